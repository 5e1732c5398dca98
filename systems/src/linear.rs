//! Sparse direct solves (faer). The symbolic analysis (ordering, elimination tree) depends only
//! on the pattern, so it is done once per [`BlockPattern`] and every numeric factorization
//! reuses it.

use crate::pattern::BlockPattern;
use faer::sparse::linalg::solvers::{Llt, Lu, SymbolicLlt, SymbolicLu};
use faer::sparse::{SparseColMatRef, SymbolicSparseColMat};
use faer::{Side, linalg::solvers::Solve};
use snare_engine::Real;

/// Why a factorization failed.
#[derive(Debug, Clone, thiserror::Error)]
pub enum SolveError {
    /// The matrix is singular (or not positive definite, for Cholesky) to working precision.
    #[error("sparse factorization failed: {0}")]
    Factor(String),
}

/// A sparse LU solver for a fixed pattern (general, nonsymmetric matrices: Newton Jacobians).
pub struct LuSolver {
    symbolic_matrix: SymbolicSparseColMat<usize>,
    symbolic: SymbolicLu<usize>,
    numeric: Option<Lu<usize, Real>>,
}

impl LuSolver {
    /// Analyse `pattern` once.
    pub fn new(pattern: &BlockPattern) -> Self {
        let symbolic_matrix = symbolic_of(pattern);
        let symbolic = SymbolicLu::try_new(symbolic_matrix.as_ref()).expect("symbolic LU");
        LuSolver {
            symbolic_matrix,
            symbolic,
            numeric: None,
        }
    }

    /// Factor the matrix with these `values` (in the pattern's order).
    pub fn factor(&mut self, values: &[Real]) -> Result<(), SolveError> {
        let m = SparseColMatRef::new(self.symbolic_matrix.as_ref(), values);
        let lu = Lu::try_new_with_symbolic(self.symbolic.clone(), m)
            .map_err(|e| SolveError::Factor(format!("{e:?}")))?;
        self.numeric = Some(lu);
        Ok(())
    }

    /// Overwrite `rhs` with the solution of `A x = rhs` for the last factored `A`.
    pub fn solve(&self, rhs: &mut [Real]) {
        let lu = self.numeric.as_ref().expect("factor before solve");
        lu.solve_in_place(faer::ColMut::from_slice_mut(rhs));
    }
}

/// A sparse Cholesky solver for the mass matrix. ANCF and point masses give `M = m ⊗ I₃` (every
/// 3×3 block a multiple of the identity, whole slots fixed), so the slot-level matrix `m`, a
/// third the size and a ninth of the entries, is factored and the three coordinates are solved
/// as three right-hand sides at once: `x, y, z` of a slot are adjacent in the DOF vector, which
/// is the row-major `n_slots × 3` matrix faer solves in place.
pub struct CholeskySolver {
    numeric: Llt<usize, Real>,
    slots: usize,
}

impl CholeskySolver {
    /// Factor the SPD mass matrix with these `values` (in the pattern's order, both triangles
    /// stored; its slot-level part is factored, see the type's docs).
    pub fn new(pattern: &BlockPattern, values: &[Real]) -> Result<Self, SolveError> {
        let (col_ptr, row_idx, m) = pattern.scalar_part(values);
        let slots = col_ptr.len() - 1;
        let sym = SymbolicSparseColMat::new_checked(slots, slots, col_ptr, None, row_idx);
        let symbolic = SymbolicLlt::try_new(sym.as_ref(), Side::Lower)
            .map_err(|e| SolveError::Factor(format!("{e:?}")))?;
        let mat = SparseColMatRef::new(sym.as_ref(), &m);
        let numeric = Llt::try_new_with_symbolic(symbolic, mat, Side::Lower)
            .map_err(|e| SolveError::Factor(format!("{e:?}")))?;
        Ok(CholeskySolver { numeric, slots })
    }

    /// Overwrite `rhs` with `M⁻¹ rhs`.
    pub fn solve(&self, rhs: &mut [Real]) {
        self.numeric
            .solve_in_place(faer::MatMut::from_row_major_slice_mut(rhs, self.slots, 3));
    }
}

/// `M⁻¹` for the mass matrix: sparse Cholesky of the consistent mass, or a division by the
/// diagonal of a lumped one (no factorization, O(n) per solve).
pub enum MassSolver {
    /// Consistent mass.
    Cholesky(CholeskySolver),
    /// Lumped mass: the reciprocal diagonal.
    Diagonal(Vec<Real>),
}

impl MassSolver {
    /// Factor (or invert the diagonal of) the mass with these `values`; `lumped` says the
    /// matrix is diagonal (it is also when the pattern is: spheres and point masses only).
    pub fn new(pattern: &BlockPattern, values: &[Real], lumped: bool) -> Result<Self, SolveError> {
        if !lumped && !pattern.is_block_diagonal() {
            return Ok(MassSolver::Cholesky(CholeskySolver::new(pattern, values)?));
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

    /// Overwrite `rhs` with `M⁻¹ rhs`.
    pub fn solve(&self, rhs: &mut [Real]) {
        match self {
            MassSolver::Cholesky(c) => c.solve(rhs),
            MassSolver::Diagonal(inv) => rhs.iter_mut().zip(inv).for_each(|(x, d)| *x *= d),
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
