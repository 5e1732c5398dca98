//! The speed–accuracy trade, measured: a work–precision study of one dynamic scene.
//!
//! Every integrator runs the scene at a ladder of steps (explicit ones up to 0.9× the critical
//! step of the consistent mass, 1.8× with the lumped mass, implicit ones far beyond it; the
//! critical step is the threads' or, if shorter, penalty contact's, and a rung above either
//! limit is run and measured, not refused); each run's error is the largest node position difference
//! at the final time from a reference run (velocity Verlet at 1/20 of the critical step, or
//! finer if the ladder needs it), and its work is its wall time. Steps divide the duration
//! exactly, so every run ends at the same time.

use crate::plot::{Curve, LinePlot};
use crate::simulation::Simulation;
use anyhow::{Result, bail};
use serde::Serialize;
use snare_engine::scene::{Integrator, MassMatrix, Scene, Solver};
use snare_engine::state::{SlotKind, State};
use std::time::Instant;

/// One run of the study.
#[derive(Debug, Clone, Serialize)]
pub struct TradeoffRow {
    /// Integrator name (with ρ∞ for generalized-α).
    pub integrator: String,
    /// Step (s).
    pub dt_s: f64,
    /// Step over the explicit critical step.
    pub dt_over_critical: f64,
    /// Steps taken.
    pub steps: usize,
    /// Newton iterations (implicit).
    pub newton_iterations: usize,
    /// Wall time (s).
    pub wall_s: f64,
    /// Largest node position error at the end (m).
    pub error_m: f64,
    /// Total energy change over the run relative to the largest kinetic energy.
    pub energy_error: f64,
    /// Why the run stopped early, if it did (its error is then infinite).
    pub failure: Option<String>,
}

fn label(i: &Integrator, mass: MassMatrix) -> String {
    let name = match i {
        Integrator::GeneralizedAlpha { rho_inf } => format!("generalized_alpha(rho_inf={rho_inf})"),
        other => other.name().to_string(),
    };
    match mass {
        MassMatrix::Consistent => name,
        MassMatrix::Lumped => format!("{name}+lumped"),
    }
}

struct Outcome {
    positions: Vec<f64>,
    row: TradeoffRow,
}

fn run_once(
    scene: &Scene,
    (integrator, mass): (Integrator, MassMatrix),
    steps: usize,
    critical: f64,
) -> Result<Outcome> {
    let mut scene = scene.clone();
    let Solver::Dynamic(d) = &mut scene.solver else {
        bail!("the trade-off study needs a dynamic scene");
    };
    let dt = d.duration / steps as f64;
    d.integrator = integrator;
    d.mass = mass;
    d.dt = dt;
    d.output_every = 100;
    d.force_step = true;
    let mut sim = Simulation::from_scene(scene)?;
    let start = Instant::now();
    let (newton, failure) = match sim.run() {
        Ok(s) => (s.newton_iterations, None),
        Err(crate::Error::Run(f)) => (f.summary.newton_iterations, Some(f.message)),
        Err(e) => return Err(e.into()),
    };
    let wall_s = start.elapsed().as_secs_f64();
    let st = sim.state();
    let positions = (0..st.n_slots())
        .filter(|&s| st.slot_kind[s] == SlotKind::Position)
        .flat_map(|s| State::slot(&st.q, s as u32).to_array())
        .collect();
    let total: Vec<f64> = sim.series().rows.iter().map(|r| r[5]).collect();
    let ke_max = sim.series().rows.iter().map(|r| r[1]).fold(0.0, f64::max);
    let energy_error = (total.last().unwrap_or(&0.0) - total.first().unwrap_or(&0.0)).abs()
        / ke_max.max(f64::MIN_POSITIVE);
    Ok(Outcome {
        positions,
        row: TradeoffRow {
            integrator: label(&integrator, mass),
            dt_s: dt,
            dt_over_critical: dt / critical,
            steps,
            newton_iterations: newton.unwrap_or(0),
            wall_s,
            error_m: 0.0,
            energy_error,
            failure,
        },
    })
}

/// Run the study on `scene`; rows in integrator order, coarse to fine.
pub fn study(scene: &Scene) -> Result<Vec<TradeoffRow>> {
    study_with(scene, &mut |_, _| {})
}

