//! The capture metric (docs/theory.md §5): a particle is captured when it is inside the envelope
//! closed by the net surface and a lid over the net's edge.
//!
//! The surface is the knot grid, two triangles per mesh cell; the lid is a fan from the centroid
//! of the four bullets to the boundary knots, traversed the other way round so the two make one
//! consistently oriented closed surface whatever shape the net takes. Inside is decided by the
//! generalized winding number `w(p) = Σ Ω_t(p) / 4π` over its triangles (Jacobson et al. 2013),
//! with the solid angle of a triangle by Van Oosterom & Strackee (1983):
//!
//! ```text
//! tan(Ω/2) = a·(b × c) / (|a||b||c| + (a·b)|c| + (a·c)|b| + (b·c)|a|),   a, b, c = vertices − p
//! ```
//!
//! `|w| ≥ ½` is inside: robust for the non-convex, self-folding envelope of a wrapping net,
//! where a convex hull would count the particles the net only brushes past.
//!
//! The triangles are summed four at a time, in lanes, with `wide`'s arctangent (Agner Fog's
//! vector-class polynomial, within a few ulp of libm's) instead of one libm `atan2` each: off
//! the surface `w` is an integer, so the sum's order and the last bits of each angle cannot
//! move a sphere across `½`. The count at each output sample was ~6 % of the capture scene's
//! run (196 spheres, 160 triangles, every 100 steps); in lanes under half of that, the same
//! counts (`docs/performance.md`).

use rayon::prelude::*;
use snare_engine::math::Lanes;
use snare_engine::state::State;
use snare_engine::{Real, Vec3};

/// Four triangles, lane by lane: `t[k][d]` is coordinate `d` of vertex `k` of each.
type Triangles = [[Lanes; 3]; 3];

/// The four triangles of `t` (padding lanes repeat the last one's first vertex: no area,
/// no angle).
fn pack(t: &[[Vec3; 3]]) -> Triangles {
    let lane = |i: usize, k: usize| match t.get(i) {
        Some(tri) => tri[k],
        None => t[t.len() - 1][0],
    };
    std::array::from_fn(|k| {
        std::array::from_fn(|d| Lanes::new([0, 1, 2, 3].map(|i| lane(i, k)[d])))
    })
}

/// The solid angles of the four triangles of `t` seen from `p` (signed by orientation; 0 for a
/// triangle with a vertex at `p`, where `wide`'s `atan2(0, 0)` would be NaN).
fn solid_angles(p: Vec3, t: &Triangles) -> Lanes {
    let rel = |k: usize| std::array::from_fn::<Lanes, 3, _>(|d| t[k][d] - p[d]);
    let (a, b, c) = (rel(0), rel(1), rel(2));
    let dot = |u: &[Lanes; 3], v: &[Lanes; 3]| u[0] * v[0] + u[1] * v[1] + u[2] * v[2];
    let (la, lb, lc) = (dot(&a, &a).sqrt(), dot(&b, &b).sqrt(), dot(&c, &c).sqrt());
    let cross = [
        b[1] * c[2] - b[2] * c[1],
        b[2] * c[0] - b[0] * c[2],
        b[0] * c[1] - b[1] * c[0],
    ];
    let num = dot(&a, &cross);
    let den = la * lb * lc + dot(&a, &b) * lc + dot(&a, &c) * lb + dot(&b, &c) * la;
    let zero = Lanes::ZERO;
    (num.simd_eq(zero) & den.simd_eq(zero)).select(zero, num.atan2(den) * 2.0)
}

/// The generalized winding number about `p` of the closed surface of `triangles`.
fn winding_of(triangles: &[Triangles], p: Vec3) -> Real {
    let total = triangles
        .iter()
        .map(|t| solid_angles(p, t))
        .fold(Lanes::ZERO, |s, a| s + a);
    total.reduce_add() / (4.0 * std::f64::consts::PI)
}

