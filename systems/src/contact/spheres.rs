//! Sphere–sphere penalty contact (docs/theory.md §4) on packed buffers, the DEM kernel of a cloud.
//!
//! For spheres `a, b` with `u = x_a − x_b`, `d = |u|`, gap `g = d − R_a − R_b < 0`:
//! `V = p g²/2` and `∂V/∂x_a = p g u/d = −∂V/∂x_b`; with normal damping (a restitution below
//! 1, [`crate::contact::ContactDamping`]) a dashpot `c ġ n` on the gap rate `ġ = n·(v_a − v_b)`
//! is added, `c = 2ζ √(p m_a m_b/(m_a + m_b))`, dissipating `c ġ²`; with friction the
//! regularized Coulomb force of [`crate::contact::friction`] on the centres' slip.
//!
//! The spheres are cut into fixed chunks of [`CHUNK`], each summed by one task in one pass over
//! its spheres' candidate pairs, the task writing its spheres' forces straight into their
//! stretch of the residual. The pass is one flat loop over the chunk's `(k, j)` pairs, not a
//! loop over spheres with a loop over each one's few partners inside: in a cloud of touching
//! neighbours a sphere lists ~3 partners, and the inner loop's varying trip count (a
//! mispredicted exit per sphere) and per-sphere bookkeeping cost as much as the candidates
//! (the 1,000-sphere benchmark lattice's kernel −13 %, `docs/performance.md`).
//!
//! A pair *inside* a chunk is listed and evaluated once, by its lower sphere, which gives the
//! upper one its share in the chunk's own buffer (`newton on` in LAMMPS terms: the task owns
//! both sums); a pair *across* two chunks is listed by both and
//! evaluated from both sides (`newton off`), and the two evaluations are exact negatives
//! (`x_b − x_a` is exactly `−(x_a − x_b)` in IEEE arithmetic, and the rest follows), so action
//! equals reaction to the bit either way. A scatter over a half list writes spheres of other
//! tasks and cannot run on two threads without atomics or locks (float atomics make sums depend
//! on timing); a per-pair buffer with a gather per sphere took the time of the plain full list
//! (0.57 s on the 10,000-sphere benchmark lattice, one thread) with a 32-byte buffer per pair
//! and a second pass; evaluating inner pairs once saves a square root and a division per
//! pair (`docs/performance.md`). The chunks do not depend on the thread count, nor the order
//! of any sum (lower partners in the chunk first, then the sphere's own list ascending; the
//! energy per chunk), so neither do the bits.
//!
//! The spheres take the state's last slots in order ([`State::particle_dofs`]), so a sphere's
//! position is read without a slot lookup.

use crate::contact::friction::Friction;
use crate::par;
use snare_engine::state::State;
use snare_engine::{Real, Vec3};

/// Spheres per chunk: the unit of parallel work and of the energy's partial sums (fixed, so
/// the sums are the same whatever the thread count).
pub const CHUNK: usize = par::CHUNK;

/// One chunk of spheres' results.
#[derive(Debug, Default, Clone)]
pub struct Chunk {
    /// Per sphere of the chunk: `Σ ∂V/∂x` over its contacts (N), as `[x, y, z]`, so that the
    /// passes over a chunk's forces (into the residual, the contact power) run over one flat
    /// slice of coordinates.
    pub force: Vec<[Real; 3]>,
    /// Contact energy (J): pairs inside the chunk in full, pairs across chunks half (the other
    /// half is the other chunk's).
    pub energy: Real,
    /// Per sphere, the dashpots' part of `force` (N; empty without damping): the energy
    /// audit's damping work.
    pub damping: Vec<[Real; 3]>,
    /// Power the dashpots and the friction dissipate (W), shared like `energy`.
    pub dissipation: Real,
    /// Per sphere, the friction's part of `force` (N; empty without friction).
    pub friction: Vec<[Real; 3]>,
    /// The friction's part of `dissipation` (W).
    pub friction_dissipation: Real,
}

/// The velocity-dependent forces of sphere–sphere contacts: the dashpot's damping ratio
/// `zeta` (0: none), the friction, each sphere's mass and velocity (by particle index).
#[derive(Clone, Copy)]
pub struct SphereDamping<'a> {
    /// `ζ`.
    pub zeta: Real,
    /// The friction, if any.
    pub friction: Option<Friction>,
    /// Masses (kg).
    pub mass: &'a [Real],
    /// Velocities (m/s).
    pub v: &'a [[Real; 3]],
}

