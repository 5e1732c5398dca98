//! The net: generator topology, folds, bullets, the deployment metrics against closed forms,
//! and the paper's deployment trends.

use snare::Simulation;
use snare::engine::Vec3;
use snare::engine::scene::{Fold, Scene, SceneError, Solver, parse_scene};
use snare::engine::state::SlotKind;

fn paper(duration: f64) -> Scene {
    let text = std::fs::read_to_string("scenes/paper_deploy.ron").unwrap();
    let mut s = parse_scene(&text, "scenes/paper_deploy.ron").unwrap();
    if let Solver::Dynamic(d) = &mut s.solver {
        d.duration = duration;
        d.output_every = 10;
    }
    s
}

#[test]
fn the_paper_net_has_shared_knots_own_gradients_and_four_bullets() {
    let sim = Simulation::from_scene(paper(0.01)).unwrap();
    let st = sim.state();
    let count = |k| st.slot_kind.iter().filter(|x| **x == k).count();
    // 9 × 9 knots; 18 threads × 9 nodes of gradients; 18 × 8 elements.
    assert_eq!(count(SlotKind::Position), 81);
    assert_eq!(count(SlotKind::Gradient), 162);
    assert_eq!(st.elements.slots.len(), 144);
    let bullets: Vec<f64> = st
        .lumped_mass
        .iter()
        .copied()
        .filter(|m| *m > 0.0)
        .collect();
    assert_eq!(bullets, vec![0.6; 4]);
}

fn invalid(scene: &Scene) -> String {
    let text = ron::ser::to_string(scene).unwrap();
    match parse_scene(&text, "net.ron") {
        Err(SceneError::Invalid { errors, .. }) => errors
            .iter()
            .map(|e| e.to_string())
            .collect::<Vec<_>>()
            .join("\n"),
        other => panic!("expected a meaning error, got {other:?}"),
    }
}

#[test]
fn bad_nets_are_errors_naming_the_field() {
    let base = paper(0.01);
    let mut s = base.clone();
    s.thread.axial = snare::engine::ancf::AxialLaw::Full;
    let m = invalid(&s);
    assert!(
        m.contains("net.fold") && m.contains("thread.axial: slack"),
        "{m}"
    );

    let mut s = base.clone();
    s.net.as_mut().unwrap().mesh = 5.0;
    let m = invalid(&s);
    assert!(
        m.contains("net.mesh: 5 is outside the allowed range (0e0, 4e0]"),
        "{m}"
    );

    let mut s = base.clone();
    s.net.as_mut().unwrap().mesh = 0.3;
    let m = invalid(&s);
    assert!(
        m.contains("net.size.0: 4 m is not a whole number of meshes of 0.3 m"),
        "{m}"
    );

    let mut s = base.clone();
    s.net.as_mut().unwrap().travel = Vec3::ZERO;
    assert!(invalid(&s).contains("net.travel"));

    let mut s = base.clone();
    s.net.as_mut().unwrap().bullets.as_mut().unwrap().speed = f64::NAN;
    assert!(invalid(&s).contains("net.bullets.speed: NaN"));

    let mut s = base;
    s.net.as_mut().unwrap().fold = Fold::Accordion {
        angle_deg: 170.0,
        wavelength: 1.0,
    };
    assert!(invalid(&s).contains("net.fold.angle_deg"));
}

