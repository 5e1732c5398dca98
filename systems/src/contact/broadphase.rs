//! Broadphase: candidate thread-element–sphere and sphere–sphere pairs from two parry BVHs.
//!
//! An element's box is the box of its Bézier control points `r_i, r_i + l r'_i/3,
//! r_j − l r'_j/3, r_j` (the convex hull of those bounds the cubic) inflated by the thread
//! radius, a sphere's its centre ± radius; both are padded by half the `margin` (the skin of
//! DEM codes' Verlet lists). Pairs are those whose padded boxes overlap: a superset of the
//! contacts, which the narrowphase sorts out, and it stays a superset until some control point
//! or centre has moved by half the margin. So [`Broadphase::update`] only measures the largest
//! motion since the last search of each list (element–sphere, sphere–sphere: each is searched
//! again only when what it depends on has moved past the skin), refitting that list's tree to
//! the new boxes; every [`Broadphase::OPTIMIZE_EVERY`] searches a tree is incrementally
//! re-optimized, so its quality does not decay as the net unfolds. Sphere pairs come from a
//! cell grid (below), the parry sphere tree only where the grid cannot bin the cloud.
//!
//! parry3d-f64 rather than parry3d (f32): the state is f64, and an f32 tree would need a
//! conversion of every box every step plus outward rounding to stay conservative; the f64 tree
//! takes the boxes as they are computed.

use crate::par;
use parry3d_f64::bounding_volume::Aabb;
use parry3d_f64::partitioning::{Bvh, BvhBuildStrategy, BvhWorkspace};
use rayon::prelude::*;
use snare_engine::math::{max_lanes, max_lanes_zip};
use snare_engine::state::{SlotKind, State};
use snare_engine::{Real, Vec3};

/// The two trees and the candidate pairs of the last update.
pub struct Broadphase {
    pad: Real,
    elements: Bvh,
    spheres: Bvh,
    workspace: BvhWorkspace,
    /// `q` at the last element–sphere search.
    anchor: Vec<Real>,
    /// The spheres' coordinates at the last sphere–sphere search.
    sphere_anchor: Vec<Real>,
    /// Longest element length over 3: how far a control point moves per unit gradient change.
    reach: Real,
    /// The slots below the spheres' (nodes, gradients, bullets): positions, then gradients
    /// (listed once, so the skin test looks up no slot kind per slot and step).
    thread_slots: [Vec<u32>; 2],
    /// Element–sphere searches so far.
    pub element_searches: usize,
    /// The largest distance a sphere centre has moved since the last element–sphere search,
    /// as the last [`Broadphase::update`] measured it (m; 0 right after a search).
    pub sphere_motion: Real,
    /// Sphere–sphere searches so far (the sphere kernel rebuilds its lists after each).
    pub sphere_searches: usize,
    /// Candidate `(element, particle)` pairs, particle-major, elements ascending.
    pub element_sphere: Vec<(u32, u32)>,
    /// Candidate `(particle, particle)` pairs with the first below the second.
    pub sphere_sphere: Vec<(u32, u32)>,
    /// The elements in some candidate pair, ascending (the narrowphase boxes only these).
    pub near_elements: Vec<u32>,
    /// Per element, whether it is in [`Broadphase::near_elements`] (kept for the next search).
    near: Vec<bool>,
    /// Each chunk of spheres' pairs (kept, so a search allocates nothing once warm).
    chunks: Vec<SearchChunk>,
    /// The sphere cell grid of the last search (sphere–sphere pairs), if the cloud allows one.
    grid: SphereGrid,
}

/// A uniform cell grid over the sphere centres, what DEM codes use for sphere pairs: cells
/// of the largest contact reach `2 R_max + skin`, so a sphere's partners lie in its own and
/// the 26 neighbouring cells. Cells are keyed `ix + X (iy + Y iz)` and the spheres sorted by
/// key; the three cells `ix − 1 … ix + 1` of a row are one contiguous key range, so a sphere's
/// neighbourhood is 9 contiguous runs, found in a table of where each cell starts when the
/// grid has at most [`SphereGrid::DENSE`] cells per sphere (a lattice, a cloud), else by
/// binary search. It finds exactly the pairs the sphere BVH finds (the same distance test
/// decides), faster (`benches/broadphase.rs`); clouds too sparse for 64-bit keys fall back to
/// the BVH.
#[derive(Default)]
struct SphereGrid {
    /// `(key, sphere)` sorted by key.
    sorted: Vec<(u64, u32)>,
    /// Where each cell's spheres start in `sorted` (one past the last cell at the end), if
    /// the grid is dense enough for a table; else empty.
    starts: Vec<u32>,
    /// Each sphere's `(ix, iy, iz)` (offset by one, so `ix − 1` stays unsigned).
    cells: Vec<[u64; 3]>,
    dims: [u64; 3],
    /// Cell size `2 R_max + skin` (the radii are fixed for a run: taken once).
    cell: Real,
    /// Whether the last binning succeeded (else the sphere BVH holds the cloud).
    binned: bool,
}