/// Counts the captured particles of a net.
#[derive(Debug, Clone, serde::Serialize, serde::Deserialize)]
pub struct CaptureObserver {
    /// Knot slots, `grid[j][i]` (row j along e₂, column i along e₁).
    grid: Vec<Vec<u32>>,
    corners: [u32; 4],
    /// The boundary knots, counter-clockwise about the travel (the orientation the cells
    /// induce): the rim of the lid.
    edge: Vec<u32>,
    /// The closed surface of the last observation, and in lanes (rebuilt each time).
    #[serde(skip)]
    triangles: Vec<[Vec3; 3]>,
    #[serde(skip)]
    lanes: Vec<Triangles>,
    /// Samples `(time, captured count)`.
    pub samples: Vec<(Real, usize)>,
    /// Per sphere, whether it has crossed the net through a cell too small for it.
    #[serde(default)]
    tunnelled: Vec<bool>,
    /// The rest length of a cell's four sides (m).
    cell_perimeter: Real,
    /// Which spheres were captured at the last sample, and the closed surface then, for the
    /// exit watch ([`CaptureMetrics::exits`]) and the crossing watch (whose cells are its
    /// first triangles).
    #[serde(default)]
    was_inside: Vec<bool>,
    #[serde(default)]
    last_triangles: Vec<[Vec3; 3]>,
    /// The spheres' centres at the last sample.
    #[serde(default)]
    was_at: Vec<Vec3>,
    /// Per sphere, whether it is captured now (a buffer of [`CaptureObserver::observe`]).
    #[serde(skip)]
    inside_now: Vec<bool>,
    /// The exits and entries so far.
    #[serde(default)]
    exits: Exits,
    #[serde(default)]
    entries: Exits,
}

/// Where spheres crossed the closed net between consecutive samples, out (captured at one
/// sample and not at the next) or in: the sphere's path against the closed surface moving
/// linearly between them.
#[derive(Debug, Clone, Copy, Default, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct Exits {
    /// Through the lid: the mouth.
    pub mouth: usize,
    /// Through the net's cells.
    pub cells: usize,
    /// Through neither, as far as linear motion between the samples shows (the surface
    /// moved too far between them to tell; a finer `output_every` resolves it).
    pub unresolved: usize,
}

impl Exits {
    /// The net loss `(through cells, by the mouth)` of these exits against `entries`: exits
    /// less entries by each route (negative: taken in).
    pub fn lost_through(&self, entries: &Exits) -> (i64, i64) {
        let net = |a: usize, b: usize| a as i64 - b as i64;
        (
            net(self.cells, entries.cells),
            net(self.mouth, entries.mouth),
        )
    }
}

/// How far outside a triangle, in barycentric coordinates, a crossing still counts ([`crosses`]).
const EDGE_SLACK: Real = 0.05;

/// Whether the segment from `p0` to `p1` passes through the triangle moving from `t0` to `t1`
/// in one sample interval, every point moving linearly: the signed distance to the triangle's
/// plane changes sign, and where it vanishes (`τ` by linear interpolation) the point is inside
/// the triangle then.
fn crosses(t0: &[Vec3; 3], t1: &[Vec3; 3], p0: Vec3, p1: Vec3) -> bool {
    let side = |t: &[Vec3; 3], p: Vec3| (t[1] - t[0]).cross(t[2] - t[0]).dot(p - t[0]);
    let (s0, s1) = (side(t0, p0), side(t1, p1));

    if s0 == 0.0 || s0.signum() == s1.signum() {
        return false;
    }
    let tau = s0 / (s0 - s1);
    let t: [Vec3; 3] = std::array::from_fn(|k| t0[k].lerp(t1[k], tau));
    let p = p0.lerp(p1, tau);
    let n = (t[1] - t[0]).cross(t[2] - t[0]);
    // Inside, or outside by at most [`EDGE_SLACK`] in barycentric coordinates: each triangle
    // has its own `τ`, so a path through a knot or along an edge can fall between the
    // triangles around it, each seeing the point just outside at its own `τ`.
    let area2 = n.length_squared();
    (0..3).all(|k| (t[(k + 1) % 3] - t[k]).cross(p - t[k]).dot(n) >= -EDGE_SLACK * area2)
}

