//! The scene schema. Every struct denies unknown fields; every field documents its unit and
//! default; [`super::validate()`] enforces the allowed ranges written here.

use crate::ancf::{AxialIntegration, AxialLaw, AxialStrain, BendingLaw};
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
    /// The thread model shared by every thread of the scene. Default: the paper's thread
    /// (131 GPa, 1 mm, 1440 kg/m³, full axial law, exact bending, no damping, ANCF).
    #[serde(default)]
    pub thread: ThreadModel,
    /// Straight threads, each meshed into equal elements. Default: none (a scene needs a thread
    /// or a net).
    #[serde(default)]
    pub threads: Vec<ThreadSpec>,
    /// A square-mesh net (docs/theory.md §3, §6). Its threads are numbered after `threads`: first
    /// the ones along the net's first axis, then those along its second. Default: none.
    #[serde(default)]
    pub net: Option<NetSpec>,
    /// Nodes held in place. Default: none.
    #[serde(default)]
    pub supports: Vec<Support>,
    /// Dead point loads on thread nodes. Default: none.
    #[serde(default)]
    pub loads: Vec<PointLoad>,
    /// Bullets: lumped masses at thread nodes (docs/theory.md §3). Default: none.
    #[serde(default)]
    pub bullets: Vec<BulletSpec>,
    /// A drawstring round a loop of rings, pulled in by a winch (docs/closing.md). Default:
    /// none (its stage does not run).
    #[serde(default)]
    pub drawstring: Option<DrawstringSpec>,
    /// A main tether from a chaser to a knot, paid out by a braked reel (docs/tether.md).
    /// Default: none (its stage does not run).
    #[serde(default)]
    pub tether: Option<TetherSpec>,
    /// A cloud of debris spheres (docs/theory.md §3). Default: none (no contact systems run).
    #[serde(default)]
    pub debris: Option<DebrisSpec>,
    /// Rigid debris of real shapes with six DOFs each (docs/rigid.md). Default: none (its
    /// stage does not run).
    #[serde(default)]
    pub rigid: Option<RigidSpec>,
    /// Penalty contact parameters (docs/theory.md §4). Default: the paper's.
    #[serde(default)]
    pub contact: ContactSpec,
    /// Gravity model. Default: `none`.
    #[serde(default)]
    pub gravity: Gravity,
    /// How the scene is solved.
    pub solver: Solver,
    /// What the scene may allocate, checked before anything is built. Default: [`Budget`]'s.
    #[serde(default)]
    pub budget: Budget,
}

/// The most a scene may allocate, checked by validation before anything is built: a scene
/// whose per-field values are each in range can still multiply to more than the machine holds
/// (a 1000 m net of 0.1 m cells with 1000 elements a cell is 2e11 elements). A larger model
/// raises a limit here, up to its `MAX`.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct Budget {
    /// Cable elements over every thread and the net's (≈ 6 KB each when built). Default
    /// 100,000; at most [`Budget::MAX_ELEMENTS`].
    pub elements: usize,
    /// Debris spheres (a lattice's product, a random cloud's count or a CSV file's rows).
    /// Default 1,000,000; at most [`Budget::MAX_SPHERES`].
    pub spheres: usize,
    /// Rows of the time series kept in memory: a dynamic run's steps over `output_every`, a
    /// static solve's load steps. Default 1,000,000 (≈ 100 MB); at most [`Budget::MAX_ROWS`].
    pub rows: usize,
}

impl Budget {
    /// The largest `elements` a scene may ask for.
    pub const MAX_ELEMENTS: usize = 100_000_000;
    /// The largest `spheres` a scene may ask for.
    pub const MAX_SPHERES: usize = 100_000_000;
    /// The largest `rows` a scene may ask for.
    pub const MAX_ROWS: usize = 1_000_000_000;
}

impl Default for Budget {
    fn default() -> Self {
        Budget {
            elements: 100_000,
            spheres: 1_000_000,
            rows: 1_000_000,
        }
    }
}

