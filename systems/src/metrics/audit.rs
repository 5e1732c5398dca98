//! The energy and momentum audit of a dynamic run: where the energy went, and how much of the
//! balance each mechanism's time discretization made up, so a user sees when a result cannot be
//! trusted and what to change.
//!
//! With `E = T + U_axial + U_bending + V_gravity + V_load + V_contact` the equations of motion
//! give `dE/dt = −D` in exact time, `D = ∫ EA α ε̇² dx` (+ the springs' `c (n·Δv)²`) the power of
//! the damping. The audit integrates `D` by the trapezoidal rule and reports
//!
//! ```text
//! integrator error = E_end − E_0 + ∫ D dt + D_brake − W_winch − W_reel − W_thrust
//! ```
//!
//! (0 for an exact integrator) with `W_winch = ∫ (∂U_closing/∂P) dP` the work of a drawstring's
//! winch while its pull `P` rises (`snare_engine::drawstring`), by the trapezoidal rule in `P`;
//! `W_reel = ∫ (∂U_tether/∂ℓ) dℓ_m` the tether's reel motor's, by the trapezoidal rule in the
//! motor's length `ℓ_m`; `D_brake` the energy the tether's brake dissipated, exact at each
//! slip (`snare_engine::tether`); and `W_thrust = Σ F̄·Δq` the corner units' thrust's, as the
//! step applied it. What they put in counts in the energy scale.
//!
//! It reports that error relative to the mechanical energy scale (the largest `T + U_strain`
//! at a checked sample), and splits it by mechanism. A step's work of a force `F_i` (axial, bending, viscous, contact, friction, drawstring) is
//! `W_i = F̄_i·Δq`, the trapezoid of its forces at the step's ends over the step's displacement,
//! and `W_i + ΔU_i` is the energy that mechanism *injected* (0 in exact time: `F_i = −∂U_i/∂q`;
//! for the viscous forces `W_v + ∫ D_v dt`, for the friction `W_f + ∫ D_f dt`, where
//! `D = D_v + D_f`). The displacement is written with each end's own velocity and acceleration, `Δq = h (v_n + c_f h a_n) = h (v_{n+1} − c_b h a_{n+1})` (velocity
//! Verlet `c_f = c_b = ½`, symplectic Euler `1, 0`), so each accepted state contributes two
//! products per mechanism, `F_i·v` and `F_i·a` ([`Powers`]), and no state is kept between
//! steps. For velocity Verlet the kinetic energy then closes the balance exactly:
//! `ΔT − Σ W_i = (h²/8) [F·a]` over the run, `F = M a` the total force (the shadow term of the
//! scheme's modified energy, bounded, not growing: [`EnergyAudit::shadow_j`]), so
//!
//! ```text
//! integrator error = Σ_i injected_i + shadow + unattributed
//! ```
//!
//! with `unattributed` zero to round-off for velocity Verlet in a scene without gravity, loads
//! or springs (which the split leaves out). The implicit schemes' displacement is not of that
//! form: there the split is a quadrature and `unattributed` what it misses. For a scene with no
//! supports, gravity or loads the linear and angular momenta are conserved exactly by the
//! equations, and their drift is reported as well.

use crate::assembly::Energies;
use snare_engine::{Real, Vec3};

/// Relative integrator error above which the summary warns that the energy balance does not
/// close.
pub const TRUST_LIMIT: Real = 1e-2;

/// Each mechanism's generalized force (the physical force, minus the residual's part) dotted
/// with the velocity and with the acceleration of one accepted state: `[F_i·v, F_i·a]` (W, W/s).
#[derive(Debug, Clone, Copy, Default, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct Powers {
    /// The axial strain force of the elements.
    pub axial: [Real; 2],
    /// The bending force of the elements.
    pub bending: [Real; 2],
    /// The Kelvin–Voigt force of the elements.
    pub viscous: [Real; 2],
    /// The penalty contact forces, thread–sphere and sphere–sphere.
    pub contact: [Real; 2],
    /// The contacts' friction.
    pub friction: [Real; 2],
    /// The drawstring's pull on its rings.
    #[serde(default)]
    pub closing: [Real; 2],
    /// The tether's pull on its chaser and knot.
    #[serde(default)]
    pub tether: [Real; 2],
    /// The corner units' thrust: work put in from outside.
    #[serde(default)]
    pub thrust: [Real; 2],
}

