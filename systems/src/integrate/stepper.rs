//! The integrator a scene names, behind one interface: the run loop (and anyone embedding the
//! engine) steps, reads energies and kinetic energy without matching on the scheme.

use crate::assembly::{Assembler, Energies};
use crate::integrate::energy_momentum::EnergyMomentum;
use crate::integrate::explicit::{Explicit, ExplicitScheme};
use crate::integrate::implicit::{GeneralizedAlpha, ImplicitError, NewtonCounters};
use crate::metrics::audit::Displacement;
use crate::solve::linear::SolveError;
use snare_engine::Real;
use snare_engine::scene::{Integrator, NewtonMethod};
use snare_engine::state::State;

/// Why an integrator could not be set up or step.
#[derive(Debug, Clone, thiserror::Error)]
pub enum StepError {
    /// The mass matrix could not be factored.
    #[error(transparent)]
    Mass(#[from] SolveError),
    /// An implicit step failed for good.
    #[error(transparent)]
    Implicit(#[from] ImplicitError),
}

/// What a stepper carries from step to step besides the packed state: what a checkpoint saves
/// so that a resumed run continues bit for bit.
#[derive(Debug, Clone, serde::Serialize, serde::Deserialize)]
pub struct StepperState {
    /// The acceleration of the last step (explicit: `-M⁻¹ r` at the last evaluation).
    pub acc: Vec<Real>,
    /// Generalized-α's pseudo-acceleration `a` (implicit only).
    pub pseudo: Option<Vec<Real>>,
    /// Generalized-α's next predictor, the last evaluated iterate (implicit only; `acc` in
    /// checkpoints from before it was kept).
    #[serde(default)]
    pub guess: Option<Vec<Real>>,
    /// Energies of the last evaluation.
    pub energies: Energies,
    /// Newton's counters (implicit schemes).
    pub counters: Option<NewtonCounters>,
    /// Modified Newton's kept matrix: its values, the step it was built for and its `max |S|`
    /// (refactored on restore, so the resumed iterations are the same).
    pub newton_matrix: Option<(Vec<Real>, Real, Real)>,
}

/// A time integrator over a packed state.
pub enum Stepper {
    /// Velocity Verlet or symplectic Euler.
    Explicit(Box<Explicit>),
    /// Generalized-α (Newmark at ρ∞ = 1).
    Alpha(Box<GeneralizedAlpha>),
    /// The energy-momentum midpoint step.
    EnergyMomentum(Box<EnergyMomentum>),
}

impl Stepper {
    /// Set up `integrator` for `st` (factors the mass matrix, computes the initial acceleration).
    pub fn new(integrator: Integrator, st: &State, asm: &mut Assembler) -> Result<Self, StepError> {
        Ok(match integrator {
            Integrator::VelocityVerlet => {
                Stepper::Explicit(Box::new(Explicit::new(ExplicitScheme::Verlet, st, asm)?))
            }
            Integrator::SymplecticEuler => Stepper::Explicit(Box::new(Explicit::new(
                ExplicitScheme::SymplecticEuler,
                st,
                asm,
            )?)),
            Integrator::Newmark => Stepper::Alpha(Box::new(GeneralizedAlpha::new(st, asm, 1.0)?)),
            Integrator::GeneralizedAlpha { rho_inf } => {
                Stepper::Alpha(Box::new(GeneralizedAlpha::new(st, asm, rho_inf)?))
            }
            Integrator::EnergyMomentum => {
                Stepper::EnergyMomentum(Box::new(EnergyMomentum::new(st, asm)?))
            }
        })
    }

    /// Advance `st` by `h`; then the tether's brake takes up the slip of the accepted step
    /// (`State::take_up_slip`: the forces stay, the potential drops by what the brake
    /// dissipated, which the energies of the step's end then say).
    pub fn step(&mut self, st: &mut State, asm: &mut Assembler, h: Real) -> Result<(), StepError> {
        match self {
            Stepper::Explicit(v) => v.step(st, asm, h),
            Stepper::Alpha(a) => {
                a.step(st, asm, h)?;
            }
            Stepper::EnergyMomentum(a) => {
                a.step(st, asm, h)?;
            }
        }
        if let Some((released, s)) = st.take_up_slip() {
            let en = match self {
                Stepper::Explicit(v) => &mut v.energies,
                Stepper::Alpha(a) => &mut a.energies,
                Stepper::EnergyMomentum(a) => &mut a.energies,
            };
            en.tether = s.law.energy;
            en.tether_paid_out = s.rest;
            en.tether_per_length = s.law.per_rest;
            en.brake_released = released;
        }
        Ok(())
    }

    /// Kinetic energy of `st`.
    pub fn kinetic_energy(&mut self, st: &State, asm: &Assembler) -> Real {
        match self {
            Stepper::Explicit(v) => v.kinetic_energy(st, asm),
            Stepper::Alpha(a) => a.kinetic_energy(st, asm),
            Stepper::EnergyMomentum(a) => a.kinetic_energy(st, asm),
        }
    }

    /// The slot-level values `m` of the mass matrix `M = m ⊗ I₃` the stepper holds (the
    /// assembler's pattern order: `BlockPattern::scalar_part`).
    pub fn mass_slots(&self) -> &[Real] {
        match self {
            Stepper::Explicit(v) => v.mass_slots(),
            Stepper::Alpha(a) => a.mass_slots(),
            Stepper::EnergyMomentum(a) => a.mass_slots(),
        }
    }

    /// Newton's counters so far: iterations, rejected steps, factorizations, … (implicit
    /// schemes only).
    pub fn newton_counters(&self) -> Option<NewtonCounters> {
        match self {
            Stepper::Explicit(_) => None,
            Stepper::Alpha(a) => Some(a.counters),
            Stepper::EnergyMomentum(a) => Some(a.counters),
        }
    }

    /// The state to save in a checkpoint.
    pub fn save(&self) -> StepperState {
        match self {
            Stepper::Explicit(v) => v.save(),
            Stepper::Alpha(a) => a.save(),
            Stepper::EnergyMomentum(a) => a.save(),
        }
    }

    /// Continue from a saved state (of a stepper built for the same scene and pattern) at
    /// time `time`.
    pub fn restore(&mut self, saved: &StepperState, time: Real) -> Result<(), StepError> {
        match self {
            Stepper::Explicit(v) => v.restore(saved),
            Stepper::Alpha(a) => a.restore(saved, time)?,
            Stepper::EnergyMomentum(a) => a.restore(saved, time)?,
        }
        Ok(())
    }

    /// Use `method` for Newton's iterations and allow a step `max_substeps` sub-steps
    /// (implicit schemes; explicit ones have neither; [`NewtonMethod::Auto`] is the scheme's
    /// own choice).
    pub fn set_newton(&mut self, method: NewtonMethod, max_substeps: usize) {
        let (settings, own) = match self {
            Stepper::Alpha(a) => (&mut a.settings, NewtonMethod::Modified),
            Stepper::EnergyMomentum(a) => (&mut a.settings, NewtonMethod::Full),
            Stepper::Explicit(_) => return,
        };
        settings.method = method.or(own);
        settings.max_substeps = max_substeps;
    }

    /// The acceleration `M⁻¹ F` at the current state (the last evaluation's).
    pub fn acceleration(&self) -> &[Real] {
        match self {
            Stepper::Explicit(v) => v.acceleration(),
            Stepper::Alpha(a) => a.acceleration(),
            Stepper::EnergyMomentum(a) => a.acceleration(),
        }
    }

    /// How this scheme's displacement over a step is audited ([`Displacement`]).
    pub fn displacement(&self) -> Displacement {
        match self {
            Stepper::Explicit(v) if v.scheme() == ExplicitScheme::SymplecticEuler => {
                Displacement::SYMPLECTIC_EULER
            }
            _ => Displacement::VERLET,
        }
    }

    /// The energies of the last evaluation.
    pub fn energies(&self) -> Energies {
        match self {
            Stepper::Explicit(v) => v.energies,
            Stepper::Alpha(a) => a.energies,
            Stepper::EnergyMomentum(a) => a.energies,
        }
    }
}