impl Scene {
    /// Whether the scene has threads: listed ones or a net's.
    pub fn has_threads(&self) -> bool {
        !self.threads.is_empty() || self.net.is_some()
    }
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
    /// Axial strain measure: `green` (`(|r_x|² − 1)/2`) or `engineering` (`|r_x| − 1`).
    /// Default: `green`.
    #[serde(default)]
    pub axial_strain: AxialStrain,
    /// Bending law. Default: `exact`.
    #[serde(default)]
    pub bending: BendingLaw,
    /// How an element integrates its axial energy: `full` (5-point Gauss, exact) or `lobatto`
    /// (3 points, free of membrane locking on coarse threads). Default: `full`.
    #[serde(default)]
    pub axial_integration: AxialIntegration,
    /// Kelvin–Voigt time constant `α` in `σ = E (ε + α ε̇)` (s), `[0, 1]`. Default: 0.
    #[serde(default)]
    pub damping: Real,
    /// How threads are discretized. Default: `ancf`.
    #[serde(default)]
    pub model: ThreadKind,
}

impl Default for ThreadModel {
    fn default() -> Self {
        ThreadModel {
            section: Section::Circular {
                young: 131e9,
                diameter: 0.001,
                density: 1440.0,
            },
            axial: AxialLaw::default(),
            axial_strain: AxialStrain::default(),
            bending: BendingLaw::default(),
            axial_integration: AxialIntegration::default(),
            damping: 0.0,
            model: ThreadKind::default(),
        }
    }
}

/// The thread discretization.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum ThreadKind {
    /// ANCF cable elements (positions and gradients at nodes; axial and bending stiffness).
    #[default]
    Ancf,
    /// Point masses at the nodes joined by axial springs (`k = EA/l`, tension-only under the
    /// slack law); no bending, no gradients. The model the paper compares against.
    MassSpring,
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
        /// Density ρ (kg/m³), `(0, 1e5]`; `ρ π d²/4` at least 1e-15 kg/m.
        density: Real,
    },
    /// Section properties given directly (for benchmarks such as the elastica).
    Properties {
        /// Axial stiffness EA (N), `(0, 1e15]`.
        ea: Real,
        /// Bending stiffness EI (N m²), `[0, 1e15]`.
        ei: Real,
        /// Line density ρA (kg/m), `[1e-15, 1e6]`.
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

/// A rectangular net of straight threads on a square mesh, woven at every crossing (knots),
/// with optional corner bullets, in the plane normal to its travel direction.
///
/// The net's axes: `e₁` is the unit vector of `x̂` (or `ŷ` when the travel is within 25° of
/// `x̂`) normal to the travel direction `d`, and `e₂ = d × e₁`. Threads along `e₁` come first.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct NetSpec {
    /// Side lengths `(a, b)` along `e₁`, `e₂` (m), each `(0, 1000]` and a whole number of meshes.
    pub size: (Real, Real),
    /// Mesh size: the spacing of parallel threads (m), `(0, min(a, b)]`.
    pub mesh: Real,
    /// Elements per mesh cell along each thread, `[1, 1000]`. Default: 1 (8 elements per 4 m
    /// thread at a 0.5 m mesh, the paper's net).
    #[serde(default = "default_one")]
    pub elements_per_cell: usize,
    /// Centre of the net (m). Default: origin.
    #[serde(default)]
    pub center: Vec3,
    /// Travel direction (normalized; non-zero). Default: `+z`.
    #[serde(default = "default_travel")]
    pub travel: Vec3,
    /// The initial (folded) configuration. Default: `flat`.
    #[serde(default)]
    pub fold: Fold,
    /// Bullets at the four corners. Default: none.
    #[serde(default)]
    pub bullets: Option<NetBullets>,
}

fn default_one() -> usize {
    1
}
fn default_travel() -> Vec3 {
    Vec3::Z
}

/// The initial configuration of a net (docs/folding.md has pictures).
#[derive(Debug, Clone, Copy, Default, PartialEq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case", deny_unknown_fields)]
pub enum Fold {
    /// The design configuration: a flat, unstretched net.
    #[default]
    Flat,
    /// The net scaled down in its plane about its centre by `scale`: every thread straight and
    /// shorter than its rest length, i.e. slack. Needs `thread.axial: slack` (under the full law
    /// it would start in compression).
    Compact {
        /// In-plane scale factor, `(0, 1)`.
        scale: Real,
    },
    /// Accordion pleats along both axes: every thread follows the unit-speed wave whose tangent
    /// angle to the net plane is `angle · cos(2π s / wavelength)` (s the arc length from the
    /// centre), the e₁ threads in the (e₁, d) plane and the e₂ threads in the (e₂, d) plane;
    /// heights add. Arc length is kept exactly, so the threads start at their rest length to the
    /// accuracy of the cubic elements (the summary reports the initial strain energy). In-plane
    /// shrink factor: `J₀(angle)`.
    Accordion {
        /// Largest tangent angle to the net plane (degrees), `(0, 135]`.
        angle_deg: Real,
        /// Pleat wavelength along the thread (m), `(0, max(a, b)]`. Resolve it: at 60°, 8
        /// elements per wavelength leave an rms strain of 3e-3, 16 of 4e-4.
        wavelength: Real,
    },
}

