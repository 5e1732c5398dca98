//! Sparse direct solves (faer). The symbolic analysis (ordering, elimination tree) depends only
//! on the pattern, so it is done once per [`BlockPattern`] and every numeric factorization
//! reuses it.

use crate::pattern::BlockPattern;
use faer::dyn_stack::{MemBuffer, MemStack, StackReq};
use faer::linalg::cholesky::llt::factor::LltRegularization;
use faer::perm::PermRef;
use faer::sparse::linalg::SupernodalThreshold;
use faer::sparse::linalg::amd;
use faer::sparse::linalg::cholesky::{
    CholeskySymbolicParams, LltRef, SymbolicCholesky, SymbolicCholeskyRaw, SymmetricOrdering,
    factorize_symbolic_cholesky,
};
use faer::sparse::linalg::lu::{LuRef, NumericLu, SymbolicLu, factorize_symbolic_lu};
use faer::sparse::{SparseColMatRef, SymbolicSparseColMat};
use faer::{Conj, Par, Side};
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
    /// Column `j`'s value in the downward solve from what the columns before left in `x_j`.
    fn down(d: &Self::Diagonal, x: Vec3) -> Vec3;
    /// Column `j`'s value in the upward solve from the downward one and the sum `acc` of the
    /// entries below the diagonal times the solution.
    fn up(d: &Self::Diagonal, x: Vec3, acc: Vec3) -> Vec3;
    /// `l x`.
    fn mul(&self, x: Vec3) -> Vec3;
    /// `lᵀ x`.
    fn mul_transpose(&self, x: Vec3) -> Vec3;
}

/// `L`'s own entries, the diagonal kept as `1 / l_jj`: `x_j / l_jj` down, `(x_j − acc) / l_jj`
/// up, faer's arithmetic.
impl Entry for Real {
    type Diagonal = Real;
    fn down(d: &Real, x: Vec3) -> Vec3 {
        x * *d
    }
    fn up(d: &Real, x: Vec3, acc: Vec3) -> Vec3 {
        (x - acc) * *d
    }
    fn mul(&self, x: Vec3) -> Vec3 {
        x * *self
    }
    fn mul_transpose(&self, x: Vec3) -> Vec3 {
        x * *self
    }
}

/// `L = L' D` with `D` the block diagonal of `L` (lower triangular 3×3 blocks) and `L'` unit
/// block lower triangular: the entries are `L'_IJ = L_IJ D_J⁻¹`, the diagonal keeps
/// `(D_J D_Jᵀ)⁻¹`, and `A = L' (D Dᵀ) L'ᵀ` is solved with no triangular block solve in either
/// sweep (`w_J = b_J − Σ L'_JK w_K` down, `z_J = (D_J D_Jᵀ)⁻¹ w_J − Σ L'_IJᵀ z_I` up, the
/// diagonal's product off the sweep's chain of dependent columns). On a thread (a chain of
/// slots each column depends on the one before), a forward substitution in every block
/// doubled that chain's length.
impl Entry for Mat3 {
    type Diagonal = Mat3;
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

/// The factor `L` of a simplicial sparse Cholesky `P A Pᵀ = L Lᵀ` (faer's), slot by slot, laid
/// out for its two triangular solves, which are this crate's own: faer's general solve (a
/// permuted copy into a column-major workspace, a loop per right-hand side, a reciprocal per
/// column and solve, iterator adapters per entry) took ~18 µs a step on the capture scene's
/// mass matrix (439 slots, 3,283 entries in `L`: a fifth of the run, `docs/performance.md`).
/// Here the diagonal is inverted once per factorization, a column's entries are `(row, entry)`
/// pairs read in one stream, and an entry updates a slot's whole `Vec3`. Two kinds of entry
/// ([`Entry`]): the mass's scalar factor of `m` (faer's arithmetic in faer's order, `x_i −=
/// l_ij x_j` down the columns, then `x_j = (x_j − Σ l_ij x_i) / l_jj` up them, the sum from the
/// last entry: the same bits as faer's solve), and a Newton matrix's factor in 3×3 blocks: its
/// ordering keeps a slot's three DOFs together ([`NewtonSolver::new`]), so the scalar factor is
/// dense 3×3 blocks, and a block solve reads one row index per nine entries and keeps three
/// independent sums where the scalar solve had one chain of additions per column (the
/// 64-element Exudyn cantilever's solve stage −40 %, docs/performance.md).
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
    fn solve(&self, x: &mut [Vec3]) {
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
            let mut acc = Vec3::ZERO;
            for (i, l) in self.below[span[0]..span[1]].iter().rev() {
                acc += l.mul_transpose(x[*i as usize]);
            }
            x[j] = E::up(d, x[j], acc);
        }
    }
}