impl SphereGrid {
    /// Most cells per sphere (plus a constant) for the start table: beyond it the table
    /// would cost more memory and filling than the binary searches it saves.
    const DENSE: u64 = 8;

    /// A grid for the spheres of `st` with skin `skin`.
    fn new(st: &State, skin: Real) -> Self {
        let r_max = st.particles.radius.iter().copied().fold(0.0, Real::max);
        SphereGrid {
            cell: 2.0 * r_max + skin,
            ..Default::default()
        }
    }

    /// Bin the spheres of `st`; false (and not `binned`) if the extent needs keys wider than
    /// 64 bits (then the BVH is used).
    fn bin(&mut self, st: &State) -> bool {
        self.binned = self.try_bin(st);
        self.binned
    }

    fn try_bin(&mut self, st: &State) -> bool {
        let h = self.cell;
        let centre = |k: usize| State::slot(&st.q, st.particles.slots[k]);
        let n = st.particles.slots.len();
        let (lo, hi) = (0..n).fold(
            (Vec3::splat(Real::MAX), Vec3::splat(Real::MIN)),
            |(a, b), k| (a.min(centre(k)), b.max(centre(k))),
        );
        let span = ((hi - lo) / h).floor() + Vec3::splat(3.0);
        if h.is_nan() || h <= 0.0 || !span.is_finite() || span.max_element() > (1u64 << 20) as Real
        {
            return false;
        }
        self.dims = [span.x as u64, span.y as u64, span.z as u64];
        self.cells.clear();
        for k in 0..n {
            let c = ((centre(k) - lo) / h).floor();
            self.cells
                .push([c.x as u64 + 1, c.y as u64 + 1, c.z as u64 + 1]);
        }
        self.sorted.clear();
        self.starts.clear();
        let cells = self.dims.iter().product::<u64>();
        if cells <= Self::DENSE * n as u64 + 1024 {
            self.counting_sort(cells as usize);
        } else {
            let dims = self.dims;
            let keyed =
                (self.cells.iter().enumerate()).map(|(k, &c)| (cell_key(dims, c), k as u32));
            self.sorted.extend(keyed);
            self.sorted.par_sort_unstable();
        }
        true
    }

    /// `sorted` and the table `starts` by counting the spheres per cell (keys `0..cells`): a
    /// pass to count, one to place each sphere at its cell's next free place, in sphere order
    /// (so the same `(key, sphere)` order a sort gives); no comparison sort and no separate
    /// pass for the table (the 1,000-sphere lattice's contact stage 10.8 → 10.0 ms, min of 21,
    /// `docs/performance.md`).
    fn counting_sort(&mut self, cells: usize) {
        let (starts, dims) = (&mut self.starts, self.dims);
        starts.resize(cells + 1, 0);
        for &c in &self.cells {
            starts[cell_key(dims, c) as usize] += 1;
        }
        // Exclusive prefix sums: `starts[c]` is where cell `c` begins.
        let mut at = 0;
        for s in starts.iter_mut() {
            (*s, at) = (at, at + *s);
        }
        // Placing a sphere advances its cell's start, which ends as the next cell's start.
        self.sorted.resize(self.cells.len(), (0, 0));
        for (k, &c) in self.cells.iter().enumerate() {
            let key = cell_key(dims, c);
            let place = &mut starts[key as usize];
            self.sorted[*place as usize] = (key, k as u32);
            *place += 1;
        }
        starts.copy_within(..cells, 1);
        starts[0] = 0;
    }

    /// The index range in `sorted` of the cells with keys `from..=to`.
    fn run(&self, from: u64, to: u64) -> std::ops::Range<usize> {
        if self.starts.is_empty() {
            let start = self.sorted.partition_point(|&(key, _)| key < from);
            let len = self.sorted[start..].partition_point(|&(key, _)| key <= to);
            start..start + len
        } else {
            self.starts[from as usize] as usize..self.starts[to as usize + 1] as usize
        }
    }

