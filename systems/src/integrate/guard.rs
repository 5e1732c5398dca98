//! Blow-up detection: a run that goes non-finite or gains energy it cannot have is stopped with a
//! diagnosis (when, where, why) instead of writing garbage.
//!
//! Without contact the only energy sources are the potentials the assembler reports and the
//! work put in from outside (the drawstring's winch, the tether's reel, the corner units), so
//! the total `E = T + U` less that work (and plus what the tether's brake took out) of an
//! undamped run is
//! conserved up to the integrator's error and a damped run only loses energy. An explicit step above `2/ω_max` amplifies round-off in the highest mode by
//! `|λ| > 1` per step: within a few dozen steps that noise dominates `T + U_strain`. The guard
//! therefore stops a run once `E − E₀` exceeds [`EnergyGuard::growth_limit`] (default 0.5) times the
//! largest mechanical energy `T + U_strain` seen so far, with a floor of 1e-6 times the largest
//! potential magnitude so round-off of a large gravity potential never trips it. A healthy run
//! stays orders of magnitude below the limit (its integrator error is O(h²) relative).

use crate::assembly::Energies;
use snare_engine::ancf::{ElementResidual, element_forces};
use snare_engine::state::{SlotKind, State};
use snare_engine::{Real, Vec3};

/// Why a run was stopped.
#[derive(Debug, Clone, PartialEq)]
pub enum BlowUp {
    /// An energy (hence the state) is NaN or infinite.
    NonFinite,
    /// The total energy rose beyond the bound.
    EnergyGrowth {
        /// Initial total energy (J).
        initial: Real,
        /// Total energy now (J).
        now: Real,
        /// The mechanical energy scale it is compared with (J).
        scale: Real,
        /// The work put in from outside so far (the drawstring's winch, the tether's reel, the
        /// corner units) less the tether's brake's dissipation, taken off `now` (J).
        supplied: Real,
    },
}

impl std::fmt::Display for BlowUp {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            BlowUp::NonFinite => write!(f, "the state became non-finite"),
            BlowUp::EnergyGrowth {
                initial,
                now,
                scale,
                supplied,
            } if *supplied != 0.0 => write!(
                f,
                "the total energy less the {supplied:.6e} J the winch, reel and thrusters put in \
                 (net of the brake) grew \
                 from {initial:.6e} J to {now:.6e} J, more than half the mechanical energy scale \
                 {scale:.3e} J"
            ),
            BlowUp::EnergyGrowth {
                initial,
                now,
                scale,
                ..
            } => write!(
                f,
                "the total energy grew from {initial:.6e} J to {now:.6e} J, more than half the \
                 mechanical energy scale {scale:.3e} J (nothing in the scene supplies energy)"
            ),
        }
    }
}

/// Watches the energy balance of a run.
#[derive(Debug, Clone, serde::Serialize, serde::Deserialize)]
pub struct EnergyGuard {
    initial: Real,
    scale: Real,
    magnitude: Real,
    /// Allowed gain of total energy relative to the mechanical energy scale.
    pub growth_limit: Real,
}

/// `T + U_strain`, never below zero (the bending density of the `paper` law can round to
/// −1e-49 J on a straight thread).
fn mechanical(ke: Real, en: &Energies) -> Real {
    (ke + en.axial + en.bending).max(0.0)
}

/// How far above the round-off energy of `q` an energy scale is floored: a 1 m thread at rest
/// in 1,000 elements gained 5e-21 J (~0.5 of its round-off energy) and its audit 3e-22 J.
pub const ROUNDOFF_MARGIN: Real = 1e3;

/// Energy differences below this are round-off whatever the scene (J).
const ENERGY_FLOOR: Real = 1e-20;

fn magnitude(ke: Real, en: &Energies) -> Real {
    mechanical(ke, en) + en.gravity.abs() + en.load.abs()
}

impl EnergyGuard {
    /// Start from the initial kinetic energy and energies; the scale is at least `floor`, the
    /// energy a run's round-off can hold (at least [`ROUNDOFF_MARGIN`] times
    /// [`State::roundoff_energy`]), so a scene at rest is not stopped for round-off.
    pub fn new(ke: Real, en: &Energies, floor: Real) -> Self {
        EnergyGuard {
            initial: ke + en.potential(),
            scale: mechanical(ke, en).max(floor),
            magnitude: magnitude(ke, en),
            growth_limit: 0.5,
        }
    }

    /// Check the state with kinetic energy `ke` and energies `en`, after the work `supplied`
    /// from outside (the drawstring's winch, the tether's reel, the thrusters, less the brake:
    /// [`crate::metrics::audit::AuditState::supplied_work`]).
    pub fn check(&mut self, ke: Real, en: &Energies, supplied: Real) -> Result<(), BlowUp> {
        let now = ke + en.potential() - supplied;
        if !now.is_finite() || !en.max_tension.is_finite() {
            return Err(BlowUp::NonFinite);
        }
        // Energy put in from outside is energy the run holds.
        self.scale = self.scale.max(mechanical(ke, en)).max(supplied.abs());
        self.magnitude = self.magnitude.max(magnitude(ke, en));
        let bound = self.growth_limit * self.scale.max(1e-6 * self.magnitude).max(ENERGY_FLOOR);
        if now - self.initial > bound {
            return Err(BlowUp::EnergyGrowth {
                initial: self.initial,
                now,
                scale: self.scale,
                supplied,
            });
        }
        Ok(())
    }
}

