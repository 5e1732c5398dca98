//! Sparse direct solves: the mass by faer's Cholesky, a Newton matrix by this crate's block
//! LDLᵀ (`BlockLdl`) or faer's LU, each factor's triangular solves by `Triangular`. The
//! symbolic analysis (ordering, the factor's structure) depends only on the pattern, so it is
//! done once per [`BlockPattern`] and every numeric factorization reuses it.

use crate::assembly::pattern::BlockPattern;
use faer::dyn_stack::{MemBuffer, MemStack, StackReq};
use faer::linalg::cholesky::llt::factor::LltRegularization;
use faer::sparse::linalg::SupernodalThreshold;
use faer::sparse::linalg::cholesky::{
    CholeskySymbolicParams, SymbolicCholesky, SymbolicCholeskyRaw, SymmetricOrdering,
    factorize_symbolic_cholesky,
};
use faer::sparse::linalg::lu::{LuRef, NumericLu, SymbolicLu, factorize_symbolic_lu};
use faer::sparse::{SparseColMatRef, SymbolicSparseColMat};
use faer::{Conj, Par, Side};
use snare_engine::math::{Lanes, max_abs_lanes};
use snare_engine::{Mat3, Real, Vec3};

/// Why a factorization failed.
#[derive(Debug, Clone, thiserror::Error)]
pub enum SolveError {
    /// The matrix is singular (or not positive definite, for Cholesky) to working precision.
    #[error("sparse factorization failed: {0}")]
    Factor(String),
}

/// Which factorization [`NewtonSolver`] holds.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum Factored {
    None,
    Cholesky,
    Lu,
}

/// One entry of a [`Triangular`] factor acting on a slot's `Vec3`: a scalar `l_ij` (a factor of
/// the slot-level matrix `m` of `M = m ⊗ I₃`, the three coordinates solved at once) or a 3×3
/// block (a Newton matrix's factor, ordered slot by slot).
trait Entry: Copy {
    /// What the diagonal of a column keeps for the solves.
    type Diagonal: Copy;
    /// A slot's three coordinates as the solves carry them.
    type Vector: Copy + Default + std::ops::AddAssign + std::ops::SubAssign;
    /// `scale · x[0..3]`.
    fn read(x: &[Real], scale: Real) -> Self::Vector;
    /// `out[0..3] = v`.
    fn write(v: Self::Vector, out: &mut [Real]);
    /// Column `j`'s value in the downward solve from what the columns before left in `x_j`.
    fn down(d: &Self::Diagonal, x: Self::Vector) -> Self::Vector;
    /// Column `j`'s value in the upward solve from the downward one and the sum `acc` of the
    /// entries below the diagonal times the solution.
    fn up(d: &Self::Diagonal, x: Self::Vector, acc: Self::Vector) -> Self::Vector;
    /// `l x`.
    fn mul(&self, x: Self::Vector) -> Self::Vector;
    /// `lᵀ x`.
    fn mul_transpose(&self, x: Self::Vector) -> Self::Vector;
}

/// `L`'s own entries, the diagonal kept as `1 / l_jj`: `x_j / l_jj` down, `(x_j − acc) / l_jj`
/// up, faer's arithmetic. A slot's coordinates ride in four lanes (the fourth zero): an entry
/// is one packed multiply and one packed subtraction where `Vec3` took three of each, the same
/// operations lane by lane, so the same bits (the capture scene's mass-solve stage −4 to −8 %:
/// what is left is the chain of dependent columns, not the arithmetic).
impl Entry for Real {
    type Diagonal = Real;
    type Vector = Lanes;
    fn read(x: &[Real], scale: Real) -> Lanes {
        Lanes::new([x[0] * scale, x[1] * scale, x[2] * scale, 0.0])
    }
    fn write(v: Lanes, out: &mut [Real]) {
        out[..3].copy_from_slice(&v.to_array()[..3]);
    }
    fn down(d: &Real, x: Lanes) -> Lanes {
        x * Lanes::splat(*d)
    }
    fn up(d: &Real, x: Lanes, acc: Lanes) -> Lanes {
        (x - acc) * Lanes::splat(*d)
    }
    fn mul(&self, x: Lanes) -> Lanes {
        x * Lanes::splat(*self)
    }
    fn mul_transpose(&self, x: Lanes) -> Lanes {
        x * Lanes::splat(*self)
    }
}

