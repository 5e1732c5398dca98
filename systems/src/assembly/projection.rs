//! The negative part of an element's stiffness, for Newton matrices that must stay positive
//! definite.
//!
//! A cable element's stiffness `K_e = ∂²U_e/∂e²` is symmetric but not always positive
//! semi-definite: the curvature of the nonlinear bending laws (`paper`, `exact`) is not a
//! convex function of the nodal coordinates, and on a thread folded to a fraction of its length
//! (`|r_x| ≪ 1`, the compact fold) their second derivatives, which carry powers of `1/|r_x|²`,
//! outgrow the inertia term `M/β'` of an implicit step. The Newton matrix `M/β' + K` is then
//! indefinite: Cholesky fails, and an LU step is not a descent direction of the step's
//! incremental potential, so Newton wanders (the 5 m capture at `generalized_alpha(0)`,
//! 1e-4 s, spent 60 of its 69 s in LU solves and rejected more steps than it accepted in its
//! first 0.1 s, docs/performance.md).
//!
//! The standard cure (projected Newton: Teran, Sifakis, Irving & Fedkiw 2005) replaces each
//! element's `K_e = Σ λ_i u_i u_iᵀ` by its positive part `K_e − N_e`, `N_e = Σ_{λ_i<0} λ_i u_i
//! u_iᵀ`, in the Newton matrix only. The sum is then positive definite with the mass, the
//! residual is untouched, so a converged step meets the same tolerances and is the same
//! solution; what changes is the path to it (linear instead of quadratic convergence in the
//! directions removed). Snare projects only a matrix that failed Cholesky, so wherever the exact
//! Newton matrix is positive definite nothing changes.

use faer::diag::Diag;
use faer::dyn_stack::{MemBuffer, MemStack};
use faer::linalg::evd::{self, ComputeEigenvectors};
use faer::{Mat, Par};
use snare_engine::{Mat3, Real};

/// An element's coordinates: four slots (`r` and `r_x` at both nodes) of three.
const DIM: usize = 12;

/// Eigenvalues below `−NEGATIVE_TOLERANCE · max|λ|` count as negative: round-off of a positive
/// semi-definite `K_e` (its rigid-body null space) stays above it.
pub const NEGATIVE_TOLERANCE: Real = 1e-12;

/// Workspace of the 12×12 symmetric eigendecomposition (faer's), allocated once.
pub struct Projector {
    a: Mat<Real>,
    u: Mat<Real>,
    s: Diag<Real>,
    memory: MemBuffer,
}

impl Default for Projector {
    fn default() -> Self {
        let scratch = evd::self_adjoint_evd_scratch::<Real>(
            DIM,
            ComputeEigenvectors::Yes,
            Par::Seq,
            Default::default(),
        );
        Projector {
            a: Mat::zeros(DIM, DIM),
            u: Mat::zeros(DIM, DIM),
            s: Diag::zeros(DIM),
            memory: MemBuffer::new(scratch),
        }
    }
}

