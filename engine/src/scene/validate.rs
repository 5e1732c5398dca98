//! Meaning checks of a parsed scene. Each error names the field path (as written in the RON
//! file), the offending value and the allowed range or choices. Ranges are physical: wide enough
//! for every real thread and debris cloud, narrow enough to reject typos and NaN/inf.

use super::schema::*;
use crate::ancf::{AxialIntegration, AxialLaw, AxialStrain};
use crate::debris::ParticleInit;
use crate::gravity::Gravity;
use crate::math::{Real, Vec3};
use crate::net::cells;
use std::fmt;

/// One meaning error.
#[derive(Debug, Clone, PartialEq)]
pub struct ValidationError {
    /// Field path, e.g. `threads[0].elements`.
    pub path: String,
    /// What is wrong and what is allowed.
    pub message: String,
}

impl fmt::Display for ValidationError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "{}: {}", self.path, self.message)
    }
}

#[derive(Default)]
struct Checker {
    errors: Vec<ValidationError>,
}

impl Checker {
    fn fail(&mut self, path: impl Into<String>, message: impl Into<String>) {
        self.errors.push(ValidationError {
            path: path.into(),
            message: message.into(),
        });
    }

    /// `lo < x ≤ hi` (`open_low`) or `lo ≤ x ≤ hi`, and finite.
    fn real(&mut self, path: &str, x: Real, lo: Real, hi: Real, open_low: bool) {
        let ok = x.is_finite() && (if open_low { x > lo } else { x >= lo }) && x <= hi;
        if !ok {
            let open = if open_low { "(" } else { "[" };
            self.fail(
                path,
                format!(
                    "{} is outside the allowed range {open}{lo:e}, {hi:e}]",
                    shown(x)
                ),
            );
        }
    }

    fn count(&mut self, path: &str, n: usize, lo: usize, hi: usize) {
        if n < lo || n > hi {
            self.fail(
                path,
                format!("{n} is outside the allowed range [{lo}, {hi}]"),
            );
        }
    }

    fn vec(&mut self, path: &str, v: Vec3, bound: Real) {
        if !v.is_finite() || v.abs().max_element() > bound {
            self.fail(
                path,
                format!("{v} must be finite with every component within ±{bound:e}"),
            );
        }
    }
}

/// `x` as written in a message: plainly, or in exponent form when that is much the shorter
/// (1e300 is not 301 digits, 2.5e-7 not 0.00000025).
fn shown(x: Real) -> String {
    let plain = format!("{x}");
    let exponent = format!("{x:e}");
    if exponent.len() + 3 < plain.len() {
        exponent
    } else {
        plain
    }
}

/// Smallest mass per length of a thread (kg/m): far below any fibre (a 1 µm one weighs
/// ~1e-9 kg/m), large enough that the element masses `ρA l/420 · […]` stay normal f64 numbers.
/// Below it the mass matrix underflows: a density of 1e-300 kg/m³ gave a critical step of
/// 0.23 s for the paper's net (1.96e-5 s at its real density), a diameter of 1e-200 m a
/// factorization failure that named no field.
const MIN_RHO_A: Real = 1e-15;

/// Largest coordinate magnitude accepted (m): far beyond a net, small enough that f64 still
/// resolves a micrometre. Orbit radii are given to the gravity model, not as coordinates.
pub(crate) const MAX_COORD: Real = 1e6;

/// Largest speed accepted (m/s): far beyond any launch or orbit-relative velocity.
pub(crate) const MAX_SPEED: Real = 1e5;

/// Smallest compact-fold scale: a thread folded to a thousandth of its length has
/// `|r_x|² = 1e-6`, still far from underflow in the bending laws' powers of `1/|r_x|²`; a scale
/// of 1e-300 collapsed the net to a point and the first sample was NaN.
const MIN_FOLD_SCALE: Real = 1e-3;

/// Shortest cable element (m): far below any modelled thread's (the paper's are 0.2–0.5 m; one
/// of 1 µm of the paper's thread has an explicit critical step of about 1e-10 s), and far above
/// where the element's mass (∝ l) and bending stiffness (∝ 1/l³) leave f64's range: a net of
/// 5e-301 m cells failed its mass factorization with a pivot error that named no field.
const MIN_ELEMENT_LENGTH: Real = 1e-6;

const TRIES_NOTE: &str = "1000 random tries per sphere";

