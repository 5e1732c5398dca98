//! # snare-systems: the ordered systems
//!
//! Systems run over the packed [`State`](snare_engine::state::State) in a fixed order written
//! once in [`schedule::Stage`]. Each module is one stage or the machinery of one:
//!
//! * [`pattern`]: the block-sparse pattern of the global matrices, built once per topology,
//!   with each element's block positions precomputed so refills are index arithmetic.
//! * [`assembly`]: global internal, damping, gravity and load forces and their Jacobians.
//! * [`audit`]: the energy and momentum balance of a run (dissipation, contact, integrator).
//! * [`broadphase`]: a parry BVH over thread elements and a cell grid over sphere centres
//!   (BVH fallback), searched again only past the Verlet skin.
//! * [`capture`]: the captured count by the generalized winding number of the closed net.
//! * [`contact`]: thread–sphere and sphere–sphere narrowphase and penalty forces.
//! * [`friction`]: regularized Coulomb friction of a contact and its Jacobians.
//! * [`par`]: deterministic data parallelism (fixed chunks, partial sums in order).
//! * [`spheres`]: the sphere–sphere kernel: per-pair forces and per-sphere sums, in parallel.
//! * [`linear`]: sparse LU and Cholesky (faer) with the symbolic factorization reused.
//! * [`statics`]: static equilibrium by Newton's method with load stepping.
//! * [`explicit`]: velocity Verlet and symplectic Euler with the consistent mass matrix factored
//!   once.
//! * [`deployment`]: the net's deployment metrics (area ratio, travel, effective period).
//! * [`guard`]: blow-up detection (non-finite state, energy growth) and where it is worst.
//! * [`critical`]: the explicit critical step from the highest eigenfrequency (Lanczos).
//! * [`implicit`]: generalized-α (Newmark at ρ∞ = 1) with full or modified Newton, step
//!   rejection and regrowth.
//! * [`stepper`]: the integrator a scene names, behind one interface.
//! * [`schedule`]: the stage order, the systems a scene needs, and per-stage timers.

#![warn(missing_docs)]
// Element math is written over slot indices `k, m ∈ 0..4` as in the equations (K_km, S_k);
// iterator rewrites of those 4×4 loops hide the indices the doc comments cite.
#![allow(clippy::needless_range_loop)]

pub mod assembly;
pub mod audit;
pub mod broadphase;
pub mod capture;
pub mod contact;
pub mod critical;
pub mod deployment;
pub mod explicit;
pub mod friction;
pub mod guard;
pub mod implicit;
pub mod linear;
pub mod par;
pub mod pattern;
pub mod schedule;
pub mod spheres;
pub mod statics;
pub mod stepper;

pub use assembly::{Assembler, Energies};
pub use schedule::{Stage, StageTimers};