/// What a capture run reports.
#[derive(Debug, Clone, Copy, Default, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct CaptureMetrics {
    /// Captured at the end.
    pub captured_final: usize,
    /// Most captured at once.
    pub captured_max: usize,
    /// First time the most were captured (s).
    pub captured_max_time_s: Real,
    /// Spheres that crossed the net surface through a mesh cell too small for them: a cell
    /// whose threads' rest length (its perimeter) is shorter than the sphere's circumference
    /// `π (d + d_T)`, which no stretch-free loop of thread lets a sphere through, so only
    /// tunnelling or a missed contact can (the threads' strain, ≲ 1 % in the paper's scenes,
    /// is neglected); 0 in a run to trust, and 0 by construction where every cell is that
    /// large (the paper's 0.5 m mesh for 0.3 m spheres: 2 m against 0.95 m).
    pub tunnelled: usize,
    /// Where the spheres that left the net went out (each exit counted: a sphere may leave,
    /// be taken in again and leave again).
    #[serde(default)]
    pub exits: Exits,
    /// Where spheres came into the net (the first layer struck, or a sphere that left taken in
    /// again), counted alike: exits less entries by the mouth and through the cells is each
    /// route's net loss.
    #[serde(default)]
    pub entries: Exits,
}

impl CaptureObserver {
    /// Observe the net with knot grid `grid[j][i]`, corner bullets `corners` and cells of
    /// threads `cell_perimeter` long (m) in all.
    pub fn new(grid: Vec<Vec<u32>>, corners: [u32; 4], cell_perimeter: Real) -> Self {
        CaptureObserver {
            edge: snare_engine::net::rim_of(&grid),
            grid,
            corners,
            triangles: vec![],
            lanes: vec![],
            samples: vec![],
            tunnelled: vec![],
            cell_perimeter,
            was_inside: vec![],
            last_triangles: vec![],
            was_at: vec![],
            inside_now: vec![],
            exits: Exits::default(),
            entries: Exits::default(),
        }
    }

    /// The closed surface at `st` (net cells, then the lid).
    fn close(&mut self, st: &State) {
        let x = |s: u32| State::slot(&st.q, s);
        let g = &self.grid;
        let (rows, cols) = (g.len(), g[0].len());
        self.triangles.clear();
        for j in 0..rows - 1 {
            for i in 0..cols - 1 {
                let (a, b, c, d) = (
                    x(g[j][i]),
                    x(g[j][i + 1]),
                    x(g[j + 1][i + 1]),
                    x(g[j + 1][i]),
                );
                self.triangles.push([a, b, c]);
                self.triangles.push([a, c, d]);
            }
        }
        let centre = self.corners.iter().map(|&s| x(s)).sum::<Vec3>() / 4.0;
        let edge = &self.edge;
        for k in 0..edge.len() {
            let (a, b) = (x(edge[k]), x(edge[(k + 1) % edge.len()]));
            self.triangles.push([centre, b, a]);
        }
        self.lanes.clear();
        self.lanes.extend(self.triangles.chunks(4).map(pack));
    }

    /// Winding number of the closed surface (as last closed) about `p`.
    pub fn winding(&self, p: Vec3) -> Real {
        winding_of(&self.lanes, p)
    }

    /// Count and record the captured particles of `st`. A point outside the box of the closed
    /// surface has winding number 0 (it is outside the surface's convex hull), so only the
    /// particles in the box are summed over the triangles, in parallel (a count: the same
    /// whatever the thread split).
    pub fn observe(&mut self, st: &State) -> usize {
        let (lo, hi) = self.close_boxed(st);
        let mut inside = std::mem::take(&mut self.inside_now);
        let slots = &st.particles.slots;
        inside.resize(slots.len(), false);
        let captured = |(flag, s): (&mut bool, &u32)| {
            *flag = self.inside(State::slot(&st.q, *s), lo, hi);
        };
        // Work stealing here, not `par`'s blocks: the cost is uneven (only spheres inside the
        // net's box need the winding number) and the count is an observation, read once. A
        // sphere in the box costs ~1 µs (40 packs of four triangles for the paper's net), so
        // 32 of them outweigh a handoff to another thread.
        if slots.len() >= 64 && crate::par::threads() {
            (inside.par_iter_mut().zip(slots))
                .with_min_len(32)
                .for_each(captured);
        } else {
            inside.iter_mut().zip(slots).for_each(captured);
        }
        let n = inside.iter().filter(|f| **f).count();
        self.samples.push((st.time, n));
        self.watch_exits(st, &inside);
        self.watch_crossings(st, lo, hi);
        self.remember(st, &inside);
        self.inside_now = inside;
        n
    }