/// Where a failing state is worst: the element with the largest (or a non-finite) strain
/// energy, the thread node and the sphere with the largest (or a non-finite) speed.
#[derive(Debug, Clone, PartialEq)]
pub struct Hotspot {
    /// Thread, element index along it, and that element's strain energy (J).
    pub element: Option<(usize, usize, Real)>,
    /// Thread, node index along it, position (m) and speed (m/s) of the fastest node.
    pub node: Option<(usize, usize, Vec3, Real)>,
    /// Number (the cloud's `id`), centre (m) and speed (m/s) of the fastest sphere.
    pub sphere: Option<(u64, Vec3, Real)>,
}

impl std::fmt::Display for Hotspot {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        let mut parts = vec![];
        if let Some((t, e, u)) = self.element {
            parts.push(format!(
                "worst element: thread {t} element {e} (strain energy {u:.3e} J)"
            ));
        }
        if let Some((t, n, x, s)) = self.node {
            parts.push(format!(
                "fastest node: thread {t} node {n} at {} m moving {s:.3e} m/s",
                position(x)
            ));
        }
        if let Some((id, x, s)) = self.sphere {
            parts.push(format!(
                "fastest sphere: id {id} at {} m moving {s:.3e} m/s",
                position(x)
            ));
        }
        if parts.is_empty() {
            return write!(f, "no element, node or sphere to blame");
        }
        write!(f, "{}", parts.join("; "))
    }
}

/// `(x, y, z)` to 0.1 mm, each coordinate from 1e5 m on in exponent form (a blown-up state
/// reaches 1e300: 300 digits in fixed form).
fn position(x: Vec3) -> String {
    let c = x.to_array().map(|c| {
        if c.abs() < 1e5 {
            format!("{c:.4}")
        } else {
            format!("{c:.4e}")
        }
    });
    format!("({}, {}, {})", c[0], c[1], c[2])
}

/// `a` is worse than `b`: NaN beats everything, then larger.
fn worse(a: Real, b: Real) -> bool {
    (a.is_nan() && !b.is_nan()) || a > b
}

/// Find the [`Hotspot`] of `st` (allocates: call it once, on failure).
pub fn hotspot(st: &State) -> Hotspot {
    let mut out = ElementResidual::default();
    let mut element: Option<(usize, usize, Real)> = None;
    let mut along = vec![0usize; st.thread_nodes.len()];
    for el in 0..st.elements.slots.len() {
        let kind = &st.element_kinds[st.elements.kind[el] as usize];
        let e = st.gather(&st.q, el);
        element_forces(&kind.cable, &e, None, &mut out, None);
        let u = out.axial_energy + out.bending_energy;
        let t = st.elements.thread[el] as usize;
        if element.is_none_or(|(_, _, w)| worse(u, w)) {
            element = Some((t, along[t], u));
        }
        along[t] += 1;
    }
    let mut node: Option<(usize, usize, Vec3, Real)> = None;
    for (t, nodes) in st.thread_nodes.iter().enumerate() {
        for (i, &s) in nodes.iter().enumerate() {
            debug_assert_eq!(st.slot_kind[s as usize], SlotKind::Position);
            let speed = State::slot(&st.v, s).length();
            if node.is_none_or(|(_, _, _, w)| worse(speed, w)) {
                node = Some((t, i, State::slot(&st.q, s), speed));
            }
        }
    }
    let mut sphere: Option<(u64, Vec3, Real)> = None;
    for (&s, &id) in st.particles.slots.iter().zip(&st.particles.id) {
        let speed = State::slot(&st.v, s).length();
        if sphere.is_none_or(|(_, _, w)| worse(speed, w)) {
            sphere = Some((id, State::slot(&st.q, s), speed));
        }
    }
    Hotspot {
        element,
        node,
        sphere,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Ordinary positions keep four decimals; a blown-up one is written in exponent form, so
    /// the diagnosis stays a line (a coordinate of 1e300 was 300 digits).
    #[test]
    fn a_blown_up_position_is_written_short() {
        let spot = Hotspot {
            element: None,
            node: Some((0, 3, Vec3::new(1e300, -0.1001, Real::NAN), Real::NAN)),
            sphere: Some((7, Vec3::new(0.35081, 0.0, 99_999.0), 1.0)),
        };
        let text = spot.to_string();
        assert!(
            text.contains("node 3 at (1.0000e300, -0.1001, NaN) m moving NaN m/s"),
            "{text}"
        );
        assert!(
            text.contains("id 7 at (0.3508, 0.0000, 99999.0000) m"),
            "{text}"
        );
        assert!(text.len() < 200, "{text}");
    }
}