    fn key(&self, cell: [u64; 3]) -> u64 {
        cell_key(self.dims, cell)
    }

    /// `visit(j)` for each sphere `j` in the 27 cells around sphere `k`'s (in key order).
    fn neighbours(&self, k: usize, mut visit: impl FnMut(u32)) {
        let [x, y, z] = self.cells[k];
        for dz in [z - 1, z, z + 1] {
            for dy in [y - 1, y, y + 1] {
                let run = self.run(self.key([x - 1, dy, dz]), self.key([x + 1, dy, dz]));
                self.sorted[run].iter().for_each(|&(_, j)| visit(j));
            }
        }
    }
}

/// The key `ix + X (iy + Y iz)` of a cell of a grid of `dims = (X, Y, Z)` cells.
fn cell_key(dims: [u64; 3], [x, y, z]: [u64; 3]) -> u64 {
    x + dims[0] * (y + dims[1] * z)
}

/// Spheres per task of the pair search: the chunk of every loop over the spheres, so a cloud
/// of one chunk is searched in place like its other loops (in 256-sphere tasks the 1,000-sphere
/// lattice's search woke the other worker 24 times a run and took the run on two threads from
/// 0.0186 to 0.0211 s, min of 9, `docs/performance.md`).
const SEARCH_CHUNK: usize = par::CHUNK;

/// One list's pairs of one chunk of spheres, and one query's hits.
#[derive(Default)]
struct SearchChunk {
    pairs: Vec<(u32, u32)>,
    found: Vec<u32>,
}

/// Which of the two candidate lists a search is for.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum Pairs {
    ElementSphere,
    SphereSphere,
}

/// Element `el`'s Bézier control points `r_i, r_i + l r'_i/3, r_j − l r'_j/3, r_j` at `st`:
/// the cubic is their Bézier curve, so it lies in their convex hull.
pub fn control_points(st: &State, el: usize) -> [Vec3; 4] {
    let kind = &st.element_kinds[st.elements.kind[el] as usize];
    let [ri, gi, rj, gj] = st.gather(&st.q, el);
    let l = kind.cable.length / 3.0;
    [ri, ri + l * gi, rj - l * gj, rj]
}

/// The box `(lo, hi)` of `points`.
pub fn bounds(points: &[Vec3; 4]) -> (Vec3, Vec3) {
    let lo = points.iter().fold(Vec3::splat(Real::MAX), |a, p| a.min(*p));
    let hi = points.iter().fold(Vec3::splat(Real::MIN), |a, p| a.max(*p));
    (lo, hi)
}

fn element_box(st: &State, el: usize, pad: Real) -> Aabb {
    let (lo, hi) = bounds(&control_points(st, el));
    let r = Vec3::splat(st.element_kinds[st.elements.kind[el] as usize].radius + pad);
    Aabb::new(lo - r, hi + r)
}

fn sphere_box(st: &State, k: usize, pad: Real) -> Aabb {
    let c = State::slot(&st.q, st.particles.slots[k]);
    let r = Vec3::splat(st.particles.radius[k] + pad);
    Aabb::new(c - r, c + r)
}

impl Broadphase {
    /// Trees are re-optimized after this many searches.
    pub const OPTIMIZE_EVERY: usize = 64;

    /// Build both trees at the state `st` with skin `margin`.
    pub fn new(st: &State, margin: Real) -> Self {
        let pad = 0.5 * margin;
        let elements = Bvh::from_iter(
            BvhBuildStrategy::Binned,
            (0..st.elements.slots.len()).map(|e| (e, element_box(st, e, pad))),
        );
        let reach = st
            .element_kinds
            .iter()
            .map(|k| k.cable.length / 3.0)
            .fold(0.0, Real::max);
        let mut b = Broadphase {
            thread_slots: [SlotKind::Position, SlotKind::Gradient].map(|k| st.thread_slots(k)),
            pad,
            elements,
            spheres: Bvh::new(),
            workspace: BvhWorkspace::default(),
            anchor: st.q.clone(),
            sphere_anchor: st.q[st.particle_dofs()].to_vec(),
            reach,
            element_searches: 0,
            sphere_motion: 0.0,
            sphere_searches: 0,
            element_sphere: vec![],
            sphere_sphere: vec![],
            near_elements: vec![],
            near: vec![],
            chunks: vec![],
            grid: SphereGrid::new(st, margin),
        };
        b.collect(st, Pairs::ElementSphere);
        b.search_spheres(st);
        b
    }

