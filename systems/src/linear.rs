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

/// A sparse Cholesky solver (symmetric positive definite: the mass matrix).
pub struct CholeskySolver {
    numeric: Llt<usize, Real>,
}

impl CholeskySolver {
    /// Factor the SPD matrix with these `values` (both triangles stored; the lower is read).
    pub fn new(pattern: &BlockPattern, values: &[Real]) -> Result<Self, SolveError> {
        let sym = symbolic_of(pattern);
        let symbolic = SymbolicLlt::try_new(sym.as_ref(), Side::Lower)
            .map_err(|e| SolveError::Factor(format!("{e:?}")))?;
        let m = SparseColMatRef::new(sym.as_ref(), values);
        let numeric = Llt::try_new_with_symbolic(symbolic, m, Side::Lower)
            .map_err(|e| SolveError::Factor(format!("{e:?}")))?;
        Ok(CholeskySolver { numeric })
    }

    /// Overwrite `rhs` with `A⁻¹ rhs`.
    pub fn solve(&self, rhs: &mut [Real]) {
        self.numeric
            .solve_in_place(faer::ColMut::from_slice_mut(rhs));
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
