//! The law of a massless line held by a winch or a reel at a capped tension: the closing
//! drawstring's ([`crate::drawstring`]) and the tether's ([`crate::tether`]).
//!
//! A line of rest length `ℓ` (the length paid out) and stiffness `EA`, stretched to `L`, is
//! tension-only and elastic until its tension reaches the cap `P` that its winch or brake holds;
//! past that the winch gives line at `P` (the line slides):
//!
//! ```text
//! T(L) = clamp(EA (L − ℓ)/ℓ, 0, P)
//! U(L) = ∫_ℓ^L T dL = EA (L − ℓ)²/(2 ℓ)                    ℓ < L ≤ L*
//!                   = P² ℓ/(2 EA) + P (L − L*)              L > L*,   L* = ℓ (1 + P/EA)
//! ```
//!
//! `U` is the potential of line and winch together (a winch holding a constant tension is a
//! constant-force spring). It depends on the cap and on the rest length too, and the work done
//! on the line at fixed ends when either changes is the matching derivative:
//!
//! ```text
//! ∂U/∂P = (L − L*)₊
//! ∂U/∂ℓ = −T (1 + ε/2),   ε = (L − ℓ)/ℓ on the elastic branch, P/EA on the sliding one
//! ```
//!
//! (`T (1 + ε)` is the tension's work on the line that crosses the reel, per unit of rest
//! length; `T ε/2` of it is the strain energy that line carries away.)

use crate::math::Real;

/// A line's state at one length.
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct LineLaw {
    /// Tension `T` (N).
    pub tension: Real,
    /// Potential `U` of line and winch (J).
    pub energy: Real,
    /// `dT/dL` (N/m): `EA/ℓ` on the elastic branch, else 0.
    pub stiffness: Real,
    /// `∂U/∂P` (m).
    pub per_cap: Real,
    /// `∂U/∂ℓ` (N).
    pub per_rest: Real,
}

/// The law at length `length` for stiffness `ea`, rest length `rest` and cap `cap`
/// (`Real::INFINITY`: a line that never slides).
pub fn law(ea: Real, rest: Real, cap: Real, length: Real) -> LineLaw {
    let stretch = length - rest;
    if stretch <= 0.0 {
        return LineLaw::default();
    }
    let elastic = ea * stretch / rest;
    if elastic < cap {
        LineLaw {
            tension: elastic,
            energy: 0.5 * elastic * stretch,
            stiffness: ea / rest,
            per_cap: 0.0,
            per_rest: -elastic * (1.0 + 0.5 * stretch / rest),
        }
    } else {
        let strain = cap / ea;
        let taut = rest * (1.0 + strain);
        LineLaw {
            tension: cap,
            energy: 0.5 * cap * cap * rest / ea + cap * (length - taut),
            stiffness: 0.0,
            per_cap: length - taut,
            per_rest: -cap * (1.0 + 0.5 * strain),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// `T = ∂U/∂L`, `dT/dL`, `∂U/∂P` and `∂U/∂ℓ` against central differences on both branches,
    /// and the branches meet.
    #[test]
    fn derivatives_match_finite_differences() {
        let (ea, rest, cap) = (400.0, 2.0, 30.0);
        let taut = rest * (1.0 + cap / ea);
        for length in [2.05, 2.3] {
            let s = law(ea, rest, cap, length);
            assert!(length < taut || s.tension == cap);
            let h = 1e-6;
            let d = |f: &dyn Fn(Real) -> LineLaw, pick: fn(LineLaw) -> Real| {
                (pick(f(h)) - pick(f(-h))) / (2.0 * h)
            };
            let by_length = |e: Real| law(ea, rest, cap, length + e);
            let by_cap = |e: Real| law(ea, rest, cap + e, length);
            let by_rest = |e: Real| law(ea, rest + e, cap, length);
            assert!((d(&by_length, |l| l.energy) - s.tension).abs() < 1e-6);
            assert!((d(&by_length, |l| l.tension) - s.stiffness).abs() < 1e-4);
            assert!((d(&by_cap, |l| l.energy) - s.per_cap).abs() < 1e-6);
            assert!((d(&by_rest, |l| l.energy) - s.per_rest).abs() < 1e-5);
        }
        let (below, above) = (
            law(ea, rest, cap, taut - 1e-9),
            law(ea, rest, cap, taut + 1e-9),
        );
        assert!((below.tension - above.tension).abs() < 1e-6);
        assert!((below.energy - above.energy).abs() < 1e-7);
        assert!((below.per_rest - above.per_rest).abs() < 1e-6);
        assert_eq!(law(ea, rest, cap, 1.9), LineLaw::default());
        let locked = law(ea, rest, Real::INFINITY, 2.3);
        assert!((locked.tension - ea * 0.3 / rest).abs() < 1e-9 && locked.per_cap == 0.0);
    }
}
