//! Rigid debris bodies (docs/rigid.md): a parry shape of uniform density with six DOFs, its
//! centre of mass a position slot of the packed state and its orientation and angular momentum
//! carried beside it.
//!
//! A body's own frame is its principal frame at the centre of mass `c`, so its inertia is the
//! diagonal `I = diag(I₁, I₂, I₃)`. Its orientation `R` maps that frame to the world, and its
//! state is `(c, ċ, R, L)` with `L` the angular momentum about `c` in the world frame, so
//! `ω = R I⁻¹ Rᵀ L` and `T_rot = ½ Πᵀ I⁻¹ Π` with `Π = Rᵀ L` (Euler's equations
//! `L̇ = τ`). The rotation is stepped by the splitting of the free rigid body into its three
//! principal rotations (Dullweber, Leimkuhler and McLachlan, J. Chem. Phys. 107, 1997):
//! each `H_i = Π_i²/(2 I_i)` turns the body about its axis `i` at the constant rate
//! `Π_i/I_i`, exactly, so the composition `1(h/2) 2(h/2) 3(h) 2(h/2) 1(h/2)` is symplectic,
//! time-reversible and second order, keeps `L` exactly and `T_rot` within a bounded `O(h²)`.

use crate::math::{Real, Vec3};
use crate::scene::{BodyShape, BodySpec};
use parry3d_f64::mass_properties::MassProperties;
use parry3d_f64::shape::SharedShape;

/// A rotation of the physics scalar.
pub type Quat = glam::DQuat;

/// The shape's frame in the body's principal frame: a point `y` of the shape is at
/// `b = rotation·y + translation` in the body frame.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Frame {
    /// Shape axes to principal axes.
    pub rotation: Quat,
    /// The shape's origin in the principal frame (m).
    pub translation: Vec3,
}

/// A body's state at the start and its constant mass properties.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct BodyInit {
    /// Mass (kg).
    pub mass: Real,
    /// Principal moments of inertia about the centre of mass (kg m²).
    pub inertia: Vec3,
    /// The shape's frame in the principal frame.
    pub frame: Frame,
    /// Centre of mass (m).
    pub center: Vec3,
    /// Velocity of the centre of mass (m/s).
    pub velocity: Vec3,
    /// Principal frame to world.
    pub rotation: Quat,
    /// Angular momentum about the centre of mass, world frame (kg m²/s).
    pub momentum: Vec3,
}

/// The parry shape of `shape`, or `None` for a convex hull of degenerate points and for a
/// mesh file, which a checked scene holds as its hull ([`crate::mesh`]).
pub fn parry_shape(shape: &BodyShape) -> Option<SharedShape> {
    Some(match shape {
        BodyShape::Ball { radius } => SharedShape::ball(*radius),
        BodyShape::Cuboid { half_extents: h } => SharedShape::cuboid(h.x, h.y, h.z),
        BodyShape::Cylinder {
            half_height,
            radius,
        } => SharedShape::cylinder(*half_height, *radius),
        BodyShape::Capsule {
            half_height,
            radius,
        } => SharedShape::capsule_y(*half_height, *radius),
        BodyShape::ConvexHull { points } => SharedShape::convex_hull(points)?,
        BodyShape::Mesh { .. } => return None,
    })
}

/// Whether `mp` is a solid's: a finite, positive mass and principal inertia (a hull of
/// points in one plane or on a line has neither).
pub fn solid(mp: &MassProperties) -> bool {
    let inverse = [mp.inv_mass, mp.inv_principal_inertia.min_element()];
    inverse.iter().all(|&x| x > 0.0 && x.is_finite())
}

