//! The ctopt harness library: validation by replaying planned inputs in independent simulators.

pub mod replay;