/// Rigid bodies: sizes, densities and poses in range, hulls with a volume, and a scene they can
/// run in (an explicit step, no rotating frame, ANCF threads).
fn check_rigid(c: &mut Checker, scene: &Scene, r: &RigidSpec) {
    c.count("rigid.bodies", r.bodies.len(), 1, 10_000);
    c.real("rigid.penalty", r.penalty, 0.0, 1e13, true);
    c.real("rigid.thread_penalty", r.thread_penalty, 0.0, 1e15, true);
    c.count("rigid.points", r.points as usize, 1, 64);
    for (i, b) in r.bodies.iter().enumerate() {
        let p = format!("rigid.bodies[{i}]");
        let before = c.errors.len();
        let size = |c: &mut Checker, name: &str, x: Real| {
            c.real(&format!("{p}.shape.{name}"), x, 0.0, 100.0, true)
        };
        match &b.shape {
            BodyShape::Ball { radius } => size(c, "radius", *radius),
            BodyShape::Cuboid { half_extents: h } => {
                for (axis, x) in ["x", "y", "z"].iter().zip(h.to_array()) {
                    size(c, &format!("half_extents.{axis}"), x);
                }
            }
            BodyShape::Cylinder {
                half_height,
                radius,
            }
            | BodyShape::Capsule {
                half_height,
                radius,
            } => {
                size(c, "half_height", *half_height);
                size(c, "radius", *radius);
            }
            BodyShape::ConvexHull { points } => {
                c.count(&format!("{p}.shape.points"), points.len(), 4, 1000);
                for (k, x) in points.iter().enumerate() {
                    c.vec(&format!("{p}.shape.points[{k}]"), *x, 100.0);
                }
            }
            // [`check`]'s callers read every mesh into its hull first.
            BodyShape::Mesh { .. } => unreachable!("a mesh is read before its scene is checked"),
        }
        c.real(&format!("{p}.density"), b.density, 0.0, 1e5, true);
        c.vec(&format!("{p}.position"), b.position, MAX_COORD);
        c.vec(&format!("{p}.orientation"), b.orientation, 100.0);
        c.vec(&format!("{p}.velocity"), b.velocity, MAX_SPEED);
        c.vec(&format!("{p}.angular_velocity"), b.angular_velocity, 1e4);
        if c.errors.len() == before && crate::body::BodyInit::new(b).is_none() {
            c.fail(
                format!("{p}.shape"),
                "the shape has no volume (a hull of points in one plane or on a line)",
            );
        }
    }
    let explicit = matches!(
        &scene.solver,
        Solver::Dynamic(d) if matches!(d.integrator, Integrator::VelocityVerlet | Integrator::SymplecticEuler)
    );
    if !explicit {
        c.fail(
            "solver",
            "rigid bodies step with a dynamic solver's velocity_verlet or symplectic_euler only \
             (their rotation has no implicit or static solve)",
        );
    }
    if scene.gravity.rotation().is_some() {
        c.fail(
            "gravity",
            "rigid bodies are not modelled in a rotating frame (hill): use orbit_relative, \
             central, uniform or none",
        );
    }
    if scene.thread.model == ThreadKind::MassSpring && scene.has_threads() {
        c.fail(
            "thread.model",
            "mass_spring threads have no contact with rigid bodies (only ancf elements touch \
             them): use ancf, or no rigid bodies",
        );
    }
}

/// Check the debris spec; true if it is valid enough to generate.
fn check_debris(c: &mut Checker, d: &DebrisSpec) -> bool {
    let before = c.errors.len();
    c.vec("debris.velocity", d.velocity, MAX_SPEED);
    if let Some(j) = d.jitter {
        c.real("debris.jitter.amplitude", j.amplitude, 0.0, 1e-3, true);
    }
    match d.cloud {
        Cloud::Lattice {
            layers,
            rows,
            columns,
            spacing,
            layer_spacing,
            distance,
        } => {
            c.real("debris.radius", d.radius, 0.0, 100.0, true);
            c.real("debris.mass", d.mass, 0.0, 1e9, true);
            c.count("debris.cloud.layers", layers, 1, 10_000);
            c.count("debris.cloud.rows", rows, 1, 10_000);
            c.count("debris.cloud.columns", columns, 1, 10_000);
            c.real("debris.cloud.spacing", spacing, 0.0, 1e3, true);
            c.real("debris.cloud.layer_spacing", layer_spacing, 0.0, 1e3, true);
            c.real("debris.cloud.distance", distance, 0.0, 1e6, false);
            for (path, gap, many) in [
                ("debris.cloud.spacing", spacing, rows.max(columns) > 1),
                ("debris.cloud.layer_spacing", layer_spacing, layers > 1),
            ] {
                if many && gap.is_finite() && d.radius.is_finite() && gap < 2.0 * d.radius {
                    c.fail(
                        path,
                        format!(
                            "{gap} m is less than the sphere diameter {} m: the spheres would start overlapping",
                            2.0 * d.radius
                        ),
                    );
                }
            }
        }
        Cloud::Random {
            count,
            center,
            half_extent,
            radius_range: (lo, hi),
            density,
            ..
        } => {
            c.count("debris.cloud.count", count, 1, Budget::MAX_SPHERES);
            c.vec("debris.cloud.center", center, MAX_COORD);
            c.vec("debris.cloud.half_extent", half_extent, 1e6);
            if half_extent.is_finite() && half_extent.min_element() <= 0.0 {
                c.fail(
                    "debris.cloud.half_extent",
                    "every half size must be positive",
                );
            }
            c.real("debris.cloud.radius_range.0", lo, 0.0, 100.0, true);
            c.real("debris.cloud.radius_range.1", hi, 0.0, 100.0, true);
            if lo.is_finite() && hi.is_finite() && lo > hi {
                c.fail(
                    "debris.cloud.radius_range",
                    format!("({lo}, {hi}): the minimum exceeds the maximum"),
                );
            }
            c.real("debris.cloud.density", density, 0.0, 1e5, true);
        }
        Cloud::Csv { .. } => {}
    }
    c.errors.len() == before
}