    /// Bring the pairs up to date with `st`. The two lists are kept apart: the element–sphere
    /// pairs while every element's control points and every centre are within half the skin
    /// of where they were at the last element search, the sphere pairs while every centre is
    /// within it of where it was at the last sphere search. A net's threads whip and strain
    /// far faster than the debris moves (the capture scene's elements call for a search every
    /// ~12 steps, its spheres seldom), so the sphere pairs are not searched again each time.
    /// Returns whether it searched.
    pub fn update(&mut self, st: &State) -> bool {
        let elements = !st.elements.slots.is_empty();
        // The largest squared motion of a list of slots since the last element search.
        let moved = |slots: &[u32]| {
            let d2 = |i: usize| {
                let s = slots[i];
                (State::slot(&st.q, s) - State::slot(&self.anchor, s)).length_squared()
            };
            let chunk = |r: std::ops::Range<usize>| max_lanes(r.len(), |i| d2(r.start + i));
            par::reduce(slots.len(), par::CHUNK, 0.0, chunk, Real::max)
        };
        let larger = |a: (Real, Real), b: (Real, Real)| (a.0.max(b.0), a.1.max(b.1));
        // The spheres (the last slots, all positions) in one flat pass over their coordinates,
        // without a slot kind to look up: the motion since each list's search (since the
        // element search only if there are elements).
        let dofs = st.particle_dofs();
        let (x, anchor, sphere_anchor) = (
            st.q[dofs.clone()].as_chunks::<3>().0,
            self.anchor[dofs.clone()].as_chunks::<3>().0,
            self.sphere_anchor.as_chunks::<3>().0,
        );
        let spheres = |r: std::ops::Range<usize>| {
            let x = &x[r.clone()];
            let since = |a: &[[Real; 3]]| {
                max_lanes_zip(x, a, |x, a| {
                    (Vec3::from_array(*x) - Vec3::from_array(*a)).length_squared()
                })
            };
            let for_elements = if elements {
                since(&anchor[r.clone()])
            } else {
                0.0
            };
            (for_elements, since(&sphere_anchor[r]))
        };
        let (for_elements, for_spheres) =
            par::reduce(x.len(), par::CHUNK, (0.0, 0.0), spheres, larger);
        let [positions, gradients] = &self.thread_slots;
        let threads = (moved(positions), moved(gradients));
        let elements_moved = threads.0.sqrt() + self.reach * threads.1.sqrt();
        self.sphere_motion = for_elements.sqrt();
        let search_elements = elements && elements_moved.max(self.sphere_motion) >= self.pad;
        let search_spheres = for_spheres.sqrt() >= self.pad;
        if search_elements {
            self.search_elements(st);
        }
        if search_spheres {
            self.search_spheres(st);
        }
        search_elements || search_spheres
    }

    /// Refit both trees to the boxes of `st` and search both lists again (what
    /// [`Broadphase::update`] does past the skin; `benches/broadphase.rs` measures it against
    /// a rebuild from scratch, [`Broadphase::new`]).
    pub fn refit_and_search(&mut self, st: &State) {
        self.search_elements(st);
        self.search_spheres(st);
    }

    /// Refit the element tree to the boxes of `st` and search the element–sphere pairs.
    fn search_elements(&mut self, st: &State) {
        for e in 0..st.elements.slots.len() {
            let fat = element_box(st, e, self.pad);
            self.elements.insert_or_update_partially(fat, e as u32, 0.0);
        }
        self.elements.refit(&mut self.workspace);
        if (self.element_searches + 1).is_multiple_of(Self::OPTIMIZE_EVERY) {
            self.elements.optimize_incremental(&mut self.workspace);
        }
        self.anchor.copy_from_slice(&st.q);
        self.sphere_motion = 0.0;
        self.collect(st, Pairs::ElementSphere);
    }