/// A block LDLᵀ factor `A = L' B L'ᵀ` ([`BlockLdl`]: `L'` unit block lower triangular, `B`
/// block diagonal, `B_J = D_J D_Jᵀ` with `D_J` the diagonal blocks of the Cholesky factor
/// `L = L' D`): the entries are `L'_IJ`, the diagonal keeps `B_J⁻¹`, and neither sweep has a
/// triangular block solve (`w_J = b_J − Σ L'_JK w_K` down, `z_J = B_J⁻¹ w_J − Σ L'_IJᵀ z_I`
/// up, the diagonal's product off the sweep's chain of dependent columns). On a thread (a
/// chain of slots, each column depending on the one before) a forward substitution in every
/// diagonal block of `L` doubled that chain's length.
impl Entry for Mat3 {
    type Diagonal = Mat3;
    type Vector = Vec3;
    fn read(x: &[Real], scale: Real) -> Vec3 {
        Vec3::from_slice(x) * scale
    }
    fn write(v: Vec3, out: &mut [Real]) {
        v.write_to_slice(out);
    }
    fn down(_: &Mat3, x: Vec3) -> Vec3 {
        x
    }
    fn up(d: &Mat3, x: Vec3, acc: Vec3) -> Vec3 {
        *d * x - acc
    }
    fn mul(&self, x: Vec3) -> Vec3 {
        *self * x
    }
    fn mul_transpose(&self, x: Vec3) -> Vec3 {
        Vec3::new(self.x_axis.dot(x), self.y_axis.dot(x), self.z_axis.dot(x))
    }
}

/// A sparse Cholesky factor of `P A Pᵀ` (`L Lᵀ`, or `L' B L'ᵀ` in blocks), slot by slot, laid
/// out for its two triangular solves, which are this crate's own: faer's general solve (a
/// permuted copy into a column-major workspace, a loop per right-hand side, a reciprocal per
/// column and solve, iterator adapters per entry) took ~18 µs a step on the capture scene's
/// mass matrix (439 slots, 3,283 entries in `L`: a fifth of the run, `docs/performance.md`).
/// Here the diagonal is inverted once per factorization, a column's entries are `(row, entry)`
/// pairs read in one stream, and an entry updates a slot's whole `Vec3`. Two kinds of entry
/// ([`Entry`]): the mass's scalar factor of `m` (faer's arithmetic in faer's order, `x_i −=
/// l_ij x_j` down the columns, then `x_j = (x_j − Σ l_ij x_i) / l_jj` up them, the sum from the
/// last entry: the same bits as faer's solve), and a Newton matrix's [`BlockLdl`] factor in 3×3
/// blocks, whose solve reads one row index per nine entries and keeps three independent sums
/// where a scalar solve has one chain of additions per column (with `L'` and `B⁻¹`, see
/// [`Entry`] for `Mat3`: the 64-element Exudyn cantilever's solve stage −55 % against faer's
/// scalar factor, docs/performance.md).
struct Triangular<E: Entry> {
    /// What each column keeps of its diagonal.
    diagonal: Vec<E::Diagonal>,
    /// Where each column's entries below the diagonal start in `below` (one past the last
    /// column at the end).
    col_ptr: Vec<usize>,
    /// `(row, L_ij)` below the diagonal, column by column, rows ascending (slots).
    below: Vec<(u32, E)>,
    /// The ordering: row `k` of `L` is slot `order[k]` of `A`.
    order: Vec<u32>,
}

impl<E: Entry> Default for Triangular<E> {
    fn default() -> Self {
        Triangular {
            diagonal: Vec::new(),
            col_ptr: Vec::new(),
            below: Vec::new(),
            order: Vec::new(),
        }
    }
}

impl<E: Entry> Triangular<E> {
    /// `x = (L Lᵀ)⁻¹ x` in `L`'s (permuted) order.
    fn solve(&self, x: &mut [E::Vector]) {
        let columns = self.col_ptr.windows(2).zip(&self.diagonal);
        // L y = P b, down the columns.
        for (j, (span, d)) in columns.clone().enumerate() {
            let xj = E::down(d, x[j]);
            x[j] = xj;
            for (i, l) in &self.below[span[0]..span[1]] {
                x[*i as usize] -= l.mul(xj);
            }
        }
        // Lᵀ z = y, up them.
        for (j, (span, d)) in columns.enumerate().rev() {
            let mut acc = E::Vector::default();
            for (i, l) in self.below[span[0]..span[1]].iter().rev() {
                acc += l.mul_transpose(x[*i as usize]);
            }
            x[j] = E::up(d, x[j], acc);
        }
    }
}

