//! Scalar and small fixed-size types. The physics is f64 throughout (docs/theory.md §2: a net on a
//! 43,000 km orbit needs it even in local coordinates).

/// The physics scalar.
pub type Real = f64;
/// A 3-vector of the physics scalar.
pub type Vec3 = glam::DVec3;
/// A 3×3 matrix of the physics scalar (column major, as glam stores it).
pub type Mat3 = glam::DMat3;

/// Four lanes of the physics scalar: the element kernel evaluates four elements at once
/// (`wide`'s SIMD type: SSE2 pairs on a baseline x86-64 build, AVX registers where the build
/// enables them). Each lane does the scalar code's IEEE operations in the same order, with no
/// fused multiply–add, so four elements at once give the bits of one at a time on any CPU.
pub type Lanes = wide::f64x4;

/// What the strain densities need of a number: the physics scalar, or [`Lanes`] of it.
/// The formulas are written once, generic over this, so the scalar Jacobian kernel and the
/// four-lane residual kernel run the same operations.
pub trait Number:
    Copy
    + std::ops::Add<Output = Self>
    + std::ops::Sub<Output = Self>
    + std::ops::Mul<Output = Self>
    + std::ops::Div<Output = Self>
    + std::ops::Mul<Real, Output = Self>
    + std::ops::Sub<Real, Output = Self>
{
    /// Every lane `x`.
    fn splat(x: Real) -> Self;
    /// `v` where `x ≥ 0` (or NaN), 0 where `x < 0`, lane by lane.
    fn unless_negative(x: Self, v: Self) -> Self;
    /// The square root, lane by lane.
    fn sqrt(self) -> Self;
}

impl Number for Real {
    #[inline]
    fn splat(x: Real) -> Self {
        x
    }
    #[inline]
    fn unless_negative(x: Self, v: Self) -> Self {
        if x < 0.0 { 0.0 } else { v }
    }
    #[inline]
    fn sqrt(self) -> Self {
        Real::sqrt(self)
    }
}

impl Number for Lanes {
    #[inline]
    fn splat(x: Real) -> Self {
        Lanes::splat(x)
    }
    #[inline]
    fn unless_negative(x: Self, v: Self) -> Self {
        x.simd_lt(Lanes::ZERO).select(Lanes::ZERO, v)
    }
    #[inline]
    fn sqrt(self) -> Self {
        Lanes::sqrt(self)
    }
}

/// `a bᵀ`, the outer product of two 3-vectors.
#[inline]
pub fn outer(a: Vec3, b: Vec3) -> Mat3 {
    Mat3::from_cols(a * b.x, a * b.y, a * b.z)
}

/// `max_i f(i)` over `0..n` of values `f(i) ≥ 0` (0 for `n = 0`), kept in four independent
/// lanes: a single running maximum is a chain of dependent instructions, and such maxima over a
/// net's slots (the skin test's and the tunnelling watch's thread slots, looked up through a
/// slot list) run every step; over slices read straight, [`max_lanes_zip`] and
/// [`max_abs_lanes`]. A NaN is skipped, as by `f64::max`.
#[inline]
pub fn max_lanes(n: usize, f: impl Fn(usize) -> Real) -> Real {
    let (m, tail) = fold_lanes(n, f, larger);
    m.iter().fold(tail, |a, &v| larger(a, v))
}

/// `max_i |x_i|` (0 for an empty `x`; a NaN is skipped, as by [`max_lanes`]), each four of
/// `x` read as an array into one vector register, in four registers at a time: the index form
/// kept a bounds check an entry and the lanes scalar, and one register is a chain of dependent
/// compares and selects (the Newton iteration's `|Δx|∞` and the step's `|q|∞` were a fifth of
/// the 64-element cantilever's step function at h = 1e-4 s). A maximum is exact, so the
/// grouping does not change the result.
#[inline]
pub fn max_abs_lanes(x: &[Real]) -> Real {
    let keep = |m: Lanes, x: &[Real; 4]| {
        let x = Lanes::new(*x).abs();
        x.simd_gt(m).select(x, m)
    };
    let (x16, rest) = x.as_chunks::<16>();
    let (x4, tail) = rest.as_chunks::<4>();
    let mut m = [Lanes::ZERO; 4];
    for x in x16 {
        for (m, x) in m.iter_mut().zip(x.as_chunks::<4>().0) {
            *m = keep(*m, x);
        }
    }
    m[0] = x4.iter().fold(m[0], keep);
    let tail = tail.iter().fold(0.0, |m, x| larger(m, x.abs()));
    m.iter().flat_map(|m| m.to_array()).fold(tail, larger)
}

