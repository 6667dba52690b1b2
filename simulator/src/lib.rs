//! simulator
//!
//! * [`lcp`]: linear complementarity problems (`z >= 0`, `w = M z + q >= 0`, `z'w = 0`) and
//!   Lemke's algorithm ([`lcp::LemkeSolver`]), with the JSON problem file format used by
//!   `ctopt lcp solve` and for dumping failing time-step LCPs.

pub mod lcp;
pub mod rollout;
pub mod stepper;
