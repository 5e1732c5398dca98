//! A sphere cloud on one and on two threads, in one run: the DEM benchmark's lattice
//! (`benches/compare/dem_vs_liggghts.py`: 25 × 20 × 20 spheres 0.29 m apart, R = 0.15 m,
//! k = 1e6 N/m, velocity Verlet at 1e-5 s) for 200 steps per iteration, from a freshly built
//! simulation each time (building is not timed). The ratio of the two is the second core's gain.
//! `cargo bench --bench cloud`; results in docs/performance.md.

use criterion::{BatchSize, Criterion, criterion_group, criterion_main};
use snare::Simulation;

#[path = "../tests/common/mod.rs"]
mod common;

fn bench(c: &mut Criterion) {
    let dir = common::temp("bench-cloud");
    let scene = common::dem_lattice(&dir, [25, 20, 20], 200);
    let mut group = c.benchmark_group("cloud_10000_spheres_200_steps");
    group.sample_size(10);
    for threads in [1, 2] {
        let pool = rayon::ThreadPoolBuilder::new()
            .num_threads(threads)
            .build()
            .expect("a thread pool");
        group.bench_function(format!("{threads}_threads"), |b| {
            pool.install(|| {
                b.iter_batched(
                    || Simulation::from_file(&scene).expect("the scene is valid"),
                    |mut sim| sim.run().expect("the run completes"),
                    BatchSize::PerIteration,
                )
            })
        });
    }
    group.finish();
    std::fs::remove_dir_all(&dir).ok();
}

criterion_group!(benches, bench);
criterion_main!(benches);
