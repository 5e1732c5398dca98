//! Large-deflection cantilever under a dead tip load against the elastica (Mattiasson 1981),
//! solved as the `scenes/cantilever.ron` scene with the load and mesh varied.
//!
//! Tolerance 0.5 % (the bar) at 16 elements: the discretization error of 16 cubic
//! elements is ~1e-4, axial extensibility at EA/(EI/L²) = 1e6 adds ~P/EA = 1e-5; a wrong
//! bending or axial term moves the tip by percents.

use snare::Simulation;
use snare::engine::Vec3;
use snare::engine::ancf::BendingLaw;
use snare::engine::scene::{Scene, parse_scene};

/// (λ = P L²/EI, w/L, u/L) from Mattiasson (1981), Table 1.
const ELASTICA: [(f64, f64, f64); 4] = [
    (1.0, 0.30172, 0.05643),
    (2.0, 0.49346, 0.16064),
    (5.0, 0.71379, 0.38763),
    (10.0, 0.81061, 0.55500),
];

fn base() -> Scene {
    let text = std::fs::read_to_string("scenes/cantilever.ron").unwrap();
    parse_scene(&text, "scenes/cantilever.ron").unwrap()
}

/// Tip (w/L, u/L) for load factor `lambda`, `n` elements and bending law `law`.
fn tip(lambda: f64, n: usize, law: BendingLaw) -> (f64, f64) {
    let mut s = base();
    s.threads[0].elements = n;
    s.thread.bending = law;
    s.loads[0].at.node = n;
    s.loads[0].force = Vec3::new(0.0, 0.0, -lambda); // EI = L = 1
    let mut sim = Simulation::from_scene(s).unwrap();
    let sum = sim.run().unwrap();
    let d = sum.loaded_nodes[0].displacement;
    (-d[2], -d[0])
}

#[test]
fn sixteen_elements_match_the_elastica_for_every_bending_law() {
    for law in [BendingLaw::Exact, BendingLaw::Paper, BendingLaw::Linear] {
        for &(lambda, w, u) in &ELASTICA {
            let (wn, un) = tip(lambda, 16, law);
            let (ew, eu) = ((wn - w).abs() / w, (un - u).abs() / u);
            assert!(
                ew < 5e-3 && eu < 5e-3,
                "{law:?} λ={lambda}: w/L {wn:.5} (ref {w}), u/L {un:.5} (ref {u})"
            );
        }
    }
}

#[test]
fn convergence_table() {
    println!("| law | λ | elements | w/L | u/L | err w | err u |");
    println!("|---|---|---|---|---|---|---|");
    for law in [BendingLaw::Exact, BendingLaw::Paper, BendingLaw::Linear] {
        for &(lambda, w, u) in &ELASTICA {
            let mut last = f64::INFINITY;
            for n in [2, 4, 8, 16, 32] {
                let (wn, un) = tip(lambda, n, law);
                let (ew, eu) = ((wn - w).abs() / w, (un - u).abs() / u);
                println!("| {law:?} | {lambda} | {n} | {wn:.5} | {un:.5} | {ew:.2e} | {eu:.2e} |");
                last = ew.max(eu);
            }
            // 32 elements: the table's 5-digit reference values are the limit.
            assert!(last < 2e-3, "{law:?} λ={lambda} at 32 elements: {last:e}");
        }
    }
}

/// The same cantilever loaded by a bullet of mass m under uniform gravity g (massless thread):
/// the lumped-mass gravity path must reproduce the dead-load elastica, m g = P (λ = 10).
#[test]
fn tip_bullet_under_uniform_gravity_equals_the_dead_load() {
    let text = std::fs::read_to_string("scenes/cantilever.ron")
        .unwrap()
        .replace("rho_a: 1.0", "rho_a: 1e-12")
        .replace(
            "loads: [",
            "bullets: [BulletSpec(at: NodeRef(thread: 0, node: 16), mass: 2.0)],\n    gravity: uniform(g: (0.0, 0.0, -5.0)),\n    loads: [",
        )
        .replace("(0.0, 0.0, -10.0)", "(0.0, 0.0, 0.0)");
    let mut sim = Simulation::from_scene(parse_scene(&text, "bullet").unwrap()).unwrap();
    let d = sim.run().unwrap().loaded_nodes[0].displacement;
    let (w, u) = (-d[2], -d[0]);
    assert!(
        (w - 0.81061).abs() < 5e-3 * 0.81061 && (u - 0.55500).abs() < 5e-3 * 0.555,
        "w/L {w}, u/L {u}"
    );
}
