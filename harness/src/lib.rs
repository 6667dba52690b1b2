//! The ctopt harness library: validation by replaying planned inputs in independent simulators.

pub mod plan_cmd;
pub mod plots;
pub mod regress;
pub mod replay;
pub mod validate;

mod io;
