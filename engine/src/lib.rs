//! # snare-engine: the data model
//!
//! Everything that describes a simulation and the element math that turns a configuration into
//! forces, lives here; the order in which that math is applied lives in `snare-systems`.
//!
//! Data flows one way:
//!
//! ```text
//! scene.ron ─load+validate─▶ Scene ─build─▶ hecs World ─pack─▶ State (structure of arrays)
//!                                               ▲                 │
//!                                               └── write_back ───┘ (each sample, the end)
//! ```
//!
//! The systems run over the [`state::State`] only; the world is written back from it at every
//! sample and at the end of a run ([`state::State::write_back`]), so what is not a hot loop (an
//! embedder, an observer) can read a node, a bullet or a sphere by its entity.
//!
//! * [`scene`]: the serde schema of a scene file, RON loading with spans, and validation.
//! * [`components`] and [`build`]: the hecs entities (nodes, gradient slots, cable elements,
//!   bullets, debris) a scene becomes.
//! * [`net`]: thread layouts: straight threads and the net generator with its folds.
//! * [`state`]: the packed buffers the hot loops run over, with the DOF numbering they own.
//! * [`ancf`]: the gradient-deficient ANCF cable element (docs/theory.md §1).
//! * [`debris`]: the debris cloud generators (lattice, seeded random).
//! * [`body`]: rigid debris bodies: parry shapes, mass properties, the free rotation.
//! * [`mesh`]: mesh files (OBJ, STL) read into a body's convex hull.
//! * [`spring`]: the mass–spring thread model (to compare with).
//! * [`drawstring`]: the closing drawstring through rings, pulled in by a winch.
//! * [`mod@line`]: the capped-tension law of a line held by a winch or a reel.
//! * [`tether`]: the main tether from a chaser to the net, paid out by a braked reel.
//! * [`gravity`]: the four gravity models with their Jacobians (docs/theory.md §2).

#![warn(missing_docs)]
// Element math is written over slot indices `k, m ∈ 0..4` as in the equations (K_km, S_k);
// iterator rewrites of those 4×4 loops hide the indices the doc comments cite.
#![allow(clippy::needless_range_loop)]

pub mod ancf;
pub mod body;
pub mod build;
pub mod components;
pub mod debris;
pub mod drawstring;
pub mod gravity;
pub mod line;
pub mod math;
pub mod mesh;
pub mod net;
pub mod scene;
pub mod spring;
pub mod state;
pub mod tether;

pub use hecs;
pub use math::{Mat3, Real, Vec3};