    /// Bin the spheres of `st` (or, where the grid cannot bin the cloud, refit the sphere tree,
    /// every leaf, so it is current whenever it is used; it is built the first time it is
    /// needed, not before: a cloud the grid bins never needs it, ~150 B a sphere) and search
    /// the sphere pairs.
    fn search_spheres(&mut self, st: &State) {
        let n = st.particles.slots.len();
        if !self.grid.bin(st) {
            if self.spheres.leaf_count() as usize != n {
                self.spheres = Bvh::from_iter(
                    BvhBuildStrategy::Binned,
                    (0..n).map(|k| (k, sphere_box(st, k, self.pad))),
                );
            } else {
                for k in 0..n {
                    let fat = sphere_box(st, k, self.pad);
                    self.spheres.insert_or_update_partially(fat, k as u32, 0.0);
                }
                self.spheres.refit(&mut self.workspace);
                if (self.sphere_searches + 1).is_multiple_of(Self::OPTIMIZE_EVERY) {
                    self.spheres.optimize_incremental(&mut self.workspace);
                }
            }
        }
        self.sphere_anchor
            .copy_from_slice(&st.q[st.particle_dofs()]);
        self.collect(st, Pairs::SphereSphere);
    }

    /// `q` at the last element search and the spheres' coordinates at the last sphere search
    /// (what a checkpoint saves).
    pub fn anchors(&self) -> (&[Real], &[Real]) {
        (&self.anchor, &self.sphere_anchor)
    }

    /// Search again at the coordinates of [`Broadphase::anchors`] (from a run of the same
    /// scene; the spheres' at `anchor`'s if `sphere_anchor` is `None`): the pairs and the skin
    /// tests are then those of that run, whatever the trees' shapes (a pair set does not
    /// depend on the tree).
    pub fn restore_anchors(&mut self, st: &State, anchor: &[Real], sphere_anchor: Option<&[Real]>) {
        let mut at = st.clone();
        at.q.copy_from_slice(anchor);
        self.search_elements(&at);
        if let Some(a) = sphere_anchor {
            at.q[st.particle_dofs()].copy_from_slice(a);
        }
        self.search_spheres(&at);
    }

    /// Search one list for every sphere: chunks of spheres in parallel, each into its own
    /// list, joined in chunk order (the same list whatever the thread count).
    fn collect(&mut self, st: &State, pairs: Pairs) {
        let n = st.particles.slots.len();
        let mut chunks = std::mem::take(&mut self.chunks);
        chunks.resize_with(n.div_ceil(SEARCH_CHUNK), SearchChunk::default);
        let this = &*self;
        par::for_chunks(&mut chunks, 1, |c, chunk| {
            let chunk = &mut chunk[0];
            chunk.pairs.clear();
            for k in c * SEARCH_CHUNK..((c + 1) * SEARCH_CHUNK).min(n) {
                match pairs {
                    Pairs::ElementSphere => this.elements_of(st, k, chunk),
                    Pairs::SphereSphere => this.spheres_of(st, k, chunk),
                }
            }
        });
        let list = match pairs {
            Pairs::ElementSphere => {
                self.element_searches += 1;
                &mut self.element_sphere
            }
            Pairs::SphereSphere => {
                self.sphere_searches += 1;
                &mut self.sphere_sphere
            }
        };
        list.clear();
        for c in &chunks {
            list.extend_from_slice(&c.pairs);
        }
        self.chunks = chunks;
        if pairs == Pairs::ElementSphere {
            self.near.clear();
            self.near.resize(st.elements.slots.len(), false);
            for &(e, _) in &self.element_sphere {
                self.near[e as usize] = true;
            }
            self.near_elements.clear();
            let near = self.near.iter().enumerate().filter(|(_, near)| **near);
            (self.near_elements).extend(near.map(|(e, _)| e as u32));
        }
    }

    /// The candidate elements of sphere `k`, ascending, into `out` as `(element, k)`.
    fn elements_of(&self, st: &State, k: usize, out: &mut SearchChunk) {
        if st.elements.slots.is_empty() {
            return;
        }
        let found = &mut out.found;
        found.clear();
        found.extend(self.elements.intersect_aabb(&sphere_box(st, k, self.pad)));
        found.sort_unstable();
        out.pairs.extend(found.iter().map(|&e| (e, k as u32)));
    }

