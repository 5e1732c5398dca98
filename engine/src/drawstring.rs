//! The closing drawstring (docs/closing.md): a string that runs round a closed loop of rings
//! (a net's edge knots, or nodes the scene names), pulled in by a winch, so the net's mouth
//! closes round what it caught.
//!
//! The rings are frictionless and the string massless, so it runs straight from ring to ring
//! and carries one tension `T` all round. With ring positions `x_0 … x_{n−1}` (cyclic), its
//! length and the length's gradient are
//!
//! ```text
//! L = Σ_k ℓ_k,  ℓ_k = |x_{k+1} − x_k|,  e_k = (x_{k+1} − x_k)/ℓ_k,
//! g_k = ∂L/∂x_k = e_{k−1} − e_k
//! ```
//!
//! The winch pulls with `P(t)`, rising linearly from 0 at `start` to `pull` over `ramp`, and
//! holds the string at that tension while it reels in, until the string is reeled in to its
//! `closed_length` `L_c`; from there the string is elastic (stiffness `EA`) and tension-only:
//!
//! ```text
//! T(L) = clamp(EA (L − L_c)/L_c, 0, P)
//! U(L, P) = ∫_{L_c}^{L} T dL = EA (L − L_c)²/(2 L_c)              L_c < L ≤ L*
//!                            = P² L_c/(2 EA) + P (L − L*)          L > L*,   L* = L_c (1 + P/EA)
//! ```
//!
//! `U` is the potential of the string and the winch together (a winch holding a constant
//! tension is a constant-force spring), so the force on ring `k` is `−T g_k` (the residual
//! `r_k = T g_k`), and the tangent
//!
//! ```text
//! ∂r_k/∂x_m = (dT/dL) g_k g_mᵀ + T Σ_segments (±)(I − e eᵀ)/ℓ
//! ```
//!
//! with `dT/dL = EA/L_c` on the elastic branch and 0 elsewhere; each segment `k` adds
//! `T (I − e_k e_kᵀ)/ℓ_k` to the blocks `(k, k)` and `(k+1, k+1)` and subtracts it from
//! `(k, k+1)` and `(k+1, k)` (a spring's transverse term). The first term couples every pair of
//! rings: one tension is shared round the loop. While the pull rises, the potential changes at
//! fixed positions: the winch's work is `∫ (∂U/∂P) dP = ∫ (L − L*)₊ dP`, which the energy audit
//! credits to it (by the trapezoidal rule in `P`, so the kinks of `P(t)` where the ramp starts
//! and ends fall inside no interval). In a static solve the pull is the full `pull` times the
//! load factor.

use crate::line;
use crate::math::{Mat3, Real, Vec3, outer};

/// The drawstring's string and winch.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Drawstring {
    /// Axial stiffness `EA` of the string (N).
    pub ea: Real,
    /// The string's length when reeled in completely, `L_c` (m).
    pub closed_length: Real,
    /// The winch's full pull (N).
    pub pull: Real,
    /// When the winch starts (s).
    pub start: Real,
    /// How long the pull takes to rise from 0 to `pull` (s); 0: at once.
    pub ramp: Real,
}

/// The string's state at one configuration.
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct DrawstringState {
    /// Length `L` round the rings (m).
    pub length: Real,
    /// Tension `T` (N).
    pub tension: Real,
    /// Potential `U` of string and winch (J).
    pub energy: Real,
    /// `dT/dL` (N/m): `EA/L_c` on the elastic branch, else 0.
    pub stiffness: Real,
    /// The winch's pull `P` (N).
    pub pull: Real,
    /// `∂U/∂P = (L − L*)₊` (m): the winch's work is `∫ (∂U/∂P) dP`.
    pub work_per_pull: Real,
}

impl Drawstring {
    /// The pull `P(t)` (N) times the load factor `lambda`.
    pub fn pull_at(&self, t: Real, lambda: Real) -> Real {
        lambda * self.pull * self.rise(t)
    }

    /// The fraction of the full pull reached at `t`, in `[0, 1]`.
    fn rise(&self, t: Real) -> Real {
        if t < self.start {
            0.0
        } else if self.ramp > 0.0 {
            ((t - self.start) / self.ramp).min(1.0)
        } else {
            1.0
        }
    }

    /// Tension, potential, `dT/dL` and `∂U/∂P` at length `length` under pull `p`
    /// ([`crate::line::law`] at rest length `L_c` and cap `P`).
    pub fn law(&self, length: Real, p: Real) -> (Real, Real, Real, Real) {
        let l = line::law(self.ea, self.closed_length, p, length);
        (l.tension, l.energy, l.stiffness, l.per_cap)
    }

    /// The state of the string through the rings at `x` (in loop order) at time `t` and load
    /// factor `lambda`, with each ring's length gradient `g_k` into `g` (resized).
    pub fn evaluate(
        &self,
        x: &[Vec3],
        t: Real,
        lambda: Real,
        g: &mut Vec<Vec3>,
    ) -> DrawstringState {
        let n = x.len();
        g.clear();
        g.resize(n, Vec3::ZERO);
        let mut length = 0.0;
        for k in 0..n {
            let next = (k + 1) % n;
            let d = x[next] - x[k];
            let l = d.length();
            length += l;
            // Two rings at one point: no direction, no force from that segment.
            if l > 0.0 {
                let e = d / l;
                g[next] += e;
                g[k] -= e;
            }
        }
        let pull = self.pull_at(t, lambda);
        let (tension, energy, stiffness, work_per_pull) = self.law(length, pull);
        DrawstringState {
            length,
            tension,
            energy,
            stiffness,
            pull,
            work_per_pull,
        }
    }