/// No sphere may start touching a thread (a particle inside the net): segments between
/// consecutive initial nodes against the spheres near the net's bounding box. The segments are
/// binned in a uniform grid of cells at least as large as the longest segment and the widest
/// reach, so a sphere is tested against the segments of the 27 cells about its centre only
/// (every segment was tested against every sphere: 1e6 spheres in a 1e5-element net, within the
/// default budget, was 1e11 tests). The sphere reported is the first in cloud order, against
/// the lowest-numbered thread it touches, as before.
fn check_clear_of_threads(c: &mut Checker, scene: &Scene, cloud: &[crate::debris::ParticleInit]) {
    let (layouts, _) = crate::build::layouts(scene);
    let thread_radius = scene.thread.section.properties().radius;
    let segments: Vec<(usize, Vec3, Vec3)> = (layouts.iter().enumerate())
        .flat_map(|(t, l)| {
            l.nodes
                .windows(2)
                .map(move |w| (t, w[0].position, w[1].position))
        })
        .collect();
    if segments.is_empty() || cloud.is_empty() {
        return;
    }
    let (lo, hi) = segments.iter().fold(
        (Vec3::splat(Real::MAX), Vec3::splat(Real::MIN)),
        |(a, b), (_, p, q)| (a.min(p.min(*q)), b.max(p.max(*q))),
    );
    let longest = (segments.iter()).fold(0.0, |m: Real, (_, p, q)| m.max((*q - *p).length()));
    let widest = cloud.iter().fold(0.0, |m: Real, p| m.max(p.radius)) + thread_radius;
    let size = longest.max(widest).max(1e-9);
    let cell = |x: Vec3| ((x - lo) / size).floor().as_i64vec3().to_array();
    let mut grid: std::collections::HashMap<[i64; 3], Vec<usize>> = Default::default();
    for (k, (_, p, q)) in segments.iter().enumerate() {
        // A segment no longer than a cell spans at most two cells an axis.
        let (a, b) = (cell(p.min(*q)), cell(p.max(*q)));
        for x in a[0]..=b[0] {
            for y in a[1]..=b[1] {
                for z in a[2]..=b[2] {
                    grid.entry([x, y, z]).or_default().push(k);
                }
            }
        }
    }
    for p in cloud {
        let reach = p.radius + thread_radius;
        if (p.position - lo).min_element() < -reach || (hi - p.position).min_element() < -reach {
            continue;
        }
        let [x, y, z] = cell(p.position);
        let touching = (-1..=1)
            .flat_map(|i| (-1..=1).flat_map(move |j| (-1..=1).map(move |k| [x + i, y + j, z + k])))
            .filter_map(|key| grid.get(&key))
            .flatten()
            .filter(|&&k| {
                let (_, a, b) = segments[k];
                let ab = b - a;
                let f = ((p.position - a).dot(ab) / ab.length_squared().max(Real::MIN_POSITIVE))
                    .clamp(0.0, 1.0);
                (a + f * ab - p.position).length() < reach
            })
            .map(|&k| segments[k].0)
            .min();
        if let Some(t) = touching {
            c.fail(
                format!("debris.cloud (sphere id {})", p.id),
                format!(
                    "the sphere at {} m (radius {} m) starts touching thread {t}: move the cloud \
                     away from the net",
                    p.position, p.radius
                ),
            );
            return;
        }
    }
}