    /// The candidate spheres above `k`, ascending, into `out` as `(k, j)`.
    fn spheres_of(&self, st: &State, k: usize, out: &mut SearchChunk) {
        // Sphere pairs by their centre distance, not their boxes (a box test keeps the 26
        // lattice neighbours, a distance test the 6 that can touch): they are candidates
        // while within `R_a + R_b` plus the skin, as each may move half the skin.
        let (x, radius) = (
            st.q[st.particle_dofs()].as_chunks::<3>().0,
            &st.particles.radius,
        );
        let (ck, rk) = (Vec3::from_array(x[k]), radius[k]);
        let near = |j: &u32| {
            let j = *j as usize;
            let reach = rk + radius[j] + 2.0 * self.pad;
            j > k && (Vec3::from_array(x[j]) - ck).length_squared() < reach * reach
        };
        let found = &mut out.found;
        found.clear();
        if self.grid.binned {
            self.grid.neighbours(k, |j| {
                if near(&j) {
                    found.push(j);
                }
            });
        } else {
            let query = sphere_box(st, k, self.pad);
            found.extend(self.spheres.intersect_aabb(&query).filter(near));
        }
        found.sort_unstable();
        out.pairs.extend(found.iter().map(|&j| (k as u32, j)));
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use snare_engine::build::build_world;
    use snare_engine::scene::parse_validated;

    /// Four spheres in a row, 0.32 m apart (R = 0.15 m, skin 0.05 m: neighbours are candidates,
    /// the next but one are not).
    fn row() -> State {
        let text = r#"Scene(
            name: "row",
            debris: Some(DebrisSpec(
                cloud: lattice(layers: 1, rows: 1, columns: 4, spacing: 0.32, layer_spacing: 1.0, distance: 0.0),
                radius: 0.15,
                mass: 0.1,
            )),
            contact: ContactSpec(penalty: 1e6, margin: 0.05),
            solver: dynamic(DynamicSolver(integrator: velocity_verlet, dt: 1e-5, duration: 1e-5, output_every: 1)),
        )"#;
        State::pack(&build_world(&parse_validated(text, "row").unwrap()))
    }

    fn shift(st: &mut State, k: usize, dx: Real) {
        let i = 3 * st.particles.slots[k] as usize;
        st.q[i] += dx;
    }

    /// The grid's two ways to find a cell's spheres give the same pairs: the start table of
    /// the counting sort in the compact row, binary searches of the sorted keys once a sphere
    /// 50 m away leaves more than [`SphereGrid::DENSE`] cells a sphere (and the far sphere
    /// pairs with none).
    #[test]
    fn the_start_table_and_the_binary_searches_find_the_same_pairs() {
        let mut st = row();
        let dense = Broadphase::new(&st, 0.05);
        assert!(dense.grid.binned && !dense.grid.starts.is_empty());
        assert_eq!(dense.sphere_sphere, [(0, 1), (1, 2), (2, 3)]);
        let cells = dense.grid.dims.iter().product::<u64>() as usize;
        assert_eq!(dense.grid.starts.len(), cells + 1);
        assert!(dense.grid.starts.windows(2).all(|w| w[0] <= w[1]));
        assert!(dense.grid.sorted.windows(2).all(|w| w[0] < w[1]));
        shift(&mut st, 3, 50.0);
        let sparse = Broadphase::new(&st, 0.05);
        assert!(sparse.grid.binned && sparse.grid.starts.is_empty());
        assert_eq!(sparse.sphere_sphere, [(0, 1), (1, 2)]);
        shift(&mut st, 3, -50.0);
        let mut back = sparse;
        back.refit_and_search(&st);
        assert!(!back.grid.starts.is_empty());
        assert_eq!(back.sphere_sphere, dense.sphere_sphere);
    }

    /// A cloud spread over 1,000 km needs cell keys past 2²⁰ an axis, so the grid gives way to
    /// the sphere tree, built when first needed (a cloud the grid bins has none), then refitted
    /// at each search: it finds the neighbours the grid finds in the compact row, and only
    /// those, also for a sphere that came back (its leaf must have been refitted).
    #[test]
    fn a_cloud_too_wide_for_the_grid_is_searched_by_the_tree() {
        let mut st = row();
        let grid = Broadphase::new(&st, 0.05);
        assert!(grid.grid.binned && grid.spheres.leaf_count() == 0);
        assert_eq!(grid.sphere_sphere, [(0, 1), (1, 2), (2, 3)]);
        shift(&mut st, 3, 1e6);
        let mut tree = Broadphase::new(&st, 0.05);
        assert!(!tree.grid.binned && tree.spheres.leaf_count() == 4);
        assert_eq!(tree.sphere_sphere, [(0, 1), (1, 2)]);
        shift(&mut st, 0, 1e6);
        tree.refit_and_search(&st);
        assert_eq!(tree.sphere_sphere, [(1, 2)]);
        shift(&mut st, 3, -1e6);
        tree.refit_and_search(&st);
        assert!(!tree.grid.binned);
        assert_eq!(tree.sphere_sphere, [(1, 2), (2, 3)]);
    }
}