impl<E: Entry> Triangular<E> {
    /// `work = scale · P rhs`, a slot's three coordinates per row of `L` (the solve's
    /// right-hand side).
    fn load(&self, work: &mut [E::Vector], rhs: &[Real], scale: Real) {
        for (x, &slot) in work.iter_mut().zip(&self.order) {
            *x = E::read(&rhs[3 * slot as usize..], scale);
        }
    }

    /// `out = Pᵀ work`, the solution back in the matrix's slot order.
    fn store(&self, work: &[E::Vector], out: &mut [Real]) {
        for (x, &slot) in work.iter().zip(&self.order) {
            E::write(*x, &mut out[3 * slot as usize..]);
        }
    }
}

impl Triangular<Real> {
    /// faer's simplicial factor (`values` of `symbolic`) of a slot-level matrix; `None` for a
    /// supernodal one.
    fn of_slots(symbolic: &SymbolicCholesky<usize>, values: &[Real]) -> Option<Self> {
        let SymbolicCholeskyRaw::Simplicial(l) = symbolic.raw() else {
            return None;
        };
        let mut t = Triangular::default();
        t.col_ptr.push(0);
        for span in l.col_ptr().windows(2) {
            // A column's first entry is its diagonal.
            t.diagonal.push(values[span[0]].recip());
            let rows = &l.row_idx()[span[0] + 1..span[1]];
            let entries = rows.iter().zip(&values[span[0] + 1..span[1]]);
            t.below.extend(entries.map(|(&i, &v)| (i as u32, v)));
            t.col_ptr.push(t.below.len());
        }
        // Row `k` of `L` is row `forward[k]` of `A`.
        match symbolic.perm() {
            Some(p) => t.order.extend(p.arrays().0.iter().map(|&k| k as u32)),
            None => t.order.extend(0..l.nrows() as u32),
        }
        Some(t)
    }
}

/// No column: the end of one of [`ColumnLists`]' lists.
const NONE: u32 = u32::MAX;

/// A symmetric positive definite matrix of a [`BlockPattern`] factored in 3×3 blocks as
/// `P A Pᵀ = L' B L'ᵀ` (`L'` unit block lower triangular, `B` block diagonal), this crate's own
/// left-looking block LDLᵀ: column `J` gathers `A`'s blocks, subtracts `L'_IK B_K L'_JKᵀ` for
/// every earlier column `K` with a block in row `J` (found by linked lists of the columns by
/// their next row, as in Davis's left-looking Cholesky), and divides by its pivot `B_J`. Blocks
/// instead of faer's scalar simplicial factorization: one row index per nine entries, the
/// update a 3×3 product, no permuted copy of the matrix (faer's numeric factorization and its
/// permutation were ~15 % of the 512-element cantilever's run at h = 1e-3 s), and the factor
/// comes out as the solve wants it ([`Entry`] for `Mat3`: `L'` below the diagonal, `B_J⁻¹`
/// on it). The ordering (AMD over the slots) and the factor's structure are faer's symbolic
/// analysis of the slot-level pattern, done once per pattern.
struct BlockLdl {
    factor: Triangular<Mat3>,
    /// The blocks of `P A Pᵀ` on and below the diagonal, column by column (`a_ptr`): their row
    /// and where each of their three scalar columns starts in `A`'s values.
    a_ptr: Vec<usize>,
    a_blocks: Vec<(u32, [usize; 3])>,
    /// The pivot blocks `B_J`.
    pivots: Vec<Mat3>,
    /// One column being factored, by row.
    work: Vec<Mat3>,
    lists: ColumnLists,
}

/// The earlier columns by the row of their next block below the current column: `head[I]` the
/// first column whose next block is in row `I`, `next[K]` the next column in the same list,
/// `at[K]` that block's index in the factor's `below`.
struct ColumnLists {
    head: Vec<u32>,
    next: Vec<u32>,
    at: Vec<usize>,
}

impl ColumnLists {
    /// Put column `k` in the list of `row`, its block `at` being in that row.
    fn push(&mut self, k: usize, at: usize, row: u32) {
        let row = row as usize;
        (self.at[k], self.next[k], self.head[row]) = (at, self.head[row], k as u32);
    }
}

