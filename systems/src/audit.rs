//! The energy and momentum audit of a dynamic run: where the energy went, and how much of the
//! balance nothing in the model explains (the integrator's error), so a user sees when a result
//! cannot be trusted.
//!
//! With `E = T + U_axial + U_bending + V_gravity + V_load + V_contact` the equations of motion
//! give `dE/dt = −D` in exact time, `D = ∫ EA α ε̇² dx` (+ the springs' `c (n·Δv)²`) the power of
//! the damping. The penalty contact is conservative, so its work `W_c = ∫ P_c dt` (with
//! `P_c = −Σ (∂V_c/∂x)·v`) equals `−ΔV_contact` in exact time; a time-discrete impact breaks
//! that, and `W_c + ΔV_contact` is the energy contact *injected*. The audit integrates `D` and
//! `P_c` by the trapezoidal rule over the steps and reports (`P_c` is taken with the velocities
//! at the end of each step: Verlet's half-step velocities bias it by `h/2 ∫ F·a dt`, which for a
//! light thread hitting a sphere is as large as the contact energy itself)
//!
//! ```text
//! integrator error = E_end − E_0 + ∫ D dt      (0 for an exact integrator)
//! ```
//!
//! relative to the mechanical energy scale (largest `T + U_strain` seen). For a scene with no
//! supports, gravity or loads the linear and angular momenta are conserved exactly by the
//! equations, and their drift is reported as well.

use crate::assembly::Energies;
use snare_engine::{Real, Vec3};

/// Relative integrator error above which the summary warns that the energy balance does not
/// close.
pub const TRUST_LIMIT: Real = 1e-2;

/// The running sums of an audit (what a checkpoint saves).
#[derive(Debug, Clone, serde::Serialize, serde::Deserialize)]
pub struct AuditState {
    initial_energy: Real,
    initial_contact: Real,
    scale: Real,
    dissipated: Real,
    contact_work: Real,
    last: (Real, Real),
    /// Linear and angular momentum at the start, for isolated scenes.
    pub momenta: Option<(Vec3, Vec3)>,
}

/// What the summary reports.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize)]
pub struct EnergyAudit {
    /// `E` at the start (J).
    pub initial_energy_j: Real,
    /// `E` at the end (J).
    pub final_energy_j: Real,
    /// Energy dissipated by damping, `∫ D dt` (J).
    pub damping_dissipated_j: Real,
    /// Work of the contact forces, `∫ P_c dt` (J).
    pub contact_work_j: Real,
    /// Energy injected by time-discrete contact, `W_c + ΔV_contact` (J).
    pub contact_injected_j: Real,
    /// `E_end − E_0 + ∫ D dt` (J).
    pub integrator_error_j: Real,
    /// The integrator error over the mechanical energy scale.
    pub relative_error: Real,
    /// Largest `T + U_strain` seen (J).
    pub energy_scale_j: Real,
    /// `|p_end − p_0|` (N s), isolated scenes only.
    pub linear_momentum_drift_n_s: Option<Real>,
    /// `|L_end − L_0|` about the origin (N m s), isolated scenes only.
    pub angular_momentum_drift_n_m_s: Option<Real>,
}

impl AuditState {
    /// Start at kinetic energy `ke`, energies `en` and contact power `contact_power`;
    /// `momenta` for isolated scenes.
    pub fn new(
        ke: Real,
        en: &Energies,
        contact_power: Real,
        momenta: Option<(Vec3, Vec3)>,
    ) -> Self {
        AuditState {
            initial_energy: ke + en.potential(),
            initial_contact: en.contact,
            scale: (ke + en.axial + en.bending).max(0.0),
            dissipated: 0.0,
            contact_work: 0.0,
            last: (en.dissipation, contact_power),
            momenta,
        }
    }

    /// Add a step of length `h` that ended with energies `en` and contact power
    /// `contact_power`.
    pub fn integrate(&mut self, en: &Energies, contact_power: Real, h: Real) {
        let (d0, c0) = self.last;
        self.dissipated += 0.5 * h * (d0 + en.dissipation);
        self.contact_work += 0.5 * h * (c0 + contact_power);
        self.last = (en.dissipation, contact_power);
        self.scale = self.scale.max(en.axial + en.bending);
    }

    /// The audit at the end, kinetic energy `ke`, energies `en`, `momenta` now (isolated scenes).
    pub fn finish(&self, ke: Real, en: &Energies, momenta: Option<(Vec3, Vec3)>) -> EnergyAudit {
        let scale = self.scale.max(ke + en.axial + en.bending);
        let final_energy = ke + en.potential();
        let error = final_energy - self.initial_energy + self.dissipated;
        let drift = self.momenta.zip(momenta);
        EnergyAudit {
            initial_energy_j: self.initial_energy,
            final_energy_j: final_energy,
            damping_dissipated_j: self.dissipated,
            contact_work_j: self.contact_work,
            contact_injected_j: self.contact_work + en.contact - self.initial_contact,
            integrator_error_j: error,
            relative_error: if scale > 0.0 { error / scale } else { 0.0 },
            energy_scale_j: scale,
            linear_momentum_drift_n_s: drift.map(|((p0, _), (p, _))| (p - p0).length()),
            angular_momentum_drift_n_m_s: drift.map(|((_, l0), (_, l))| (l - l0).length()),
        }
    }
}

impl EnergyAudit {
    /// The summary's warning when the balance does not close to [`TRUST_LIMIT`].
    pub fn warning(&self) -> Option<String> {
        (self.relative_error.abs() > TRUST_LIMIT).then(|| {
            format!(
                "energy balance: the integrator error is {:.3e} J, {:.1} % of the energy scale \
                 {:.3e} J (contact injected {:.3e} J, damping dissipated {:.3e} J): the result \
                 may not be trusted; reduce solver.dt",
                self.integrator_error_j,
                100.0 * self.relative_error,
                self.energy_scale_j,
                self.contact_injected_j,
                self.damping_dissipated_j
            )
        })
    }
}