impl SphereDamping<'_> {
    /// The dashpot coefficient `c = 2ζ √(p m_eff)` of the pair `(a, b)` and the gap rate.
    pub fn of(&self, penalty: Real, a: usize, b: usize, n: Vec3) -> (Real, Real) {
        let (ma, mb) = (self.mass[a], self.mass[b]);
        let c = 2.0 * self.zeta * (penalty * ma * mb / (ma + mb)).sqrt();
        let rate = n.dot(Vec3::from_array(self.v[a]) - Vec3::from_array(self.v[b]));
        (c, rate)
    }
}

/// The neighbour lists and the last evaluation's totals.
#[derive(Debug, Default)]
pub struct SpherePairs {
    /// The last evaluation, per chunk of [`CHUNK`] spheres in order (each chunk's own buffer:
    /// the task that computes a chunk writes its forces and its stretch of the residual).
    pub chunks: Vec<Chunk>,
    /// Candidate pairs `(k, j)` by `k`, then `j` ascending; sphere `k`'s are
    /// `list[start[k]..start[k + 1]]`: every partner in another chunk and the partners above
    /// `k` in its own (a pair inside a chunk is its lower sphere's to evaluate, so the upper
    /// one does not list it: half the candidates a step of a cloud that fits one chunk).
    start: Vec<u32>,
    list: Vec<(u32, u32)>,
    /// Fill cursor per sphere (kept, so a pair search allocates nothing once warm).
    cursor: Vec<u32>,
    /// The pair search the lists were built for.
    built_for: Option<usize>,
}

/// What one chunk's task reads: the spheres' centres and radii.
struct Spheres<'a> {
    x: &'a [[Real; 3]],
    radius: &'a [Real],
    damping: Option<SphereDamping<'a>>,
}

impl Spheres<'_> {
    /// The chunk of spheres from `lo` (as many as `force` holds) over its candidate pairs
    /// `pairs`: each sphere's total into `force` (zero on entry) and added to its three entries
    /// of `r`; returns the chunk's energy. A sphere's sum takes its lower partners in the
    /// chunk first (their pairs come earlier), then its own pairs ascending. The buffers are
    /// arguments of their own (not captured by a closure), so the compiler knows the force
    /// stores do not alias the centres.
    fn chunk(
        &self,
        lo: usize,
        pairs: &[(u32, u32)],
        penalty: Real,
        r: &mut [Real],
        force: &mut [[Real; 3]],
        out: &mut Chunk,
    ) -> Real {
        let (x, radius) = (self.x, self.radius);
        let add = |to: &mut [Real; 3], f: Vec3| *to = (Vec3::from_array(*to) + f).to_array();
        let hi = lo + force.len();
        let mut energy = 0.0;
        for &(k, j) in pairs {
            let (k, j) = (k as usize, j as usize);
            let u = Vec3::from_array(x[k]) - Vec3::from_array(x[j]);
            let d2 = u.length_squared();
            let reach = radius[k] + radius[j];
            // Only pairs that touch need the square root (a branch: computing it for every
            // candidate was measured slower); a coincident pair has no normal and gets no
            // force.
            if d2 < reach * reach && d2 > 0.0 {
                let d = d2.sqrt();
                let gap = d - reach;
                let mut f = u * (penalty * gap / d);
                let inside = j > k && j < hi;
                let share = if inside { 1.0 } else { 0.5 };
                if let Some(damp) = &self.damping {
                    let n = u / d;
                    if damp.zeta > 0.0 {
                        let (c, rate) = damp.of(penalty, k, j, n);
                        let fd = u * (c * rate / d);
                        f += fd;
                        add(&mut out.damping[k - lo], fd);
                        if inside {
                            add(&mut out.damping[j - lo], -fd);
                        }
                        out.dissipation += share * c * rate * rate;
                    }
                    if let Some(law) = damp.friction {
                        let dv = Vec3::from_array(damp.v[k]) - Vec3::from_array(damp.v[j]);
                        let slip = law.slip(penalty, gap, n, dv);
                        f += slip.resistance;
                        add(&mut out.friction[k - lo], slip.resistance);
                        if inside {
                            add(&mut out.friction[j - lo], -slip.resistance);
                        }
                        out.dissipation += share * slip.dissipation;
                        out.friction_dissipation += share * slip.dissipation;
                    }
                }
                add(&mut force[k - lo], f);
                // The only partners in the chunk listed are those above `k`.
                if inside {
                    add(&mut force[j - lo], -f);
                }
                energy += share * 0.5 * penalty * gap * gap;
            }
        }
        for (r, f) in r.iter_mut().zip(force.as_flattened()) {
            *r += f;
        }
        energy
    }
}