impl BlockLdl {
    /// The ordering and structure of `pattern`'s factor.
    fn new(pattern: &BlockPattern) -> Self {
        let (slot_matrix, symbolic) =
            slot_symbolic(pattern).expect("symbolic Cholesky of a square pattern");
        let n = slot_matrix.ncols();
        let SymbolicCholeskyRaw::Simplicial(l) = symbolic.raw() else {
            unreachable!("forced simplicial");
        };
        let mut factor = Triangular::<Mat3>::default();
        factor.col_ptr.push(0);
        for span in l.col_ptr().windows(2) {
            // A column's first entry is its diagonal; the rest sorted (the lists need it).
            let first = factor.below.len();
            let rows = l.row_idx()[span[0] + 1..span[1]].iter();
            (factor.below).extend(rows.map(|&i| (i as u32, Mat3::ZERO)));
            factor.below[first..].sort_unstable_by_key(|b| b.0);
            factor.col_ptr.push(factor.below.len());
        }
        let identity: Vec<usize> = (0..n).collect();
        let (order, inverse) = symbolic
            .perm()
            .map_or((&identity[..], &identity[..]), |p| p.arrays());
        factor.order = order.iter().map(|&s| s as u32).collect();
        factor.diagonal = vec![Mat3::ZERO; n];
        let (mut a_ptr, mut a_blocks) = (vec![0], Vec::new());
        let (slot_ptr, slot_rows) = (slot_matrix.col_ptr(), slot_matrix.row_idx());
        for (j, &s) in order.iter().enumerate() {
            let ranks = slot_rows[slot_ptr[s]..slot_ptr[s + 1]].iter().enumerate();
            for (rank, &i) in ranks.filter(|&(_, &i)| inverse[i] >= j) {
                let starts = std::array::from_fn(|c| pattern.column_start(3 * s + c) + 3 * rank);
                a_blocks.push((inverse[i] as u32, starts));
            }
            a_ptr.push(a_blocks.len());
        }
        BlockLdl {
            factor,
            a_ptr,
            a_blocks,
            pivots: vec![Mat3::ZERO; n],
            work: vec![Mat3::ZERO; n],
            lists: ColumnLists {
                head: vec![NONE; n],
                next: vec![NONE; n],
                at: vec![0; n],
            },
        }
    }

    /// Factor the matrix with these `values` (in the pattern's order, both triangles
    /// stored); false if a pivot block is not positive definite.
    fn factor(&mut self, values: &[Real]) -> bool {
        let f = &mut self.factor;
        let block = |starts: &[usize; 3]| {
            Mat3::from_cols(
                Vec3::from_slice(&values[starts[0]..]),
                Vec3::from_slice(&values[starts[1]..]),
                Vec3::from_slice(&values[starts[2]..]),
            )
        };
        let lists = &mut self.lists;
        lists.head.fill(NONE);
        // (A factorization that failed left a column here.)
        self.work.fill(Mat3::ZERO);
        for j in 0..f.diagonal.len() {
            for (i, starts) in &self.a_blocks[self.a_ptr[j]..self.a_ptr[j + 1]] {
                self.work[*i as usize] = block(starts);
            }
            let mut k = lists.head[j];
            while k != NONE {
                let (kk, at) = (k as usize, lists.at[k as usize]);
                k = lists.next[kk];
                let t = self.pivots[kk] * f.below[at].1.transpose();
                let end = f.col_ptr[kk + 1];
                for (i, l) in &f.below[at..end] {
                    self.work[*i as usize] -= *l * t;
                }
                if at + 1 < end {
                    lists.push(kk, at + 1, f.below[at + 1].0);
                }
            }
            let pivot = std::mem::replace(&mut self.work[j], Mat3::ZERO);
            let Some(d) = cholesky3(&pivot) else {
                return false;
            };
            let d_inverse = lower_inverse(&d);
            let b_inverse = d_inverse.transpose() * d_inverse;
            (self.pivots[j], f.diagonal[j]) = (pivot, b_inverse);
            let span = f.col_ptr[j]..f.col_ptr[j + 1];
            for (i, l) in &mut f.below[span.clone()] {
                *l = std::mem::replace(&mut self.work[*i as usize], Mat3::ZERO) * b_inverse;
            }
            if !span.is_empty() {
                lists.push(j, span.start, f.below[span.start].0);
            }
        }
        true
    }
}

