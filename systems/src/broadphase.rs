//! Broadphase: candidate thread-element–sphere and sphere–sphere pairs from two parry BVHs.
//!
//! An element's box is the box of its Bézier control points `r_i, r_i + l r'_i/3,
//! r_j − l r'_j/3, r_j` (the convex hull of those bounds the cubic) inflated by the thread
//! radius, a sphere's its centre ± radius; both are padded by half the `margin` (the skin of
//! DEM codes' Verlet lists). Pairs are those whose padded boxes overlap: a superset of the
//! contacts, which the narrowphase sorts out, and it stays a superset until some control point
//! or centre has moved by half the margin. So [`Broadphase::update`] only measures the largest
//! motion since the last pair search, and only past the skin refits both trees to the new boxes
//! and searches again; every [`Broadphase::OPTIMIZE_EVERY`] searches the trees are incrementally
//! re-optimized, so their quality does not decay as the net unfolds.
//!
//! parry3d-f64 rather than parry3d (f32): the state is f64, and an f32 tree would need a
//! conversion of every box every step plus outward rounding to stay conservative; the f64 tree
//! takes the boxes as they are computed.

use parry3d_f64::bounding_volume::Aabb;
use parry3d_f64::partitioning::{Bvh, BvhBuildStrategy, BvhWorkspace};
use snare_engine::state::{SlotKind, State};
use snare_engine::{Real, Vec3};

/// The two trees and the candidate pairs of the last update.
pub struct Broadphase {
    pad: Real,
    elements: Bvh,
    spheres: Bvh,
    workspace: BvhWorkspace,
    /// `q` at the last pair search.
    anchor: Vec<Real>,
    /// Longest element length over 3: how far a control point moves per unit gradient change.
    reach: Real,
    /// Pair searches so far.
    pub searches: usize,
    /// Candidate `(element, particle)` pairs, particle-major, elements ascending.
    pub element_sphere: Vec<(u32, u32)>,
    /// Candidate `(particle, particle)` pairs with the first below the second.
    pub sphere_sphere: Vec<(u32, u32)>,
    /// One query's hits (kept, so a search allocates nothing once warm).
    found: Vec<u32>,
}

fn element_box(st: &State, el: usize, pad: Real) -> Aabb {
    let kind = &st.element_kinds[st.elements.kind[el] as usize];
    let [ri, gi, rj, gj] = st.gather(&st.q, el);
    let l = kind.cable.length / 3.0;
    let pts = [ri, ri + l * gi, rj - l * gj, rj];
    let lo = pts.iter().fold(Vec3::splat(Real::MAX), |a, p| a.min(*p));
    let hi = pts.iter().fold(Vec3::splat(Real::MIN), |a, p| a.max(*p));
    Aabb::new(
        lo - Vec3::splat(kind.radius + pad),
        hi + Vec3::splat(kind.radius + pad),
    )
}

fn sphere_box(st: &State, k: usize, pad: Real) -> Aabb {
    let c = State::slot(&st.q, st.particles.slots[k]);
    let r = Vec3::splat(st.particles.radius[k] + pad);
    Aabb::new(c - r, c + r)
}

impl Broadphase {
    /// Trees are re-optimized after this many updates.
    pub const OPTIMIZE_EVERY: usize = 64;

    /// Build both trees at the state `st` with skin `margin`.
    pub fn new(st: &State, margin: Real) -> Self {
        let pad = 0.5 * margin;
        let elements = Bvh::from_iter(
            BvhBuildStrategy::Binned,
            (0..st.elements.slots.len()).map(|e| (e, element_box(st, e, pad))),
        );
        let spheres = Bvh::from_iter(
            BvhBuildStrategy::Binned,
            (0..st.particles.slots.len()).map(|k| (k, sphere_box(st, k, pad))),
        );
        let reach = st
            .element_kinds
            .iter()
            .map(|k| k.cable.length / 3.0)
            .fold(0.0, Real::max);
        let mut b = Broadphase {
            pad,
            elements,
            spheres,
            workspace: BvhWorkspace::default(),
            anchor: st.q.clone(),
            reach,
            searches: 0,
            element_sphere: vec![],
            sphere_sphere: vec![],
            found: vec![],
        };
        b.collect(st);
        b
    }

