//! Broadphase: refitting the parry BVHs and searching the pairs, against rebuilding the trees
//! from scratch, on the paper's capture scene in the middle of the capture (t = 0.35 s: the net
//! wrapped around the cloud, 144 elements and 196 spheres, thousands of candidate pairs).
//! `cargo bench --bench broadphase`; results in docs/performance.md.

use criterion::{Criterion, criterion_group, criterion_main};
use snare::Simulation;
use snare::systems::contact::broadphase::Broadphase;

fn capture_state() -> snare::engine::state::State {
    let text = std::fs::read_to_string("scenes/paper_capture.ron")
        .expect("run from the repository root")
        .replace("duration: 1.2", "duration: 0.35");
    let mut sim = Simulation::from_ron_str(&text, "paper_capture").expect("the scene is valid");
    sim.run().expect("the run completes");
    sim.state().clone()
}

fn bench(c: &mut Criterion) {
    let st = capture_state();
    let margin = 0.05;
    let mut refitted = Broadphase::new(&st, margin);
    println!(
        "{} element-sphere and {} sphere-sphere candidate pairs",
        refitted.element_sphere.len(),
        refitted.sphere_sphere.len()
    );
    let mut group = c.benchmark_group("broadphase");
    group.bench_function("refit_and_search", |b| {
        b.iter(|| refitted.refit_and_search(std::hint::black_box(&st)))
    });
    group.bench_function("rebuild", |b| {
        b.iter(|| Broadphase::new(std::hint::black_box(&st), margin))
    });
    group.finish();
}

criterion_group!(benches, bench);
criterion_main!(benches);