/// The slot-level pattern of `pattern` (one entry per block) and its symbolic Cholesky analysis:
/// AMD ordering, simplicial (the factors' solves and the block LDLᵀ read its column lists).
/// Shared by the mass's scalar factor and the Newton matrices' block factor.
fn slot_symbolic(
    pattern: &BlockPattern,
) -> Result<(SymbolicSparseColMat<usize>, SymbolicCholesky<usize>), faer::sparse::FaerError> {
    let (slot_ptr, slot_rows) = pattern.slot_pattern();
    let n = slot_ptr.len() - 1;
    let matrix = SymbolicSparseColMat::new_checked(n, n, slot_ptr, None, slot_rows);
    let params = CholeskySymbolicParams {
        supernodal_flop_ratio_threshold: SupernodalThreshold::FORCE_SIMPLICIAL,
        ..Default::default()
    };
    let symbolic =
        factorize_symbolic_cholesky(matrix.as_ref(), Side::Lower, SymmetricOrdering::Amd, params)?;
    Ok((matrix, symbolic))
}

/// The lower triangular Cholesky factor of a symmetric 3×3 block; `None` unless it is positive
/// definite.
fn cholesky3(b: &Mat3) -> Option<Mat3> {
    let at = |row: usize, col: usize| b.col(col)[row];
    let root = |x: Real| (x > 0.0).then(|| x.sqrt());
    let d00 = root(at(0, 0))?;
    let (d10, d20) = (at(1, 0) / d00, at(2, 0) / d00);
    let d11 = root(at(1, 1) - d10 * d10)?;
    let d21 = (at(2, 1) - d20 * d10) / d11;
    let d22 = root(at(2, 2) - d20 * d20 - d21 * d21)?;
    Some(Mat3::from_cols(
        Vec3::new(d00, d10, d20),
        Vec3::new(0.0, d11, d21),
        Vec3::new(0.0, 0.0, d22),
    ))
}

/// The inverse of a lower triangular 3×3 block (a Cholesky factor's diagonal block: its
/// diagonal positive).
fn lower_inverse(l: &Mat3) -> Mat3 {
    let at = |row: usize, col: usize| l.col(col)[row];
    let (i00, i11, i22) = (at(0, 0).recip(), at(1, 1).recip(), at(2, 2).recip());
    let i10 = -at(1, 0) * i00 * i11;
    let i21 = -at(2, 1) * i11 * i22;
    let i20 = -(at(2, 0) * i00 + at(2, 1) * i10) * i22;
    Mat3::from_cols(
        Vec3::new(i00, i10, i20),
        Vec3::new(0.0, i11, i21),
        Vec3::new(0.0, 0.0, i22),
    )
}

/// A sparse solver for a fixed pattern's Newton matrices: **Cholesky** when the matrix is
/// symmetric (to [`SYMMETRY_TOLERANCE`]) and positive definite, which an implicit step's
/// `M/β' + K` is whenever the mass term dominates (hyperelastic threads, penalty contact and
/// gravity all have symmetric Jacobians), and **LU** with partial pivoting otherwise (viscous
/// damping's position Jacobian is not symmetric; an indefinite matrix fails Cholesky and falls
/// back, and the pattern's later matrices go to LU directly). Cholesky (here the block LDLᵀ,
/// `BlockLdl`) needs no pivoting and half the work: the Newton-solve stage (factorizations
/// and solves) of the Exudyn cantilever at 512 elements and h = 1e-3 s took 0.62 s with faer's
/// scalar Cholesky against LU's 1.10 s, and 0.32 s with the block LDLᵀ (docs/performance.md).
/// Each symbolic analysis is done once per pattern, LU's only when a matrix of it first goes
/// to LU (most patterns never do: with contact an implicit run builds a solver at every
/// pattern rebuild); the factors' storage and the workspace are allocated once and reused by
/// every factorization and solve (an implicit run factors and solves every Newton iteration).
pub struct NewtonSolver {
    symbolic_matrix: SymbolicSparseColMat<usize>,
    /// For each stored block `(i, s)` (row slot `i` of slot column `s`, in storage order) where
    /// block `(s, i)` is: the index of its `(0, 0)` entry and the length of its slot's scalar
    /// columns (its `(r, c)` entry is `r` on from the start of column `c`; the pattern is
    /// symmetric). One pair a block: a scalar entry's transpose index was 8 bytes for each of
    /// its nine entries (~0.9 kB an element of a thread).
    transpose: Vec<(u32, u32)>,
    /// LU's analysis, factor and workspace, once a matrix needed them.
    lu: Option<Box<Lu>>,
    /// The symmetric positive definite matrices' factor.
    ldl: BlockLdl,
    /// The permuted right-hand side of its solves, a `Vec3` per slot.
    work: Vec<Vec3>,
    /// A symmetric matrix of this pattern was not positive definite.
    indefinite: bool,
    factored: Factored,
}

