//! The integrate stage: the time steppers, the explicit step's limit, and the blow-up guard.

pub mod critical;
pub mod energy_momentum;
pub mod explicit;
pub mod guard;
pub mod implicit;
pub mod newton;
pub mod stepper;