/// The ordering of faer's factor: row `k` of `L` is row `forward[k]` of `A`.
fn forward_order(symbolic: &SymbolicCholesky<usize>) -> Option<&[usize]> {
    symbolic.perm().map(|p| p.arrays().0)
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
        match forward_order(symbolic) {
            Some(f) => t.order.extend(f.iter().map(|&k| k as u32)),
            None => t.order.extend(0..l.nrows() as u32),
        }
        Some(t)
    }
}

impl Triangular<Mat3> {
    /// The block layout of faer's factor `symbolic` of a scalar matrix whose ordering keeps
    /// each slot's three DOFs together and in order (scalar column `3J + c` of `L` is column
    /// `c` of slot column `J`'s blocks), with where each of faer's values goes
    /// ([`refill`](Self::refill)); `None` for a supernodal factor, which faer's own solve then
    /// handles. Done once per pattern: the structure is the symbolic factor's.
    fn layout(symbolic: &SymbolicCholesky<usize>) -> Option<(Self, Vec<u32>)> {
        let SymbolicCholeskyRaw::Simplicial(l) = symbolic.raw() else {
            return None;
        };
        let (col_ptr, row_idx) = (l.col_ptr(), l.row_idx());
        let slots = l.nrows() / 3;
        let mut t = Triangular::<Mat3>::default();
        let mut below_rows = Vec::new();
        t.col_ptr.push(0);
        for slot in 0..slots {
            let rows = row_idx[col_ptr[3 * slot]..col_ptr[3 * slot + 3]].iter();
            below_rows.clear();
            below_rows.extend(rows.map(|i| i / 3).filter(|&i| i > slot));
            below_rows.sort_unstable();
            below_rows.dedup();
            (t.below).extend(below_rows.iter().map(|&i| (i as u32, Mat3::ZERO)));
            t.col_ptr.push(t.below.len());
        }
        // A block entry goes to `9 b + 3 c + a` (column c, row a of block b), a diagonal one
        // after all blocks, nine per slot likewise.
        let diagonal_start = 9 * t.below.len();
        let mut targets = vec![0u32; row_idx.len()];
        for slot in 0..slots {
            let blocks = &t.below[t.col_ptr[slot]..t.col_ptr[slot + 1]];
            for c in 0..3 {
                let span = col_ptr[3 * slot + c]..col_ptr[3 * slot + c + 1];
                for (&i, target) in row_idx[span.clone()].iter().zip(&mut targets[span]) {
                    let (row_slot, a) = (i / 3, i % 3);
                    *target = if row_slot == slot {
                        // Within the diagonal block (a ≥ c).
                        diagonal_start + 9 * slot + 3 * c + a
                    } else {
                        let rank = blocks.partition_point(|b| (b.0 as usize) < row_slot);
                        9 * (t.col_ptr[slot] + rank) + 3 * c + a
                    } as u32;
                }
            }
        }
        t.diagonal = vec![Mat3::ZERO; slots];
        let forward = forward_order(symbolic).expect("a slot ordering");
        (t.order).extend(forward.iter().step_by(3).map(|&k| (k / 3) as u32));
        Some((t, targets))
    }

