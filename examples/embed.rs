//! Embedding snare in another Rust tool: build a simulation from a RON string, run it with an
//! observer of one's own that sees the packed state, and read the metrics. Run by the tests
//! (`tests/embed.rs`): `cargo run --release --example embed`.

use snare::Simulation;
use snare::engine::state::State;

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
    let tip = *sim.state.thread_nodes[0]
        .last()
        .expect("a thread has nodes");
    // Our own observer: the lowest point the tip reaches, from the packed state.
    let mut lowest = f64::INFINITY;
    let summary = sim.run_with(&mut |st: &State, _row: &[f64]| {
        lowest = lowest.min(State::slot(&st.q, tip).z);
    })?;
    println!(
        "{}: {} steps in {:.3} s wall; tip lowest z = {lowest:.4} m; final kinetic energy {:.4e} J",
        summary.scene, summary.steps, summary.wall_time_s, summary.kinetic_energy_j
    );
    // A released pendulum of length 1.2 m swings its tip down to about −1.2 m.
    anyhow::ensure!(lowest < -1.0 && lowest > -1.25, "tip lowest {lowest}");
    Ok(())
}