/// Check the net; true if it is valid enough to count its threads.
fn check_net(c: &mut Checker, net: &NetSpec, axial: AxialLaw, solver: &Solver) -> bool {
    let before = c.errors.len();
    let (a, b) = net.size;
    c.real("net.size.0", a, 0.0, 1e3, true);
    c.real("net.size.1", b, 0.0, 1e3, true);
    c.real("net.mesh", net.mesh, 0.0, a.min(b).max(0.0), true);
    c.count("net.elements_per_cell", net.elements_per_cell, 1, 1000);
    c.vec("net.center", net.center, MAX_COORD);
    c.vec("net.travel", net.travel, 1e12);
    if net.travel.is_finite() && net.travel.length() < 1e-12 {
        c.fail(
            "net.travel",
            "the travel direction must be a non-zero vector",
        );
    }
    if c.errors.len() > before {
        return false;
    }
    let element = net.mesh / net.elements_per_cell as Real;
    if element < MIN_ELEMENT_LENGTH {
        c.fail(
            "net.mesh",
            format!(
                "{} m cells of {} elements give elements {element:e} m long, shorter than the \
                 allowed {MIN_ELEMENT_LENGTH:e} m",
                shown(net.mesh),
                net.elements_per_cell
            ),
        );
        return false;
    }
    for (path, side) in [("net.size.0", a), ("net.size.1", b)] {
        let n = side / net.mesh;
        if (n - n.round()).abs() > 1e-9 * n.max(1.0) {
            c.fail(
                path,
                format!(
                    "{side} m is not a whole number of meshes of {} m ({n:.6} cells)",
                    net.mesh
                ),
            );
        } else if n.round() > 10_000.0 {
            c.fail(path, format!("{n} cells: at most 10000 per side"));
        }
    }
    match net.fold {
        Fold::Flat => {}
        Fold::Compact { scale } => {
            if !(scale.is_finite() && (MIN_FOLD_SCALE..1.0).contains(&scale)) {
                c.fail(
                    "net.fold.scale",
                    format!("{scale} is outside the allowed range [{MIN_FOLD_SCALE}, 1)"),
                );
            }
            if axial != AxialLaw::Slack {
                c.fail(
                    "net.fold",
                    "compact folding shortens every thread below its rest length: it needs \
                     thread.axial: slack (under the full law the net would start in compression)",
                );
            }
        }
        Fold::Accordion {
            angle_deg,
            wavelength,
        } => {
            c.real("net.fold.angle_deg", angle_deg, 0.0, 135.0, true);
            c.real("net.fold.wavelength", wavelength, 0.0, a.max(b), true);
        }
    }
    if let Some(bl) = net.bullets {
        c.real("net.bullets.mass", bl.mass, 0.0, 1e3, true);
        c.real("net.bullets.speed", bl.speed, 0.0, 1e4, false);
        c.real("net.bullets.angle_deg", bl.angle_deg, 0.0, 90.0, false);
        if let Some(t) = bl.thrust {
            if matches!(solver, Solver::Static(_)) {
                c.fail(
                    "net.bullets.thrust",
                    "corner units burn over time and a static scene has none: use loads",
                );
            }
            c.real("net.bullets.thrust.force", t.force, 0.0, 1e6, false);
            c.real(
                "net.bullets.thrust.angle_deg",
                t.angle_deg,
                0.0,
                180.0,
                false,
            );
            c.real("net.bullets.thrust.start", t.start, 0.0, 1e6, false);
            c.real("net.bullets.thrust.duration", t.duration, 0.0, 1e6, true);
            if let Some(hold) = t.hold {
                c.real("net.bullets.thrust.hold", hold, 0.0, 1.0, true);
            }
        }
    }
    c.errors.len() == before
}

/// A tether's chaser, knot, line and reel: dynamic scenes only (the brake's slip is a history),
/// and a paid-out length that stays above 0 while the motor reels in.
fn check_tether(
    c: &mut Checker,
    scene: &Scene,
    t: &TetherSpec,
    node_ref: &dyn Fn(&mut Checker, &str, &NodeRef),
) {
    let duration = match &scene.solver {
        Solver::Dynamic(d) => d.duration,
        Solver::Static(_) => {
            c.fail(
                "tether",
                "a tether's reel pays out over time and a static scene has none: solve it \
                 dynamically",
            );
            0.0
        }
    };
    c.vec("tether.chaser.position", t.chaser.position, MAX_COORD);
    c.vec("tether.chaser.velocity", t.chaser.velocity, MAX_SPEED);
    match t.chaser.mass {
        Some(m) => c.real("tether.chaser.mass", m, 0.0, 1e9, true),
        None if t.chaser.velocity != Vec3::ZERO => c.fail(
            "tether.chaser.velocity",
            "a chaser without a mass is held in place: give it a mass, or no velocity",
        ),
        None => {}
    }
    match &t.knot {
        TetherKnot::Centre => match &scene.net {
            None => c.fail(
                "tether.knot",
                "centre is a net's middle knot and the scene has no net: add a net or name \
                 the node (node((thread: …, node: …)))",
            ),
            Some(net) if crate::net::centre(net, 0).is_none() => c.fail(
                "tether.knot",
                format!(
                    "the net has {} × {} cells, and only a net with an even number each way \
                     has a knot at its centre: name the node (node((thread: …, node: …)))",
                    cells(net.size.0, net.mesh),
                    cells(net.size.1, net.mesh)
                ),
            ),
            Some(_) => {}
        },
        TetherKnot::Node(at) => node_ref(c, "tether.knot", at),
    }
    c.real("tether.ea", t.ea, 0.0, 1e12, true);
    c.real("tether.paid_out", t.paid_out, 0.0, 1e6, true);
    if let Some(b) = t.brake {
        c.real("tether.brake", b, 0.0, 1e9, true);
    }
    c.real("tether.rate", t.rate, -1e3, 1e3, false);
    c.real("tether.start", t.start, 0.0, 1e6, false);
    let last = t.paid_out + t.rate * (duration - t.start).max(0.0);
    if t.rate < 0.0 && last <= 0.0 && last.is_finite() {
        c.fail(
            "tether.rate",
            format!(
                "{} m/s from {} s reels the {} m paid out in completely before the run ends \
                 at {} s: allowed, a rate that leaves line paid out ({} m/s or slower)",
                shown(t.rate),
                shown(t.start),
                shown(t.paid_out),
                shown(duration),
                shown(-t.paid_out / (duration - t.start))
            ),
        );
    }
}