    /// Take faer's factor `values` into `L' = L D⁻¹` and `(D Dᵀ)⁻¹` (see [`Entry`] for
    /// `Mat3`) at their `targets` (from [`layout`](Self::layout)).
    fn refill(&mut self, targets: &[u32], values: &[Real]) {
        self.diagonal.fill(Mat3::ZERO);
        let diagonal_start = 9 * self.below.len() as u32;
        for (&t, &v) in targets.iter().zip(values) {
            let k = (t % 9) as usize;
            let block = match t.checked_sub(diagonal_start) {
                None => &mut self.below[t as usize / 9].1,
                Some(d) => &mut self.diagonal[d as usize / 9],
            };
            block.col_mut(k / 3)[k % 3] = v;
        }
        let columns = self.col_ptr.windows(2).zip(&mut self.diagonal);
        for (span, d) in columns {
            let inverse = lower_inverse(d);
            for (_, l) in &mut self.below[span[0]..span[1]] {
                *l *= inverse;
            }
            *d = inverse.transpose() * inverse;
        }
    }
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
/// back, and the pattern's later matrices go to LU directly). Cholesky needs no pivoting and
/// half the work: the Newton-solve stage (factorizations and solves) of the Exudyn cantilever
/// at 512 elements and h = 1e-3 s took 0.62 s against LU's 1.10 s (docs/performance.md).
/// Both symbolic analyses are done once per pattern; the factors' storage and the workspace
/// are allocated once, here, and reused by every factorization and solve (an implicit run
/// factors and solves every Newton iteration).
pub struct NewtonSolver {
    symbolic_matrix: SymbolicSparseColMat<usize>,
    /// For each stored entry `(i, j)`, the index of `(j, i)` (the pattern is symmetric).
    transpose: Vec<usize>,
    symbolic: SymbolicLu<usize>,
    numeric: NumericLu<usize, Real>,
    cholesky: SymbolicCholesky<usize>,
    cholesky_values: Vec<Real>,
    /// The Cholesky factor in blocks for [`Triangular`]'s solves, and where each of faer's
    /// values goes in it, when faer's factor is simplicial.
    blocks: Option<(Triangular<Mat3>, Vec<u32>)>,
    /// The permuted right-hand side of those solves, a `Vec3` per slot.
    work: Vec<Vec3>,
    /// A symmetric matrix of this pattern was not positive definite.
    indefinite: bool,
    factored: Factored,
    workspace: MemBuffer,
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
        let symbolic = factorize_symbolic_lu(symbolic_matrix.as_ref(), Default::default())
            .expect("symbolic LU of a square pattern");
        // AMD on the slots, each slot's DOFs then taken together (so the factor is 3×3 blocks).
        let (slot_ptr, slot_rows) = pattern.slot_pattern();
        let slots = slot_ptr.len() - 1;
        let slot_matrix =
            SymbolicSparseColMat::new_checked(slots, slots, slot_ptr, None, slot_rows);
        let (mut slot_order, mut slot_inverse) = (vec![0usize; slots], vec![0usize; slots]);
        amd::order(
            &mut slot_order,
            &mut slot_inverse,
            slot_matrix.as_ref(),
            Default::default(),
            MemStack::new(&mut MemBuffer::new(amd::order_scratch::<usize>(
                slots,
                slot_matrix.compute_nnz(),
            ))),
        )
        .expect("AMD ordering of a square pattern");
        let expand = |order: &[usize]| -> Box<[usize]> {
            order
                .iter()
                .flat_map(|&s| [3 * s, 3 * s + 1, 3 * s + 2])
                .collect()
        };
        let (forward, inverse) = (expand(&slot_order), expand(&slot_inverse));
        let cholesky = factorize_symbolic_cholesky(
            symbolic_matrix.as_ref(),
            Side::Lower,
            SymmetricOrdering::Custom(PermRef::new_checked(&forward, &inverse, 3 * slots)),
            Default::default(),
        )
        .expect("symbolic Cholesky of a square pattern");
        let (cp, ri) = (pattern.col_ptr(), pattern.row_idx());
        let transpose = (0..pattern.dim())
            .flat_map(|col| (cp[col]..cp[col + 1]).map(move |idx| (ri[idx], col)))
            .map(|(row, col)| {
                let rows = &ri[cp[row]..cp[row + 1]];
                cp[row] + rows.binary_search(&col).expect("symmetric pattern")
            })
            .collect();
        let workspace = MemBuffer::new(StackReq::any_of(&[
            symbolic.factorize_numeric_lu_scratch::<Real>(Par::Seq, Default::default()),
            symbolic.solve_in_place_scratch::<Real>(1, Par::Seq),
            cholesky.factorize_numeric_llt_scratch::<Real>(Par::Seq, Default::default()),
            cholesky.solve_in_place_scratch::<Real>(1, Par::Seq),
        ]));
        NewtonSolver {
            symbolic_matrix,
            transpose,
            symbolic,
            numeric: NumericLu::new(),
            cholesky_values: vec![0.0; cholesky.len_val()],
            blocks: Triangular::layout(&cholesky),
            cholesky,
            work: vec![Vec3::ZERO; slots],
            indefinite: false,
            factored: Factored::None,
            workspace,
        }
    }