    /// The tangent `∂r/∂x` of [`Drawstring::evaluate`]'s residual `r_k = T g_k`, block by
    /// block: `add(k, m, K_km)` for ring indices `k`, `m` (several calls may name one pair).
    pub fn stiffness_blocks(
        &self,
        x: &[Vec3],
        s: &DrawstringState,
        g: &[Vec3],
        mut add: impl FnMut(usize, usize, Mat3),
    ) {
        let n = x.len();
        if s.stiffness > 0.0 {
            for k in 0..n {
                for m in 0..n {
                    add(k, m, outer(g[k], g[m]) * s.stiffness);
                }
            }
        }
        if s.tension > 0.0 {
            for k in 0..n {
                let next = (k + 1) % n;
                let d = x[next] - x[k];
                let l = d.length();
                if l > 0.0 {
                    let e = d / l;
                    let b = (Mat3::IDENTITY - outer(e, e)) * (s.tension / l);
                    add(k, k, b);
                    add(next, next, b);
                    add(k, next, -b);
                    add(next, k, -b);
                }
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn string() -> Drawstring {
        Drawstring {
            ea: 400.0,
            closed_length: 2.0,
            pull: 30.0,
            start: 0.1,
            ramp: 0.2,
        }
    }

    /// A skew loop of five rings (not planar, uneven segments).
    fn rings(scale: Real) -> Vec<Vec3> {
        (0..5)
            .map(|k| {
                let a = k as Real * 1.3;
                Vec3::new(a.cos(), a.sin(), 0.3 * (2.0 * a).sin()) * scale * (1.0 + 0.1 * k as Real)
            })
            .collect()
    }

    /// The residual derives from the potential, and the tangent from the residual, on every
    /// branch: sliding at the full pull, elastic, while the pull rises, and slack.
    #[test]
    fn forces_and_tangent_match_finite_differences() {
        let d = string();
        // Lengths ≈ 7.6 × scale: scale 0.4 is sliding at 30 N (L* = 2.15), 0.275 elastic.
        for (scale, t, branch) in [
            (0.4, 1.0, "sliding"),
            (0.275, 1.0, "elastic"),
            (0.4, 0.2, "rising"),
            (0.2, 1.0, "slack"),
        ] {
            let x = rings(scale);
            let mut g = vec![];
            let s = d.evaluate(&x, t, 1.0, &mut g);
            match branch {
                "sliding" => assert!(s.tension == 30.0 && s.stiffness == 0.0),
                "elastic" => assert!(s.tension > 0.0 && s.tension < 30.0 && s.stiffness > 0.0),
                "rising" => assert!(s.work_per_pull > 0.0 && (s.tension - 15.0).abs() < 1e-12),
                _ => assert_eq!(s.tension, 0.0),
            }
            let mut k = vec![Mat3::ZERO; 25];
            d.stiffness_blocks(&x, &s, &g, |a, b, m| k[5 * a + b] += m);
            let h = 1e-7;
            for m in 0..5 {
                for c in 0..3 {
                    let moved = |sign: Real| {
                        let mut y = x.clone();
                        y[m][c] += sign * h;
                        let mut gy = vec![];
                        let sy = d.evaluate(&y, t, 1.0, &mut gy);
                        (
                            sy.energy,
                            gy.iter().map(|v| *v * sy.tension).collect::<Vec<_>>(),
                        )
                    };
                    let ((up, rp), (down, rm)) = (moved(1.0), moved(-1.0));
                    // r = ∂U/∂x.
                    let du = (up - down) / (2.0 * h);
                    assert!((du - s.tension * g[m][c]).abs() < 1e-6, "{branch}: {du}");
                    // K_km column c = ∂r_k/∂x_mc.
                    for kk in 0..5 {
                        let fd = (rp[kk] - rm[kk]) / (2.0 * h);
                        let an = k[5 * kk + m].col(c);
                        assert!((fd - an).length() < 1e-5, "{branch}: {fd} vs {an}");
                    }
                }
            }
        }
    }

    /// `∂U/∂P` against a difference in the pull at fixed rings; the pull rises from `start`
    /// over `ramp` and holds.
    #[test]
    fn work_per_pull_is_the_potentials_derivative() {
        let d = string();
        let x = rings(0.4);
        let mut g = vec![];
        let s = d.evaluate(&x, 0.17, 1.0, &mut g);
        let h = 1e-6;
        let du = (d.law(s.length, s.pull + h).1 - d.law(s.length, s.pull - h).1) / (2.0 * h);
        assert!((du - s.work_per_pull).abs() < 1e-6 && s.work_per_pull > 0.0);
        assert!((s.pull - 30.0 * 0.35).abs() < 1e-12);
        assert_eq!(d.evaluate(&x, 0.05, 1.0, &mut g).pull, 0.0);
        assert_eq!(d.evaluate(&x, 0.5, 1.0, &mut g).pull, 30.0);
    }

    /// The tension is continuous where the elastic branch meets the pull, and the potential
    /// with it.
    #[test]
    fn the_branches_meet() {
        let d = string();
        let taut = d.closed_length * (1.0 + d.pull / d.ea);
        let (below, above) = (d.law(taut - 1e-9, d.pull), d.law(taut + 1e-9, d.pull));
        assert!((below.0 - above.0).abs() < 1e-6 && (below.1 - above.1).abs() < 1e-7);
    }
}