/// A drawstring's rings (a net's rim, or nodes that exist, at least 3, each knot once), its
/// string and its winch (a dynamic scene's pull rises over a ramp; a static one's at once, with
/// the load steps).
fn check_drawstring(
    c: &mut Checker,
    scene: &Scene,
    d: &DrawstringSpec,
    node_ref: &dyn Fn(&mut Checker, &str, &NodeRef),
) {
    match &d.rings {
        Rings::Rim if scene.net.is_none() => c.fail(
            "drawstring.rings",
            "rim runs round a net's edge and the scene has no net: add a net or name the \
             rings' nodes (nodes([(thread: …, node: …), …]))",
        ),
        Rings::Rim => {}
        Rings::Nodes(nodes) => {
            if nodes.len() < 3 {
                c.fail(
                    "drawstring.rings",
                    format!("{} rings make no loop: name at least 3 nodes", nodes.len()),
                );
            }
            let errors = c.errors.len();
            for (i, at) in nodes.iter().enumerate() {
                node_ref(c, &format!("drawstring.rings[{i}]"), at);
            }
            // Each node once (a knot named on two threads is one ring: the builder would
            // make it one slot twice).
            if c.errors.len() == errors {
                let (layouts, _) = crate::build::layouts(scene);
                let key = |at: &NodeRef| {
                    crate::build::knot_key(layouts[at.thread].nodes[at.node].reference)
                };
                for (i, at) in nodes.iter().enumerate() {
                    if let Some(j) = nodes[..i].iter().position(|b| key(b) == key(at)) {
                        c.fail(
                            format!("drawstring.rings[{i}]"),
                            format!("names the same node (or knot) as drawstring.rings[{j}]: a ring is named once"),
                        );
                    }
                }
            }
        }
    }
    c.real("drawstring.ea", d.ea, 0.0, 1e12, true);
    c.real("drawstring.closed_length", d.closed_length, 0.0, 1e6, true);
    c.real("drawstring.pull", d.pull, 0.0, 1e9, false);
    c.real("drawstring.start", d.start, 0.0, 1e6, false);
    match d.trigger {
        WinchTrigger::Time => {}
        _ if matches!(scene.solver, Solver::Static(_)) => c.fail(
            "drawstring.trigger",
            "a static scene has no events to start the winch: use time (the load steps raise \
             the pull)",
        ),
        WinchTrigger::FirstContact if scene.debris.is_none() => c.fail(
            "drawstring.trigger",
            "first_contact waits for a thread to touch a sphere and the scene has no debris: \
             use time or area_peak",
        ),
        WinchTrigger::AreaPeak if scene.net.is_none() => c.fail(
            "drawstring.trigger",
            "area_peak watches a net's area and the scene has no net: use time",
        ),
        _ => {}
    }
    match scene.solver {
        Solver::Dynamic(_) => c.real("drawstring.ramp", d.ramp, 0.0, 1e6, true),
        Solver::Static(_) => {
            for (field, x) in [("drawstring.start", d.start), ("drawstring.ramp", d.ramp)] {
                if x != 0.0 {
                    c.fail(
                        field,
                        format!(
                            "{} s: a static scene has no time; the load steps raise the pull (use 0)",
                            shown(x)
                        ),
                    );
                }
            }
        }
    }
}

/// `"the scene has {n} {what}, over its budget of {limit}"` and how to raise it.
fn over_budget(what: &str, n: impl std::fmt::Display, limit: usize) -> String {
    format!(
        "the scene has {n} {what}, over its budget of {limit}: a larger model raises the limit \
         in the scene's `budget` (see `Budget`), if the machine has the memory"
    )
}

/// The scene against its [`Budget`], before anything is allocated: the budget's own ranges,
/// the cable elements of every thread (`elements`, one entry a thread, the net's included),
/// the spheres a lattice or random cloud would place, and the time-series rows of its solver.
fn check_budget(c: &mut Checker, scene: &Scene, elements: &[usize]) {
    let b = &scene.budget;
    c.count("budget.elements", b.elements, 1, Budget::MAX_ELEMENTS);
    c.count("budget.spheres", b.spheres, 1, Budget::MAX_SPHERES);
    c.count("budget.rows", b.rows, 1, Budget::MAX_ROWS);
    let total = elements.iter().fold(0usize, |a, &n| a.saturating_add(n));
    if total > b.elements {
        c.fail(
            "budget.elements",
            over_budget("cable elements (≈ 6 KB each)", total, b.elements),
        );
    }
    let spheres = scene.debris.as_ref().and_then(|d| match d.cloud {
        Cloud::Lattice {
            layers,
            rows,
            columns,
            ..
        } => Some(layers.saturating_mul(rows).saturating_mul(columns)),
        Cloud::Random { count, .. } => Some(count),
        Cloud::Csv { .. } => None,
    });
    if let Some(n) = spheres.filter(|&n| n > b.spheres) {
        c.fail(
            "budget.spheres",
            over_budget("debris spheres", n, b.spheres),
        );
    }
    let rows = match &scene.solver {
        Solver::Static(s) => Some(s.load_steps as Real),
        Solver::Dynamic(d) if d.dt > 0.0 && d.output_every > 0 => {
            Some((d.duration / d.dt).ceil() / d.output_every as Real)
        }
        Solver::Dynamic(_) => None,
    };
    if let Some(n) = rows.filter(|n| n.is_finite() && *n + 1.0 > b.rows as Real) {
        c.fail(
            "budget.rows",
            over_budget(
                "time-series rows (steps over output_every, or load steps)",
                format!("{:.0}", n + 1.0),
                b.rows,
            ),
        );
    }
}