    /// Whether `values` are symmetric to [`SYMMETRY_TOLERANCE`].
    fn symmetric(&self, values: &[Real]) -> bool {
        let scale = values.iter().fold(0.0, |a: Real, v| a.max(v.abs()));
        let tol = SYMMETRY_TOLERANCE * scale;
        values
            .iter()
            .zip(&self.transpose)
            .all(|(v, &t)| (v - values[t]).abs() <= tol)
    }

    /// Factor the matrix with these `values` (in the pattern's order).
    pub fn factor(&mut self, values: &[Real]) -> Result<(), SolveError> {
        self.factored = Factored::None;
        // (No symmetry pass once the pattern is known to go to LU.)
        let symmetric = !self.indefinite && self.symmetric(values);
        let m = SparseColMatRef::new(self.symbolic_matrix.as_ref(), values);
        let workspace = &mut self.workspace;
        if symmetric
            && self
                .cholesky
                .factorize_numeric_llt(
                    &mut self.cholesky_values,
                    m,
                    Side::Lower,
                    LltRegularization::default(),
                    Par::Seq,
                    MemStack::new(workspace),
                    Default::default(),
                )
                .is_ok()
        {
            self.factored = Factored::Cholesky;
            if let Some((blocks, targets)) = &mut self.blocks {
                blocks.refill(targets, &self.cholesky_values);
            }
            return Ok(());
        }
        // A symmetric matrix that failed Cholesky is indefinite (a load past buckling): the
        // later matrices of this pattern go to LU straight away.
        self.indefinite |= symmetric;
        self.symbolic
            .factorize_numeric_lu(
                &mut self.numeric,
                m,
                Par::Seq,
                MemStack::new(workspace),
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
        if let (Factored::Cholesky, Some((t, _))) = (self.factored, &self.blocks) {
            for (x, &slot) in self.work.iter_mut().zip(&t.order) {
                *x = Vec3::from_slice(&rhs[3 * slot as usize..]);
            }
            t.solve(&mut self.work);
            for (x, &slot) in self.work.iter().zip(&t.order) {
                x.write_to_slice(&mut rhs[3 * slot as usize..]);
            }
            return;
        }
        let rhs = faer::MatMut::from_column_major_slice_mut(rhs, self.symbolic_matrix.nrows(), 1);
        let stack = MemStack::new(&mut self.workspace);
        match self.factored {
            Factored::None => panic!("factor before solve"),
            Factored::Cholesky => LltRef::new(&self.cholesky, &self.cholesky_values)
                .solve_in_place_with_conj(Conj::No, rhs, Par::Seq, stack),
            // `numeric` is the output of `factorize_numeric_lu` with `symbolic`, for a
            // matrix of `symbolic_matrix`'s structure (the only way `Lu` is set).
            Factored::Lu => LuRef::new_unchecked(&self.symbolic, &self.numeric)
                .solve_in_place_with_conj(Conj::No, rhs, Par::Seq, stack),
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
    work: Vec<Vec3>,
}

impl CholeskySolver {
    /// Factor the SPD mass matrix with these `values` (in the pattern's order, both triangles
    /// stored; its slot-level part is factored, see the type's docs).
    pub fn new(pattern: &BlockPattern, values: &[Real]) -> Result<Self, SolveError> {
        let (col_ptr, row_idx) = pattern.slot_pattern();
        let m = pattern.scalar_part(values);
        let slots = col_ptr.len() - 1;
        let sym = SymbolicSparseColMat::new_checked(slots, slots, col_ptr, None, row_idx);
        let fail = |e: &dyn std::fmt::Debug| SolveError::Factor(format!("{e:?}"));
        let params = CholeskySymbolicParams {
            supernodal_flop_ratio_threshold: SupernodalThreshold::FORCE_SIMPLICIAL,
            ..Default::default()
        };
        let symbolic =
            factorize_symbolic_cholesky(sym.as_ref(), Side::Lower, SymmetricOrdering::Amd, params)
                .map_err(|e| fail(&e))?;
        let mut values = vec![0.0; symbolic.len_val()];
        let mut workspace = MemBuffer::new(
            symbolic.factorize_numeric_llt_scratch::<Real>(Par::Seq, Default::default()),
        );
        symbolic
            .factorize_numeric_llt(
                &mut values,
                SparseColMatRef::new(sym.as_ref(), &m),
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
            work: vec![Vec3::ZERO; slots],
        })
    }

    /// Take `scale · rhs` into the workspace, permuted, for [`CholeskySolver::solve_into`]
    /// (two steps, so one vector can be both the right-hand side and the solution).
    fn load(&mut self, rhs: &[Real], scale: Real) {
        for (x, &slot) in self.work.iter_mut().zip(&self.factor.order) {
            *x = Vec3::from_slice(&rhs[3 * slot as usize..]) * scale;
        }
    }

    /// `out = M⁻¹ b` for the `b` [`CholeskySolver::load`] took.
    fn solve_into(&mut self, out: &mut [Real]) {
        self.factor.solve(&mut self.work);
        for (x, &slot) in self.work.iter().zip(&self.factor.order) {
            x.write_to_slice(&mut out[3 * slot as usize..]);
        }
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
    /// Factor (or invert the diagonal of) the mass with these `values`; `lumped` says the
    /// matrix is diagonal (it is also when the pattern is: spheres and point masses only).
    pub fn new(pattern: &BlockPattern, values: &[Real], lumped: bool) -> Result<Self, SolveError> {
        if !lumped && !pattern.is_block_diagonal() {
            return Ok(MassSolver::Cholesky(Box::new(CholeskySolver::new(
                pattern, values,
            )?)));
        }
        let n = pattern.dim();
        let mut inv = vec![0.0; n];
        for (col, span) in pattern.col_ptr().windows(2).enumerate() {
            for idx in span[0]..span[1] {
                if pattern.row_idx()[idx] == col {
                    inv[col] = 1.0 / values[idx];
                }
            }
        }
        if let Some(i) = inv.iter().position(|v| !v.is_finite() || *v <= 0.0) {
            return Err(SolveError::Factor(format!(
                "lumped mass of DOF {i} is not positive"
            )));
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
    SymbolicSparseColMat::new_checked(
        p.dim(),
        p.dim(),
        p.col_ptr().to_vec(),
        None,
        p.row_idx().to_vec(),
    )
}
