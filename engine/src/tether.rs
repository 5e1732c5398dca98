//! The main tether (docs/tether.md): a massless line from the chaser to a knot of the net,
//! paid out by a reel that a motor drives at a set rate and a brake holds.
//!
//! With the chaser at `x_a` and the knot at `x_b`, `L = |x_b − x_a|`, `e = (x_b − x_a)/L`. The
//! line's rest length is what the reel has paid out, `ℓ(t) = ℓ_m(t) + s`: the motor's part
//! `ℓ_m(t) = ℓ_0 + rate (t − start)₊` and the brake's slip `s ≥ 0`, which only grows. The
//! tension is the capped law of [`crate::line`] with the brake's tension `P` as the cap: the
//! line is elastic while `EA (L − ℓ)/ℓ < P`, and past that the reel turns against its brake and
//! gives line at `P`. The force on the knot is `−T e` (residual `+T e`), on the chaser `+T e`, and
//! the tangent is a spring's, `∂(T e)/∂x_b = (dT/dL) e eᵀ + (T/L)(I − e eᵀ)`.
//!
//! The slip is a history variable: within a step the rest length is held (`s_n`), so the
//! force is the capped law's at `ℓ_n`; after an accepted step the slip takes up what the line
//! slid, `ℓ_{n+1} = max(ℓ_n, L/(1 + P/EA))` ([`Tether::slip`]), which leaves the tension at `L`
//! unchanged (`P`) and lowers the potential by exactly the energy the brake dissipated,
//! `ΔD = U(L, ℓ_n) − U(L, ℓ_{n+1}) = P (1 + P/(2EA)) Δℓ`. The motor's work at fixed ends is
//! `∫ (∂U/∂ℓ) dℓ_m`, which the energy audit credits (by the trapezoidal rule in `ℓ_m`).

use crate::line::{self, LineLaw};
use crate::math::{Mat3, Real, Vec3, outer};

/// The tether's line and reel.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Tether {
    /// Axial stiffness `EA` of the line (N).
    pub ea: Real,
    /// The length paid out at the start, `ℓ_0` (m).
    pub paid_out: Real,
    /// The brake's tension `P` (N): the reel gives line above it; `Real::INFINITY`: a reel that
    /// never slips.
    pub brake: Real,
    /// The motor's rate (m/s, > 0 paying out, < 0 reeling in) from `start`.
    pub rate: Real,
    /// When the motor starts (s).
    pub start: Real,
}

/// The tether at one configuration.
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct TetherState {
    /// Length `L` from chaser to knot (m).
    pub length: Real,
    /// Rest length `ℓ` paid out (m).
    pub rest: Real,
    /// The line's law at `L`.
    pub law: LineLaw,
    /// `r_b = T e` (N): the residual on the knot (`−r_b` on the chaser).
    pub force: Vec3,
    /// `∂r_b/∂x_b` (N/m) (`= K_aa = −K_ab`).
    pub stiffness: Mat3,
}

impl Tether {
    /// The motor's part of the rest length at `t`, `ℓ_m(t)` (m).
    pub fn motor_length(&self, t: Real) -> Real {
        self.paid_out + self.rate * (t - self.start).max(0.0)
    }

    /// The state with the chaser at `xa`, the knot at `xb`, at time `t` after the brake's slip
    /// `slip`.
    pub fn evaluate(&self, xa: Vec3, xb: Vec3, t: Real, slip: Real) -> TetherState {
        let d = xb - xa;
        let length = d.length();
        let rest = self.motor_length(t) + slip;
        let law = line::law(self.ea, rest, self.brake, length);
        // Chaser and knot at one point: no direction, no force.
        if length == 0.0 || law.tension == 0.0 {
            return TetherState {
                length,
                rest,
                law,
                ..Default::default()
            };
        }
        let e = d / length;
        let across = Mat3::IDENTITY - outer(e, e);
        TetherState {
            length,
            rest,
            law,
            force: e * law.tension,
            stiffness: outer(e, e) * law.stiffness + across * (law.tension / length),
        }
    }

    /// The slip after a step that ended at length `length` with rest length `rest`: the new
    /// slip increment `Δℓ ≥ 0` and the energy the brake dissipated over it (J).
    pub fn slip(&self, length: Real, rest: Real) -> (Real, Real) {
        let held = length / (1.0 + self.brake / self.ea);
        if held <= rest {
            return (0.0, 0.0);
        }
        let before = line::law(self.ea, rest, self.brake, length).energy;
        let after = line::law(self.ea, held, self.brake, length).energy;
        (held - rest, before - after)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn tether() -> Tether {
        Tether {
            ea: 2e3,
            paid_out: 3.0,
            brake: 40.0,
            rate: -0.5,
            start: 0.2,
        }
    }

    /// The residual derives from the potential and the tangent from the residual, elastic and
    /// sliding.
    #[test]
    fn force_and_tangent_match_finite_differences() {
        let t = tether();
        let xa = Vec3::new(0.1, -0.2, 0.3);
        // The rest length at 0.6 s is 3 − 0.5 × 0.4 + 0.1 = 2.9 m, taut from 2.9 m and sliding
        // from L* = 2.9 × 1.02 = 2.958 m.
        let along = Vec3::new(0.4, 0.8, 0.3).normalize();
        for (length, sliding) in [(2.93, false), (3.2, true)] {
            let xb = xa + along * length;
            let s = t.evaluate(xa, xb, 0.6, 0.1);
            assert!(s.law.tension > 0.0 && (s.law.tension == t.brake) == sliding);
            let h = 1e-7;
            for c in 0..3 {
                let mut e = Vec3::ZERO;
                e[c] = h;
                let (up, down) = (
                    t.evaluate(xa, xb + e, 0.6, 0.1),
                    t.evaluate(xa, xb - e, 0.6, 0.1),
                );
                assert!(((up.law.energy - down.law.energy) / (2.0 * h) - s.force[c]).abs() < 1e-6);
                let fd = (up.force - down.force) / (2.0 * h);
                assert!(
                    (fd - s.stiffness.col(c)).length() < 1e-5,
                    "{fd} vs {}",
                    s.stiffness.col(c)
                );
            }
        }
    }

    /// The slip keeps the tension and lowers the potential by `P (1 + P/(2EA)) Δℓ`, the brake's
    /// dissipation; a line below the brake's tension does not slip.
    #[test]
    fn slip_dissipates_the_brakes_work() {
        let t = tether();
        let (length, rest) = (3.5, 3.2);
        let before = line::law(t.ea, rest, t.brake, length);
        assert_eq!(before.tension, t.brake);
        let (ds, released) = t.slip(length, rest);
        let after = line::law(t.ea, rest + ds, t.brake, length);
        assert!((after.tension - t.brake).abs() < 1e-9);
        let work = t.brake * (1.0 + t.brake / (2.0 * t.ea)) * ds;
        assert!(ds > 0.0 && (released - work).abs() < 1e-12 * work.max(1.0));
        assert!((before.energy - after.energy - released).abs() < 1e-12);
        assert_eq!(t.slip(3.21, 3.2), (0.0, 0.0));
        let locked = Tether {
            brake: Real::INFINITY,
            ..t
        };
        assert_eq!(locked.slip(length, rest), (0.0, 0.0));
    }

    /// The motor pays out (or reels in) from `start` at its rate.
    #[test]
    fn the_motor_runs_from_its_start() {
        let t = tether();
        assert_eq!(t.motor_length(0.1), 3.0);
        assert!((t.motor_length(1.2) - 2.5).abs() < 1e-15);
    }
}
