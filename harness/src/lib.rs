//! The ctopt harness library: validation by replaying planned inputs in independent simulators.

pub mod control;
pub mod engines;
pub mod pictures;
pub mod plan_cmd;
pub mod plots;
pub mod regress;
pub mod sweep;
pub mod validate;

mod io;