/// faer's sparse LU of one pattern: the symbolic analysis, the numeric factor, their scratch.
struct Lu {
    symbolic: SymbolicLu<usize>,
    numeric: NumericLu<usize, Real>,
    workspace: MemBuffer,
}

impl Lu {
    fn new(symbolic_matrix: &SymbolicSparseColMat<usize>) -> Self {
        let symbolic = factorize_symbolic_lu(symbolic_matrix.as_ref(), Default::default())
            .expect("symbolic LU of a square pattern");
        let workspace = MemBuffer::new(StackReq::any_of(&[
            symbolic.factorize_numeric_lu_scratch::<Real>(Par::Seq, Default::default()),
            symbolic.solve_in_place_scratch::<Real>(1, Par::Seq),
        ]));
        Lu {
            symbolic,
            numeric: NumericLu::new(),
            workspace,
        }
    }
}

/// What [`NewtonSolver::cholesky`] found.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Cholesky {
    /// Symmetric positive definite: factored.
    Factored,
    /// Symmetric, not positive definite.
    Indefinite,
    /// Not symmetric (to [`SYMMETRY_TOLERANCE`]).
    Asymmetric,
}

/// A matrix is factored as symmetric when every entry is within this fraction of the largest
/// entry of its transpose: round-off of the element Hessians' two triangles (~1e-16) passes, a
/// real asymmetry (viscous damping: ~`α/h` of the stiffness) does not. The Cholesky factor
/// then solves with the lower triangle, a matrix within 1e-12 of the assembled one.
pub const SYMMETRY_TOLERANCE: Real = 1e-12;

impl NewtonSolver {
    /// Analyse `pattern` once.
    pub fn new(pattern: &BlockPattern) -> Self {
        let symbolic_matrix = symbolic_of(pattern);
        let (slot_ptr, slot_rows) = pattern.slot_pattern();
        let cp = symbolic_matrix.col_ptr();
        let index = |i: usize| u32::try_from(i).expect("fewer than 2³² stored entries");
        let transpose = (0..slot_ptr.len() - 1)
            .flat_map(|s| {
                slot_rows[slot_ptr[s]..slot_ptr[s + 1]]
                    .iter()
                    .map(move |&i| (s, i))
            })
            .map(|(s, i)| {
                let rows = &slot_rows[slot_ptr[i]..slot_ptr[i + 1]];
                let rank = rows.binary_search(&s).expect("symmetric pattern");
                (
                    index(cp[3 * i] + 3 * rank),
                    index(cp[3 * i + 1] - cp[3 * i]),
                )
            })
            .collect();
        NewtonSolver {
            symbolic_matrix,
            transpose,
            lu: None,
            ldl: BlockLdl::new(pattern),
            work: vec![Vec3::ZERO; pattern.dim() / 3],
            indefinite: false,
            factored: Factored::None,
        }
    }

    /// Whether `values` are symmetric to [`SYMMETRY_TOLERANCE`] (a NaN is not): entry `(r, c)`
    /// of block `(i, s)`, at `3 rank + r` of scalar column `3 s + c`, against entry `(c, r)` of
    /// block `(s, i)`.
    fn symmetric(&self, values: &[Real]) -> bool {
        let tol = SYMMETRY_TOLERANCE * max_abs_lanes(values);
        // False for a NaN.
        let close = |v: Real, t: Real| (v - t).abs() <= tol;
        let cp = self.symbolic_matrix.col_ptr();
        let mut blocks = self.transpose.iter();
        for s in 0..cp.len() / 3 {
            // A slot's three scalar columns hold `stride` entries each, its blocks' in rank order.
            let (start, stride) = (cp[3 * s], cp[3 * s + 1] - cp[3 * s]);
            for (at, &(t_at, t_stride)) in (start..start + stride).step_by(3).zip(blocks.by_ref()) {
                let (t_at, t_stride) = (t_at as usize, t_stride as usize);
                // The block's columns and its transpose's.
                let v: [&[Real]; 3] = std::array::from_fn(|c| &values[at + c * stride..][..3]);
                let t: [&[Real]; 3] = std::array::from_fn(|r| &values[t_at + r * t_stride..][..3]);
                let mut same = true;
                for c in 0..3 {
                    for r in 0..3 {
                        same &= close(v[c][r], t[r][c]);
                    }
                }
                if !same {
                    return false;
                }
            }
        }
        true
    }

