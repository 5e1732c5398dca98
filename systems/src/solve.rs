//! The solve stage: sparse linear solves and the static Newton solver.

pub mod linear;
pub mod statics;