/// Corner bullets of a net (docs/theory.md §3): lumped masses shot at `speed` at `angle_deg` from
/// the travel direction, outward along each corner's diagonal; the rest of the net at rest.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct NetBullets {
    /// Mass of each bullet (kg), `(0, 1e3]`.
    pub mass: Real,
    /// Shooting speed (m/s), `[0, 1e4]`.
    pub speed: Real,
    /// Shooting angle from the travel direction (degrees), `[0, 90]`.
    pub angle_deg: Real,
    /// Thrusters on the bullets (corner units), each pushing alike. Default: none.
    #[serde(default)]
    pub thrust: Option<Thrust>,
}

/// Corner units: every bullet pushes with `force` from `start` for `duration`, along the
/// direction `angle_deg` from the travel towards its corner's outward diagonal, fixed in space
/// (the design diagonals): 90° holds the mouth open, 0° flies on. A dead force while it burns:
/// its work is energy put in from outside, which the energy audit credits.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Thrust {
    /// Force of each unit (N), `[0, 1e6]`.
    pub force: Real,
    /// Direction from the travel towards the corner's outward diagonal (degrees), `[0, 180]`.
    pub angle_deg: Real,
    /// When the units fire (s), `[0, 1e6]`. Default: 0.
    #[serde(default)]
    pub start: Real,
    /// How long they burn (s), `(0, 1e6]`.
    pub duration: Real,
    /// Feedback (beyond the paper): within the burn, the units fire only while the net's area
    /// ratio is below this, `(0, 1]`, each step deciding from the last one's (sample and hold,
    /// docs/corner_units.md). Default: none (they burn the whole duration).
    #[serde(default)]
    pub hold: Option<Real>,
}

/// A debris cloud: spheres of one radius and mass (or per-particle values), placed by a
/// generator.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct DebrisSpec {
    /// Where the spheres are.
    pub cloud: Cloud,
    /// Sphere radius (m), `(0, 100]` (the lattice's; a random cloud draws its own).
    #[serde(default = "default_radius")]
    pub radius: Real,
    /// Sphere mass (kg), `(0, 1e9]` (the lattice's; a random cloud derives it from `density`).
    #[serde(default = "default_particle_mass")]
    pub mass: Real,
    /// Initial velocity of every sphere (m/s), added to a CSV cloud's own. Default: at rest
    /// (a CSV cloud: its own).
    #[serde(default)]
    pub velocity: Vec3,
    /// A perturbation of the spheres' initial positions, for an ensemble of a chaotic run
    /// (the `seed` axis of a study). Default: none.
    #[serde(default)]
    pub jitter: Option<Jitter>,
}

/// Every sphere's initial centre moved by an offset drawn uniformly from `[−a, a]³` (a PCG
/// stream of `seed`, in sphere order): two seeds give two members of an ensemble whose
/// spread is the run's sensitivity, not a model change.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Jitter {
    /// Seed of the offsets.
    pub seed: u64,
    /// Largest offset per coordinate `a` (m), `(0, 1e-3]`.
    pub amplitude: Real,
}

fn default_radius() -> Real {
    0.15
}
fn default_particle_mass() -> Real {
    0.1
}