/// The accordion fold keeps arc length exactly; the cubic elements follow it to their
/// interpolation error, so the threads start near their rest length under the *full* axial
/// law. The root-mean-square strain `√(2U_a/(EA L))` over all threads falls as the pleats are
/// resolved by more elements (measured 9.9e-2, 2.9e-2, 3.1e-3, 4.0e-4 at 2, 4, 8, 16 per 1 m
/// pleat: third order); at 16 per pleat it is below 1e-3, against
/// |ε| = (1 − s²)/2 ≈ 0.22 for a compact fold of the same shrink. (The bending energy of the
/// pleats is physical and reported apart.)
#[test]
fn accordion_fold_starts_nearly_stress_free_under_the_full_law() {
    let mut last = f64::INFINITY;
    for per in [1usize, 2, 4, 8] {
        let mut s = paper(0.01);
        s.thread.axial = snare::engine::ancf::AxialLaw::Full;
        let net = s.net.as_mut().unwrap();
        net.elements_per_cell = per;
        net.fold = Fold::Accordion {
            angle_deg: 60.0,
            wavelength: 1.0,
        };
        if let Solver::Dynamic(d) = &mut s.solver {
            (d.dt, d.duration) = (1e-7, 1e-7);
        }
        let mut sim = Simulation::from_scene(s).unwrap();
        let ea = sim.scene().thread.section.properties().ea;
        let summary = sim.run().unwrap();
        let rms = (2.0 * summary.initial_axial_energy_j / (ea * 72.0)).sqrt();
        let ratio = sim.series().rows[0][7];
        println!("{per} elements per cell: rms strain {rms:.3e}, area ratio {ratio:.4}");
        assert!(rms < last, "refinement must help: {rms} after {last}");
        last = rms;
        // Shrink J₀(60°)² = 0.5537 of the design area.
        assert!((ratio - 0.744_07f64.powi(2)).abs() < 1e-3, "{ratio}");
    }
    assert!(last < 1e-3, "{last}");
}

/// Momentum and the travel metric against closed forms: the corners carry all the initial
/// momentum, `4 (m_b + ρA l) v cos θ d` (the outward parts cancel; `ρA l` is the thread mass a
/// corner node carries in the consistent mass, two half elements); with no external force it
/// is conserved, so the centre of mass moves at `v_c = p / (4 m_b + m_net)` and the reported
/// travel is `v_c t` (to 1e-9 relative). The area ratio starts at the fold's `s²`.
#[test]
fn bullets_set_the_momentum_and_the_travel_is_the_centre_of_mass_motion() {
    let mut sim = Simulation::from_scene(paper(0.05)).unwrap();
    let (mb, v, th) = (0.6, 21.0, 30f64.to_radians());
    let rho_a = sim.scene().thread.section.properties().rho_a;
    let p0 = sim.momenta().0;
    let expected = Vec3::new(0.0, 0.0, 4.0 * (mb + rho_a * 0.5) * v * th.cos());
    assert!((p0 - expected).length() < 1e-12 * expected.length(), "{p0}");
    sim.run().unwrap();
    let p1 = sim.momenta().0;
    assert!((p1 - p0).length() < 1e-11 * p0.length(), "{p0} -> {p1}");
    let m_net = 18.0 * 4.0 * rho_a;
    let vc = expected.z / (4.0 * mb + m_net);
    let row = sim.series().rows.last().unwrap();
    let (t, travel) = (row[0], row[8]);
    assert!(
        (travel - vc * t).abs() < 1e-9 * vc * t,
        "{travel} vs {}",
        vc * t
    );
    assert!((sim.series().rows[0][7] - 0.01).abs() < 1e-12);
}

/// The paper's trends with shooting speed (docs/theory.md §6), at 18 and 24 m/s: the deployment
/// time and the effective period shrink as the speed rises. (The paper also reports a larger
/// maximum area and effective distance; this model gives a maximum area falling by ~1 % and
/// an effective distance flat within 1 %: docs/paper_deploy.md discusses it. The test holds
/// the trends that this model does reproduce, and the peak within 2 % of the paper's 0.92.)
#[test]
fn faster_shots_deploy_sooner_with_a_shorter_effective_period() {
    let run = |speed: f64| {
        let mut s = paper(0.4);
        s.net.as_mut().unwrap().bullets.as_mut().unwrap().speed = speed;
        let mut sim = Simulation::from_scene(s).unwrap();
        sim.run().unwrap().deployment.unwrap()
    };
    let (slow, fast) = (run(18.0), run(24.0));
    println!("18 m/s: {slow:?}\n24 m/s: {fast:?}");
    assert!(fast.deployment_time_s < 0.85 * slow.deployment_time_s);
    assert!(fast.effective_period_s < 0.85 * slow.effective_period_s);
    for m in [slow, fast] {
        assert!((m.max_area_ratio - 0.92).abs() < 0.02 * 0.92, "{m:?}");
    }
}