/// All meaning errors of `scene` (empty when valid).
pub fn validate(scene: &Scene) -> Vec<ValidationError> {
    let mut read = scene.clone();
    let unread = read_files(&mut read);
    if !unread.is_empty() {
        return unread;
    }
    check(&read).0
}

/// A scene that passed [`validate`], with its debris cloud generated (or read from its file)
/// once: what [`crate::build::build_world`] takes, so a world is built only from a valid scene
/// and a cloud file is read once.
#[derive(Debug, Clone, PartialEq)]
pub struct ValidatedScene {
    scene: Scene,
    cloud: Vec<ParticleInit>,
    cloud_crc: Option<u32>,
}

impl ValidatedScene {
    /// Validate `scene`; its meaning errors if it has any.
    pub fn new(mut scene: Scene) -> Result<Self, Vec<ValidationError>> {
        let unread = read_files(&mut scene);
        if !unread.is_empty() {
            return Err(unread);
        }
        let (errors, cloud) = check(&scene);
        if errors.is_empty() {
            let (cloud, cloud_crc) = cloud.unwrap_or_default();
            Ok(ValidatedScene {
                scene,
                cloud,
                cloud_crc,
            })
        } else {
            Err(errors)
        }
    }

    /// The scene.
    pub fn scene(&self) -> &Scene {
        &self.scene
    }

    /// Its debris spheres (none without debris), jitter applied.
    pub fn cloud(&self) -> &[ParticleInit] {
        &self.cloud
    }

    /// The CRC-32 of its CSV cloud file as it was read (a CSV cloud only).
    pub fn cloud_crc(&self) -> Option<u32> {
        self.cloud_crc
    }

    /// The scene, to change (and validate again).
    pub fn into_scene(self) -> Scene {
        self.scene
    }
}

/// The files the scene's bodies name, read into it: the bodies of `rigid.file` appended to
/// `rigid.bodies`, then every body's mesh file into the `convex_hull` of its hull's vertices
/// ([`crate::mesh::hull_points`]); or the errors of those that cannot be (a file unreadable
/// or not the schema's, a mesh's scale out of range or its vertices no solid).
fn read_files(scene: &mut Scene) -> Vec<ValidationError> {
    let mut c = Checker::default();
    if let Some(r) = scene.rigid.as_mut()
        && let Some(file) = r.file.take()
    {
        match read_bodies(&file) {
            Ok(more) => r.bodies.extend(more),
            Err(why) => c.fail("rigid.file", why),
        }
    }
    let bodies = scene
        .rigid
        .as_mut()
        .map_or(&mut [][..], |r| &mut r.bodies[..]);
    for (i, b) in bodies.iter_mut().enumerate() {
        let BodyShape::Mesh { path, scale } = &b.shape else {
            continue;
        };
        let p = format!("rigid.bodies[{i}].shape");
        let before = c.errors.len();
        c.real(&format!("{p}.scale"), *scale, 0.0, 1e3, true);
        if c.errors.len() > before {
            continue;
        }
        match crate::mesh::hull_points(path, *scale) {
            Ok(points) => b.shape = BodyShape::ConvexHull { points },
            Err(why) => c.fail(format!("{p}.path"), format!("{path}: {why}")),
        }
    }
    c.errors
}

/// The bodies listed in the file at `path` (RON, or JSON for `*.json`), their relative mesh
/// paths taken from the file's folder; the error names the file (with the line and column of
/// a syntax error).
fn read_bodies(path: &str) -> Result<Vec<BodySpec>, String> {
    use super::load::{MAX_TEXT_BYTES, parse_json, parse_ron, read_text};
    let text = read_text(std::path::Path::new(path), MAX_TEXT_BYTES)
        .map_err(|e| format!("{path}: {e}"))?;
    let json = path.to_ascii_lowercase().ends_with(".json");
    let mut bodies: Vec<BodySpec> = if json {
        parse_json(&text, path)
    } else {
        parse_ron(&text, path)
    }
    .map_err(|e| e.to_string())?;
    let dir = std::path::Path::new(path)
        .parent()
        .unwrap_or(std::path::Path::new("."));
    for b in &mut bodies {
        if let BodyShape::Mesh { path: mesh, .. } = &mut b.shape
            && std::path::Path::new(mesh.as_str()).is_relative()
        {
            *mesh = dir.join(&*mesh).display().to_string();
        }
    }
    Ok(bodies)
}

/// The spheres of a cloud and its CSV file's CRC-32 (a CSV cloud only).
type Placed = (Vec<ParticleInit>, Option<u32>);