/// Rigid debris bodies and how they touch the threads, the spheres and each other
/// (docs/rigid.md): penalty contact with the dashpots of `contact.restitution` and the
/// friction of `contact.friction`; velocity Verlet or symplectic Euler only.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RigidSpec {
    /// The bodies, `[1, 10000]` of them with those of `file`. Default: none.
    #[serde(default)]
    pub bodies: Vec<BodySpec>,
    /// More bodies, after `bodies`: a file holding a list of `BodySpec`s, RON (or, named
    /// `*.json`, JSON), relative to the scene file (a mesh path in it, to the file). Read when
    /// the scene is checked: the resolved scene lists them in `bodies`. Default: none.
    #[serde(default)]
    pub file: Option<String>,
    /// Penalty stiffness `p` (N/m) of body–sphere and body–body contact, `(0, 1e13]`.
    /// Default: 1e6.
    #[serde(default = "default_penalty")]
    pub penalty: Real,
    /// Penalty per length `k` (N/m², force per length of thread per penetration) of a thread
    /// on a body, `(0, 1e15]`. Default: 1e7 (the distributed thread–sphere contact's
    /// of the shipped scenes).
    #[serde(default = "default_thread_penalty")]
    pub thread_penalty: Real,
    /// Points per element where a thread presses on a body (the midpoint rule of
    /// `∫ (k/2) g² ds`), `[1, 64]`. Default: 16.
    #[serde(default = "default_points")]
    pub points: u32,
}

fn default_thread_penalty() -> Real {
    1e7
}

/// One rigid body: a parry shape of uniform density, its pose and its motion at the start.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct BodySpec {
    /// The shape, in its own frame.
    pub shape: BodyShape,
    /// Density (kg/m³), `(0, 1e5]`: mass and inertia follow from the shape.
    pub density: Real,
    /// Where the shape's own origin is (m).
    pub position: Vec3,
    /// The shape's orientation as a rotation vector (axis times angle, rad), each component
    /// `[−100, 100]`. Default: none (the shape's axes are the world's).
    #[serde(default)]
    pub orientation: Vec3,
    /// Velocity of the centre of mass (m/s). Default: at rest.
    #[serde(default)]
    pub velocity: Vec3,
    /// Angular velocity in the world frame (rad/s), each component `[−1e4, 1e4]`. Default: none.
    #[serde(default)]
    pub angular_velocity: Vec3,
}

/// A rigid body's shape (parry's), in its own frame. Every size is `(0, 100]` m.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case", deny_unknown_fields)]
pub enum BodyShape {
    /// A ball about the origin.
    Ball {
        /// Radius (m).
        radius: Real,
    },
    /// A box about the origin.
    Cuboid {
        /// Half sizes along the shape's x, y, z (m).
        half_extents: Vec3,
    },
    /// A cylinder about the origin, its axis along the shape's y.
    Cylinder {
        /// Half its length (m).
        half_height: Real,
        /// Radius (m).
        radius: Real,
    },
    /// A capsule about the origin, its axis along the shape's y.
    Capsule {
        /// Half the length of its axis segment (m).
        half_height: Real,
        /// Radius (m).
        radius: Real,
    },
    /// The convex hull of `[4, 1000]` points (m), not all in one plane.
    ConvexHull {
        /// The points, in the shape's frame.
        points: Vec<Vec3>,
    },
    /// The convex hull of a mesh file's vertices, in the file's frame: Wavefront OBJ (`.obj`)
    /// or STL (`.stl`, ASCII or binary), relative to the scene file. It is read when the
    /// scene is checked and held from then on as the `convex_hull` of its hull's vertices
    /// (at most 1000): the resolved scene lists them, and runs without the file.
    Mesh {
        /// The file.
        path: String,
        /// Factor from the file's units to metres, `(0, 1e3]`. Default: 1.
        #[serde(default = "default_scale")]
        scale: Real,
    },
}

fn default_scale() -> Real {
    1.0
}