impl SpherePairs {
    /// Build the candidate lists of the candidate half list `pairs` (`(a, b)`, `a < b`,
    /// sorted by `a` then `b`, from pair search `search`) over `n` spheres, unless they are
    /// already those of that search.
    fn index(&mut self, pairs: &[(u32, u32)], n: usize, search: usize) {
        if self.built_for == Some(search) {
            return;
        }
        self.built_for = Some(search);
        self.start.clear();
        self.start.resize(n + 1, 0);
        // `b` lists `a` only if they are in different chunks.
        let across = |a: u32, b: u32| a as usize / CHUNK != b as usize / CHUNK;
        for &(a, b) in pairs {
            self.start[a as usize + 1] += 1;
            self.start[b as usize + 1] += u32::from(across(a, b));
        }
        for k in 0..n {
            self.start[k + 1] += self.start[k];
        }
        self.list.resize(self.start[n] as usize, (0, 0));
        self.cursor.clear();
        self.cursor.extend_from_slice(&self.start[..n]);
        // In pair order, sphere b's lower partners a arrive ascending (and before any of its
        // upper ones, all of which come in b's own run later), and a's upper partners arrive
        // ascending: every list ends up sorted.
        let (cursor, entries) = (&mut self.cursor, &mut self.list);
        let mut list = |s: u32, other: u32| {
            let c = &mut cursor[s as usize];
            entries[*c as usize] = (s, other);
            *c += 1;
        };
        for &(a, b) in pairs {
            list(a, b);
            if across(a, b) {
                list(b, a);
            }
        }
    }

    /// Evaluate the candidates of pair search `search` (`pairs`, the half list) at `st` with
    /// penalty `penalty` (and the dashpots of `damping`): each sphere's total force, added to
    /// `residual` (the spheres' DOFs, [`State::particle_dofs`]) by the task that computes it,
    /// and the energy.
    pub fn evaluate(
        &mut self,
        st: &State,
        pairs: &[(u32, u32)],
        search: usize,
        penalty: Real,
        damping: Option<SphereDamping<'_>>,
        residual: &mut [Real],
    ) {
        let n = st.particles.slots.len();
        self.index(pairs, n, search);
        self.chunks.resize_with(n.div_ceil(CHUNK), Chunk::default);
        let spheres = Spheres {
            x: st.q[st.particle_dofs()].as_chunks::<3>().0,
            radius: &st.particles.radius,
            damping,
        };
        let (start, list) = (&self.start, &self.list);
        let damped = damping.is_some_and(|d| d.zeta > 0.0);
        let rough = damping.is_some_and(|d| d.friction.is_some());
        par::for_chunks_with(residual, &mut self.chunks, 3 * CHUNK, |c, r, out| {
            let (lo, hi) = (c * CHUNK, c * CHUNK + r.len() / 3);
            let pairs = &list[start[lo] as usize..start[hi] as usize];
            let mut force = std::mem::take(&mut out.force);
            force.clear();
            force.resize(hi - lo, [0.0; 3]);
            out.damping.clear();
            out.damping
                .resize(if damped { hi - lo } else { 0 }, [0.0; 3]);
            out.friction.clear();
            out.friction
                .resize(if rough { hi - lo } else { 0 }, [0.0; 3]);
            (out.dissipation, out.friction_dissipation) = (0.0, 0.0);
            out.energy = spheres.chunk(lo, pairs, penalty, r, &mut force, out);
            out.force = force;
        });
    }

    /// The penalty energy of the last evaluation (J).
    pub fn energy(&self) -> Real {
        self.chunks.iter().map(|c| c.energy).sum()
    }

    /// The power the dashpots and the friction dissipated at the last evaluation (W).
    pub fn dissipation(&self) -> Real {
        self.chunks.iter().map(|c| c.dissipation).sum()
    }

    /// The friction's part of [`SpherePairs::dissipation`] (W).
    pub fn friction(&self) -> Real {
        self.chunks.iter().map(|c| c.friction_dissipation).sum()
    }
}
