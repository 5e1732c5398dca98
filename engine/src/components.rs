//! hecs components. An entity gets only the components its role needs: a free node carries no
//! `Fixed`, an unloaded node no `PointLoad`, so systems that query them see only what a scene
//! asks for.
//!
//! *Slots* are the 3-vector coordinate groups the packed state numbers: a node's position, or
//! one thread's gradient at a node. A knot shared by two threads is one position entity with a
//! gradient entity per thread.

use crate::ancf::{AxialIntegration, AxialLaw, AxialStrain, BendingLaw};
use crate::body::{Frame, Quat};
use crate::math::{Real, Vec3};
use crate::scene::BodyShape;
use crate::spring::Spring;
use hecs::Entity;

/// The position of a node (m): a position slot.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Position(pub Vec3);

/// The velocity of a position slot (m/s).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Velocity(pub Vec3);

/// The position gradient `∂r/∂x` of one thread at a node (1): a gradient slot.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Gradient(pub Vec3);

/// The rate of a gradient slot (1/s).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct GradientRate(pub Vec3);

/// The design (unfolded, unstretched) value of a slot: a node's design point or a thread's
/// design tangent. A folded net starts away from it; the explicit critical step is also
/// estimated there, where slack threads are taut.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Reference(pub Vec3);

/// A slot held in place (a support).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Fixed;

/// A dead load on a position slot (N).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PointLoad(pub Vec3);

/// A bullet: a lumped mass (kg) on the position slot of the node entity it is attached to.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Bullet {
    /// Mass (kg).
    pub mass: Real,
}

/// A debris sphere on the position entity it is (docs/theory.md §3: 3 DOFs, `M = m I₃`).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Particle {
    /// Order in the cloud (numbering is by this, not by hecs row).
    pub index: usize,
    /// The sphere's number in the user's terms ([`crate::debris::ParticleInit::id`]).
    pub id: u64,
    /// Radius (m).
    pub radius: Real,
    /// Mass (kg).
    pub mass: Real,
}

/// A rigid debris body on the position entity of its centre of mass (docs/rigid.md: the
/// slot carries `c` and `ċ`, this its shape, mass properties and rotation).
#[derive(Debug, Clone, PartialEq)]
pub struct Body {
    /// Order in the scene's list (numbering is by this, not by hecs row).
    pub index: usize,
    /// The shape, in its own frame.
    pub shape: BodyShape,
    /// Mass (kg).
    pub mass: Real,
    /// Principal moments of inertia (kg m²).
    pub inertia: Vec3,
    /// The shape's frame in the principal frame.
    pub frame: Frame,
    /// Principal frame to world.
    pub rotation: Quat,
    /// Angular momentum about the centre of mass, world frame (kg m²/s).
    pub momentum: Vec3,
}

/// Cross-section and constitutive choices of a cable element.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct CableSection {
    /// Axial stiffness EA (N).
    pub ea: Real,
    /// Bending stiffness EI (N m²).
    pub ei: Real,
    /// Line density ρA (kg/m).
    pub rho_a: Real,
    /// Thread radius (m), for contact.
    pub radius: Real,
    /// Kelvin–Voigt time constant (s).
    pub damping: Real,
    /// Axial law.
    pub axial: AxialLaw,
    /// Bending law.
    pub bending: BendingLaw,
    /// How the axial energy is integrated.
    pub axial_integration: AxialIntegration,
    /// The axial strain measure.
    pub axial_strain: AxialStrain,
}

/// One ANCF cable element: its four slots `[r_i, r'_i, r_j, r'_j]` and reference length.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Cable {
    /// Slot entities in element order.
    pub slots: [Entity; 4],
    /// Reference (unstretched) length (m).
    pub length: Real,
    /// Section and laws.
    pub section: CableSection,
}

/// One spring of the mass–spring thread model between two node entities.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SpringLink {
    /// The node entities `[i, j]`.
    pub ends: [Entity; 2],
    /// Its parameters.
    pub spring: Spring,
    /// Line density ρA (kg/m): half the spring's mass goes to each end.
    pub rho_a: Real,
}

/// A thread: its nodes, gradients and elements in order along its arc coordinate `ζ`.
#[derive(Debug, Clone, PartialEq)]
pub struct Thread {
    /// Order of threads in the scene (numbering is by this, not by hecs row).
    pub index: usize,
    /// Position entities of its nodes, `elements + 1` of them.
    pub nodes: Vec<Entity>,
    /// This thread's gradient entities at those nodes (none for mass–spring threads).
    pub gradients: Vec<Entity>,
    /// Its element (cable or spring) entities.
    pub elements: Vec<Entity>,
}

/// A closing drawstring: the node entities of its rings in loop order, and its string and
/// winch.
#[derive(Debug, Clone, PartialEq)]
pub struct DrawstringLoop {
    /// The rings' position entities, each once, the loop closing from the last to the first.
    pub rings: Vec<Entity>,
    /// String and winch.
    pub string: crate::drawstring::Drawstring,
}

/// The chaser a tether is reeled from: a point mass (kg) on its position entity, or, with
/// [`Fixed`], a point held in place (mass 0).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Chaser {
    /// Mass (kg).
    pub mass: Real,
}

/// The main tether: the chaser's and the knot's position entities, and its line and reel.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct TetherLine {
    /// `[chaser, knot]`.
    pub ends: [Entity; 2],
    /// Line and reel.
    pub tether: crate::tether::Tether,
}

/// A corner unit's thruster on a bullet's node: a dead force while it burns.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Thruster {
    /// Force (N).
    pub force: Vec3,
    /// When it fires (s).
    pub start: Real,
    /// When it stops (s).
    pub stop: Real,
    /// Whether its feedback lets it fire now (always, without one: `thrust.hold`).
    pub on: bool,
}

impl Thruster {
    /// The force at time `t`: `force` in `[start, stop)` while [`Thruster::on`], else 0.
    pub fn force_at(&self, t: Real) -> Vec3 {
        if self.on && t >= self.start && t < self.stop {
            self.force
        } else {
            Vec3::ZERO
        }
    }
}