/// Debris cloud generators.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case", deny_unknown_fields)]
pub enum Cloud {
    /// The paper's lattice: `layers` of `rows × columns` spheres `spacing` apart, layers
    /// `layer_spacing` apart along the net's travel direction, centred on the net's axis, the
    /// first layer `distance` from the net's centre (origin and `+z` without a net).
    Lattice {
        /// Layers, `[1, 10000]`.
        layers: usize,
        /// Rows (along e₂), `[1, 10000]`.
        rows: usize,
        /// Columns (along e₁), `[1, 10000]`.
        columns: usize,
        /// In-layer spacing (m), `(0, 1e3]`; at least the diameter.
        spacing: Real,
        /// Layer spacing (m), `(0, 1e3]`; at least the diameter.
        layer_spacing: Real,
        /// Distance from the net's centre to the first layer along the travel (m), `[0, 1e6]`.
        distance: Real,
    },
    /// `count` non-overlapping spheres drawn uniformly in a box (seeded, reproducible).
    Random {
        /// Number of spheres, `[1, 10000000]`.
        count: usize,
        /// Seed of the PCG generator.
        seed: u64,
        /// Box centre (m).
        center: Vec3,
        /// Box half sizes (m), each `(0, 1e6]`.
        half_extent: Vec3,
        /// Radius range (m): uniform in `[min, max]`, `0 < min ≤ max ≤ 100`.
        radius_range: (Real, Real),
        /// Density (kg/m³), `(0, 1e5]`: mass `ρ 4/3 π r³`.
        density: Real,
    },
    /// Spheres read from a CSV file with the header `id,x,y,z,vx,vy,vz,radius,mass` (SI units;
    /// `id` is kept for the reader, rows are taken in file order), so clouds made elsewhere can
    /// be used as they are. A relative path is relative to the scene file.
    Csv {
        /// The file.
        path: String,
    },
}

/// Penalty contact (docs/theory.md §4).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ContactSpec {
    /// Penalty stiffness `p` (N/m), `(0, 1e13]`. Default: 1e6 (the paper's).
    #[serde(default = "default_penalty")]
    pub penalty: Real,
    /// Broadphase margin (m), `[0, 10]`: boxes are inflated by it so the pair list survives
    /// small motions. Default: 0.05.
    #[serde(default = "default_margin")]
    pub margin: Real,
    /// How a thread presses on a sphere. Default: `point` (the paper's).
    #[serde(default)]
    pub thread: ThreadContactModel,
    /// Coefficient of restitution of a head-on impact, `(0, 1]`: below 1 every contact
    /// spring gets a dashpot on its gap rate (beyond the paper). Default: 1 (elastic, the
    /// paper's).
    #[serde(default = "default_restitution")]
    pub restitution: Real,
    /// Coefficient of Coulomb friction `μ`, `[0, 10]`: above 0 every contact spring of normal
    /// force `N` gets a tangential force `−μ N w/√(|w|² + ε²)` against its slip velocity `w`
    /// (regularized Coulomb, beyond the paper). Default: 0 (frictionless, the paper's).
    #[serde(default)]
    pub friction: Real,
    /// The friction's regularizing slip velocity `ε` (m/s), `(0, 100]`: below it the friction
    /// grows linearly with the slip, as a viscous force `μ N/ε`. Default: 0.01.
    #[serde(default = "default_slip_velocity")]
    pub slip_velocity: Real,
    /// Contact of the threads with each other (beyond the paper, docs/self_contact.md): none
    /// unless set. Its dashpot and friction are the other contacts' (`restitution`,
    /// `friction`, `slip_velocity`), its skin is `margin`.
    #[serde(default)]
    pub self_contact: Option<SelfContactSpec>,
}

/// Thread–thread contact: a penalty spring at the closest points of every two elements that
/// share no node (docs/self_contact.md).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SelfContactSpec {
    /// Penalty stiffness `p` (N/m) of each contact, `(0, 1e13]`. Default: 1e6.
    #[serde(default = "default_penalty")]
    pub penalty: Real,
}

impl Default for SelfContactSpec {
    fn default() -> Self {
        SelfContactSpec {
            penalty: default_penalty(),
        }
    }
}

fn default_slip_velocity() -> Real {
    0.01
}

fn default_restitution() -> Real {
    1.0
}

fn default_penalty() -> Real {
    1e6
}
fn default_margin() -> Real {
    0.05
}
fn default_points() -> u32 {
    16
}

impl Default for ContactSpec {
    fn default() -> Self {
        ContactSpec {
            penalty: default_penalty(),
            margin: default_margin(),
            thread: ThreadContactModel::default(),
            restitution: default_restitution(),
            friction: 0.0,
            slip_velocity: default_slip_velocity(),
            self_contact: None,
        }
    }
}