/// Where the thrust's work is in [`Powers::each`]'s order (and the audit's `work`).
const THRUST: usize = 7;

impl Powers {
    /// Add a contact stage's `[springs, dashpots, friction]` powers to the contact, viscous
    /// and friction terms.
    pub fn add_contact(&mut self, [springs, dashpots, friction]: [[Real; 2]; 3]) {
        for i in 0..2 {
            self.contact[i] += springs[i];
            self.viscous[i] += dashpots[i];
            self.friction[i] += friction[i];
        }
    }

    fn each(&self) -> [[Real; 2]; 8] {
        [
            self.axial,
            self.bending,
            self.viscous,
            self.contact,
            self.friction,
            self.closing,
            self.tether,
            self.thrust,
        ]
    }

    /// `F·a` of the mechanisms together.
    fn force_acceleration(&self) -> Real {
        self.each().iter().map(|p| p[1]).sum()
    }
}

/// How a scheme's displacement over a step is written with either end's velocity and
/// acceleration: `Δq = h (v_n + forward h a_n) = h (v_{n+1} − backward h a_{n+1})`.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct Displacement {
    /// `c_f`.
    pub forward: Real,
    /// `c_b`.
    pub backward: Real,
}

impl Displacement {
    /// Velocity Verlet's (and the trapezoid the implicit schemes are audited with).
    pub const VERLET: Displacement = Displacement {
        forward: 0.5,
        backward: 0.5,
    };
    /// Symplectic Euler's: `q_{n+1} = q_n + h v_{n+1}`, `v_{n+1} = v_n + h a_n`.
    pub const SYMPLECTIC_EULER: Displacement = Displacement {
        forward: 1.0,
        backward: 0.0,
    };
}

/// The running sums of an audit (what a checkpoint saves).
#[derive(Debug, Clone, serde::Serialize, serde::Deserialize)]
pub struct AuditState {
    initial_energy: Real,
    /// `[U_axial, U_bending, V_contact, U_closing, U_tether]` at the start.
    initial_parts: [Real; 5],
    scale: Real,
    dissipated: Real,
    /// The friction's part of `dissipated`.
    rubbed: Real,
    /// The winch's work `∫ (∂U/∂P) dP`.
    #[serde(default)]
    winched: Real,
    /// The reel motor's work `∫ (∂U/∂ℓ) dℓ_m`.
    reeled: Real,
    /// The energy the tether's brake dissipated.
    braked: Real,
    /// `Σ W_i` per mechanism, in [`Powers`]' order.
    work: [Real; 8],
    displacement: Displacement,
    /// `Σ F·a` at the start.
    initial_force_acceleration: Real,
    last_dissipation: Real,
    last_friction: Real,
    /// The winch's pull and `∂U/∂P` at the last state.
    #[serde(default)]
    last_winch: [Real; 2],
    /// The motor's length `ℓ_m` and `∂U/∂ℓ` at the last state.
    last_reel: [Real; 2],
    last: Powers,
    /// The last step's length.
    h: Real,
    /// Linear and angular momentum at the start, for isolated scenes.
    pub momenta: Option<(Vec3, Vec3)>,
}