/// [`validate`]'s errors, and the cloud it placed (if it got that far).
fn check(scene: &Scene) -> (Vec<ValidationError>, Option<Placed>) {
    let mut c = Checker::default();
    let mut placed = None;
    let t = &scene.thread;
    match t.section {
        Section::Circular {
            young,
            diameter,
            density,
        } => {
            c.real("thread.section.young", young, 0.0, 1e13, true);
            c.real("thread.section.diameter", diameter, 0.0, 1.0, true);
            c.real("thread.section.density", density, 0.0, 1e5, true);
            let rho_a = t.section.properties().rho_a;
            if rho_a < MIN_RHO_A && diameter > 0.0 && density > 0.0 {
                c.fail(
                    "thread.section",
                    format!(
                        "density {} kg/m³ and diameter {} m give a mass per length of {rho_a:.3e} \
                         kg/m, below the allowed {MIN_RHO_A:e} kg/m (the mass matrix would \
                         underflow)",
                        shown(density),
                        shown(diameter)
                    ),
                );
            }
        }
        Section::Properties {
            ea,
            ei,
            rho_a,
            radius,
        } => {
            c.real("thread.section.ea", ea, 0.0, 1e15, true);
            c.real("thread.section.ei", ei, 0.0, 1e15, false);
            c.real("thread.section.rho_a", rho_a, MIN_RHO_A, 1e6, false);
            c.real("thread.section.radius", radius, 0.0, 1.0, false);
        }
    }
    c.real("thread.damping", t.damping, 0.0, 1.0, false);
    if !scene.has_threads() && scene.debris.is_none() && scene.rigid.is_none() {
        c.fail(
            "threads",
            "a scene needs at least one thread, a net, debris or a rigid body",
        );
    }
    if let Some(r) = &scene.rigid {
        check_rigid(&mut c, scene, r);
    }
    for (i, th) in scene.threads.iter().enumerate() {
        let p = format!("threads[{i}]");
        c.vec(&format!("{p}.start"), th.start, MAX_COORD);
        c.vec(&format!("{p}.end"), th.end, MAX_COORD);
        c.vec(&format!("{p}.velocity"), th.velocity, MAX_SPEED);
        c.count(&format!("{p}.elements"), th.elements, 1, 100_000);
        let len = (th.end - th.start).length();
        if th.start.is_finite() && th.end.is_finite() && len <= 1e-9 {
            c.fail(
                format!("{p}.end"),
                format!("the thread has length {len:e} m: end must differ from start by more than 1e-9 m"),
            );
        } else if th.elements > 0 && len / (th.elements as Real) < MIN_ELEMENT_LENGTH {
            c.fail(
                format!("{p}.elements"),
                format!(
                    "{} elements over {len:e} m are {:e} m long, shorter than the allowed \
                     {MIN_ELEMENT_LENGTH:e} m",
                    th.elements,
                    len / th.elements as Real
                ),
            );
        }
    }
    // Elements of every thread, the net's after the straight ones (if the net is valid).
    let mut elements: Vec<usize> = scene.threads.iter().map(|t| t.elements).collect();
    if let Some(net) = &scene.net
        && check_net(&mut c, net, scene.thread.axial, &scene.solver)
    {
        let (na, nb) = (cells(net.size.0, net.mesh), cells(net.size.1, net.mesh));
        let per = net.elements_per_cell;
        elements.extend(std::iter::repeat_n(na * per, nb + 1));
        elements.extend(std::iter::repeat_n(nb * per, na + 1));
    }
    check_budget(&mut c, scene, &elements);
    let node_ref = |c: &mut Checker, path: &str, at: &NodeRef| match elements.get(at.thread) {
        None => c.fail(
            format!("{path}.thread"),
            format!(
                "{} names no thread: allowed [0, {}] (net threads follow the straight ones)",
                at.thread,
                elements.len().saturating_sub(1)
            ),
        ),
        Some(&n) => c.count(&format!("{path}.node"), at.node, 0, n),
    };
    for (i, s) in scene.supports.iter().enumerate() {
        node_ref(&mut c, &format!("supports[{i}].at"), &s.at);
        if s.kind == SupportKind::Clamped && t.model == ThreadKind::MassSpring {
            c.fail(
                format!("supports[{i}].kind"),
                "clamped holds a gradient, and mass_spring threads have none: use pinned",
            );
        }
    }
    for (i, l) in scene.loads.iter().enumerate() {
        node_ref(&mut c, &format!("loads[{i}].at"), &l.at);
        c.vec(&format!("loads[{i}].force"), l.force, 1e12);
    }
    for (i, b) in scene.bullets.iter().enumerate() {
        node_ref(&mut c, &format!("bullets[{i}].at"), &b.at);
        c.real(&format!("bullets[{i}].mass"), b.mass, 0.0, 1e6, true);
    }
    if let Some(d) = &scene.drawstring {
        check_drawstring(&mut c, scene, d, &node_ref);
    }
    if let Some(tether) = &scene.tether {
        check_tether(&mut c, scene, tether, &node_ref);
    }
    if t.model == ThreadKind::MassSpring && t.axial_integration != AxialIntegration::Full {
        c.fail(
            "thread.axial_integration",
            "applies to ancf elements; a mass_spring thread's springs have no quadrature: use full",
        );
    }
    if t.model == ThreadKind::MassSpring && t.axial_strain != AxialStrain::Green {
        c.fail(
            "thread.axial_strain",
            "applies to ancf elements; a mass_spring thread's springs are linear in their \
             stretch already: use green (the default)",
        );
    }
    // Only ANCF elements are searched against spheres: a mass–spring net would pass through the
    // cloud untouched, a silent wrong answer.
    if t.model == ThreadKind::MassSpring && scene.debris.is_some() && scene.has_threads() {
        c.fail(
            "thread.model",
            "mass_spring threads have no contact with spheres (only ancf elements touch them): \
             the cloud would pass through the net; use ancf, or no debris",
        );
    }
    c.real("contact.penalty", scene.contact.penalty, 0.0, 1e13, true);
    c.real("contact.margin", scene.contact.margin, 0.0, 10.0, false);
    c.real(
        "contact.restitution",
        scene.contact.restitution,
        0.0,
        1.0,
        true,
    );
    c.real("contact.friction", scene.contact.friction, 0.0, 10.0, false);
    c.real(
        "contact.slip_velocity",
        scene.contact.slip_velocity,
        0.0,
        100.0,
        true,
    );
    if let ThreadContactModel::Distributed { penalty, points } = scene.contact.thread {
        c.real("contact.thread.penalty", penalty, 0.0, 1e15, true);
        c.count("contact.thread.points", points as usize, 1, 64);
    }
    if let Some(s) = scene.contact.self_contact {
        c.real("contact.self_contact.penalty", s.penalty, 0.0, 1e13, true);
        if t.model == ThreadKind::MassSpring || !scene.has_threads() {
            c.fail(
                "contact.self_contact",
                "threads touch each other as ancf elements only: use thread.model: ancf with \
                 threads (a net or thread list), or no self_contact",
            );
        }
    }
    // The cloud is placed against the threads only once they (net included) are valid and
    // the scene is within its budget: an invalid net has no layout to test against.
    if let Some(d) = &scene.debris
        && check_debris(&mut c, d)
        && c.errors.is_empty()
    {
        match crate::debris::particles(scene) {
            Err(crate::debris::CloudError::Overfull(placed)) => c.fail(
                "debris.cloud.count",
                format!(
                    "only {placed} spheres fit in the box without overlap ({TRIES_NOTE}): \
                     enlarge half_extent or lower count"
                ),
            ),
            Err(crate::debris::CloudError::Csv(why)) => c.fail("debris.cloud.path", why),
            Ok((cloud, _)) if cloud.len() > scene.budget.spheres => c.fail(
                "budget.spheres",
                over_budget(
                    "spheres (rows of the cloud file)",
                    cloud.len(),
                    scene.budget.spheres,
                ),
            ),
            Ok((cloud, crc)) => {
                check_clear_of_threads(&mut c, scene, &cloud);
                placed = Some((cloud, crc));
            }
        }
    }
    match scene.gravity {
        Gravity::None => {}
        Gravity::Uniform { g } => c.vec("gravity.g", g, 1e4),
        Gravity::Central { mu, center } => {
            c.real("gravity.mu", mu, 0.0, 1e22, true);
            c.vec("gravity.center", center, 1e12);
            if center.is_finite() && center.length() < 1.0 {
                c.fail(
                    "gravity.center",
                    "the attracting centre must be at least 1 m from the origin",
                );
            }
        }
        Gravity::OrbitRelative { mu, radius } | Gravity::Hill { mu, radius } => {
            c.real("gravity.mu", mu, 0.0, 1e22, true);
            c.real("gravity.radius", radius, 1.0, 1e12, true);
        }
    }
    match &scene.solver {
        Solver::Static(s) => {
            c.count("solver.load_steps", s.load_steps, 1, 100_000);
            c.real("solver.tolerance", s.tolerance, 0.0, 1e-2, true);
            c.count("solver.max_iterations", s.max_iterations, 1, 1000);
        }
        Solver::Dynamic(d) => {
            c.real("solver.dt", d.dt, 0.0, 1.0, true);
            c.real("solver.duration", d.duration, 0.0, 1e6, true);
            c.count("solver.output_every", d.output_every, 1, 1_000_000_000);
            c.count("solver.max_substeps", d.max_substeps, 1, 1_000_000_000);
            if let Integrator::GeneralizedAlpha { rho_inf } = d.integrator {
                c.real("solver.integrator.rho_inf", rho_inf, 0.0, 1.0, false);
            }
            if d.dt.is_finite() && d.duration.is_finite() && d.duration < d.dt {
                c.fail(
                    "solver.duration",
                    format!(
                        "{} s is shorter than one step (solver.dt = {} s)",
                        d.duration, d.dt
                    ),
                );
            }
            if d.dt.is_finite() && d.duration.is_finite() && d.dt > 0.0 && d.duration / d.dt > 1e10
            {
                c.fail(
                    "solver.dt",
                    format!(
                        "{} s gives more than 1e10 steps over {} s",
                        d.dt, d.duration
                    ),
                );
            }
        }
    }
    (c.errors, placed)
}