/// `Σ_i a_i b_i` over two slices of one length, summed in four independent lanes (lane `k`
/// takes `i ≡ k mod 4`), added `(l0 + l1) + (l2 + l3)` and then the tail, in that fixed order:
/// a single running sum is a chain of dependent additions (the contact power over a cloud's
/// spheres runs every step and was as long as that chain, 7 % of a 1,000-sphere step). The
/// same bits for given slices, but not those of a sequential sum. The fours are read as
/// arrays into one vector register each, not by index: an index into a captured slice kept
/// four bounds checks a four and the lanes scalar (the contact power over a 1,000-sphere cloud
/// twice as long).
#[inline]
pub fn dot_lanes(a: &[Real], b: &[Real]) -> Real {
    assert_eq!(a.len(), b.len(), "slices of one length");
    let ((a4, a_tail), (b4, b_tail)) = (a.as_chunks::<4>(), b.as_chunks::<4>());
    let s = (a4.iter().zip(b4))
        .fold(Lanes::ZERO, |s, (a, b)| s + Lanes::new(*a) * Lanes::new(*b))
        .to_array();
    let tail = a_tail.iter().zip(b_tail).fold(0.0, |t, (a, b)| t + a * b);
    ((s[0] + s[1]) + (s[2] + s[3])) + tail
}

/// [`max_lanes`] of `f(a_i, b_i)` over two slices of one length, read as whole fours
/// (arrays), not by index, so the loop has no bounds checks (the tunnelling watch over a
/// 1,000-sphere cloud's velocities −35 %).
#[inline]
pub fn max_lanes_zip<A, B>(a: &[A], b: &[B], f: impl Fn(&A, &B) -> Real) -> Real {
    assert_eq!(a.len(), b.len(), "slices of one length");
    let ((a4, a_tail), (b4, b_tail)) = (a.as_chunks::<4>(), b.as_chunks::<4>());
    let mut m = [0.0; 4];
    for (a, b) in a4.iter().zip(b4) {
        for (k, m) in m.iter_mut().enumerate() {
            *m = larger(*m, f(&a[k], &b[k]));
        }
    }
    let tail = a_tail
        .iter()
        .zip(b_tail)
        .fold(0.0, |t, (a, b)| larger(t, f(a, b)));
    m.iter().fold(tail, |a, &v| larger(a, v))
}

/// The larger of a running maximum `m` and a value `v`, `m` if `v` is NaN (as `f64::max`).
#[inline]
fn larger(m: Real, v: Real) -> Real {
    if v > m { v } else { m }
}

/// `op`-folds from 0 of `f(i)` over `0..n`: of the whole fours in four lanes (lane `k` takes
/// `i ≡ k mod 4`), and of the tail apart. The loop of [`max_lanes`].
#[inline]
fn fold_lanes(
    n: usize,
    f: impl Fn(usize) -> Real,
    op: impl Fn(Real, Real) -> Real,
) -> ([Real; 4], Real) {
    let mut lanes = [0.0; 4];
    let whole = n / 4 * 4;
    for i in (0..whole).step_by(4) {
        for (k, lane) in lanes.iter_mut().enumerate() {
            *lane = op(*lane, f(i + k));
        }
    }
    let tail = (whole..n).fold(0.0, |a, i| op(a, f(i)));
    (lanes, tail)
}

/// `s I₃`.
#[inline]
pub fn scaled_identity(s: Real) -> Mat3 {
    Mat3::from_diagonal(Vec3::splat(s))
}

/// Quadrature points on `[0, 1]` and their weights (summing to 1): Gauss–Legendre unless
/// named otherwise.
#[derive(Debug, Clone, Copy)]
pub struct Gauss<const N: usize> {
    /// Abscissae in `[0, 1]`.
    pub points: [Real; N],
    /// Weights; they sum to 1.
    pub weights: [Real; N],
}

/// 3 Gauss–Lobatto points (the ends and the middle, Simpson's weights): exact for polynomials
/// of degree 3 (the axial rule [`crate::ancf::AxialIntegration::Lobatto`]).
pub const LOBATTO3: Gauss<3> = Gauss {
    points: [0.0, 0.5, 1.0],
    weights: [1.0 / 6.0, 4.0 / 6.0, 1.0 / 6.0],
};