/// [`study`], calling `done(rows, planned)` after the reference run and after each rung with
/// the rows so far and the number of rungs the study runs (a progress bar, a table written row
/// by row).
pub fn study_with(
    scene: &Scene,
    done: &mut dyn FnMut(&[TradeoffRow], usize),
) -> Result<Vec<TradeoffRow>> {
    let Solver::Dynamic(d) = &scene.solver else {
        bail!("the trade-off study needs a dynamic scene (solver: dynamic(...))");
    };
    let duration = d.duration;
    let probe = Simulation::from_scene({
        let mut s = scene.clone();
        if let Solver::Dynamic(d) = &mut s.solver {
            d.integrator = Integrator::Newmark;
        }
        s
    })?;
    let critical = [
        probe.critical().map(|c| c.dt),
        probe.contact_step().map(|c| c.dt),
    ]
    .into_iter()
    .flatten()
    .fold(f64::INFINITY, f64::min);
    if !critical.is_finite() {
        bail!("the scene has no stiffness: nothing limits the step, no trade to measure");
    }
    let steps_for = |factor: f64| ((duration / (factor * critical)).ceil() as usize).max(1);
    let reference = run_once(
        scene,
        (Integrator::VelocityVerlet, MassMatrix::Consistent),
        steps_for(0.05),
        critical,
    )?;
    if let Some(why) = reference.row.failure {
        bail!("the reference run failed: {why}");
    }
    let mut rows = vec![];
    let explicit = [0.9, 0.45, 0.225, 0.1125];
    // The lumped mass raises the critical step (about 2× for cable chains): one rung more.
    let lumped = [1.8, 0.9, 0.45, 0.225];
    let implicit = [512.0, 128.0, 32.0, 8.0, 2.0, 0.5];
    use MassMatrix::{Consistent, Lumped};
    let plan: [((Integrator, MassMatrix), &[f64]); 7] = [
        ((Integrator::VelocityVerlet, Consistent), &explicit),
        ((Integrator::VelocityVerlet, Lumped), &lumped),
        ((Integrator::SymplecticEuler, Consistent), &explicit),
        ((Integrator::Newmark, Consistent), &implicit),
        (
            (Integrator::GeneralizedAlpha { rho_inf: 0.8 }, Consistent),
            &implicit,
        ),
        (
            (Integrator::GeneralizedAlpha { rho_inf: 0.0 }, Consistent),
            &implicit,
        ),
        ((Integrator::EnergyMomentum, Consistent), &implicit),
    ];
    // Rungs of fewer than 20 steps are not run.
    let planned = (plan.iter())
        .flat_map(|(_, factors)| factors.iter())
        .filter(|&&f| steps_for(f) >= 20)
        .count();
    done(&rows, planned);
    for (integrator, factors) in plan {
        for &f in factors {
            let steps = steps_for(f);
            if steps < 20 {
                continue;
            }
            let out = run_once(scene, integrator, steps, critical)?;
            let mut row = out.row;
            row.error_m = if row.failure.is_some() {
                f64::INFINITY
            } else {
                (out.positions.iter())
                    .zip(&reference.positions)
                    .map(|(a, b)| (a - b).abs())
                    .fold(0.0, f64::max)
            };
            rows.push(row);
            done(&rows, planned);
        }
    }
    Ok(rows)
}

/// The rows as CSV (units in the header).
pub fn to_csv(rows: &[TradeoffRow]) -> String {
    let mut s = String::from(
        "integrator,dt [s],dt/critical [1],steps [1],newton_iterations [1],wall [s],error [m],energy_error [1],status\n",
    );
    for r in rows {
        s.push_str(&format!(
            "{},{:e},{:.4},{},{},{:e},{:e},{:e},{}\n",
            r.integrator,
            r.dt_s,
            r.dt_over_critical,
            r.steps,
            r.newton_iterations,
            r.wall_s,
            r.error_m,
            r.energy_error,
            if r.failure.is_some() { "failed" } else { "ok" }
        ));
    }
    s
}

/// Error against wall time, one curve per integrator (log–log).
pub fn plot(rows: &[TradeoffRow], scene: &str) -> LinePlot {
    let mut curves: Vec<Curve> = vec![];
    for r in rows {
        let point = (r.wall_s, r.error_m.max(1e-16));
        match curves.iter_mut().find(|c| c.label == r.integrator) {
            Some(c) => c.points.push(point),
            None => curves.push(Curve {
                label: r.integrator.clone(),
                points: vec![point],
                markers: true,
            }),
        }
    }
    LinePlot {
        title: format!("{scene}: error against wall time"),
        x_label: "wall time [s]".into(),
        y_label: "largest position error at the end [m]".into(),
        log_x: true,
        log_y: true,
        curves,
    }
}