impl Projector {
    /// The negative part `N_e` of the symmetric element stiffness `k` (block `k[a][b]` couples
    /// slot `a`'s force to slot `b`'s coordinates) into `out`; false, `out` untouched, when `k`
    /// has no negative eigenvalue (to [`NEGATIVE_TOLERANCE`]).
    pub fn negative_part(&mut self, k: &[[Mat3; 4]; 4], out: &mut [[Mat3; 4]; 4]) -> bool {
        for (a, row) in k.iter().enumerate() {
            for (b, block) in row.iter().enumerate() {
                for j in 0..3 {
                    let col = block.col(j);
                    for i in 0..3 {
                        self.a[(3 * a + i, 3 * b + j)] = col[i];
                    }
                }
            }
        }
        let stack = MemStack::new(&mut self.memory);
        let decomposed = evd::self_adjoint_evd(
            self.a.as_ref(),
            self.s.as_mut(),
            Some(self.u.as_mut()),
            Par::Seq,
            stack,
            Default::default(),
        );
        if decomposed.is_err() {
            return false;
        }
        let lambda = self.s.column_vector();
        let largest = (0..DIM).map(|i| lambda[i].abs()).fold(0.0, Real::max);
        let mut negative = [0; DIM];
        let mut count = 0;
        for i in (0..DIM).filter(|&i| lambda[i] < -NEGATIVE_TOLERANCE * largest) {
            negative[count] = i;
            count += 1;
        }
        let negative = &negative[..count];
        if negative.is_empty() {
            return false;
        }
        for (a, row) in out.iter_mut().enumerate() {
            for (b, block) in row.iter_mut().enumerate() {
                let mut cols = [[0.0; 3]; 3];
                for (j, col) in cols.iter_mut().enumerate() {
                    for (i, x) in col.iter_mut().enumerate() {
                        *x = negative
                            .iter()
                            .map(|&m| lambda[m] * self.u[(3 * a + i, m)] * self.u[(3 * b + j, m)])
                            .sum();
                    }
                }
                *block = Mat3::from_cols_array_2d(&cols);
            }
        }
        true
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use snare_engine::Vec3;

    /// `k` as a dense 12×12 (row-major).
    fn dense(k: &[[Mat3; 4]; 4]) -> [[Real; DIM]; DIM] {
        let mut a = [[0.0; DIM]; DIM];
        for (ra, row) in k.iter().enumerate() {
            for (cb, block) in row.iter().enumerate() {
                for j in 0..3 {
                    for i in 0..3 {
                        a[3 * ra + i][3 * cb + j] = block.col(j)[i];
                    }
                }
            }
        }
        a
    }

    /// `Σ λ u uᵀ` of orthonormal `u`s (the 12 unit vectors rotated in pairs), as blocks.
    fn from_spectrum(lambda: [Real; DIM], angle: Real) -> [[Mat3; 4]; 4] {
        let (c, s) = (angle.cos(), angle.sin());
        let u = |m: usize| -> [Real; DIM] {
            let mut v = [0.0; DIM];
            let (i, j) = (m & !1, m | 1);
            if m.is_multiple_of(2) {
                (v[i], v[j]) = (c, s);
            } else {
                (v[i], v[j]) = (-s, c);
            }
            v
        };
        let mut k = [[Mat3::ZERO; 4]; 4];
        for (a, row) in k.iter_mut().enumerate() {
            for (b, block) in row.iter_mut().enumerate() {
                let col = |j: usize| {
                    Vec3::from_array(std::array::from_fn(|i| {
                        (0..DIM)
                            .map(|m| lambda[m] * u(m)[3 * a + i] * u(m)[3 * b + j])
                            .sum()
                    }))
                };
                *block = Mat3::from_cols(col(0), col(1), col(2));
            }
        }
        k
    }

    /// A matrix with eigenvalues −3 and −0.5 among positive ones loses exactly those: `K − N`
    /// is `K` with them set to zero (entries to 1e-12 of the largest eigenvalue, 7), and a
    /// positive semi-definite `K` (a zero eigenvalue: a rigid motion) has no negative part.
    #[test]
    fn the_negative_part_is_the_negative_spectrum() {
        let mut lambda = [1.0, 2.0, -3.0, 4.0, 5.0, -0.5, 7.0, 0.0, 1.5, 2.5, 3.5, 6.0];
        let k = from_spectrum(lambda, 0.3);
        let mut n = [[Mat3::ZERO; 4]; 4];
        let mut p = Projector::default();
        assert!(p.negative_part(&k, &mut n));
        let only = from_spectrum(lambda.map(|l: Real| l.min(0.0)), 0.3);
        let (got, want) = (dense(&n), dense(&only));
        for i in 0..DIM {
            for j in 0..DIM {
                assert!((got[i][j] - want[i][j]).abs() < 1e-12 * 7.0, "({i}, {j})");
            }
        }
        lambda[2] = 3.0;
        lambda[5] = 0.5;
        let untouched = [[Mat3::IDENTITY; 4]; 4];
        let mut n = untouched;
        assert!(!p.negative_part(&from_spectrum(lambda, 0.3), &mut n));
        assert_eq!(n, untouched);
    }
}