/// 4 points: exact for polynomials of degree 7 (the mass matrix, degree 6).
pub const GAUSS4: Gauss<4> = {
    let a = 0.339_981_043_584_856_3;
    let b = 0.861_136_311_594_052_6;
    let wa = 0.652_145_154_862_546_1;
    let wb = 0.347_854_845_137_453_9;
    Gauss {
        points: [
            0.5 * (1.0 - b),
            0.5 * (1.0 - a),
            0.5 * (1.0 + a),
            0.5 * (1.0 + b),
        ],
        weights: [0.5 * wb, 0.5 * wa, 0.5 * wa, 0.5 * wb],
    }
};

/// 5 points: exact for polynomials of degree 9 (the axial energy `ε²`, degree 8).
pub const GAUSS5: Gauss<5> = {
    let a = 0.538_469_310_105_683_1;
    let b = 0.906_179_845_938_664;
    let w0 = 0.568_888_888_888_888_9;
    let wa = 0.478_628_670_499_366_5;
    let wb = 0.236_926_885_056_189_1;
    Gauss {
        points: [
            0.5 * (1.0 - b),
            0.5 * (1.0 - a),
            0.5,
            0.5 * (1.0 + a),
            0.5 * (1.0 + b),
        ],
        weights: [0.5 * wb, 0.5 * wa, 0.5 * w0, 0.5 * wa, 0.5 * wb],
    }
};

#[cfg(test)]
mod tests {
    use super::*;

    fn integrate<const N: usize>(g: &Gauss<N>, f: impl Fn(Real) -> Real) -> Real {
        g.points.iter().zip(g.weights).map(|(&x, w)| w * f(x)).sum()
    }

    #[test]
    fn gauss_rules_are_exact_to_their_degree() {
        for k in 0..=9 {
            let exact = 1.0 / (k as Real + 1.0);
            let i5 = integrate(&GAUSS5, |x| x.powi(k));
            assert!((i5 - exact).abs() < 1e-15, "5-point, degree {k}");
            if k <= 7 {
                let i4 = integrate(&GAUSS4, |x| x.powi(k));
                assert!((i4 - exact).abs() < 1e-15, "4-point, degree {k}");
            }
            if k <= 3 {
                let l3 = integrate(&LOBATTO3, |x| x.powi(k));
                assert!((l3 - exact).abs() < 1e-15, "3-point Lobatto, degree {k}");
            }
        }
    }

    /// The lane sum adds every term once (integers: exact for every length and tail) in its
    /// stated grouping: with `1e16` in lane 0 and `1` in lanes 1–3, `(1e16 + 1) + (1 + 1)` loses
    /// the first 1 (a sequential sum loses all three), which fails if the grouping changes. The
    /// lane maxima see every entry, the tail's too, and skip a NaN.
    #[test]
    fn lane_reductions_take_every_term_once_in_their_order() {
        let ones = [1.0; 13];
        for n in 0..=13 {
            let x: Vec<Real> = (1..=n).map(|i| i as Real).collect();
            let s = dot_lanes(&x, &ones[..n]);
            assert_eq!(s, (n * (n + 1) / 2) as Real, "n = {n}");
        }
        let big = [1e16, 1.0, 1.0, 1.0];
        assert_eq!(dot_lanes(&big, &ones[..4]), 1e16 + 2.0);
        assert_eq!(big.iter().sum::<Real>(), 1e16);
        let x = [1.0, 5.0, 2.0, 0.5, 3.0, 7.0];
        assert_eq!(max_lanes(5, |i| x[i]), 5.0);
        assert_eq!(max_lanes_zip(&x, &ones[..6], |x, one| x * one), 7.0);
        assert_eq!(max_lanes_zip(&x[..5], &ones[..5], |x, _| *x), 5.0);
        let signed = [1.0, -5.0, Real::NAN, 0.5, 3.0, -7.0];
        assert_eq!(max_abs_lanes(&signed), 7.0);
        assert_eq!(max_abs_lanes(&signed[..5]), 5.0);
        assert_eq!(max_abs_lanes(&[]), 0.0);
        // Every position of a 16-, 4- and 1-wide part of 23 entries is seen.
        for at in 0..23 {
            let mut x = [-1.0; 23];
            x[at] = -9.0;
            assert_eq!(max_abs_lanes(&x), 9.0, "at {at}");
        }
    }
}
