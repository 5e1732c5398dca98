//! Regularized Coulomb friction of a contact (docs/theory.md §4.3), thread–sphere and
//! sphere–sphere alike.
//!
//! A contact of stiffness `k` and gap `g < 0` presses with the normal force `N = −k g` along
//! its normal `n` (from the second body to the first: the sphere to the thread point, sphere
//! `b` to sphere `a`). With the relative velocity `Δv = v₁ − v₂` at the contact and its slip
//! `w = P Δv`, `P = I − n nᵀ`, the first body feels
//!
//! ```text
//! F = −f,   f = μ N w / s,   s = √(|w|² + ε²)
//! ```
//!
//! and the second `+f`: Coulomb's `|F| = μ N` against the slip once `|w| ≫ ε`, a viscous
//! `μ N/ε` below it (the regularization that makes the force a smooth function of the state,
//! so that it has a Jacobian for implicit Newton; a sphere on a slope creeps at `~ε` where
//! Coulomb's would stick). It dissipates `f·w = μ N |w|²/s ≥ 0`. The spheres carry no spin:
//! their slip is their centres' relative motion, so a sphere slides and never rolls.
//!
//! Its derivatives, with `ġ = n·Δv` and `u = x₁ − x₂` the relative position (`d = |u|`):
//!
//! ```text
//! ∂f/∂Δv = T = (μ N/s) (P − w wᵀ/s²)                          (symmetric: P w = w)
//! ∂f/∂u  = −(μ k/s) w nᵀ − (1/d) (ġ T + (μ N/s) n wᵀ)        (N = −k g, ∂n/∂u = P/d)
//! ```
//!
//! A contact point `x = Σ S_k e_k` weighs them with its shape functions like the spring.

use snare_engine::math::outer;
use snare_engine::{Mat3, Real, Vec3};

/// The friction law of every contact: `μ` and the regularizing slip velocity `ε` (m/s).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Friction {
    /// The coefficient `μ` (> 0).
    pub mu: Real,
    /// The slip velocity `ε` (m/s, > 0).
    pub slip: Real,
}

/// One contact's friction at a state.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Slip {
    /// The resistance `f` (N): the residual's share of the first body (the physical force on
    /// it is `−f`).
    pub resistance: Vec3,
    /// The power it dissipates, `f·w` (W, ≥ 0).
    pub dissipation: Real,
    /// `N` (N), `w` and `s` (m/s), kept for the derivatives.
    normal_force: Real,
    slip: Vec3,
    s: Real,
}

impl Friction {
    /// The friction of a contact of stiffness `k` (N/m), gap `gap` (< 0) and normal `n`,
    /// whose bodies move apart at `dv`.
    pub fn slip(&self, k: Real, gap: Real, n: Vec3, dv: Vec3) -> Slip {
        let normal_force = -k * gap;
        let w = dv - n * n.dot(dv);
        let s = (w.length_squared() + self.slip * self.slip).sqrt();
        let resistance = w * (self.mu * normal_force / s);
        Slip {
            resistance,
            dissipation: resistance.dot(w),
            normal_force,
            slip: w,
            s,
        }
    }

    /// `(∂f/∂Δv, ∂f/∂u)` of `slip`, a contact of stiffness `k` with normal `n` at centre
    /// distance `d` whose bodies move apart at `dv` (module docs).
    pub fn jacobians(&self, slip: &Slip, k: Real, n: Vec3, d: Real, dv: Vec3) -> (Mat3, Mat3) {
        let (w, s) = (slip.slip, slip.s);
        let a = self.mu * slip.normal_force / s;
        let t = (Mat3::IDENTITY - outer(n, n) - outer(w, w) / (s * s)) * a;
        let rate = n.dot(dv);
        let u = outer(w, n) * (-self.mu * k / s) - (t * rate + outer(n, w) * a) / d;
        (t, u)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Both derivatives against central differences of the resistance, at a slip of the order
    /// of `ε` (where the law bends most) and far above it.
    #[test]
    fn jacobians_match_finite_differences() {
        let law = Friction { mu: 0.4, slip: 0.3 };
        let k = 2e3;
        let reach = 0.25;
        let f = |u: Vec3, dv: Vec3| {
            let d = u.length();
            law.slip(k, d - reach, u / d, dv).resistance
        };
        for (u, dv) in [
            (Vec3::new(0.1, 0.05, 0.2), Vec3::new(0.2, -0.1, 0.3)),
            (Vec3::new(-0.15, 0.1, 0.05), Vec3::new(5.0, 2.0, -3.0)),
        ] {
            let d = u.length();
            let n = u / d;
            let slip = law.slip(k, d - reach, n, dv);
            let (jv, ju) = law.jacobians(&slip, k, n, d, dv);
            let h = 1e-6;
            for j in 0..3 {
                let mut e = Vec3::ZERO;
                e[j] = h;
                let fd_v = (f(u, dv + e) - f(u, dv - e)) / (2.0 * h);
                let fd_u = (f(u + e, dv) - f(u - e, dv)) / (2.0 * h);
                let scale = slip.resistance.length() / slip.s.min(d);
                assert!((fd_v - jv.col(j)).length() < 1e-7 * scale, "∂f/∂Δv col {j}");
                assert!((fd_u - ju.col(j)).length() < 1e-7 * scale, "∂f/∂u col {j}");
            }
        }
    }
}