    /// Count where each sphere captured at the last sample and not now went out, and each
    /// one captured now and not then came in ([`Exits`]).
    fn watch_exits(&mut self, st: &State, inside: &[bool]) {
        let cells = 2 * (self.grid.len() - 1) * (self.grid[0].len() - 1);
        let at = |k: usize| State::slot(&st.q, st.particles.slots[k]);
        if self.was_inside.len() == inside.len() {
            for (k, (&was, &is)) in self.was_inside.iter().zip(inside).enumerate() {
                if was == is {
                    continue;
                }
                let (a, b) = (self.was_at[k], at(k));
                let through = (self.last_triangles.iter().zip(&self.triangles))
                    .position(|(t0, t1)| crosses(t0, t1, a, b));
                let count = if was {
                    &mut self.exits
                } else {
                    &mut self.entries
                };
                match through {
                    Some(t) if t < cells => count.cells += 1,
                    Some(_) => count.mouth += 1,
                    None => count.unresolved += 1,
                }
            }
        }
    }

    /// Keep this sample's flags, sphere centres and surface for the next one's watches.
    fn remember(&mut self, st: &State, inside: &[bool]) {
        let at = |k: usize| State::slot(&st.q, st.particles.slots[k]);
        self.was_inside.clear();
        self.was_inside.extend_from_slice(inside);
        self.was_at.clear();
        self.was_at.extend((0..inside.len()).map(at));
        self.last_triangles.clone_from(&self.triangles);
    }

    /// Which spheres of `st` are captured now (in particle order), without recording a sample
    /// (the snapshots' marks).
    pub fn captured(&mut self, st: &State) -> Vec<bool> {
        let (lo, hi) = self.close_boxed(st);
        (st.particles.slots.iter())
            .map(|&s| self.inside(State::slot(&st.q, s), lo, hi))
            .collect()
    }

    /// Close the surface at `st` ([`CaptureObserver::close`]) and return its box.
    fn close_boxed(&mut self, st: &State) -> (Vec3, Vec3) {
        self.close(st);
        self.triangles.iter().flatten().fold(
            (Vec3::splat(Real::MAX), Vec3::splat(Real::MIN)),
            |(a, b), x| (a.min(*x), b.max(*x)),
        )
    }

    /// Whether `p` is inside the surface as last closed, whose box is `lo`–`hi`: a point
    /// outside the box has winding number 0.
    fn inside(&self, p: Vec3, lo: Vec3, hi: Vec3) -> bool {
        p.cmpge(lo).all() && p.cmple(hi).all() && self.winding(p).abs() >= 0.5
    }

    /// Mark the spheres too large for a cell ([`CaptureMetrics::tunnelled`]) that crossed
    /// one since the last sample ([`crosses`]): only spheres within the net's box (inflated by
    /// their radius) are tested, against the cells whose box holds their path. A sphere is
    /// counted once, however often it crosses.
    fn watch_crossings(&mut self, st: &State, lo: Vec3, hi: Vec3) {
        let radius_t = (st.element_kinds.iter())
            .map(|k| k.radius)
            .fold(0.0, Real::max);
        let too_small = |r: Real| std::f64::consts::TAU * (r + radius_t) > self.cell_perimeter;
        // Where every cell is large enough for every sphere (the paper's scenes) there is
        // nothing to watch.
        if !st.particles.radius.iter().any(|&r| too_small(r)) {
            return;
        }
        let slots = &st.particles.slots;
        self.tunnelled.resize(slots.len(), false);
        // The last sample's cells are the first triangles of its surface, two a cell in
        // row-major order ([`CaptureObserver::close`]).
        if self.was_at.len() == slots.len() && !self.last_triangles.is_empty() {
            let (rows, cols) = (self.grid.len(), self.grid[0].len());
            let cell = |t: &[[Vec3; 3]], j: usize, i: usize| {
                let k = 2 * (j * (cols - 1) + i);
                (t[k], t[k + 1])
            };
            for (sphere, (&a, &s)) in self.was_at.iter().zip(slots).enumerate() {
                let b = State::slot(&st.q, s);
                let r = st.particles.radius[sphere];
                let (plo, phi) = (a.min(b) - Vec3::splat(r), a.max(b) + Vec3::splat(r));
                if self.tunnelled[sphere]
                    || !too_small(r)
                    || phi.cmplt(lo).any()
                    || plo.cmpgt(hi).any()
                {
                    continue;
                }
                let crossed = (0..rows - 1).any(|j| {
                    (0..cols - 1).any(|i| {
                        let (p0, p1) = cell(&self.last_triangles, j, i);
                        let (q0, q1) = cell(&self.triangles, j, i);
                        let all = || p0.iter().chain(&p1).chain(&q0).chain(&q1);
                        let box_lo = all().fold(Vec3::MAX, |m, x| m.min(*x));
                        let box_hi = all().fold(Vec3::MIN, |m, x| m.max(*x));
                        let apart = phi.cmplt(box_lo).any() || plo.cmpgt(box_hi).any();
                        !apart && (crosses(&p0, &q0, a, b) || crosses(&p1, &q1, a, b))
                    })
                });
                self.tunnelled[sphere] = crossed;
            }
        }
    }

