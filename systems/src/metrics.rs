//! The observers of a run: its energy audit, the captured count and the deployment metrics.

pub mod audit;
pub mod capture;
pub mod deployment;
