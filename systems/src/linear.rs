//! Sparse direct solves (faer). The symbolic analysis (ordering, elimination tree) depends only
//! on the pattern, so it is done once per [`BlockPattern`] and every numeric factorization
//! reuses it.

use crate::pattern::BlockPattern;
use faer::dyn_stack::{MemBuffer, MemStack, StackReq};
use faer::linalg::cholesky::llt::factor::LltRegularization;
use faer::sparse::linalg::SupernodalThreshold;
use faer::sparse::linalg::cholesky::{
    CholeskySymbolicParams, LltRef, SymbolicCholesky, SymbolicCholeskyRaw, SymmetricOrdering,
    factorize_symbolic_cholesky,
};
use faer::sparse::linalg::lu::{LuRef, NumericLu, SymbolicLu, factorize_symbolic_lu};
use faer::sparse::{SparseColMatRef, SymbolicSparseColMat};
use faer::{Conj, Par, Side};
use snare_engine::{Real, Vec3};
use std::ops::{AddAssign, Mul, Sub, SubAssign};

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

/// The factor `L` of a simplicial sparse Cholesky `P A Pᵀ = L Lᵀ` (faer's), laid out for its
/// two triangular solves, which are this crate's own: faer's general solve (a permuted copy
/// into a column-major workspace, a loop per right-hand side, a reciprocal per column and
/// solve, iterator adapters per entry) took ~18 µs a step on the capture scene's mass matrix
/// (439 slots, 3,283 entries in `L`: a fifth of the run, `docs/performance.md`). Here the
/// reciprocals are taken once per factorization, a column's entries are `(row, value)` pairs
/// read in one stream, and an entry updates a whole `T` (a slot's `Vec3` for the mass, one
/// DOF for a Newton matrix). The arithmetic is faer's, in faer's order (`x_i −= l_ij x_j` down
/// the columns, then `x_j = (x_j − Σ l_ij x_i) / l_jj` up them, the sum from the last entry),
/// so the solutions are the same bits.
#[derive(Default)]
struct Triangular {
    /// `1 / l_jj` per column.
    recip: Vec<Real>,
    /// Where each column's entries below the diagonal start in `below` (one past the last
    /// column at the end).
    col_ptr: Vec<usize>,
    /// `(row, l_ij)` below the diagonal, column by column, rows ascending.
    below: Vec<(u32, Real)>,
    /// The ordering: row `k` of `L` is row `order[k]` of `A`.
    order: Vec<u32>,
}

impl Triangular {
    /// Refill from faer's factor (`values` of `symbolic`); false (and empty) for a supernodal
    /// one, which faer's own solve then handles.
    fn fill(&mut self, symbolic: &SymbolicCholesky<usize>, values: &[Real]) -> bool {
        self.recip.clear();
        self.below.clear();
        self.col_ptr.clear();
        self.order.clear();
        let SymbolicCholeskyRaw::Simplicial(l) = symbolic.raw() else {
            return false;
        };
        self.col_ptr.push(0);
        for span in l.col_ptr().windows(2) {
            // A column's first entry is its diagonal.
            self.recip.push(values[span[0]].recip());
            let rows = &l.row_idx()[span[0] + 1..span[1]];
            let entries = rows.iter().zip(&values[span[0] + 1..span[1]]);
            self.below.extend(entries.map(|(&i, &v)| (i as u32, v)));
            self.col_ptr.push(self.below.len());
        }
        match symbolic.perm() {
            Some(p) => (self.order).extend(p.arrays().0.iter().map(|&k| k as u32)),
            None => self.order.extend(0..l.nrows() as u32),
        }
        true
    }

    /// `x = (L Lᵀ)⁻¹ x` in `L`'s (permuted) order.
    fn solve<T>(&self, x: &mut [T])
    where
        T: Copy + Default + Mul<Real, Output = T> + Sub<Output = T> + AddAssign + SubAssign,
    {
        let columns = self.col_ptr.windows(2).zip(&self.recip);
        // L y = P b, down the columns.
        for (j, (span, &recip)) in columns.clone().enumerate() {
            let xj = x[j] * recip;
            x[j] = xj;
            for &(i, l) in &self.below[span[0]..span[1]] {
                x[i as usize] -= xj * l;
            }
        }
        // Lᵀ z = y, up them.
        for (j, (span, &recip)) in columns.enumerate().rev() {
            let mut acc = T::default();
            for &(i, l) in self.below[span[0]..span[1]].iter().rev() {
                acc += x[i as usize] * l;
            }
            x[j] = (x[j] - acc) * recip;
        }
    }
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
    /// The Cholesky factor for [`Triangular`]'s solves, when faer's is simplicial.
    triangular: Triangular,
    /// The permuted right-hand side of those solves.
    work: Vec<Real>,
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
        let cholesky = factorize_symbolic_cholesky(
            symbolic_matrix.as_ref(),
            Side::Lower,
            SymmetricOrdering::Amd,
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
            cholesky,
            triangular: Triangular::default(),
            work: vec![0.0; pattern.dim()],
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
            (self.triangular).fill(&self.cholesky, &self.cholesky_values);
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
        let t = &self.triangular;
        if self.factored == Factored::Cholesky && !t.recip.is_empty() {
            for (x, &row) in self.work.iter_mut().zip(&t.order) {
                *x = rhs[row as usize];
            }
            t.solve(&mut self.work);
            for (x, &row) in self.work.iter().zip(&t.order) {
                rhs[row as usize] = *x;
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
    factor: Triangular,
    work: Vec<Vec3>,
}

impl CholeskySolver {
    /// Factor the SPD mass matrix with these `values` (in the pattern's order, both triangles
    /// stored; its slot-level part is factored, see the type's docs).
    pub fn new(pattern: &BlockPattern, values: &[Real]) -> Result<Self, SolveError> {
        let (col_ptr, row_idx, m) = pattern.scalar_part(values);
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
        let mut factor = Triangular::default();
        let simplicial = factor.fill(&symbolic, &values);
        debug_assert!(simplicial, "the factorization is forced simplicial");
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