    /// The metrics of the samples so far.
    pub fn metrics(&self) -> CaptureMetrics {
        let mut m = CaptureMetrics::default();
        for &(t, n) in &self.samples {
            if n > m.captured_max {
                m.captured_max = n;
                m.captured_max_time_s = t;
            }
        }
        m.captured_final = self.samples.last().map_or(0, |s| s.1);
        m.tunnelled = self.tunnelled.iter().filter(|t| **t).count();
        m.exits = self.exits;
        m.entries = self.entries;
        m
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Solid angle of the triangle `(a, b, c)` seen from `p` by Van Oosterom & Strackee with
    /// libm's `atan2`, one triangle at a time: the reference for the lanes.
    fn solid_angle(p: Vec3, [a, b, c]: [Vec3; 3]) -> Real {
        let (a, b, c) = (a - p, b - p, c - p);
        let (la, lb, lc) = (a.length(), b.length(), c.length());
        let num = a.dot(b.cross(c));
        let den = la * lb * lc + a.dot(b) * lc + a.dot(c) * lb + b.dot(c) * la;
        2.0 * num.atan2(den)
    }

    fn packed(triangles: &[[Vec3; 3]]) -> Vec<Triangles> {
        triangles.chunks(4).map(pack).collect()
    }

    /// A closed unit cube of 12 triangles: winding 1 inside, 0 outside.
    #[test]
    fn winding_number_of_a_cube() {
        let v = |x: f64, y: f64, z: f64| Vec3::new(x, y, z);
        let c = [
            v(0., 0., 0.),
            v(1., 0., 0.),
            v(1., 1., 0.),
            v(0., 1., 0.),
            v(0., 0., 1.),
            v(1., 0., 1.),
            v(1., 1., 1.),
            v(0., 1., 1.),
        ];
        let faces = [
            [0, 3, 2, 1],
            [4, 5, 6, 7],
            [0, 1, 5, 4],
            [1, 2, 6, 5],
            [2, 3, 7, 6],
            [3, 0, 4, 7],
        ];
        let triangles: Vec<[Vec3; 3]> = (faces.iter())
            .flat_map(|f| [[c[f[0]], c[f[1]], c[f[2]]], [c[f[0]], c[f[2]], c[f[3]]]])
            .collect();
        let w = |p: Vec3| winding_of(&packed(&triangles), p);
        assert!((w(v(0.5, 0.4, 0.3)) - 1.0).abs() < 1e-12);
        assert!(w(v(1.5, 0.4, 0.3)).abs() < 1e-12);
        assert!(w(v(0.5, 0.5, -3.0)).abs() < 1e-12);
        // A vertex is no NaN (its three faces' triangles through it add nothing).
        assert!(w(c[6]).is_finite());
    }

    /// The lanes give each triangle libm's angle to a few ulp, at every distance and in every
    /// quadrant of the arctangent: 10 triangles (so the last pack has padding lanes) of a
    /// crumpled strip, seen from 2,000 points from 1e-9 to 10 triangle sizes away. A wrong
    /// quadrant or sign would be off by up to 2π; a padding lane with an angle, by its angle.
    #[test]
    fn lanes_match_one_atan2_per_triangle() {
        let mut seed = 12345u64;
        let mut rand = move || {
            seed = seed
                .wrapping_mul(6364136223846793005)
                .wrapping_add(1442695040888963407);
            (seed >> 11) as f64 / (1u64 << 53) as f64 - 0.5
        };
        let mut random3 = || Vec3::new(rand(), rand(), rand());
        let triangles: Vec<[Vec3; 3]> = (0..10)
            .map(|k| {
                let base = Vec3::new(k as f64 * 0.3, 0.0, 0.0);
                [base + random3(), base + random3(), base + random3()]
            })
            .collect();
        let lanes = packed(&triangles);
        for n in 0..2000 {
            let t = triangles[n % 10];
            let scale = 10f64.powf(-9.0 + 10.0 * (n as f64 / 2000.0));
            let p = (t[0] + t[1] + t[2]) / 3.0 + random3() * scale;
            let reference: Real = triangles.iter().map(|&t| solid_angle(p, t)).sum();
            let w = winding_of(&lanes, p) * (4.0 * std::f64::consts::PI);
            assert!(
                (w - reference).abs() < 1e-12,
                "at {p}: {w} against {reference}"
            );
        }
    }

    /// A bowl of four cells (the centre knot 1 m below a square rim of side 2 m), closed by
    /// its lid: a sphere lifted out over the rim leaves by the mouth, one pushed down through
    /// the bottom leaves through a cell (and comes in again that way), one moving about
    /// outside crosses nothing.
    #[test]
    fn crossings_are_told_apart_by_mouth_and_cells() {
        use snare_engine::state::{Elements, Particles, SlotKind, Springs};
        let mut q = vec![];
        for j in 0..3 {
            for i in 0..3 {
                let z = if (i, j) == (1, 1) { -1.0 } else { 0.0 };
                q.extend([i as Real - 1.0, j as Real - 1.0, z]);
            }
        }
        let spheres = [
            Vec3::new(0.1, 0.1, -0.3),
            Vec3::new(-0.2, 0.3, -0.4),
            Vec3::new(3.0, 0.0, 0.0),
        ];
        q.extend(spheres.iter().flat_map(|p| p.to_array()));
        let n = q.len() / 3;
        let mut st = State {
            time: 0.0,
            q_reference: q.clone(),
            v: vec![0.0; q.len()],
            fixed: vec![false; q.len()],
            load: vec![0.0; q.len()],
            q,
            lumped_mass: vec![0.0; n],
            slot_kind: vec![SlotKind::Position; n],
            slot_entity: vec![],
            elements: Elements::default(),
            element_kinds: vec![],
            springs: Springs::default(),
            bullets: vec![],
            drawstring: None,
            tether: None,
            thrusters: vec![],
            bodies: Default::default(),
            particles: Particles {
                slots: (9..12).collect(),
                radius: vec![0.1; 3],
                id: vec![0, 1, 2],
            },
            thread_nodes: vec![],
        };
        let grid: Vec<Vec<u32>> = (0..3)
            .map(|j| (0..3).map(|i| 3 * j + i).collect())
            .collect();
        let mut watch = CaptureObserver::new(grid, [0, 2, 8, 6], 4.0);
        assert_eq!(watch.observe(&st), 2);
        for (k, p) in [
            (9, Vec3::new(0.1, 0.1, 0.5)),
            (10, Vec3::new(-0.2, 0.3, -1.5)),
            (11, Vec3::new(3.0, 1.0, -2.0)),
        ] {
            st.q[3 * k..3 * k + 3].copy_from_slice(&p.to_array());
        }
        assert_eq!(watch.observe(&st), 0);
        let e = watch.metrics().exits;
        assert_eq!((e.mouth, e.cells, e.unresolved), (1, 1, 0));
        // Back in through the bottom.
        st.q[30..33].copy_from_slice(&[-0.2, 0.3, -0.4]);
        assert_eq!(watch.observe(&st), 1);
        let (e, i) = (watch.metrics().exits, watch.metrics().entries);
        assert_eq!((e.cells, i.cells, i.mouth), (1, 1, 0));
    }
}
