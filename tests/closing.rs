//! The closing drawstring (docs/closing.md): its statics against the closed form of a wheel of
//! spokes, its tangent inside the assembled Newton matrix against finite differences, and a
//! net's mouth closed by the winch with every joule of the balance attributed, and the events
//! that start a winch.

mod common;
use snare::Simulation;
use snare::engine::Vec3;
use snare::engine::state::State;
use snare::simulation::RunStatus;
use snare::systems::assembly::Jacobians;

/// `n` spokes in the plane z = 0, each from an anchor (pinned) at radius 2 m in to a ring at
/// radius 1 m (rest length 1 m, engineering strain, so a spoke's tension is `EA (ℓ/ℓ₀ − 1)`
/// exactly), the drawstring through the rings.
fn wheel(n: usize, drawstring: &str, solver: &str) -> String {
    let spokes: Vec<String> = (0..n)
        .map(|k| {
            let a = std::f64::consts::TAU * k as f64 / n as f64;
            let (c, s) = (a.cos(), a.sin());
            format!(
                "ThreadSpec(start: ({:.17}, {:.17}, 0.0), end: ({:.17}, {:.17}, 0.0), elements: 4)",
                2.0 * c,
                2.0 * s,
                c,
                s
            )
        })
        .collect();
    let supports: Vec<String> = (0..n)
        .map(|k| format!("Support(at: NodeRef(thread: {k}, node: 0), kind: pinned)"))
        .collect();
    let rings: Vec<String> = (0..n)
        .map(|k| format!("NodeRef(thread: {k}, node: 4)"))
        .collect();
    format!(
        r#"Scene(
        name: "wheel",
        thread: ThreadModel(
            section: properties(ea: 1e3, ei: 1e-3, rho_a: 0.01, radius: 0.001),
            axial_strain: engineering,
        ),
        threads: [{}],
        supports: [{}],
        drawstring: Some(DrawstringSpec(rings: nodes([{}]), {drawstring})),
        solver: {solver},
    )"#,
        spokes.join(", "),
        supports.join(", "),
        rings.join(", ")
    )
}

/// The rings' radii after the solve.
fn ring_radii(sim: &Simulation, n: usize) -> Vec<f64> {
    let st = sim.state();
    (0..n)
        .map(|k| State::slot(&st.q, st.thread_nodes[k][4]).length())
        .collect()
}

/// Eight spokes of `EA_s = 1e3 N` drawn in by the string. A ring balances the string's inward
/// pull `2 T sin(π/n)` with its spoke's tension `EA_s (R₀ − R)/ℓ₀`:
///
/// * sliding (the winch holds 20 N): `R = R₀ − 2 P sin(π/n) ℓ₀/EA_s`;
/// * elastic (reeled in to `L_c = 5 m`, `EA = 1e3 N`, the pull never reached): with
///   `s = 2 sin(π/n)` and `L = n s R`, `EA (n s R − L_c)/L_c · s = EA_s (R₀ − R)/ℓ₀`, so
///   `R = (EA_s R₀/ℓ₀ + EA s)/(EA n s²/L_c + EA_s/ℓ₀)`, and the mouth, a regular octagon,
///   is `(n/2) R² sin(2π/n)`.
///
/// Both to 1e-9 m: the closed forms are exact for these spokes, so only the solve's tolerance
/// is left (a tension off by the share of one segment would move R by 1e-3).
#[test]
fn a_drawstring_through_spokes_balances_them_in_closed_form() {
    let n = 8;
    let s = 2.0 * (std::f64::consts::PI / n as f64).sin();
    let solver = "static(StaticSolver(load_steps: 4, tolerance: 1e-12))";
    let cases = [
        (
            "ea: 1e4, closed_length: 1.0, pull: 20.0",
            1.0 - 20.0 * s / 1e3,
        ),
        (
            "ea: 1e3, closed_length: 5.0, pull: 1e4",
            (1e3 + 1e3 * s) / (1e3 * n as f64 * s * s / 5.0 + 1e3),
        ),
    ];
    for (drawstring, expected) in cases {
        let mut sim = Simulation::from_ron_str(&wheel(n, drawstring, solver), "wheel").unwrap();
        sim.run().unwrap();
        for r in ring_radii(&sim, n) {
            assert!(
                (r - expected).abs() < 1e-9,
                "{drawstring}: R = {r}, closed form {expected}"
            );
        }
        let st = sim.state();
        let mut r = vec![0.0; st.n_dofs()];
        let (st, asm) = sim.parts_mut();
        let en = asm.residual(st, 1.0, &mut r, None);
        let length = n as f64 * s * expected;
        assert!((en.drawstring_length - length).abs() < 1e-8);
        if drawstring.contains("pull: 20.0") {
            assert_eq!(en.drawstring_tension, 20.0);
        } else {
            let tension = 1e3 * (length - 5.0) / 5.0;
            assert!((en.drawstring_tension - tension).abs() < 1e-6 * tension);
            let area =
                0.5 * n as f64 * expected * expected * (std::f64::consts::TAU / n as f64).sin();
            println!("closed mouth {area:.6} m² at R = {expected:.9} m, T = {tension:.6} N");
        }
    }
}