/// What the summary reports.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct EnergyAudit {
    /// `E` at the start (J).
    pub initial_energy_j: Real,
    /// `E` at the end (J).
    pub final_energy_j: Real,
    /// Energy dissipated by damping and friction, `∫ D dt` (J).
    pub damping_dissipated_j: Real,
    /// The friction's part of `damping_dissipated_j`, `∫ D_f dt` (J).
    pub friction_dissipated_j: Real,
    /// Work of the contact forces, `Σ F̄_c·Δq` (J).
    pub contact_work_j: Real,
    /// Energy injected by the time-discrete axial force, `W_a + ΔU_axial` (J).
    pub axial_injected_j: Real,
    /// Energy injected by the time-discrete bending force, `W_b + ΔU_bending` (J).
    pub bending_injected_j: Real,
    /// Energy the time-discrete viscous forces (Kelvin–Voigt, springs, the contacts'
    /// dashpots) took less than they dissipated, `W_v + ∫ (D − D_f) dt` (J).
    pub damping_injected_j: Real,
    /// Energy the time-discrete friction took less than it dissipated, `W_f + ∫ D_f dt` (J).
    pub friction_injected_j: Real,
    /// Energy injected by time-discrete contact, `W_c + ΔV_contact` (J).
    pub contact_injected_j: Real,
    /// Work of the drawstring's winch while its pull rises, `∫ (∂U/∂P) dP` (J): energy put in
    /// from outside, which the balance credits.
    #[serde(default)]
    pub winch_work_j: Real,
    /// Energy injected by the time-discrete drawstring, `W_d + ΔU_closing − winch work` (J).
    #[serde(default)]
    pub closing_injected_j: Real,
    /// Work of the tether's reel motor, `∫ (∂U_tether/∂ℓ) dℓ_m` (J): energy put in (paying
    /// in against the tension) or taken out (paying out), which the balance credits.
    #[serde(default)]
    pub reel_work_j: Real,
    /// Energy the tether's brake dissipated as it gave line (J).
    #[serde(default)]
    pub brake_dissipated_j: Real,
    /// Energy injected by the time-discrete tether, `W_t + ΔU_tether + brake − reel work` (J).
    #[serde(default)]
    pub tether_injected_j: Real,
    /// Work of the corner units' thrust, `Σ F̄·Δq` (J): energy put in from outside, which the
    /// balance credits as the step applied it.
    #[serde(default)]
    pub thrust_work_j: Real,
    /// Velocity Verlet's shadow term `(h²/8) [F·a]` from start to end (J): bounded, part of
    /// the scheme's modified energy, not a drift.
    pub shadow_j: Real,
    /// The error that the parts above do not account for (J): round-off for velocity Verlet
    /// without gravity, loads or springs.
    pub unattributed_j: Real,
    /// `E_end − E_0 + ∫ D dt` (J).
    pub integrator_error_j: Real,
    /// The integrator error over the mechanical energy scale.
    pub relative_error: Real,
    /// Largest `T + U_strain` seen (J).
    pub energy_scale_j: Real,
    /// `|p_end − p_0|` (N s), isolated scenes only.
    pub linear_momentum_drift_n_s: Option<Real>,
    /// `|L_end − L_0|` about the origin (N m s), isolated frictionless scenes only (friction
    /// on spheres without spin turns their orbital angular momentum).
    pub angular_momentum_drift_n_m_s: Option<Real>,
}

impl AuditState {
    /// Start at kinetic energy `ke`, energies `en` and powers `powers`, for a scheme whose
    /// step moves as `displacement`; `momenta` for isolated scenes. The energy scale is at
    /// least `floor` (the guard's round-off floor, at least `ROUNDOFF_MARGIN` times
    /// `State::roundoff_energy`), so a scene at rest does not report round-off as an error.
    pub fn new(
        ke: Real,
        en: &Energies,
        powers: Powers,
        displacement: Displacement,
        momenta: Option<(Vec3, Vec3)>,
        floor: Real,
    ) -> Self {
        AuditState {
            initial_energy: ke + en.potential(),
            initial_parts: [en.axial, en.bending, en.contact, en.closing, en.tether],
            scale: (ke + en.axial + en.bending).max(floor),
            dissipated: 0.0,
            rubbed: 0.0,
            winched: 0.0,
            reeled: 0.0,
            braked: 0.0,
            work: [0.0; 8],
            displacement,
            initial_force_acceleration: powers.force_acceleration(),
            last_dissipation: en.dissipation,
            last_friction: en.friction,
            last_winch: [en.winch_pull, en.winch_work_per_pull],
            last_reel: [en.tether_motor_length, en.tether_per_length],
            last: powers,
            h: 0.0,
            momenta,
        }
    }

