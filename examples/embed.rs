//! Embedding snare in another Rust tool: build a simulation from a RON string, run it in two
//! legs (`run_until` pauses, the next call continues) with an observer of one's own that sees
//! the packed state, and read the metrics. Run by the tests (`tests/embed.rs`):
//! `cargo run --release --example embed`.

use snare::engine::state::State;
use snare::simulation::{RunStatus, Sample, Simulation};

const SCENE: &str = r#"Scene(
    name: "embedded_pendulum",
    thread: ThreadModel(section: circular(young: 1e7, diameter: 0.005, density: 1000.0)),
    threads: [ThreadSpec(start: (0.0, 0.0, 0.0), end: (1.2, 0.0, 0.0), elements: 8)],
    supports: [Support(at: NodeRef(thread: 0, node: 0), kind: pinned)],
    gravity: uniform(g: (0.0, 0.0, -9.81)),
    solver: dynamic(DynamicSolver(integrator: velocity_verlet, dt: 2e-5, duration: 0.5, output_every: 250)),
)"#;

fn main() -> anyhow::Result<()> {
    let mut sim = Simulation::from_ron_str(SCENE, "embedded")?;
    let tip = *sim.state().thread_nodes[0]
        .last()
        .expect("a thread has nodes");
    // Our own observer: the lowest point the tip reaches, from the packed state.
    let mut lowest = f64::INFINITY;
    let mut observe = |s: &Sample| lowest = lowest.min(State::slot(&s.state.q, tip).z);
    // First leg: a quarter swing, then pause (the state can be read or changed here).
    let half = sim.run_until(0.25, &mut observe)?;
    anyhow::ensure!(half.status == RunStatus::Paused, "status {:?}", half.status);
    println!(
        "paused at t = {:.3} s after {} steps",
        half.sim_time_s, half.steps
    );
    // Second leg: on to the scene's end.
    let summary = sim.run_with(&mut observe)?;
    anyhow::ensure!(
        summary.status == RunStatus::Complete,
        "status {:?}",
        summary.status
    );
    println!(
        "{}: {} steps in {:.3} s wall; tip lowest z = {lowest:.4} m; final kinetic energy {:.4e} J",
        summary.scene, summary.steps, summary.wall_time_s, summary.kinetic_energy_j
    );
    // A released pendulum of length 1.2 m swings its tip down to about −1.2 m.
    anyhow::ensure!(lowest < -1.0 && lowest > -1.25, "tip lowest {lowest}");
    Ok(())
}
