//! # snare
//!
//! Tethered-net capture of space debris: threads as ANCF cable elements, penalty contact,
//! explicit and implicit time stepping. This crate is the facade users embed and the `snare`
//! command line; the data model is [`engine`] (`snare-engine`) and the ordered systems are
//! [`systems`] (`snare-systems`).
//!
//! ```no_run
//! let mut sim = snare::Simulation::from_file("scenes/cantilever.ron")?;
//! let summary = sim.run()?;
//! println!("{}", summary.to_json());
//! # Ok::<(), snare::Error>(())
//! ```
//!
//! * [`simulation`]: scene → world → packed state → the run loop, its observers, pauses
//!   ([`Simulation::run_until`]), clean stops and the summary (with the energy audit).
//! * [`checkpoint`]: the restartable state of a run (bit-identical resume).
//! * [`error`]: what the calls fail with ([`Error`]).
//! * [`output`]: atomic writes and the time series; [`vtk`]: ParaView frames; [`plot`] and
//!   [`snapshot`]: PNG plots and configuration panels.
//! * [`provenance`]: the version, commit, resolved scene and its hash an output carries.
//! * [`sweep`]: parameter studies (cases in parallel, shards, merge); [`tradeoff`]: the
//!   work–precision study of the integrators.

#![warn(missing_docs)]

pub mod checkpoint;
pub mod error;
pub mod output;
pub mod plot;
pub mod provenance;
pub mod simulation;
pub mod snapshot;
pub mod sweep;
pub mod tradeoff;
pub mod vtk;

pub use error::Error;
pub use simulation::{BodyNow, RunSummary, Simulation, SimulationBuilder, TetherNow};
/// The data model (`snare-engine`), documented here: scenes, state, elements, gravity.
#[doc(inline)]
pub use snare_engine as engine;
/// The ordered systems (`snare-systems`), documented here: contact, assembly, solvers,
/// integrators, metrics.
#[doc(inline)]
pub use snare_systems as systems;
