//! Thread layouts: what the world builder spawns, from straight threads or from a net.
//!
//! A layout gives every node of a thread its *reference* point (where it is in the design, used
//! to match knots), its initial position and gradient (the folded configuration) and its
//! velocity. Keeping the two apart is what lets a folded net keep its rest lengths: elements
//! take the design length `mesh / elements_per_cell`, whatever the fold does to the positions.
//!
//! The net (docs/theory.md §3, §6): `a/mesh + 1` threads along `e₁` then `b/mesh + 1` along `e₂`,
//! crossing at knots; the fold maps the design point `(u, w)` to space:
//!
//! ```text
//! flat:       x = c + u e₁ + w e₂
//! compact:    x = c + s (u e₁ + w e₂)
//! accordion:  x = c + P(u) e₁ + P(w) e₂ + (H(u) + H(w)) d,
//!             P(s) = ∫₀ˢ cos φ,  H(s) = ∫₀ˢ sin φ,  φ(s) = φ₀ cos(2π s / λ)
//! ```
//!
//! and a thread's gradient is the derivative of that map along it (`∂x/∂u` for the e₁ threads,
//! `∂x/∂w` for the e₂ threads): unit length for `flat` and `accordion` (arc length kept), `s`
//! for `compact` (slack).

use crate::math::{GAUSS5, Real, Vec3};
use crate::scene::{Fold, NetSpec, NodeRef, ThreadSpec};

/// The initial state of one node of a thread.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct NodeInit {
    /// Design point (m): nodes of different threads with the same one are one knot.
    pub reference: Vec3,
    /// Initial position (m).
    pub position: Vec3,
    /// Initial gradient of this thread at the node.
    pub gradient: Vec3,
    /// Design (unit) tangent of this thread at the node.
    pub tangent: Vec3,
    /// Initial velocity (m/s).
    pub velocity: Vec3,
}

/// One thread: equal elements of `rest_length` between consecutive nodes.
#[derive(Debug, Clone, PartialEq)]
pub struct ThreadLayout {
    /// Reference length of each element (m).
    pub rest_length: Real,
    /// Nodes in order, `elements + 1` of them.
    pub nodes: Vec<NodeInit>,
}

impl ThreadLayout {
    /// A straight, unstretched thread, every node at the thread's velocity.
    pub fn straight(spec: &ThreadSpec) -> Self {
        let span = spec.end - spec.start;
        let tangent = span.normalize();
        let n = spec.elements;
        let nodes = (0..=n)
            .map(|k| {
                let x = spec.start + span * (k as Real / n as Real);
                NodeInit {
                    reference: x,
                    position: x,
                    gradient: tangent,
                    tangent,
                    velocity: spec.velocity,
                }
            })
            .collect();
        ThreadLayout {
            rest_length: span.length() / n as Real,
            nodes,
        }
    }
}

/// A net's threads and the four corners (counter-clockwise about `d`, from `(−a/2, −b/2)`).
#[derive(Debug, Clone, PartialEq)]
pub struct NetLayout {
    /// The threads, e₁ ones first.
    pub threads: Vec<ThreadLayout>,
    /// Corner nodes, thread indices counted from `first_thread`.
    pub corners: [NodeRef; 4],
    /// The net's axes `(e₁, e₂, d)`.
    pub axes: (Vec3, Vec3, Vec3),
}

/// The in-plane axes of a net travelling along `travel` (see [`NetSpec`]).
pub fn net_axes(travel: Vec3) -> (Vec3, Vec3, Vec3) {
    let d = travel.normalize();
    let seed = if d.x.abs() > 0.9 { Vec3::Y } else { Vec3::X };
    let e1 = (seed - d * seed.dot(d)).normalize();
    (e1, d.cross(e1), d)
}

/// Number of mesh cells along a side (the validator checks it is whole).
pub fn cells(side: Real, mesh: Real) -> usize {
    (side / mesh).round() as usize
}

/// Coordinate `k` of `n` steps of `step` across a side of length `side` centred on 0, the last
/// one exactly `side/2` (so corner tests and knot keys are not off by round-off).
fn grid(k: usize, n: usize, side: Real, step: Real) -> Real {
    if k == n {
        0.5 * side
    } else {
        -0.5 * side + k as Real * step
    }
}