    /// Factor the matrix with these `values` (in the pattern's order) by Cholesky if it is
    /// symmetric positive definite; otherwise nothing is factored, and the answer says why.
    pub fn cholesky(&mut self, values: &[Real]) -> Cholesky {
        self.factored = Factored::None;
        if !self.symmetric(values) {
            return Cholesky::Asymmetric;
        }
        if !self.ldl.factor(values) {
            return Cholesky::Indefinite;
        }
        self.factored = Factored::Cholesky;
        Cholesky::Factored
    }

    /// Factor the matrix with these `values` (in the pattern's order).
    pub fn factor(&mut self, values: &[Real]) -> Result<(), SolveError> {
        // (No symmetry pass once the pattern is known to go to LU.)
        if !self.indefinite {
            match self.cholesky(values) {
                Cholesky::Factored => return Ok(()),
                // A symmetric matrix that failed Cholesky is indefinite (a load past
                // buckling): the later matrices of this pattern go to LU straight away.
                Cholesky::Indefinite => self.indefinite = true,
                Cholesky::Asymmetric => {}
            }
        }
        self.lu(values)
    }

    /// Factor the matrix with these `values` (in the pattern's order) by LU with partial
    /// pivoting, whatever it is.
    pub fn lu(&mut self, values: &[Real]) -> Result<(), SolveError> {
        self.factored = Factored::None;
        let m = SparseColMatRef::new(self.symbolic_matrix.as_ref(), values);
        let symbolic_matrix = &self.symbolic_matrix;
        let lu = self
            .lu
            .get_or_insert_with(|| Box::new(Lu::new(symbolic_matrix)));
        lu.symbolic
            .factorize_numeric_lu(
                &mut lu.numeric,
                m,
                Par::Seq,
                MemStack::new(&mut lu.workspace),
                Default::default(),
            )
            .map_err(|e| SolveError::Factor(format!("{e:?}")))?;
        self.factored = Factored::Lu;
        Ok(())
    }

    /// Whether the last factorization was Cholesky's (else LU's).
    pub fn is_cholesky(&self) -> bool {
        self.factored == Factored::Cholesky
    }

    /// Overwrite `rhs` with the solution of `A x = rhs` for the last factored `A`.
    pub fn solve(&mut self, rhs: &mut [Real]) {
        match self.factored {
            Factored::None => panic!("factor before solve"),
            Factored::Cholesky => {
                let t = &self.ldl.factor;
                t.load(&mut self.work, rhs, 1.0);
                t.solve(&mut self.work);
                t.store(&self.work, rhs);
            }
            // `numeric` is the output of `factorize_numeric_lu` with `symbolic`, for a
            // matrix of `symbolic_matrix`'s structure (the only way `Lu` is set).
            Factored::Lu => {
                let n = self.symbolic_matrix.nrows();
                let rhs = faer::MatMut::from_column_major_slice_mut(rhs, n, 1);
                let lu = self.lu.as_mut().expect("an LU factor");
                let stack = MemStack::new(&mut lu.workspace);
                LuRef::new_unchecked(&lu.symbolic, &lu.numeric).solve_in_place_with_conj(
                    Conj::No,
                    rhs,
                    Par::Seq,
                    stack,
                )
            }
        }
    }
}

/// A sparse Cholesky solver for the mass matrix. ANCF and point masses give `M = m ⊗ I₃` (every
/// 3×3 block a multiple of the identity, whole slots fixed), so the slot-level matrix `m`, a
/// third the size and a ninth of the entries, is factored (faer: AMD ordering, forced
/// simplicial, it is factored once) and the three coordinates of a slot are solved at once, as
/// one `Vec3` of `Triangular`'s solves. The permuted right-hand side is kept: an explicit
/// step solves with `M` every step and must not allocate.
pub struct CholeskySolver {
    factor: Triangular<Real>,
    work: Vec<Lanes>,
}