/// The assembled Newton matrix carries the drawstring's tangent: `K δ` against the central
/// difference of the residual along a random `δ`, on the elastic branch (every ring pair
/// coupled) and the sliding one, to 1e-6 of `|K δ|`.
#[test]
fn the_assembled_tangent_holds_the_drawstrings() {
    let n = 6;
    let solver = "dynamic(DynamicSolver(integrator: newmark, dt: 1e-3, duration: 1e-3))";
    for drawstring in [
        "ea: 1e3, closed_length: 5.0, pull: 1e4, ramp: 1.0",
        "ea: 1e4, closed_length: 1.0, pull: 20.0, ramp: 1.0",
    ] {
        let mut sim = Simulation::from_ron_str(&wheel(n, drawstring, solver), "wheel").unwrap();
        let (st, asm) = sim.parts_mut();
        st.time = 2.0;
        // Move the rings off the symmetric configuration.
        for k in 0..n {
            let s = st.thread_nodes[k][4] as usize;
            for i in 0..3 {
                st.q[3 * s + i] += 0.05 * ((7 * k + 3 * i) as f64).sin();
            }
        }
        let dofs = st.n_dofs();
        let mut k = asm.matrix();
        let mut r = vec![0.0; dofs];
        asm.residual(
            st,
            1.0,
            &mut r,
            Some(Jacobians {
                stiffness: &mut k,
                damping: None,
                contact: false,
            }),
        );
        let delta: Vec<f64> = (0..dofs)
            .map(|i| {
                if st.fixed[i] {
                    0.0
                } else {
                    (1.7 * i as f64).cos()
                }
            })
            .collect();
        let mut kd = vec![0.0; dofs];
        asm.pattern.mul(&k, &delta, &mut kd);
        let h = 1e-7;
        let mut at = |sign: f64| {
            let mut moved = st.clone();
            moved
                .q
                .iter_mut()
                .zip(&delta)
                .for_each(|(q, d)| *q += sign * h * d);
            let mut out = vec![0.0; dofs];
            asm.residual(&moved, 1.0, &mut out, None);
            out
        };
        let (up, down) = (at(1.0), at(-1.0));
        let norm: f64 = kd.iter().map(|x| x * x).sum::<f64>().sqrt();
        let err: f64 = (0..dofs)
            .map(|i| ((up[i] - down[i]) / (2.0 * h) - kd[i]).powi(2))
            .sum::<f64>()
            .sqrt();
        assert!(
            err < 1e-6 * norm,
            "{drawstring}: |FD − K δ| = {err:e} of {norm:e}"
        );
    }
}