/// The accordion wave: `(P(s), H(s), φ(s))`, with `P = ∫₀ˢ cos φ`, `H = ∫₀ˢ sin φ`. The angle is
/// periodic, so `s = k λ + r` integrates as `k` whole wavelengths and the rest `r`, each with
/// 5-point Gauss on 64 panels a wavelength (error ~1e-15 relative) — at most 128 panels
/// whatever `s/λ` is (panels over all of `s` never ended for a wavelength of 1e-300 m).
fn accordion(s: Real, phi0: Real, wavelength: Real) -> (Real, Real, Real) {
    let phi = |t: Real| phi0 * (std::f64::consts::TAU * t / wavelength).cos();
    let integral = |s: Real| {
        let panels = ((s.abs() / wavelength * 64.0).ceil() as usize).clamp(1, 64);
        let h = s / panels as Real;
        let (mut p, mut z) = (0.0, 0.0);
        for i in 0..panels {
            for (&xi, &w) in GAUSS5.points.iter().zip(&GAUSS5.weights) {
                let f = phi((i as Real + xi) * h);
                p += w * h * f.cos();
                z += w * h * f.sin();
            }
        }
        (p, z)
    };
    let whole = (s / wavelength).trunc();
    let (p, z) = integral(s - whole * wavelength);
    if whole == 0.0 {
        return (p, z, phi(s));
    }
    let (pw, zw) = integral(wavelength.copysign(s));
    (whole.abs() * pw + p, whole.abs() * zw + z, phi(s))
}

/// The net's knots as a grid, `grid[j][i]` the knot at cell corner `(i, j)` (`i` along the
/// first axis, `j` along the second), each named on the e₁ thread through it: what the
/// capture watch closes into a surface, and what [`rim`] walks round.
pub fn knot_grid(spec: &NetSpec, first_thread: usize) -> Vec<Vec<NodeRef>> {
    let (na, nb) = (cells(spec.size.0, spec.mesh), cells(spec.size.1, spec.mesh));
    let per = spec.elements_per_cell;
    (0..=nb)
        .map(|j| {
            (0..=na)
                .map(|i| NodeRef {
                    thread: first_thread + j,
                    node: i * per,
                })
                .collect()
        })
        .collect()
}

/// The edge of a knot grid (as [`knot_grid`] lays it out) in order round the rim,
/// counter-clockwise about the net's travel from the first corner `grid[0][0]`, each edge knot
/// once.
pub fn rim_of<T: Copy>(grid: &[Vec<T>]) -> Vec<T> {
    let (rows, cols) = (grid.len(), grid[0].len());
    let mut edge = Vec::with_capacity(2 * (rows + cols) - 4);
    edge.extend((0..cols - 1).map(|i| grid[0][i]));
    edge.extend((0..rows - 1).map(|j| grid[j][cols - 1]));
    edge.extend((1..cols).rev().map(|i| grid[rows - 1][i]));
    edge.extend((1..rows).rev().map(|j| grid[j][0]));
    edge
}

/// The net's edge knots in order round its rim ([`rim_of`] its [`knot_grid`]): `2 (a + b)/mesh`
/// of them. What a drawstring's `rim` runs through.
pub fn rim(spec: &NetSpec, first_thread: usize) -> Vec<NodeRef> {
    rim_of(&knot_grid(spec, first_thread))
}

/// The net's centre knot (design point `(0, 0)`), named on the e₁ thread through it: where a
/// tether's `centre` is tied. `None` unless both cell counts are even (otherwise no knot is
/// there).
pub fn centre(spec: &NetSpec, first_thread: usize) -> Option<NodeRef> {
    let (na, nb) = (cells(spec.size.0, spec.mesh), cells(spec.size.1, spec.mesh));
    (na % 2 == 0 && nb % 2 == 0).then(|| NodeRef {
        thread: first_thread + nb / 2,
        node: na / 2 * spec.elements_per_cell,
    })
}

/// The unit direction `angle_deg` from the net's travel towards the outward diagonal of its
/// corner at design point `(u, w)`: where a bullet is shot, and where a corner unit pushes.
pub fn corner_heading(spec: &NetSpec, u: Real, w: Real, angle_deg: Real) -> Vec3 {
    let (e1, e2, d) = net_axes(spec.travel);
    let th = angle_deg.to_radians();
    let diag = (u * e1 + w * e2).normalize();
    th.cos() * d + th.sin() * diag
}

/// The design points `(u, w)` of the four corners, in [`NetLayout::corners`]' order.
pub fn corner_points(spec: &NetSpec) -> [(Real, Real); 4] {
    let (a, b) = (0.5 * spec.size.0, 0.5 * spec.size.1);
    [(-a, -b), (a, -b), (a, b), (-a, b)]
}