/// The thread–sphere contact model (docs/theory.md §4).
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize, Deserialize)]
#[serde(rename_all = "snake_case", deny_unknown_fields)]
pub enum ThreadContactModel {
    /// The paper's: one force `−p g n` at each local minimum of the distance along a thread,
    /// with `contact.penalty` (N/m).
    #[default]
    Point,
    /// Beyond the paper: a penalty per length along the thread, `V = ∫ (k/2) g² ds` over the
    /// penetrating part, by the midpoint rule on `points` equal pieces of each element. A
    /// thread bent around a sphere is pushed out wherever it penetrates, not at one point
    /// only (which let a second penetration grow unseen and then inject its energy,
    /// docs/paper_capture.md).
    Distributed {
        /// `k` (N/m², force per length per penetration), `(0, 1e15]`.
        penalty: Real,
        /// Points per element, `[1, 64]`: a sphere of radius `R` sinks at most `(l/n)²/(8R)`
        /// between two of them before one engages. Default: 16.
        #[serde(default = "default_points")]
        points: u32,
    },
}

/// A closing drawstring (docs/closing.md): a massless string through frictionless rings,
/// pulled in by a winch with a tension that rises from 0 at `start` to `pull` over `ramp`,
/// until it is reeled in to `closed_length`; from there it is elastic and tension-only.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct DrawstringSpec {
    /// The rings it runs through, in order round the loop. Default: `rim`.
    #[serde(default)]
    pub rings: Rings,
    /// Axial stiffness `EA` of the string (N), `(0, 1e12]`.
    pub ea: Real,
    /// Its length when reeled in completely (m), `(0, 1e6]`: the closed mouth's perimeter.
    pub closed_length: Real,
    /// The winch's pull (N), `[0, 1e9]`.
    pub pull: Real,
    /// What starts the winch: `time` (at `start`), `first_contact` (the first thread–sphere
    /// contact) or `area_peak` (the net's area ratio fallen 0.01 below its largest), `start`
    /// after the event. Default: `time`.
    #[serde(default)]
    pub trigger: WinchTrigger,
    /// When the winch starts (s), `[0, 1e6]`: the time itself with the `time` trigger, the
    /// delay after the event with the others; 0 in a static scene. Default: 0.
    #[serde(default)]
    pub start: Real,
    /// How long the pull takes to rise from 0 to `pull` (s): `(0, 1e6]` in a dynamic scene
    /// (a pull switched on at once would do work no step resolves), 0 in a static one, where
    /// the load steps raise it. Default: 0.
    #[serde(default)]
    pub ramp: Real,
}

/// The main tether (docs/tether.md): a massless line from a chaser to a knot, paid out by a
/// reel whose motor runs at `rate` from `start` and whose brake gives line at `brake`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct TetherSpec {
    /// The chaser the tether is reeled from.
    pub chaser: ChaserSpec,
    /// The knot it is tied to. Default: `centre`.
    #[serde(default)]
    pub knot: TetherKnot,
    /// Axial stiffness `EA` of the line (N), `(0, 1e12]`.
    pub ea: Real,
    /// The length paid out at the start (m), `(0, 1e6]`.
    pub paid_out: Real,
    /// The brake's tension (N), `(0, 1e9]`: above it the reel gives line and the brake
    /// dissipates its work. Default: none (the reel never slips).
    #[serde(default)]
    pub brake: Option<Real>,
    /// The motor's rate (m/s), `[-1e3, 1e3]`: > 0 pays out, < 0 reels in (the paid-out length
    /// must stay above 0 for the whole run). Default: 0.
    #[serde(default)]
    pub rate: Real,
    /// When the motor starts (s), `[0, 1e6]`. Default: 0.
    #[serde(default)]
    pub start: Real,
}

/// The chaser: a point mass, or a point held in place (a chaser much heavier than the net, in
/// the frame of the scene's gravity).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ChaserSpec {
    /// Where it starts (m).
    pub position: Vec3,
    /// Its velocity at the start (m/s); zero for a held chaser. Default: 0.
    #[serde(default)]
    pub velocity: Vec3,
    /// Its mass (kg), `(0, 1e9]`. Default: none (held in place).
    #[serde(default)]
    pub mass: Option<Real>,
}

/// The knot a tether is tied to.
#[derive(Debug, Clone, Copy, Default, PartialEq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case", deny_unknown_fields)]
pub enum TetherKnot {
    /// The net's centre knot (a net of an even number of cells each way has one).
    #[default]
    Centre,
    /// This node.
    Node(NodeRef),
}