impl BodyInit {
    /// The body of `spec`, or `None` if its shape is degenerate (a hull of coplanar points)
    /// or its mass properties are not finite and positive.
    pub fn new(spec: &BodySpec) -> Option<Self> {
        let shape = parry_shape(&spec.shape)?;
        let mp = shape.mass_properties(spec.density);
        if !solid(&mp) {
            return None;
        }
        // parry's principal frame `F` maps principal axes to shape axes: `y = com + F b`.
        let f = mp.principal_inertia_local_frame;
        let turned = Quat::from_scaled_axis(spec.orientation);
        let rotation = (turned * f).normalize();
        let inertia = mp.inv_principal_inertia.recip();
        let omega = rotation.inverse() * spec.angular_velocity;
        Some(BodyInit {
            mass: 1.0 / mp.inv_mass,
            inertia,
            frame: Frame {
                rotation: f.inverse(),
                translation: -(f.inverse() * mp.local_com),
            },
            center: spec.position + turned * mp.local_com,
            velocity: spec.velocity,
            rotation,
            momentum: rotation * (inertia * omega),
        })
    }
}

/// Turn `rotation` over `h` as the free body with angular momentum `momentum` (world frame,
/// constant over the flow) and principal moments `inertia` turns: the splitting above.
pub fn free_rotation(rotation: Quat, momentum: Vec3, inertia: Vec3, h: Real) -> Quat {
    let mut r = rotation;
    for (axis, part) in [(0, 0.5), (1, 0.5), (2, 1.0), (1, 0.5), (0, 0.5)] {
        let pi = r.inverse() * momentum;
        let e = Vec3::AXES[axis];
        r *= Quat::from_axis_angle(e, part * h * pi[axis] / inertia[axis]);
    }
    r.normalize()
}

/// The surface of `shape` as triangles, in the shape's own frame: `(vertices, triangles)`,
/// each triangle's vertex indices counter-clockwise seen from outside (parry's
/// triangulations; a ball and a capsule in 16 × 8 facets, a cylinder in 24: pictures).
pub fn surface(shape: &BodyShape) -> (Vec<Vec3>, Vec<[u32; 3]>) {
    let shape = parry_shape(shape).expect("validation refused degenerate bodies");
    if let Some(b) = shape.as_ball() {
        b.to_trimesh(16, 8)
    } else if let Some(c) = shape.as_cuboid() {
        c.to_trimesh()
    } else if let Some(c) = shape.as_cylinder() {
        c.to_trimesh(24)
    } else if let Some(c) = shape.as_capsule() {
        c.to_trimesh(16, 8)
    } else if let Some(h) = shape.as_convex_polyhedron() {
        h.to_trimesh()
    } else {
        unreachable!("parry_shape makes only these shapes")
    }
}

/// Kinetic energy of rotation `½ Πᵀ I⁻¹ Π`, `Π = Rᵀ L` (J).
pub fn rotational_energy(rotation: Quat, momentum: Vec3, inertia: Vec3) -> Real {
    let pi = rotation.inverse() * momentum;
    0.5 * (pi * pi / inertia).element_sum()
}

/// Angular velocity `ω = R I⁻¹ Rᵀ L` in the world frame (rad/s).
pub fn angular_velocity(rotation: Quat, momentum: Vec3, inertia: Vec3) -> Vec3 {
    rotation * ((rotation.inverse() * momentum) / inertia)
}

/// `n` points of the surface of `shape` at the pose `(rotation, translation)`: its support
/// points towards `n` directions spread evenly over the sphere (a Fibonacci lattice), whose
/// projection's convex hull is the shape's outline in any view (pictures).
pub fn outline_points(
    shape: &BodyShape,
    (rotation, translation): (Quat, Vec3),
    n: usize,
) -> Vec<Vec3> {
    let shape = parry_shape(shape).expect("validation refused degenerate bodies");
    let support = shape
        .as_support_map()
        .expect("parry's convex shapes have support maps");
    let golden = std::f64::consts::PI * (3.0 - 5.0_f64.sqrt());
    (0..n)
        .map(|i| {
            let z = 1.0 - (2.0 * i as Real + 1.0) / n as Real;
            let r = (1.0 - z * z).sqrt();
            let (s, c) = (golden * i as Real).sin_cos();
            let local = support.local_support_point(Vec3::new(r * c, r * s, z));
            rotation * local + translation
        })
        .collect()
}
