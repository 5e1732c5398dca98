//! The scene schema. Every struct denies unknown fields; every field documents its unit and
//! default; [`super::validate`] enforces the allowed ranges written here.

use crate::ancf::{AxialLaw, BendingLaw};
use crate::gravity::Gravity;
use crate::math::{Real, Vec3};
use serde::{Deserialize, Serialize};

/// A whole scene: what exists, what acts on it, and how it is solved.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Scene {
    /// A name for outputs (no unit). Default: `"scene"`.
    #[serde(default = "default_name")]
    pub name: String,
    /// The thread model shared by every thread of the scene.
    pub thread: ThreadModel,
    /// Straight threads, each meshed into equal elements. At least one.
    pub threads: Vec<ThreadSpec>,
    /// Nodes held in place. Default: none.
    #[serde(default)]
    pub supports: Vec<Support>,
    /// Dead point loads on thread nodes. Default: none.
    #[serde(default)]
    pub loads: Vec<PointLoad>,
    /// Bullets: lumped masses at thread nodes (PHYSICS.md §3). Default: none.
    #[serde(default)]
    pub bullets: Vec<BulletSpec>,
    /// Gravity model. Default: `none`.
    #[serde(default)]
    pub gravity: Gravity,
    /// How the scene is solved.
    pub solver: Solver,
}

fn default_name() -> String {
    "scene".into()
}

/// The cross-section and material of the threads, and the constitutive choices.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ThreadModel {
    /// Cross-section and material.
    pub section: Section,
    /// Axial law. Default: `full`.
    #[serde(default)]
    pub axial: AxialLaw,
    /// Bending law. Default: `exact`.
    #[serde(default)]
    pub bending: BendingLaw,
    /// Kelvin–Voigt time constant `α` in `σ = E (ε + α ε̇)` (s), `[0, 1]`. Default: 0.
    #[serde(default)]
    pub damping: Real,
}

/// A thread cross-section.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case", deny_unknown_fields)]
pub enum Section {
    /// A solid circular section of a homogeneous material.
    Circular {
        /// Young's modulus E (Pa), `(0, 1e13]`.
        young: Real,
        /// Diameter d (m), `(0, 1]`.
        diameter: Real,
        /// Density ρ (kg/m³), `(0, 1e5]`.
        density: Real,
    },
    /// Section properties given directly (for benchmarks such as the elastica).
    Properties {
        /// Axial stiffness EA (N), `(0, 1e15]`.
        ea: Real,
        /// Bending stiffness EI (N m²), `[0, 1e15]`.
        ei: Real,
        /// Line density ρA (kg/m), `(0, 1e6]`.
        rho_a: Real,
        /// Contact radius of the thread (m), `(0, 1]`. Default: 0.
        #[serde(default)]
        radius: Real,
    },
}

/// Derived section properties.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SectionProperties {
    /// Axial stiffness EA (N).
    pub ea: Real,
    /// Bending stiffness EI (N m²).
    pub ei: Real,
    /// Line density ρA (kg/m).
    pub rho_a: Real,
    /// Thread radius (m).
    pub radius: Real,
}

impl Section {
    /// EA, EI, ρA and the radius of this section (`A = π d²/4`, `I = π d⁴/64`).
    pub fn properties(&self) -> SectionProperties {
        match *self {
            Section::Circular {
                young,
                diameter,
                density,
            } => {
                let area = std::f64::consts::PI * diameter * diameter / 4.0;
                let inertia = area * diameter * diameter / 16.0;
                SectionProperties {
                    ea: young * area,
                    ei: young * inertia,
                    rho_a: density * area,
                    radius: 0.5 * diameter,
                }
            }
            Section::Properties {
                ea,
                ei,
                rho_a,
                radius,
            } => SectionProperties {
                ea,
                ei,
                rho_a,
                radius,
            },
        }
    }
}

/// A straight thread from `start` to `end`, unstretched, meshed into `elements` equal elements.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ThreadSpec {
    /// First end (m).
    pub start: Vec3,
    /// Second end (m); distinct from `start`.
    pub end: Vec3,
    /// Number of elements, `[1, 100000]`.
    pub elements: usize,
    /// Initial velocity of every node (m/s). Default: zero.
    #[serde(default)]
    pub velocity: Vec3,
}