/// What starts a drawstring's winch.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum WinchTrigger {
    /// A set time, `start`.
    #[default]
    Time,
    /// The first thread–sphere contact, after the step in which it begins (scenes with debris).
    FirstContact,
    /// The net's area ratio fallen [`AREA_PEAK_FALL`] below the largest it has reached, after
    /// the step in which it does (scenes with a net).
    AreaPeak,
}

/// How far (in area ratio) the net's area must fall below its largest for the `area_peak`
/// trigger: the peak is past, not a wobble at it.
pub const AREA_PEAK_FALL: Real = 0.01;

/// Where a drawstring's rings are.
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case", deny_unknown_fields)]
pub enum Rings {
    /// The net's edge knots, counter-clockwise about its travel from the first corner
    /// (`2 (a + b)/mesh` rings).
    #[default]
    Rim,
    /// These nodes, at least 3 and each once, the loop closing from the last to the first.
    Nodes(Vec<NodeRef>),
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
    /// Mass matrix: `consistent` (exact, constant, factored once) or `lumped` (HRZ diagonal: no
    /// factorization, a larger critical step, measured in docs/tradeoff.md). Default:
    /// `consistent`.
    #[serde(default)]
    pub mass: MassMatrix,
    /// Run an explicit integrator even when `dt` is above the estimated critical step or the
    /// limit penalty contact sets (the run is then watched for blow-up and stopped with a
    /// diagnosis). Default: false, such a scene is refused.
    #[serde(default)]
    pub force_step: bool,
    /// Newton's method of the implicit integrators: `modified` (the factored Newton matrix is
    /// kept across iterations and steps and refreshed when convergence slows, the step size
    /// changes or contact changes the pattern) or `full` (a new Jacobian and factorization
    /// every iteration). Both converge to the same tolerances, which leave modified Newton
    /// less accurate below ~2× the critical step (docs/tradeoff.md); docs/performance.md
    /// measures the cost. Default: `auto`, each integrator's faster one on the capture
    /// (`modified` for generalized-α and Newmark, `full` for `energy_momentum`).
    #[serde(default)]
    pub newton: NewtonMethod,
    /// The most sub-steps, accepted and rejected, an implicit step may take when its Newton
    /// does not converge at the full step, `[1, 1e9]`; past it the run stops with a diagnosis
    /// (a scene that converges only at tiny sub-steps would otherwise grind on without end).
    /// Default: 10,000.
    #[serde(default = "default_max_substeps")]
    pub max_substeps: usize,
}

/// [`DynamicSolver::max_substeps`]'s default, generous: a hundred times what a legitimate
/// contact cascade takes (Newmark through a thread–sphere contact at 4e-4 s cuts a step
/// 2¹¹-fold and takes over 100 sub-steps).
pub const DEFAULT_MAX_SUBSTEPS: usize = 10_000;

fn default_max_substeps() -> usize {
    DEFAULT_MAX_SUBSTEPS
}

/// How the implicit integrators run Newton's method.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum NewtonMethod {
    /// The integrator's own choice: [`NewtonMethod::Modified`] for generalized-α (and Newmark),
    /// [`NewtonMethod::Full`] for the energy–momentum step, whose slack net's matrices change
    /// too much from step to step to keep (the 5 m capture's deployment at 1e-4 s: modified
    /// 11,895 iterations and 193 rejected steps against full's 4,200 and 5).
    #[default]
    Auto,
    /// Keep the factored Newton matrix while it converges fast (refresh when it slows).
    Modified,
    /// A new Jacobian and factorization every iteration.
    Full,
}

impl NewtonMethod {
    /// This method, or `default` for [`NewtonMethod::Auto`].
    pub fn or(self, default: NewtonMethod) -> NewtonMethod {
        match self {
            NewtonMethod::Auto => default,
            chosen => chosen,
        }
    }
}

fn default_output_every() -> usize {
    1
}

/// Which mass matrix the integrator uses.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum MassMatrix {
    /// The consistent cubic-Hermite mass.
    #[default]
    Consistent,
    /// The HRZ lumped (diagonal) mass.
    Lumped,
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
    /// The average-vector-field midpoint step: implicit, energy-consistent (no numerical
    /// dissipation), Newton on the Jacobian.
    EnergyMomentum,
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
            Integrator::EnergyMomentum => "energy_momentum",
        }
    }
}