/// A 2 m net (0.5 m mesh, slack threads) at rest, its rim drawn in by a winch pulling 2 N
/// from 0.05 s over a 0.05 s ramp, to a closed length of 0.5 m. The balance credits the
/// winch's work (13.7 J) and attributes the rest: what the velocity Verlet step's drawstring
/// injected is below 1e-5 of that work (a trapezoid in time across the ramp's kinks left
/// 2e-4), nothing is left unattributed beyond round-off (1e-9 of the energy scale), and the
/// error closes to 1e-3. The mouth closes: the string is reeled in from 8 m to within 0.1 m
/// of its closed length and the corners meet (area ratio below 1 %). Undamped, the net then
/// springs open against the winch's pull and closes again (docs/closing.md).
#[test]
fn a_winch_closes_a_nets_mouth_and_the_balance_credits_its_work() {
    let text = common::purse(
        "",
        "drawstring: Some(DrawstringSpec(ea: 1e3, closed_length: 0.5, pull: 2.0, start: 0.05, \
         ramp: 0.05)), solver: dynamic(DynamicSolver(integrator: velocity_verlet, dt: 1e-5, \
         duration: 0.5, output_every: 100)),",
    );
    let mut sim = Simulation::from_ron_str(&text, "purse").unwrap();
    let summary = sim.run().unwrap();
    let audit = summary.audit.expect("a dynamic run is audited");
    println!("{audit:#?}");
    assert!(audit.winch_work_j > 10.0, "{}", audit.winch_work_j);
    assert!(audit.closing_injected_j.abs() < 1e-5 * audit.winch_work_j);
    assert!(audit.unattributed_j.abs() < 1e-9 * audit.energy_scale_j);
    assert!(audit.relative_error.abs() < 1e-3);
    let series = sim.series();
    let col = |name: &str| series.column(name).expect(name);
    let (length, area) = (col("drawstring_length"), col("area_ratio"));
    assert!((length[0] - 8.0).abs() < 1e-12);
    let shortest = length.iter().fold(f64::INFINITY, |a, &b| a.min(b));
    let smallest = area.iter().fold(f64::INFINITY, |a, &b| a.min(b));
    println!("string down to {shortest:.4} m, mouth to {smallest:.2e} of the net's area");
    assert!(shortest < 0.6 && smallest < 0.01, "{shortest} {smallest}");
    // The series' length is the loop's through the rings' positions.
    let st = sim.state();
    let rings = &st.drawstring.as_ref().unwrap().slots;
    let x: Vec<Vec3> = rings.iter().map(|&s| State::slot(&st.q, s)).collect();
    let loop_length: f64 = (0..x.len())
        .map(|k| (x[(k + 1) % x.len()] - x[k]).length())
        .sum();
    assert!((loop_length - length.last().unwrap()).abs() < 1e-9);
}

/// A small net shot open (5 m/s corner bullets at 30°), its winch started by the net's area
/// peak: the event is the first step at which the area ratio has fallen 0.01 below its
/// largest (every step is a sample here), and the string pulls from 0.01 s after it, not
/// before.
#[test]
fn the_area_peak_starts_the_winch() {
    let text = common::purse(
        common::SHOT_OPEN,
        "drawstring: Some(DrawstringSpec(ea: 1e3, closed_length: 0.5, pull: 2.0, \
         trigger: area_peak, start: 0.01, ramp: 0.01)), solver: dynamic(DynamicSolver(\
         integrator: velocity_verlet, dt: 1e-5, duration: 0.45, output_every: 1)),",
    );
    let mut sim = Simulation::from_ron_str(&text, "purse").unwrap();
    let summary = sim.run().unwrap();
    let seen = summary.winch_trigger_s.expect("the area peaks");
    let series = sim.series();
    let col = |name: &str| series.column(name).expect(name);
    let (time, area, tension) = (col("time"), col("area_ratio"), col("drawstring_tension"));
    let mut largest = 0.0f64;
    let first = (0..time.len())
        .find(|&k| {
            largest = largest.max(area[k]);
            area[k] < largest - 0.01
        })
        .expect("the area falls past its peak");
    println!(
        "area peak {largest:.4}, trigger seen at {seen} s (series: {} s)",
        time[first]
    );
    assert_eq!(seen, time[first]);
    let start = seen + 0.01;
    for (&t, pull) in time.iter().zip(tension) {
        if t <= start - 1e-9 {
            assert_eq!(pull, 0.0, "pulling at {t} s, before {start} s");
        } else if t > start + 1e-9 {
            assert!(pull > 0.0, "not pulling at {t} s, after {start} s");
        }
    }
    assert!(summary.brief().contains("winch: its trigger seen at"));
}

/// A small net shot at a sphere, its winch started by the first thread–sphere contact: the
/// event is the first step that ends with a contact.
#[test]
fn the_first_contact_starts_the_winch() {
    let text = common::purse_at_a_sphere(10);
    let mut sim = Simulation::from_ron_str(&text, "purse").unwrap();
    let mut first = None;
    let summary = loop {
        let s = sim.advance(1, &mut |_| {}).unwrap();
        let touching = !sim
            .assembler()
            .contact
            .as_ref()
            .unwrap()
            .thread_contacts
            .is_empty();
        if touching && first.is_none() {
            first = Some(s.sim_time_s);
        }
        if s.status != RunStatus::Paused {
            break s;
        }
    };
    println!(
        "first contact at {first:?} s, trigger {:?}",
        summary.winch_trigger_s
    );
    assert!(first.is_some());
    assert_eq!(summary.winch_trigger_s, first);
}
