//! Rigid debris bodies (`rigid`): the free rigid body against Euler's equations (a symmetric
//! top's precession, a tumbling box's energy and angular momentum), elastic impacts of bodies
//! on bodies, spheres and threads against the closed-form exchange of momentum and the
//! conservation of both momenta, and the capture of a cylinder by a net.

use snare::Simulation;
use snare::engine::Vec3;
use snare::engine::state::State;

/// A scene of `bodies` (RON list items) under `rest` (more scene fields), stepped by velocity
/// Verlet at `dt` for `duration`.
fn scene(bodies: &str, rest: &str, dt: f64, duration: f64) -> String {
    format!(
        r#"Scene(
        name: "rigid",
        rigid: Some(RigidSpec(bodies: [{bodies}])),
        {rest}
        solver: dynamic(DynamicSolver(integrator: velocity_verlet, dt: {dt:e}, duration: {duration:e})),
    )"#
    )
}

/// The scene fields of one debris sphere, the CSV row `x,y,z,vx,vy,vz,radius,mass`, and
/// `contact` (`ContactSpec` fields), its cloud file in a folder of its own named `name`.
fn one_sphere(name: &str, row: &str, contact: &str) -> String {
    let dir = std::env::temp_dir().join(format!("snare-rigid-{name}-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let cloud = dir.join("cloud.csv");
    std::fs::write(&cloud, format!("id,x,y,z,vx,vy,vz,radius,mass\n1,{row}\n")).unwrap();
    format!(
        "debris: Some(DebrisSpec(cloud: csv(path: {:?}))), contact: ContactSpec({contact}),",
        cloud.to_str().unwrap()
    )
}

/// Run `text` to its end and return the final state.
fn run(text: &str) -> (Simulation, snare::RunSummary) {
    let mut sim = Simulation::from_ron_str(text, "rigid").unwrap();
    let summary = sim.run().unwrap();
    (sim, summary)
}

/// Body `k`'s shape axis `axis` in the world.
fn axis(st: &State, k: usize, axis: Vec3) -> Vec3 {
    let c = State::slot(&st.q, st.bodies.slots[k]);
    st.bodies.shape_pose(k, c).0 * axis
}

/// A symmetric top: a cylinder (axis y) spinning about its axis at 20 rad/s with a transverse
/// 1 rad/s. Torque-free, its axis `a` turns about the fixed `L` at `Ω = |L|/I_t` (Euler's
/// equations of the symmetric body). Over 2 s (about 1.7 turns of the cone) the axis is within
/// 1e-5 of the closed form at 1e-3 s, and the error falls by 4 per halving of the step (second
/// order); `L` is kept to round-off.
#[test]
fn a_symmetric_top_precesses_at_eulers_rate() {
    let (r, hh, rho) = (0.1_f64, 0.5_f64, 1000.0);
    let m = rho * std::f64::consts::PI * r * r * 2.0 * hh;
    let (ia, it) = (0.5 * m * r * r, m * (3.0 * r * r + 4.0 * hh * hh) / 12.0);
    let omega0 = Vec3::new(1.0, 20.0, 0.0);
    let l = Vec3::new(it * omega0.x, ia * omega0.y, 0.0);
    let rate = l.length() / it;
    let t = 2.0;
    let expected = snare::engine::body::Quat::from_axis_angle(l.normalize(), rate * t) * Vec3::Y;
    let body = format!(
        "BodySpec(shape: cylinder(half_height: {hh}, radius: {r}), density: {rho}, \
         position: (0.0, 0.0, 0.0), angular_velocity: ({}, {}, 0.0))",
        omega0.x, omega0.y
    );
    let errors: Vec<f64> = [1e-3, 5e-4]
        .iter()
        .map(|&dt| {
            let (sim, _) = run(&scene(&body, "", dt, t));
            let top = sim.bodies().next().unwrap();
            let drift = (top.angular_momentum - l).length() / l.length();
            assert!(drift < 1e-13, "L drifted by {drift:e} of |L|");
            // The shape's origin is its centre of mass, at rest.
            assert!(top.origin.length() < 1e-15 && top.center.length() < 1e-15);
            (top.orientation * Vec3::Y - expected).length()
        })
        .collect();
    eprintln!("top axis error at 1e-3, 5e-4 s: {errors:?}");
    assert!(errors[0] < 1e-5, "axis off by {:e}", errors[0]);
    let ratio = errors[0] / errors[1];
    assert!(
        (3.5..4.5).contains(&ratio),
        "error ratio per halving {ratio}"
    );
}

/// A box tumbling about its intermediate axis (the Dzhanibekov flip, unstable): the splitting
/// keeps `L` to round-off and the rotational energy within a bounded O(h²) band, 1e-6 of it at
/// 1e-3 s over 20 s (ten flips).
#[test]
fn a_tumbling_box_keeps_its_energy_and_angular_momentum() {
    let body = "BodySpec(shape: cuboid(half_extents: (0.3, 0.2, 0.1)), density: 1000.0, \
                position: (0.0, 0.0, 0.0), angular_velocity: (0.05, 5.0, 0.05))";
    let text = scene(body, "", 1e-3, 20.0);
    let mut sim = Simulation::from_ron_str(&text, "rigid").unwrap();
    let e0 = sim.state().bodies.rotational_energy();
    let l0 = sim.state().bodies.momentum[0];
    let (mut worst, mut flips, mut last) = (0.0_f64, 0, 1.0);
    sim.run_with(&mut |s| {
        let b = &s.state.bodies;
        worst = worst.max((b.rotational_energy() - e0).abs() / e0);
        // The box's y axis turns over against `L` at every flip.
        let sign = axis(s.state, 0, Vec3::Y).dot(l0).signum();
        if sign != last {
            flips += 1;
            last = sign;
        }
    })
    .unwrap();
    let l = sim.state().bodies.momentum[0];
    eprintln!("tumbling box: energy band {worst:e}, flips {flips}");
    assert!((l - l0).length() < 1e-13 * l0.length());
    assert!(worst < 1e-6, "rotational energy off by {worst:e}");
    assert!(flips >= 4, "the box flipped {flips} times");
}

/// Two equal cubes, face to face, one at 1 m/s: an elastic impact swaps their velocities
/// (contact half period `π √(m/(2p))` = 6.3 ms). The faces meet flat, so the four corners of
/// parry's manifold push evenly and no spin is made. The exchange is exact in exact time; the
/// step leaves 6e-6 m/s at 1e-5 s (bound 2e-5) and less than half that at 5e-6 s.
#[test]
fn two_cubes_swap_velocities_face_to_face() {
    let cube = |x: f64, v: f64| {
        format!(
            "BodySpec(shape: cuboid(half_extents: (0.1, 0.1, 0.1)), density: 1000.0, \
             position: ({x}, 0.0, 0.0), velocity: ({v}, 0.0, 0.0))"
        )
    };
    let bodies = format!("{}, {}", cube(-0.3, 1.0), cube(0.3, 0.0));
    let errors: Vec<f64> = [1e-5, 5e-6]
        .iter()
        .map(|&dt| {
            let (sim, summary) = run(&scene(&bodies, "", dt, 0.6));
            let st = sim.state();
            let v = |k: usize| State::slot(&st.v, st.bodies.slots[k]);
            let audit = summary.audit.unwrap();
            assert!(
                st.bodies.spin().length() < 1e-12,
                "spin {:?}",
                st.bodies.momentum
            );
            assert!(audit.linear_momentum_drift_n_s.unwrap() < 1e-12);
            v(0).length().max((v(1) - Vec3::X).length())
        })
        .collect();
    eprintln!("cubes: velocity errors {errors:?}");
    assert!(errors[0] < 2e-5, "velocities off by {:e}", errors[0]);
    assert!(errors[1] < 0.5 * errors[0], "no convergence: {errors:?}");
}

/// A cube tilted by 0.05 and 0.03 rad strikes a resting one off its centre line, an edge
/// first, then the faces: parry's manifold points come and go as the faces tilt, so the
/// energy is kept to that resolution only (measured 2.7e-6 at 1e-5 s, 7.3e-7 for a cube
/// turned 45° striking corner first; bound 1e-4), while both momenta (the spins included)
/// are kept to round-off and the struck cube turns.
#[test]
fn an_oblique_cube_impact_keeps_both_momenta() {
    let bodies = "BodySpec(shape: cuboid(half_extents: (0.1, 0.1, 0.1)), density: 1000.0, \
                  position: (-0.35, 0.05, 0.02), orientation: (0.0, 0.05, 0.03), \
                  velocity: (1.0, 0.0, 0.0)), \
                  BodySpec(shape: cuboid(half_extents: (0.1, 0.1, 0.1)), density: 1000.0, \
                  position: (0.0, 0.0, 0.0))";
    let (sim, summary) = run(&scene(bodies, "", 1e-5, 0.6));
    let audit = summary.audit.unwrap();
    let st = sim.state();
    let struck = State::slot(&st.v, st.bodies.slots[1]);
    eprintln!(
        "oblique cubes: audit {:e}, drifts {:?} {:?}, struck {struck:?}, spins {:?}",
        audit.relative_error,
        audit.linear_momentum_drift_n_s,
        audit.angular_momentum_drift_n_m_s,
        st.bodies.momentum
    );
    assert!(struck.x > 0.1, "the struck cube stayed: {struck:?}");
    assert!(st.bodies.momentum[1].length() > 1e-4, "it did not turn");
    assert!(audit.linear_momentum_drift_n_s.unwrap() < 1e-12);
    assert!(audit.angular_momentum_drift_n_m_s.unwrap() < 1e-12);
    assert!(audit.relative_error.abs() < 1e-4);
}

/// A free thread thrown broadside at a free cylinder off its centre: the cylinder takes
/// momentum and spin, and with nothing outside acting, the linear and angular momenta of the
/// whole (the cylinder's spin included) are kept to round-off, the energy to the step's
/// error (2e-4 at 2e-6 s; bound 1e-3).
#[test]
fn a_thread_striking_a_cylinder_keeps_both_momenta() {
    let rest = "threads: [ThreadSpec(start: (-0.6, 0.2, 0.3), end: (0.6, 0.2, 0.3), elements: 12, \
                velocity: (0.0, 0.0, -2.0))],";
    let body = "BodySpec(shape: cylinder(half_height: 0.4, radius: 0.1), density: 200.0, \
                position: (0.0, 0.0, 0.0))";
    let (sim, summary) = run(&scene(body, rest, 2e-6, 0.4));
    let st = sim.state();
    let audit = summary.audit.unwrap();
    let (v, spin) = (State::slot(&st.v, st.bodies.slots[0]), st.bodies.spin());
    eprintln!(
        "thread on cylinder: v {v:?}, spin {spin:?}, audit {:e}, drifts {:?} {:?}",
        audit.relative_error, audit.linear_momentum_drift_n_s, audit.angular_momentum_drift_n_m_s
    );
    // The thread (1.4 g at 2 m/s) gives the 5 kg cylinder at most twice its momentum.
    assert!(v.z < -1e-4 && v.z > -1.2e-3, "cylinder velocity {v:?}");
    assert!(
        spin.x < -1e-4,
        "the push at y = 0.2 m turns it about −x: {spin:?}"
    );
    assert!(audit.linear_momentum_drift_n_s.unwrap() < 1e-12);
    assert!(audit.angular_momentum_drift_n_m_s.unwrap() < 1e-12);
    assert!(audit.relative_error.abs() < 1e-3);
}

/// A sphere strikes a resting box off its centre line: the box takes momentum and spin, and
/// linear and angular momentum (the box's spin included) are kept to round-off and energy to
/// the step's error.
#[test]
fn a_sphere_striking_a_box_off_centre_keeps_both_momenta() {
    let body = "BodySpec(shape: cuboid(half_extents: (0.2, 0.1, 0.1)), density: 500.0, \
                position: (0.0, 0.0, 0.0), orientation: (0.0, 0.0, 0.3))";
    let rest = one_sphere("strike", "-0.6,0.12,0.03,2.0,0.0,0.0,0.05,0.5", "");
    let text = scene(body, &rest, 1e-5, 0.4);
    let (sim, summary) = run(&text);
    let audit = summary.audit.unwrap();
    let st = sim.state();
    let spin = st.bodies.spin().length();
    eprintln!(
        "sphere on box: audit {:e}, p drift {:?}, L drift {:?}, spin {spin:e}",
        audit.relative_error, audit.linear_momentum_drift_n_s, audit.angular_momentum_drift_n_m_s
    );
    assert!(spin > 1e-3, "the box did not turn: {spin:e}");
    assert!(audit.linear_momentum_drift_n_s.unwrap() < 1e-12);
    assert!(audit.angular_momentum_drift_n_m_s.unwrap() < 1e-12);
    assert!(audit.relative_error.abs() < 1e-5);
}

/// A sphere (0.5 kg) strikes the face of a heavy box (8,000 kg) head-on at 1 m/s with
/// restitution 0.5: the dashpot's damping ratio is set from the closed form of the linear
/// spring–dashpot with the pair's reduced mass, so the sphere leaves at `e` times its speed:
/// to 1 % (the thread–sphere contact's bound; measured 0.32 % at 1e-5 s, 0.014 % at 5e-6 s
/// and 0.14 % at 2.5e-6 s: the step's resolution of where the gap opens), and the audit books
/// the dissipated energy (closing to 1.1e-4 at 1e-5 s, bound 1e-3).
#[test]
fn a_sphere_rebounds_from_a_box_at_the_restitution() {
    let body = "BodySpec(shape: cuboid(half_extents: (1.0, 1.0, 1.0)), density: 1000.0, \
                position: (0.0, 0.0, 0.0))";
    let rest = one_sphere(
        "rebound",
        "0.0,0.0,1.2,0.0,0.0,-1.0,0.1,0.5",
        "restitution: 0.5",
    );
    let (sim, summary) = run(&scene(body, &rest, 1e-5, 0.4));
    let st = sim.state();
    let relative =
        State::slot(&st.v, st.particles.slots[0]) - State::slot(&st.v, st.bodies.slots[0]);
    let audit = summary.audit.unwrap();
    eprintln!(
        "rebound: {relative:?}, audit {:e}, dissipated {}",
        audit.relative_error, audit.damping_dissipated_j
    );
    assert!(
        (relative.z / 0.5 - 1.0).abs() < 0.01,
        "rebound {}",
        relative.z
    );
    assert!(relative.x.abs() < 1e-12 && relative.y.abs() < 1e-12);
    assert!(audit.relative_error.abs() < 1e-3);
    assert!(audit.damping_dissipated_j > 0.0);
}

/// A sphere strikes a heavy box's face at 45° (1 m/s across, 1 m/s in) with friction
/// μ = 0.2, sliding throughout: Coulomb's tangential impulse is μ times the normal one, so
/// the sphere's tangential speed falls by `μ (1 + e) v_n` (elastic here: 0.4 m/s) to 0.6 m/s
/// (the regularization `ε` = 1e-3 m/s against a slip of 0.6 m/s and more: a few 1e-6), to
/// 1e-3. The audit books the friction's dissipation.
#[test]
fn friction_on_a_box_takes_mu_times_the_normal_impulse() {
    let body = "BodySpec(shape: cuboid(half_extents: (1.0, 1.0, 1.0)), density: 1000.0, \
                position: (0.0, 0.0, 0.0))";
    let rest = one_sphere(
        "friction",
        "0.0,0.0,1.2,1.0,0.0,-1.0,0.1,0.5",
        "friction: 0.2, slip_velocity: 1e-3",
    );
    let (sim, summary) = run(&scene(body, &rest, 1e-5, 0.4));
    let st = sim.state();
    let v = State::slot(&st.v, st.particles.slots[0]);
    let audit = summary.audit.unwrap();
    eprintln!(
        "friction: {v:?}, audit {:e}, friction dissipated {}",
        audit.relative_error, audit.friction_dissipated_j
    );
    assert!((v.x - 0.6).abs() < 1e-3, "tangential {}", v.x);
    assert!((v.z - 1.0).abs() < 1e-3, "normal {}", v.z);
    assert!(audit.relative_error.abs() < 1e-4);
    assert!(audit.friction_dissipated_j > 0.0);
    // The slip (0.6 m/s and more) is far beyond what a step's friction takes off it.
    assert!(summary.warnings.is_empty(), "{:?}", summary.warnings);
}

/// A flat plate (0.6 m × 0.1 m × 0.02 m, 2.4 kg) slides at 0.5 m/s along a thread pinned at
/// x = ±1.01 m, pre-stretched by 1 % (EA = 1.03e5 N: 1,030 N of tension) under
/// g = 9.81 m/s², with friction μ = 0.3 regularized at `ε` = 0.05 m/s. The taut thread
/// carries the plate's weight at a slope of `mg/2T` = 0.011, so the normal is vertical to
/// `O(θ)` and the plate slides on the regularized law, `m dv = −μ N v/√(v² + ε²) dt`. In the
/// normal impulse per mass `J = ∫ N dt/m = g t + Δv_z` (the plate bobs on the thread, so `N`
/// varies) this is autonomous and integrates to `Φ(v₀) − Φ(v) = μ J`,
/// `Φ(v) = √(v² + ε²) + ε ln(v/(ε + √(v² + ε²)))`. The plate's loss of speed meets it to 1 %
/// (measured 0.09 % at 5e-7 s, 0.28 % at 2.5e-7 s: the slope's `θ²` and the plate's tilt under
/// the friction's torque; Coulomb's law without the regularization would be 1.4 % off). The
/// balance closes to 1e-5 (measured 3e-9).
///
/// At 2e-6 s a thread element's friction takes more than `ε` off the slip in one step (the
/// step overshoots the viscous branch), and the run says so and names the slip velocity that
/// would do.
#[test]
fn a_plate_sliding_along_a_taut_thread_takes_coulombs_friction() {
    let body = "BodySpec(shape: cuboid(half_extents: (0.3, 0.05, 0.01)), density: 2000.0, \
                position: (0.0, 0.0, 0.0105), velocity: (0.5, 0.0, 0.0))";
    let rest = "threads: [ThreadSpec(start: (-1.0, 0.0, 0.0), end: (1.0, 0.0, 0.0), elements: 16)],
        supports: [Support(at: NodeRef(thread: 0, node: 0), kind: pinned),
                   Support(at: NodeRef(thread: 0, node: 16), kind: pinned)],
        gravity: uniform(g: (0.0, 0.0, -9.81)),
        contact: ContactSpec(friction: 0.3, slip_velocity: 0.05),";
    let (t_end, g, mu, eps, v0) = (0.1, 9.81, 0.3, 0.05, 0.5);
    let slide = |dt: f64| {
        let mut sim = Simulation::from_ron_str(&scene(body, rest, dt, t_end), "rigid").unwrap();
        let st = sim.parts_mut().0;
        let mut slots: Vec<u32> = st.elements.slots.iter().flatten().copied().collect();
        slots.sort_unstable();
        slots.dedup();
        for s in slots {
            st.q[3 * s as usize] *= 1.01;
        }
        let summary = sim.run().unwrap();
        let st = sim.state();
        (State::slot(&st.v, st.bodies.slots[0]), summary)
    };
    let (v, summary) = slide(5e-7);
    let audit = summary.audit.unwrap();
    let phi = |v: f64| {
        let s = (v * v + eps * eps).sqrt();
        s + eps * (v / (eps + s)).ln()
    };
    let target = phi(v0) - mu * (g * t_end + v.z);
    let (mut lo, mut hi) = (1e-9, v0);
    for _ in 0..100 {
        let mid = 0.5 * (lo + hi);
        if phi(mid) > target {
            hi = mid;
        } else {
            lo = mid;
        }
    }
    let expected = 0.5 * (lo + hi);
    eprintln!(
        "plate on thread: v {v:?}, closed form v.x {expected}, audit {:e}, friction {} J",
        audit.relative_error, audit.friction_dissipated_j
    );
    assert!(((v0 - v.x) / (v0 - expected) - 1.0).abs() < 0.01, "{v:?}");
    assert!(audit.relative_error.abs() < 1e-5);
    assert!(summary.warnings.is_empty(), "{:?}", summary.warnings);

    let (_, coarse) = slide(2e-6);
    let said = coarse.warnings.iter().find(|w| w.contains("slip_velocity"));
    eprintln!("at 2e-6 s: {said:?}");
    assert!(said.is_some(), "{:?}", coarse.warnings);
}

/// A free thread (8 elements, 0.8 m, 0.2 m/s) falls flat onto a heavy box's face. The
/// bodies' contact limit (`ContactStep`, from `rigid.thread_penalty` = 1e10 N/m²: an element
/// pressed along its length, `ω² = k l (1/m_T + 1/M)`) is what `snare check` reports, below
/// the threads' own. At 0.1× the thread bounces off with its energy kept to 5e-3 (measured
/// 2.1e-3; 8.9e-3 at 0.2×: second order); at the limit itself it runs to the end; at 1.5× the
/// run is refused by name, and forced, it blows up (measured: bounded at 1.2×, blown up at
/// 1.3×, so the limit is conservative by about a fifth, the element's consistent mass being
/// heavier than its lumped `m_T`).
#[test]
fn a_thread_on_a_face_has_the_explicit_limit_that_is_checked() {
    let text = |dt: f64, force: bool| {
        let rest = "threads: [ThreadSpec(start: (-0.4, 0.0, 0.0006), end: (0.4, 0.0, 0.0006), \
                    elements: 8, velocity: (0.0, 0.0, -0.2))],";
        let body = "BodySpec(shape: cuboid(half_extents: (1.0, 1.0, 0.1)), density: 1000.0, \
                    position: (0.0, 0.0, -0.1))";
        scene(body, rest, dt, 0.01)
            .replace(
                "duration: 1e-2)",
                &format!("duration: 1e-2, force_step: {force})"),
            )
            .replace("bodies: [", "thread_penalty: 1e10, bodies: [")
    };
    let probe = Simulation::from_ron_str(&text(1e-7, false), "rigid").unwrap();
    let c = probe.contact_step().expect("a contact limit");
    eprintln!("thread on a face: {c:?}");
    assert_eq!(c.pair.to_string(), "thread–body");
    assert!(probe.critical().unwrap().dt > c.dt);
    let fine = run(&text(0.1 * c.dt, false)).1;
    let error = fine.audit.unwrap().relative_error;
    eprintln!("energy at 0.1x: {error:e}");
    assert!(error.abs() < 5e-3, "{error:e}");
    assert!(fine.warnings.is_empty(), "{:?}", fine.warnings);
    Simulation::from_ron_str(&text(c.dt, false), "rigid")
        .unwrap()
        .run()
        .unwrap();
    let refused = Simulation::from_ron_str(&text(1.5 * c.dt, false), "rigid");
    let message = format!("{:#}", refused.err().expect("1.5x must be refused"));
    for needle in ["penalty contact", "thread–body", "rigid.thread_penalty"] {
        assert!(message.contains(needle), "{needle:?}: {message}");
    }
    assert!(
        !message.contains("implicit"),
        "bodies step explicitly: {message}"
    );
    let forced = Simulation::from_ron_str(&text(1.5 * c.dt, true), "rigid")
        .unwrap()
        .run();
    let blown = format!("{:#}", forced.expect_err("1.5x forced must blow up"));
    assert!(blown.contains("run stopped"), "{blown}");
}

/// A body from a mesh file is the convex hull of its vertices: a unit cube written as a
/// Wavefront OBJ and as an ASCII and a binary STL (with a vertex inside it, which the hull
/// drops), scaled by 0.4 and taken relative to the scene file, has the mass and inertia of
/// `cuboid(half_extents: (0.2, 0.2, 0.2))` to 1e-12 and the resolved scene lists the hull's 8
/// corners. A mesh that cannot be a body is refused with the field, the file and why.
#[test]
fn a_mesh_file_body_is_the_hull_of_its_vertices() {
    let dir = std::env::temp_dir().join(format!("snare-mesh-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let corners: Vec<[f64; 3]> = (0..8)
        .map(|i| [0, 1, 2].map(|a| if i >> a & 1 == 1 { 0.5 } else { -0.5 }))
        .collect();
    // Two triangles a face, each face of the cube at `axis = ±0.5`.
    let mut triangles: Vec<[usize; 3]> = vec![];
    for axis in 0..3 {
        for side in [0, 1] {
            let face: Vec<usize> = (0..8).filter(|i| i >> axis & 1 == side).collect();
            triangles.push([face[0], face[1], face[3]]);
            triangles.push([face[0], face[3], face[2]]);
        }
    }
    let mut obj: String = corners
        .iter()
        .map(|c| format!("v {} {} {}\n", c[0], c[1], c[2]))
        .collect();
    obj += "v 0.1 0.0 0.0\n";
    for t in &triangles {
        obj += &format!("f {} {} {}\n", t[0] + 1, t[1] + 1, t[2] + 1);
    }
    obj += "f 9 1 2\n";
    std::fs::write(dir.join("cube.obj"), obj).unwrap();
    let mut stl = String::from("solid cube\n");
    for t in &triangles {
        stl += "facet normal 0 0 0\nouter loop\n";
        for &v in t {
            let c = corners[v];
            stl += &format!("vertex {} {} {}\n", c[0], c[1], c[2]);
        }
        stl += "endloop\nendfacet\n";
    }
    stl += "endsolid cube\n";
    std::fs::write(dir.join("cube.stl"), stl).unwrap();
    let mut binary = vec![0u8; 80];
    binary.extend((triangles.len() as u32).to_le_bytes());
    for t in &triangles {
        binary.extend([0u8; 12]);
        for &v in t {
            for x in corners[v] {
                binary.extend((x as f32).to_le_bytes());
            }
        }
        binary.extend([0u8; 2]);
    }
    std::fs::write(dir.join("cube_binary.stl"), binary).unwrap();

    let body = |shape: &str| {
        format!("BodySpec(shape: {shape}, density: 500.0, position: (0.0, 0.0, 0.0))")
    };
    let reference = Simulation::from_ron_str(
        &scene(
            &body("cuboid(half_extents: (0.2, 0.2, 0.2))"),
            "",
            1e-3,
            0.01,
        ),
        "rigid",
    )
    .unwrap();
    let mass = |sim: &Simulation| {
        let st = sim.state();
        (
            st.lumped_mass[st.bodies.slots[0] as usize],
            st.bodies.inertia[0],
        )
    };
    let (m0, i0) = mass(&reference);
    for file in ["cube.obj", "cube.stl", "cube_binary.stl"] {
        let text = scene(
            &body(&format!("mesh(path: {file:?}, scale: 0.4)")),
            "",
            1e-3,
            0.01,
        );
        let path = dir.join("mesh_scene.ron");
        std::fs::write(&path, text).unwrap();
        let mut sim = Simulation::from_file(&path).unwrap();
        let (m, i) = mass(&sim);
        eprintln!("{file}: mass {m} ({m0}), inertia {i:?} ({i0:?})");
        assert!(
            (m / m0 - 1.0).abs() < 1e-12,
            "{file}: mass {m} against {m0}"
        );
        assert!((i - i0).abs().max_element() < 1e-12 * i0.x, "{file}: {i:?}");
        let shape = &sim.scene().rigid.as_ref().unwrap().bodies[0].shape;
        match shape {
            snare::engine::scene::BodyShape::ConvexHull { points } => {
                assert_eq!(points.len(), 8, "{file}");
                assert!(
                    points
                        .iter()
                        .all(|p| (p.abs() - 0.2).abs().max_element() < 1e-7)
                );
            }
            other => panic!("{file}: {other:?}"),
        }
        sim.run().unwrap();
    }

    let refused = |shape: &str| {
        let path = dir.join("mesh_scene.ron");
        std::fs::write(&path, scene(&body(shape), "", 1e-3, 0.01)).unwrap();
        format!("{:#}", Simulation::from_file(&path).err().expect(shape))
    };
    std::fs::write(
        dir.join("flat.obj"),
        "v 0 0 0\nv 1 0 0\nv 0 1 0\nv 1 1 0\nf 1 2 3\nf 2 4 3\n",
    )
    .unwrap();
    std::fs::write(dir.join("cube.ply"), "ply\n").unwrap();
    for (shape, needles) in [
        (
            r#"mesh(path: "missing.obj")"#,
            &["rigid.bodies[0].shape.path", "missing.obj"][..],
        ),
        (r#"mesh(path: "flat.obj")"#, &["flat.obj", "one plane"][..]),
        (
            r#"mesh(path: "cube.ply")"#,
            &["cube.ply", ".obj (Wavefront) or .stl"][..],
        ),
        (
            r#"mesh(path: "cube.obj", scale: 0.0)"#,
            &["rigid.bodies[0].shape.scale: 0 is"][..],
        ),
        (
            r#"mesh(path: "cube.obj", scale: 1000.0)"#,
            &["cube.obj", "beyond ±100 m", "`scale`"][..],
        ),
    ] {
        let message = refused(shape);
        for needle in needles {
            assert!(message.contains(needle), "{needle:?}: {message}");
        }
    }
}

/// Bodies from a file (`rigid.file`, relative to the scene file; a mesh in it relative to the
/// file) follow the scene's own, in the file's order; RON and JSON read alike, and the resolved
/// scene lists them all. A file with a syntax error is refused with its line and column.
#[test]
fn bodies_are_read_from_a_file_after_the_scenes_own() {
    let dir = std::env::temp_dir().join(format!("snare-bodies-{}", std::process::id()));
    std::fs::create_dir_all(dir.join("debris")).unwrap();
    std::fs::write(
        dir.join("debris/tetra.obj"),
        "v 0 0 0\nv 1 0 0\nv 0 1 0\nv 0 0 1\nf 1 2 3\nf 1 2 4\nf 1 3 4\nf 2 3 4\n",
    )
    .unwrap();
    std::fs::write(
        dir.join("debris/bodies.ron"),
        "[\n  BodySpec(shape: ball(radius: 0.1), density: 100.0, position: (1.0, 0.0, 0.0)),\n  \
         BodySpec(shape: mesh(path: \"tetra.obj\", scale: 0.5), density: 100.0, position: (2.0, 0.0, 0.0)),\n]\n",
    )
    .unwrap();
    std::fs::write(
        dir.join("debris/bodies.json"),
        r#"[{"shape": {"ball": {"radius": 0.1}}, "density": 100.0, "position": [1.0, 0.0, 0.0]},
            {"shape": {"mesh": {"path": "tetra.obj", "scale": 0.5}}, "density": 100.0, "position": [2.0, 0.0, 0.0]}]"#,
    )
    .unwrap();
    let own = "BodySpec(shape: cuboid(half_extents: (0.1, 0.1, 0.1)), density: 100.0, \
               position: (0.0, 0.0, 0.0))";
    let with = |file: &str| {
        let path = dir.join("scene.ron");
        let text = scene(own, "", 1e-3, 0.01)
            .replace("bodies: [", &format!("file: Some({file:?}), bodies: ["));
        std::fs::write(&path, text).unwrap();
        Simulation::from_file(&path)
    };
    let mut centres = vec![];
    for file in ["debris/bodies.ron", "debris/bodies.json"] {
        let sim = with(file).unwrap();
        let rigid = sim.scene().rigid.as_ref().unwrap();
        assert!(rigid.file.is_none() && rigid.bodies.len() == 3, "{rigid:?}");
        let here: Vec<_> = sim.bodies().map(|b| b.center).collect();
        // The scene's cube, the file's ball, then its tetrahedron (0.5 m edges: centroid at
        // an eighth of them along each axis from its corner).
        assert_eq!(here[0], Vec3::ZERO);
        assert_eq!(here[1], Vec3::new(1.0, 0.0, 0.0));
        assert!(
            (here[2] - Vec3::new(2.125, 0.125, 0.125)).length() < 1e-12,
            "{here:?}"
        );
        centres.push(here);
    }
    assert_eq!(centres[0], centres[1]);
    std::fs::write(
        dir.join("debris/broken.ron"),
        "[\n  BodySpec(shape: ball(radius: 0.1),\n  density: )\n]\n",
    )
    .unwrap();
    let message = format!("{:#}", with("debris/broken.ron").err().unwrap());
    for needle in ["rigid.file", "broken.ron:3:"] {
        assert!(message.contains(needle), "{needle:?}: {message}");
    }
}

/// A 2 m net (four 0.3 kg bullets at 10 m/s, 30° out from the travel; soft 1 GPa threads, so
/// the step is 1e-5 s) shot broadside at a free 10 kg cylinder 2 m ahead wraps it and hands it
/// the momentum of an impact, to the same bits on one thread as on the pool: with nothing outside acting, both momenta of the whole (the
/// cylinder's spin included) are kept to round-off (measured 6e-14 N s and 1.4e-12 N m s)
/// and the energy to the step's error (4.5e-3; bound 1e-2); at 1 s the cylinder moves along
/// the travel between the perfectly inelastic impact's `P/(M + m)` (0.92 m/s) and the elastic
/// one's `2P/(M + m)` (1.84 m/s): measured 1.18 m/s.
#[test]
fn a_net_shot_at_a_cylinder_hands_it_an_impacts_momentum() {
    let text = r#"Scene(
        name: "wrap",
        thread: ThreadModel(section: circular(young: 1e9, diameter: 0.001, density: 1440.0),
                            axial: slack, bending: paper),
        net: Some(NetSpec(size: (2.0, 2.0), mesh: 0.5, elements_per_cell: 1, travel: (0.0, 0.0, 1.0),
                          fold: compact(scale: 0.1),
                          bullets: Some(NetBullets(mass: 0.3, speed: 10.0, angle_deg: 30.0)))),
        rigid: Some(RigidSpec(bodies: [BodySpec(shape: cylinder(half_height: 0.4, radius: 0.2),
                    density: 100.0, position: (0.0, 0.0, 2.0), orientation: (0.0, 0.0, 1.5707963267948966))],
                    thread_penalty: 1e7, points: 8)),
        gravity: none,
        solver: dynamic(DynamicSolver(integrator: velocity_verlet, dt: 1e-5, duration: 1.0, output_every: 100)),
    )"#;
    let mut sim = Simulation::from_ron_str(text, "wrap").unwrap();
    let p = sim.momenta().0;
    let summary = sim.run().unwrap();
    // The bodies' contact search runs in parallel, its results applied in a fixed order: one
    // thread gives the same bits.
    let alone = snare::systems::par::with_threads(1, || {
        let mut one = Simulation::from_ron_str(text, "wrap").unwrap();
        one.run().unwrap();
        one.state().q.clone()
    });
    assert!(alone == sim.state().q, "one thread and the pool differ");
    let audit = summary.audit.unwrap();
    let cylinder = sim.bodies().next().unwrap();
    // The summary and its brief report the body at the end.
    assert_eq!(summary.bodies[0].velocity, cylinder.velocity.to_array());
    assert!(
        summary.brief().contains("body 0: at ("),
        "{}",
        summary.brief()
    );
    let big = sim.state().lumped_mass[sim.state().bodies.slots[0] as usize];
    // Four bullets and 2 × 5 threads of 2 m.
    let small = 4.0 * 0.3 + 20.0 * 1440.0 * std::f64::consts::PI * 0.0005_f64.powi(2);
    let inelastic = p.z / (big + small);
    eprintln!(
        "net on cylinder: v {:?} ({inelastic} to {}), drifts {:?} {:?}, audit {:e}",
        cylinder.velocity,
        2.0 * inelastic,
        audit.linear_momentum_drift_n_s,
        audit.angular_momentum_drift_n_m_s,
        audit.relative_error
    );
    assert!(audit.linear_momentum_drift_n_s.unwrap() < 1e-11);
    assert!(audit.angular_momentum_drift_n_m_s.unwrap() < 1e-11);
    assert!(audit.relative_error.abs() < 1e-2);
    let v = cylinder.velocity.z;
    assert!(
        v > inelastic && v < 2.0 * inelastic,
        "{v} against {inelastic}"
    );
}