impl CholeskySolver {
    /// Factor the SPD mass matrix `M = m ⊗ I₃` of slot-level values `m`
    /// ([`BlockPattern::scalar_part`], both triangles stored).
    pub fn new(pattern: &BlockPattern, m: &[Real]) -> Result<Self, SolveError> {
        let fail = |e: &dyn std::fmt::Debug| SolveError::Factor(format!("{e:?}"));
        let (sym, symbolic) = slot_symbolic(pattern).map_err(|e| fail(&e))?;
        let slots = sym.ncols();
        let mut values = vec![0.0; symbolic.len_val()];
        let mut workspace = MemBuffer::new(
            symbolic.factorize_numeric_llt_scratch::<Real>(Par::Seq, Default::default()),
        );
        symbolic
            .factorize_numeric_llt(
                &mut values,
                SparseColMatRef::new(sym.as_ref(), m),
                Side::Lower,
                LltRegularization::default(),
                Par::Seq,
                MemStack::new(&mut workspace),
                Default::default(),
            )
            .map_err(|e| fail(&e))?;
        let factor = Triangular::of_slots(&symbolic, &values)
            .ok_or_else(|| fail(&"the mass factor is not simplicial"))?;
        Ok(CholeskySolver {
            factor,
            work: vec![Lanes::ZERO; slots],
        })
    }

    /// Take `scale · rhs` into the workspace, permuted, for [`CholeskySolver::solve_into`]
    /// (two steps, so one vector can be both the right-hand side and the solution).
    fn load(&mut self, rhs: &[Real], scale: Real) {
        self.factor.load(&mut self.work, rhs, scale);
    }

    /// `out = M⁻¹ b` for the `b` [`CholeskySolver::load`] took.
    fn solve_into(&mut self, out: &mut [Real]) {
        self.factor.solve(&mut self.work);
        self.factor.store(&self.work, out);
    }
}

/// `M⁻¹` for the mass matrix: sparse Cholesky of the consistent mass, or a division by the
/// diagonal of a lumped one (no factorization, O(n) per solve).
pub enum MassSolver {
    /// Consistent mass.
    Cholesky(Box<CholeskySolver>),
    /// Lumped mass: the reciprocal diagonal.
    Diagonal(Vec<Real>),
}

impl MassSolver {
    /// Factor (or invert the diagonal of) the mass `M = m ⊗ I₃` of slot-level values `m`
    /// ([`BlockPattern::scalar_part`]); `lumped` says the matrix is diagonal (it is also when
    /// the pattern is: spheres and point masses only).
    pub fn new(pattern: &BlockPattern, m: &[Real], lumped: bool) -> Result<Self, SolveError> {
        if !lumped && !pattern.is_block_diagonal() {
            return Ok(MassSolver::Cholesky(Box::new(CholeskySolver::new(
                pattern, m,
            )?)));
        }
        let mut inv = vec![0.0; pattern.dim()];
        for (s, &diagonal) in pattern.diagonal.iter().enumerate() {
            let v = 1.0 / m[pattern.slot_index(diagonal)];
            if !v.is_finite() || v <= 0.0 {
                return Err(SolveError::Factor(format!(
                    "lumped mass of slot {s} is not positive"
                )));
            }
            inv[3 * s..3 * s + 3].fill(v);
        }
        Ok(MassSolver::Diagonal(inv))
    }

    /// `out = −M⁻¹ r` (the explicit acceleration from the residual): one pass for a diagonal
    /// mass, a negated copy and the triangular solves for a consistent one.
    pub fn solve_negated(&mut self, r: &[Real], out: &mut [Real]) {
        let stream = crate::par::STREAM;
        match self {
            MassSolver::Cholesky(c) => {
                c.load(r, -1.0);
                c.solve_into(out);
            }
            MassSolver::Diagonal(inv) => crate::par::for_chunks(out, stream, |k, out| {
                let (r, inv) = (&r[k * stream..], &inv[k * stream..]);
                for ((o, r), d) in out.iter_mut().zip(r).zip(inv) {
                    *o = -r * d;
                }
            }),
        }
    }

    /// Overwrite `rhs` with `M⁻¹ rhs`.
    pub fn solve(&mut self, rhs: &mut [Real]) {
        match self {
            MassSolver::Cholesky(c) => {
                c.load(rhs, 1.0);
                c.solve_into(rhs);
            }
            MassSolver::Diagonal(inv) => crate::par::for_chunks(rhs, crate::par::STREAM, |c, x| {
                let inv = &inv[c * crate::par::STREAM..];
                x.iter_mut().zip(inv).for_each(|(x, d)| *x *= d);
            }),
        }
    }
}

fn symbolic_of(p: &BlockPattern) -> SymbolicSparseColMat<usize> {
    let (col_ptr, row_idx) = p.scalar_csc();
    SymbolicSparseColMat::new_checked(p.dim(), p.dim(), col_ptr, None, row_idx)
}