/// A node of a thread: `node` counts from 0 at `start` to `elements` at `end`.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct NodeRef {
    /// Index into `threads`.
    pub thread: usize,
    /// Node index along the thread, `[0, elements]`.
    pub node: usize,
}

/// How a node is held.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum SupportKind {
    /// Position held; the thread may turn freely.
    Pinned,
    /// Position and gradient held (a cantilever root).
    Clamped,
}

/// A support at a node.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Support {
    /// Where.
    pub at: NodeRef,
    /// How.
    pub kind: SupportKind,
}

/// A dead (constant direction and size) load at a node.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct PointLoad {
    /// Where.
    pub at: NodeRef,
    /// Force (N).
    pub force: Vec3,
}

/// A bullet: a lumped mass added to a node's position DOFs.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct BulletSpec {
    /// Where.
    pub at: NodeRef,
    /// Mass (kg), `(0, 1e6]`.
    pub mass: Real,
}

/// How a scene is solved.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case", deny_unknown_fields)]
pub enum Solver {
    /// Static equilibrium under the loads, by Newton's method with load stepping.
    Static(StaticSolver),
    /// Time integration.
    Dynamic(DynamicSolver),
}

/// Parameters of the static Newton solve.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct StaticSolver {
    /// Number of equal load increments, `[1, 100000]`. Default: 20.
    #[serde(default = "default_load_steps")]
    pub load_steps: usize,
    /// Convergence tolerance on the residual relative to the load scale, `(0, 1e-2]`.
    /// Default: 1e-8 (round-off floors it near 1e-10 for EA/P ~ 1e5).
    #[serde(default = "default_tolerance")]
    pub tolerance: Real,
    /// Newton iterations allowed per increment, `[1, 1000]`. Default: 50.
    #[serde(default = "default_max_iterations")]
    pub max_iterations: usize,
}

fn default_load_steps() -> usize {
    20
}
fn default_tolerance() -> Real {
    1e-8
}
fn default_max_iterations() -> usize {
    50
}

impl Default for StaticSolver {
    fn default() -> Self {
        StaticSolver {
            load_steps: default_load_steps(),
            tolerance: default_tolerance(),
            max_iterations: default_max_iterations(),
        }
    }
}

/// Parameters of a time integration.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct DynamicSolver {
    /// The integrator.
    pub integrator: Integrator,
    /// Time step (s), `(0, 1]`.
    pub dt: Real,
    /// Simulated duration (s), `(0, 1e6]`.
    pub duration: Real,
    /// Write one time-series row every this many steps, `[1, 1e9]`. Default: 1.
    #[serde(default = "default_output_every")]
    pub output_every: usize,
    /// Run an explicit integrator even when `dt` is above the estimated critical step (the run
    /// is then watched for blow-up and stopped with a diagnosis). Default: false, such a scene
    /// is refused.
    #[serde(default)]
    pub force_step: bool,
}

fn default_output_every() -> usize {
    1
}

/// Time integrators.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case", deny_unknown_fields)]
pub enum Integrator {
    /// Velocity Verlet (leapfrog) with the consistent mass matrix, factored once.
    VelocityVerlet,
    /// Symplectic (semi-implicit) Euler, first order, same cost as Verlet.
    SymplecticEuler,
    /// Newmark average acceleration (generalized-α with ρ∞ = 1), Newton on the Jacobian.
    Newmark,
    /// Generalized-α (Chung–Hulbert) with Newton on the Jacobian.
    GeneralizedAlpha {
        /// Spectral radius at infinite frequency, `[0, 1]`: 1 keeps every mode, 0 damps the
        /// highest ones out in one step.
        rho_inf: Real,
    },
}

impl Integrator {
    /// Whether the scheme is explicit (conditionally stable).
    pub fn is_explicit(&self) -> bool {
        matches!(
            self,
            Integrator::VelocityVerlet | Integrator::SymplecticEuler
        )
    }

    /// A short name for summaries.
    pub fn name(&self) -> &'static str {
        match self {
            Integrator::VelocityVerlet => "velocity_verlet",
            Integrator::SymplecticEuler => "symplectic_euler",
            Integrator::Newmark => "newmark",
            Integrator::GeneralizedAlpha { .. } => "generalized_alpha",
        }
    }
}