    /// Add a step of length `h` that ended with energies `en` and powers `powers`.
    pub fn integrate(&mut self, en: &Energies, powers: Powers, h: Real) {
        let Displacement { forward, backward } = self.displacement;
        self.dissipated += 0.5 * h * (self.last_dissipation + en.dissipation);
        self.rubbed += 0.5 * h * (self.last_friction + en.friction);
        let [pull, per_pull] = self.last_winch;
        self.winched += 0.5 * (per_pull + en.winch_work_per_pull) * (en.winch_pull - pull);
        let [motor, per_length] = self.last_reel;
        self.reeled += 0.5 * (per_length + en.tether_per_length) * (en.tether_motor_length - motor);
        self.braked += en.brake_released;
        for ((w, p0), p1) in self
            .work
            .iter_mut()
            .zip(self.last.each())
            .zip(powers.each())
        {
            *w += 0.5 * h * ((p0[0] + forward * h * p0[1]) + (p1[0] - backward * h * p1[1]));
        }
        self.last_dissipation = en.dissipation;
        self.last_friction = en.friction;
        self.last_winch = [en.winch_pull, en.winch_work_per_pull];
        self.last_reel = [en.tether_motor_length, en.tether_per_length];
        self.last = powers;
        self.h = h;
        self.scale = (self.scale.max(en.axial + en.bending))
            .max(self.winched.abs())
            .max(self.reeled.abs())
            .max(self.work[THRUST].abs());
    }

    /// Count a state whose kinetic energy `ke` is known (the run loop's checked samples) in
    /// the energy scale: the largest `T + U_strain` is often reached mid-run (a net swinging,
    /// a pair librating), not at the ends.
    pub fn observe(&mut self, ke: Real, en: &Energies) {
        self.scale = self.scale.max(ke + en.axial + en.bending);
    }

    /// The work put in from outside so far, less what the tether's brake took out (J): the
    /// drawstring's winch's, the reel motor's and the corner units' thrust's.
    pub fn supplied_work(&self) -> Real {
        self.winched + self.reeled + self.work[THRUST] - self.braked
    }

    /// The audit at the end, kinetic energy `ke`, energies `en`, `momenta` now (isolated
    /// scenes).
    pub fn finish(&self, ke: Real, en: &Energies, momenta: Option<(Vec3, Vec3)>) -> EnergyAudit {
        let h = self.h;
        let scale = self.scale.max(ke + en.axial + en.bending);
        let final_energy = ke + en.potential();
        let [
            axial,
            bending,
            viscous,
            contact,
            friction,
            closing,
            tether,
            thrust,
        ] = self.work;
        let error = final_energy - self.initial_energy + self.dissipated + self.braked
            - self.winched
            - self.reeled
            - thrust;
        let drift = self.momenta.zip(momenta);
        let [axial0, bending0, contact0, closing0, tether0] = self.initial_parts;
        let injected = [
            axial + en.axial - axial0,
            bending + en.bending - bending0,
            viscous + self.dissipated - self.rubbed,
            contact + en.contact - contact0,
            friction + self.rubbed,
            closing + en.closing - closing0 - self.winched,
            tether + en.tether - tether0 + self.braked - self.reeled,
        ];
        let shadow =
            h * h / 8.0 * (self.last.force_acceleration() - self.initial_force_acceleration);
        EnergyAudit {
            initial_energy_j: self.initial_energy,
            final_energy_j: final_energy,
            damping_dissipated_j: self.dissipated,
            friction_dissipated_j: self.rubbed,
            contact_work_j: contact,
            axial_injected_j: injected[0],
            bending_injected_j: injected[1],
            damping_injected_j: injected[2],
            contact_injected_j: injected[3],
            friction_injected_j: injected[4],
            winch_work_j: self.winched,
            thrust_work_j: thrust,
            closing_injected_j: injected[5],
            reel_work_j: self.reeled,
            brake_dissipated_j: self.braked,
            tether_injected_j: injected[6],
            shadow_j: shadow,
            unattributed_j: error - injected.iter().sum::<Real>() - shadow,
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
                 {:.3e} J (injected by the axial force {:.3e} J, bending {:.3e} J, contact \
                 {:.3e} J, damping {:.3e} J, friction {:.3e} J; damping and friction \
                 dissipated {:.3e} J): the result may not be trusted; reduce solver.dt",
                self.integrator_error_j,
                100.0 * self.relative_error,
                self.energy_scale_j,
                self.axial_injected_j,
                self.bending_injected_j,
                self.contact_injected_j,
                self.damping_injected_j,
                self.friction_injected_j,
                self.damping_dissipated_j
            )
        })
    }
}