/// Lay out the net `spec`, numbering its threads from `first_thread`.
pub fn net_layout(spec: &NetSpec, first_thread: usize) -> NetLayout {
    let (a, b) = spec.size;
    let (e1, e2, d) = net_axes(spec.travel);
    let (na, nb) = (cells(a, spec.mesh), cells(b, spec.mesh));
    let per = spec.elements_per_cell;
    let l = spec.mesh / per as Real;
    // Position and the derivative along u (dir = 0) or w (dir = 1) of the fold map.
    let map = |u: Real, w: Real, along_w: bool| -> (Vec3, Vec3) {
        let c = spec.center;
        match spec.fold {
            Fold::Flat => (c + u * e1 + w * e2, if along_w { e2 } else { e1 }),
            Fold::Compact { scale } => (
                c + scale * (u * e1 + w * e2),
                scale * if along_w { e2 } else { e1 },
            ),
            Fold::Accordion {
                angle_deg,
                wavelength,
            } => {
                let phi0 = angle_deg.to_radians();
                let (pu, hu, fu) = accordion(u, phi0, wavelength);
                let (pw, hw, fw) = accordion(w, phi0, wavelength);
                let x = c + pu * e1 + pw * e2 + (hu + hw) * d;
                let g = if along_w {
                    fw.cos() * e2 + fw.sin() * d
                } else {
                    fu.cos() * e1 + fu.sin() * d
                };
                (x, g)
            }
        }
    };
    let bullet_velocity = |u: Real, w: Real| -> Vec3 {
        match spec.bullets {
            Some(bl) if u.abs() == 0.5 * a && w.abs() == 0.5 * b => {
                bl.speed * corner_heading(spec, u, w, bl.angle_deg)
            }
            _ => Vec3::ZERO,
        }
    };
    let thread = |fixed: Real, cells_along: usize, side: Real, along_w: bool| {
        let nodes = (0..=cells_along * per)
            .map(|k| {
                let s = grid(k, cells_along * per, side, l);
                let (u, w) = if along_w { (fixed, s) } else { (s, fixed) };
                let (position, gradient) = map(u, w, along_w);
                NodeInit {
                    reference: spec.center + u * e1 + w * e2,
                    position,
                    gradient,
                    tangent: if along_w { e2 } else { e1 },
                    velocity: bullet_velocity(u, w),
                }
            })
            .collect();
        ThreadLayout {
            rest_length: l,
            nodes,
        }
    };
    let mut threads = Vec::with_capacity(na + nb + 2);
    for j in 0..=nb {
        threads.push(thread(grid(j, nb, b, spec.mesh), na, a, false));
    }
    for i in 0..=na {
        threads.push(thread(grid(i, na, a, spec.mesh), nb, b, true));
    }
    let last = na * per;
    let at = |t: usize, node: usize| NodeRef {
        thread: first_thread + t,
        node,
    };
    NetLayout {
        threads,
        corners: [at(0, 0), at(0, last), at(nb, last), at(nb, 0)],
        axes: (e1, e2, d),
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::scene::NetBullets;

    fn spec(fold: Fold) -> NetSpec {
        NetSpec {
            size: (4.0, 2.0),
            mesh: 0.5,
            elements_per_cell: 2,
            center: Vec3::new(1.0, 2.0, 3.0),
            travel: Vec3::Z,
            fold,
            bullets: Some(NetBullets {
                mass: 0.1,
                speed: 20.0,
                angle_deg: 30.0,
                thrust: None,
            }),
        }
    }

    #[test]
    fn net_counts_corners_and_bullet_velocities() {
        let net = net_layout(&spec(Fold::Flat), 0);
        assert_eq!(net.threads.len(), 5 + 9);
        assert_eq!(net.threads[0].nodes.len(), 17);
        assert_eq!(net.threads[5].nodes.len(), 9);
        let corner = |r: NodeRef| net.threads[r.thread].nodes[r.node];
        let c0 = corner(net.corners[0]);
        assert_eq!(c0.position, Vec3::new(-1.0, 1.0, 3.0));
        assert_eq!(corner(net.corners[2]).position, Vec3::new(3.0, 3.0, 3.0));
        // 20 m/s at 30°: 17.32 along travel, 10 outward along the diagonal (−2, −1)/√5.
        let v = c0.velocity;
        assert!((v.z - 20.0 * 30f64.to_radians().cos()).abs() < 1e-12);
        let out = Vec3::new(-2.0, -1.0, 0.0).normalize() * 10.0;
        assert!((Vec3::new(v.x, v.y, 0.0) - out).length() < 1e-12);
        // Interior nodes start at rest.
        assert_eq!(net.threads[2].nodes[5].velocity, Vec3::ZERO);
    }

    /// The rim visits every edge knot once, counter-clockwise about the travel, starting at
    /// the first corner.
    #[test]
    fn the_rim_runs_round_the_edge_once() {
        let s = spec(Fold::Flat);
        let net = net_layout(&s, 3);
        let rim = rim(&s, 3);
        assert_eq!(rim.len(), 2 * (8 + 4));
        assert_eq!(rim[0], net.corners[0]);
        let at = |r: &NodeRef| net.threads[r.thread - 3].nodes[r.node].reference;
        let points: Vec<Vec3> = rim.iter().map(at).collect();
        for (k, p) in points.iter().enumerate() {
            let q = points[(k + 1) % points.len()];
            // Neighbours are one mesh apart along the edge, and the loop turns about +z.
            assert!(((q - *p).length() - 0.5).abs() < 1e-12);
            let (rel, next) = (*p - s.center, q - s.center);
            assert!(rel.cross(next).z > 0.0);
            let (u, w) = (rel.x.abs(), rel.y.abs());
            assert!((u - 2.0).abs() < 1e-12 || (w - 1.0).abs() < 1e-12);
        }
        let mut unique = points
            .iter()
            .map(|p| (p * 1e6).round().as_i64vec3().to_array())
            .collect::<Vec<_>>();
        unique.sort_unstable();
        unique.dedup();
        assert_eq!(unique.len(), rim.len());
    }

    #[test]
    fn accordion_keeps_arc_length_and_unit_gradients() {
        let net = net_layout(
            &spec(Fold::Accordion {
                angle_deg: 60.0,
                wavelength: 1.0,
            }),
            0,
        );
        for th in &net.threads {
            for n in &th.nodes {
                assert!((n.gradient.length() - 1.0).abs() < 1e-14);
            }
        }
        // The end-to-end in-plane span shrinks by J₀(π/3) = 0.744 07 (the wave is whole-period).
        let th = &net.threads[0];
        let span = (th.nodes.last().unwrap().position - th.nodes[0].position).x;
        assert!((span / 4.0 - 0.744_07).abs() < 1e-5, "{span}");
    }

    /// Whole wavelengths and the rest give the integral over the whole: against Simpson's rule
    /// over all of `s` (to 1e-12 of `s`), and a wavelength far below the mesh (1e-300 m) lays
    /// out at once, finite.
    #[test]
    fn accordion_integrates_whole_wavelengths_once() {
        // Simpson's rule on 20,000 intervals: another method for the same integrals.
        let direct = |s: Real, phi0: Real, l: Real| {
            let n = 20_000;
            let h = s / n as Real;
            let phi = |t: Real| phi0 * (std::f64::consts::TAU * t / l).cos();
            let weight = |i: usize| match i {
                0 => 1.0,
                i if i == n => 1.0,
                i if i % 2 == 1 => 4.0,
                _ => 2.0,
            };
            (0..=n).fold((0.0, 0.0), |(p, z), i| {
                let f = phi(i as Real * h);
                let w = weight(i) * h / 3.0;
                (p + w * f.cos(), z + w * f.sin())
            })
        };
        for s in [0.3, -1.7, 2.0, 7.25, -13.9] {
            let (p, z, _) = accordion(s, 1.0, 0.4);
            let (pd, zd) = direct(s, 1.0, 0.4);
            assert!((p - pd).abs() < 1e-12 * s.abs() && (z - zd).abs() < 1e-12 * s.abs());
        }
        let start = std::time::Instant::now();
        let net = net_layout(
            &spec(Fold::Accordion {
                angle_deg: 60.0,
                wavelength: 1e-300,
            }),
            0,
        );
        assert!(start.elapsed().as_secs_f64() < 1.0);
        let finite = |n: &NodeInit| n.position.is_finite() && n.gradient.is_finite();
        assert!(net.threads.iter().all(|t| t.nodes.iter().all(finite)));
    }

    #[test]
    fn axes_are_right_handed_and_normal_to_travel() {
        for t in [Vec3::Z, Vec3::X, Vec3::new(1.0, 2.0, -0.5)] {
            let (e1, e2, d) = net_axes(t);
            assert!(e1.dot(d).abs() < 1e-15 && e2.dot(d).abs() < 1e-15);
            assert!((e1.cross(e2) - d).length() < 1e-15);
        }
    }
}
