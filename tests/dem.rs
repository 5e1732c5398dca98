//! The sphere-cloud (DEM) path on the benchmark's lattice (`benches/compare/dem_vs_liggghts.py`):
//! overlapping neighbours, large enough (3,375 spheres, ~9,500 candidate pairs) that every
//! parallel stage of the cloud runs in several chunks.

mod common;

use snare::Simulation;
use snare::engine::Vec3;
use snare::engine::state::State;
use snare::systems::par::with_threads;

/// The lattice's penalty and radius (`common::dem_lattice`).
const PENALTY: f64 = 1e6;
const RADIUS: f64 = 0.15;

/// The benchmark's lattice, `n³` spheres, for `steps` steps, in a scratch folder `name`.
fn lattice(name: &str, n: usize, steps: usize) -> std::path::PathBuf {
    common::dem_lattice(&common::temp(name), [n; 3], steps)
}

/// Every sphere's contact force and the contact energy equal the direct sum over all `N²/2`
/// pairs (no broadphase), to round-off: a candidate pair the grid missed would be off by
/// `p |g|` ≈ 1e4 N, a pair counted twice by as much, a sign error by twice it.
#[test]
fn cloud_forces_are_the_direct_pairwise_sum() {
    let scene = lattice("dem-direct", 15, 1);
    let mut sim = Simulation::from_file(&scene).unwrap();
    // Shuffle the lattice a little so the gaps differ (some pairs part, some close).
    for (i, q) in sim.parts_mut().0.q.iter_mut().enumerate() {
        *q += 0.012 * ((i as f64) * 0.618).sin();
    }
    let st = sim.state().clone();
    let mut r = vec![0.0; st.n_dofs()];
    let en = sim.parts_mut().1.residual(&st, 1.0, &mut r, None);
    let n = st.particles.slots.len();
    let centre = |k: usize| State::slot(&st.q, st.particles.slots[k]);
    let (mut direct, mut energy, mut contacts) = (vec![Vec3::ZERO; n], 0.0, 0);
    for a in 0..n {
        for b in a + 1..n {
            let u = centre(a) - centre(b);
            let gap = u.length() - 2.0 * RADIUS;
            if gap < 0.0 {
                let f = u * (PENALTY * gap / u.length());
                direct[a] += f;
                direct[b] -= f;
                energy += 0.5 * PENALTY * gap * gap;
                contacts += 1;
            }
        }
    }
    assert!(
        contacts > 5_000,
        "{contacts} contacts: the test needs a dense cloud"
    );
    let scale = direct.iter().map(|f| f.length()).fold(0.0, f64::max);
    let worst = (0..n)
        .map(|k| (State::slot(&r, st.particles.slots[k]) - direct[k]).length())
        .fold(0.0, f64::max);
    assert!(worst < 1e-10 * scale, "force error {worst} N of {scale} N");
    assert!(
        (en.contact - energy).abs() < 1e-12 * energy,
        "energy {} J against {energy} J",
        en.contact
    );
}

/// A run on 1 and on 2 threads ends in the same bits (positions, velocities, energies), and
/// the cloud's linear momentum is conserved to round-off (every pair's two forces are exact
/// negatives): |Δp| below 1e-12 of Σ m|v|.
#[test]
fn cloud_runs_are_the_same_on_any_thread_count_and_conserve_momentum() {
    let scene = lattice("dem-threads", 15, 300);
    let run = |threads: usize| {
        with_threads(threads, || {
            let mut sim = Simulation::from_file(&scene).unwrap();
            let summary = sim.run().unwrap();
            (sim, summary)
        })
    };
    let (one, s1) = run(1);
    let (two, s2) = run(2);
    assert!(one.state().q == two.state().q && one.state().v == two.state().v);
    assert_eq!(s1.kinetic_energy_j.to_bits(), s2.kinetic_energy_j.to_bits());
    let audit = s1.audit.unwrap();
    let momentum_scale: f64 = one
        .state()
        .v
        .chunks(3)
        .map(|v| 0.1 * Vec3::from_slice(v).length())
        .sum();
    let drift = audit.linear_momentum_drift_n_s.unwrap();
    assert!(
        drift < 1e-12 * momentum_scale,
        "momentum drift {drift} N s of {momentum_scale}"
    );
    // The lattice's released spring energy went into motion, and the balance closes.
    assert!(audit.relative_error.abs() < 1e-4, "{audit:?}");
}