    /// Bring the pairs up to date with `st`: nothing to do while every control point and
    /// centre is within the skin of where it was at the last search; past it, refit the trees
    /// and search again. Returns whether it searched.
    pub fn update(&mut self, st: &State) -> bool {
        let (mut position, mut gradient): (Real, Real) = (0.0, 0.0);
        for (s, kind) in st.slot_kind.iter().enumerate() {
            let i = 3 * s;
            let d = Vec3::new(
                st.q[i] - self.anchor[i],
                st.q[i + 1] - self.anchor[i + 1],
                st.q[i + 2] - self.anchor[i + 2],
            )
            .length();
            match kind {
                SlotKind::Position => position = position.max(d),
                SlotKind::Gradient => gradient = gradient.max(d),
            }
        }
        if position + self.reach * gradient < self.pad {
            return false;
        }
        self.refit_and_search(st);
        true
    }

    /// Refit both trees to the boxes of `st` and search the pairs again (what
    /// [`Broadphase::update`] does past the skin; `benches/broadphase.rs` measures it against
    /// a rebuild from scratch, [`Broadphase::new`]).
    pub fn refit_and_search(&mut self, st: &State) {
        for e in 0..st.elements.slots.len() {
            let fat = element_box(st, e, self.pad);
            self.elements.insert_or_update_partially(fat, e as u32, 0.0);
        }
        for k in 0..st.particles.slots.len() {
            let fat = sphere_box(st, k, self.pad);
            self.spheres.insert_or_update_partially(fat, k as u32, 0.0);
        }
        self.elements.refit(&mut self.workspace);
        self.spheres.refit(&mut self.workspace);
        if (self.searches + 1).is_multiple_of(Self::OPTIMIZE_EVERY) {
            self.elements.optimize_incremental(&mut self.workspace);
            self.spheres.optimize_incremental(&mut self.workspace);
        }
        self.anchor.copy_from_slice(&st.q);
        self.collect(st);
    }

    /// `q` at the last pair search (what a checkpoint saves).
    pub fn anchor(&self) -> &[Real] {
        &self.anchor
    }

    /// Search again at the coordinates `anchor` (from [`Broadphase::anchor`] of a run of the same
    /// scene): the pairs and the skin test are then those of that run, whatever the trees'
    /// shapes (a pair set does not depend on the tree).
    pub fn restore_anchor(&mut self, st: &State, anchor: &[Real]) {
        let mut at = st.clone();
        at.q.copy_from_slice(anchor);
        self.refit_and_search(&at);
    }

    fn collect(&mut self, st: &State) {
        self.searches += 1;
        self.element_sphere.clear();
        self.sphere_sphere.clear();
        let mut found = std::mem::take(&mut self.found);
        for k in 0..st.particles.slots.len() {
            let query = sphere_box(st, k, self.pad);
            found.clear();
            found.extend(self.elements.intersect_aabb(&query));
            found.sort_unstable();
            self.element_sphere
                .extend(found.iter().map(|&e| (e, k as u32)));
            // Sphere pairs by their centre distance, not their boxes (a box test keeps the 26
            // lattice neighbours, a distance test the 6 that can touch): they are candidates
            // while within `R_a + R_b` plus the skin, as each may move half the skin.
            let (ck, rk) = (
                State::slot(&st.q, st.particles.slots[k]),
                st.particles.radius[k],
            );
            found.clear();
            found.extend(self.spheres.intersect_aabb(&query).filter(|&j| {
                let j = j as usize;
                let reach = rk + st.particles.radius[j] + 2.0 * self.pad;
                j > k
                    && (State::slot(&st.q, st.particles.slots[j]) - ck).length_squared()
                        < reach * reach
            }));
            found.sort_unstable();
            self.sphere_sphere
                .extend(found.iter().map(|&j| (k as u32, j)));
        }
        self.found = found;
    }
}
