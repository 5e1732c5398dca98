//! The README's "Verified" section states what the tests assert: each tolerance it quotes is
//! paired here with the assertion that holds it, and both are read from the files. Changing a
//! bound in a test without the README (or the README without the test) fails this test.
//! Whitespace is compared collapsed, so the README's line wrapping does not matter.

/// `(claim in the README, test file, the assertion's text in that file)`.
const CLAIMS: &[(&str, &str, &str)] = &[
    (
        "a distributed contact's dashpots sum to the restitution's damping density along the thread to 2e-3",
        "tests/contact.rs",
        "assert!(mean.abs() < 2e-3, \"mean relative deviation {mean:e}\");",
    ),
    (
        "a torque-free symmetric top's axis precesses at Euler's rate to 1e-5",
        "tests/rigid.rs",
        "assert!(errors[0] < 1e-5, \"axis off by {:e}\", errors[0]);",
    ),
    (
        "a cube's elastic face-on impact swaps velocities to 2e-5 m/s",
        "tests/rigid.rs",
        "assert!(errors[0] < 2e-5, \"velocities off by {:e}\", errors[0]);",
    ),
    (
        "a thread or a sphere striking a body keeps both momenta to 1e-12",
        "tests/rigid.rs",
        "assert!(audit.angular_momentum_drift_n_m_s.unwrap() < 1e-12);",
    ),
    (
        "a sphere leaves a box at the set restitution to 1 %",
        "tests/rigid.rs",
        "assert!( (relative.z / 0.5 - 1.0).abs() < 0.01,",
    ),
    (
        "a thread falling on a face at 1.5× the reported explicit limit is refused",
        "tests/rigid.rs",
        "refused.err().expect(\"1.5x must be refused\")",
    ),
    (
        "a plate sliding along a taut thread loses the speed of the regularized Coulomb law to 1 %",
        "tests/rigid.rs",
        "assert!(((v0 - v.x) / (v0 - expected) - 1.0).abs() < 0.01, \"{v:?}\");",
    ),
    (
        "units with feedback are on after every step exactly when its area ratio is below the held one",
        "tests/corner_units.rs",
        "assert_eq!(on, decided);",
    ),
    (
        "the self-contact's stiffness and damping matrices agree with finite differences to 1e-7",
        "tests/self_contact.rs",
        "worst < 1e-7 * scale,",
    ),
    (
        "a thread pressed into a clamped beam sags to the beam's closed form to 1e-5",
        "tests/self_contact.rs",
        "assert!((sag - delta).abs() < 1e-5 * delta, \"sag {sag} vs {delta}\");",
    ),
    (
        "a thread falling onto a free one swaps velocities with it to 1e-5 of the speed",
        "tests/self_contact.rs",
        "(a[2] + v).abs() < 1e-5 * v && b[2].abs() < 1e-5 * v,",
    ),
    (
        "a tethered pair in the Hill frame librates about the radial at √3 n to 1e-5",
        "tests/tether.rs",
        "assert!((period / exact - 1.0).abs() < 1e-5);",
    ),
    (
        "a tethered mass's pendulum period within 1e-6 of the closed form",
        "tests/tether.rs",
        "assert!((period / exact - 1.0).abs() < 1e-6);",
    ),
    (
        "the brake's dissipation equals the work of its tension to 1e-10",
        "tests/tether.rs",
        "assert!(gap.abs() < 1e-10);",
    ),
    (
        "the braked mass stops where the closed form says to 1e-5",
        "tests/tether.rs",
        "assert!((paid / lf - 1.0).abs() < 1e-5);",
    ),
    (
        "keeps its angular momentum to 1e-10 and the balance credits the motor's work to 1e-5",
        "tests/tether.rs",
        "assert!(worst < 1e-10, \"{worst}\");",
    ),
    (
        "the balance credits the motor's work to 1e-5",
        "tests/tether.rs",
        "audit.relative_error.abs() < 1e-5,",
    ),
    (
        "a net's momentum after its units' burn is their impulse to one step's impulse, with nothing across it to 1e-12 N s",
        "tests/corner_units.rs",
        "(along - 4.0 * force * tau).abs() <= 1.001 * 4.0 * force * h, \"{along}\" ); assert!(across < 1e-12, \"{across}\");",
    ),
    (
        "meets the statics closed form of both the winch's pull and the reeled-in string to 1e-9 m",
        "tests/closing.rs",
        "(r - expected).abs() < 1e-9",
    ),
    (
        "the assembled tangent agrees with finite differences to 1e-6",
        "tests/closing.rs",
        "err < 1e-6 * norm",
    ),
    (
        "closes its energy balance to 1e-3 with the winch's work credited, the drawstring's time-discrete work within 1e-5 of it",
        "tests/closing.rs",
        "assert!(audit.closing_injected_j.abs() < 1e-5 * audit.winch_work_j); assert!(audit.unattributed_j.abs() < 1e-9 * audit.energy_scale_j); assert!(audit.relative_error.abs() < 1e-3);",
    ),
    (
        "within 1.5e-6 m of the closed form (implicit schemes) and 1.5e-3 m with velocity Verlet",
        "tests/orbit.rs",
        "err < 1.5e-6",
    ),
    (
        "and 1.5e-3 m with velocity Verlet",
        "tests/orbit.rs",
        "fine < 1.5e-3",
    ),
    (
        "the Jacobi integral to 1e-9 of the kinetic energy (Newmark)",
        "tests/orbit.rs",
        "drift < 1e-9 * scale",
    ),
    (
        "a radial thread's gravity-gradient stretch within 1e-7 of its closed form",
        "tests/orbit.rs",
        "(moved - sign * exact).abs() < 1e-7 * exact",
    ),
    (
        "against finite differences: < 1e-6 relative",
        "tests/assembly.rs",
        "worst_k / scale_k < 1e-6",
    ),
    (
        "Elastica within 0.5 % at 16 elements",
        "tests/elastica.rs",
        "ew < 5e-3 && eu < 5e-3",
    ),
    (
        "below 1e-7 at 64 elements, at least 10× smaller a halving",
        "tests/elastica.rs",
        "assert!(errors[2] < 1e-7, \"{law}: {errors:?}\"); assert!( errors.windows(2).all(|e| e[1] < 0.1 * e[0]),",
    ),
    (
        "4 elements meet the closed-form elastica within 1.5e-4 at λ = 1 and 7e-3 up to λ = 20, at least 5× closer than the full rule",
        "tests/elastica.rs",
        "let bound = if lambda == 1.0 { 1.5e-4 } else { 7e-3 }; assert!( lobatto < bound,",
    ),
    (
        "With Exudyn's strain and curvature measures the 64-element elastica is Exudyn's tip within 5e-8",
        "tests/elastica.rs",
        "(w - exudyn.0).abs() < 5e-8 && (u - exudyn.1).abs() < 5e-8",
    ),
    (
        "a free element has only its 5 rigid modes under either rule",
        "engine/tests/ancf_element.rs",
        "assert_eq!( zeros, 5,",
    ),
    (
        "axial tip load against the Green-strain closed form to 1e-10",
        "tests/statics.rs",
        "(d[0] - exact).abs() < 1e-10 * exact",
    ),
    (
        "fixed–free bar's first frequency c/(4L) within 1 %",
        "tests/dynamics.rs",
        "(f - 250.0).abs() < 0.01 * 250.0",
    ),
    (
        "to 1e-13 (Verlet, symplectic Euler; Newmark to 1e-8, its Newton tolerance)",
        "tests/stability.rs",
        "(Integrator::VelocityVerlet, 1e-13), (Integrator::SymplecticEuler, 1e-13), (Integrator::Newmark, 1e-8),",
    ),
    (
        "observed orders of convergence 2 (Verlet, Newmark, generalized-α, energy–momentum) and 1 (symplectic Euler)",
        "tests/dynamics.rs",
        "(\"velocity_verlet\", 2.0, 0.25, true), (\"symplectic_euler\", 1.0, 0.25, true), (\"newmark\", 2.0, 0.3, false), (\"generalized_alpha(rho_inf=0.8)\", 2.0, 0.3, false), (\"energy_momentum\", 2.0, 0.3, false),",
    ),
    (
        "energy to 1e-7 of its scale",
        "tests/energy_momentum.rs",
        "assert!(a.relative_error.abs() < 1e-7,",
    ),
    (
        "momenta to 1e-9",
        "tests/energy_momentum.rs",
        "assert!(a.angular_momentum_drift_n_m_s.unwrap() < 1e-9 * momentum);",
    ),
    (
        "`F̄·Δe = ΔU` to 1e-12 for every law",
        "engine/tests/ancf_element.rs",
        "assert!(err < 1e-12, \"{bending:?} {axial:?} {trial}: {err:e}\");",
    ),
    (
        "the critical step of a chain near 0.2 l/c (test bound 25 %)",
        "tests/stability.rs",
        "(dt / rule - 1.0).abs() < 0.25",
    ),
    (
        "(bound 2 %; the Lanczos estimate matches a dense eigensolve of its own matrices to 1e-5)",
        "systems/src/integrate/critical.rs",
        "assert!((dt - dense).abs() < 1e-5 * dense, \"{dt} against {dense}\");",
    ),
    (
        "(bound 2 %;",
        "systems/src/integrate/critical.rs",
        "assert!((limit - flat_dense).abs() < 0.02 * flat_dense);",
    ),
    (
        "explicit at 0.9× bounded (energy error below 1e-3 of the swing)",
        "tests/stability.rs",
        "worst < 1e-3 * swing",
    ),
    (
        "caught before step 2,000",
        "tests/stability.rs",
        "stopped < 2000",
    ),
    (
        "implicit at 100× converges with no rejected step",
        "tests/stability.rs",
        "assert_eq!(s.rejected_steps, Some(0), \"{integrator}\");",
    ),
    (
        "rejects at most 1 % of its steps with full Newton (10 % modified) and keeps the bullets within 2 cm of Verlet's",
        "tests/dynamics.rs",
        "[(\"full\", 1, 5), (\"modified\", 10, 12)]",
    ),
    (
        "keeps the bullets within 2 cm of Verlet's",
        "tests/dynamics.rs",
        "apart < 2e-2",
    ),
    (
        "against `4 m_b v cos θ / (4 m_b + m_net)` to 1e-9, the paper's peak area within 2 %",
        "tests/deployment.rs",
        "(m.max_area_ratio - 0.92).abs() < 0.02 * 0.92",
    ),
    (
        "to 1e-9, the paper's peak area",
        "tests/deployment.rs",
        "(travel - vc * t).abs() < 1e-9 * vc * t",
    ),
    (
        "impact duration π/√(2p/m) within 1 %",
        "tests/contact.rs",
        "(duration - expected).abs() < 0.01 * expected",
    ),
    (
        "a set restitution 0.5 or 0.2 within 1 %",
        "tests/contact.rs",
        "(v / e - 1.0).abs() < 0.01",
    ),
    (
        "creeps at the regularized law's closed-form speed below the friction angle (1 %)",
        "tests/contact.rs",
        "(v / creep - 1.0).abs() < 0.01",
    ),
    (
        "slides with `g (sin θ − μ cos θ)` above it (0.5 %)",
        "tests/contact.rs",
        "(v / 0.5 / expected - 1.0).abs() < 5e-3",
    ),
    (
        "an oblique sphere impact loses `2 μ u_n` of its slip (1 %)",
        "tests/contact.rs",
        "((1.0 - w) / 0.8 - 1.0).abs() < 0.01",
    ),
    (
        "momentum through contact to 1e-12",
        "tests/contact.rs",
        "(p1 - p0).length() < 1e-12 * p0.length()",
    ),
    (
        "(4 of 4 with contact off, 0 with it on)",
        "tests/contact.rs",
        "assert_eq!(with, 0, \"{warnings:?}\"); let (without, warnings) = run(\"1e-9\"); assert_eq!(without, 4);",
    ),
    (
        "the line law on a straight thread within 2e-3 of its closed form across element ends",
        "tests/contact.rs",
        "worst < 2e-3",
    ),
    (
        "under 2 J injected by contact (measured −0.43 J) where the point contact injects over 50 J",
        "tests/contact.rs",
        "assert!(point > 50.0, \"the point contact's injection: {point} J\"); assert!(distributed.abs() < 2.0, \"{distributed} J\");",
    ),
    (
        "the split by mechanism sums to velocity Verlet's error to 1e-9 of the energy scale",
        "tests/dynamics.rs",
        "(a.integrator_error_j - parts).abs() < 1e-9 * a.energy_scale_j",
    ),
    (
        "Modified Newton reaches full Newton's answer (test bound 1e-6 m",
        "tests/dynamics.rs",
        "(full - modified).length() < 1e-6",
    ),
    (
        "with under a tenth as many factorizations as iterations",
        "tests/dynamics.rs",
        "factors * 10 < its",
    ),
];

/// `text` with every run of whitespace made one space.
fn collapsed(text: &str) -> String {
    text.split_whitespace().collect::<Vec<_>>().join(" ")
}

#[test]
fn the_readmes_tolerances_are_the_tests() {
    let readme = collapsed(&std::fs::read_to_string("README.md").unwrap());
    let verified = readme
        .split("## Verified")
        .nth(1)
        .expect("the README has a Verified section");
    let mut wrong = vec![];
    for &(claim, file, assertion) in CLAIMS {
        if !verified.contains(claim) {
            wrong.push(format!("README no longer claims {claim:?}"));
        }
        let source = collapsed(&std::fs::read_to_string(file).unwrap());
        if !source.contains(assertion) {
            wrong.push(format!(
                "{file} no longer asserts {assertion:?} ({claim:?})"
            ));
        }
    }
    assert!(wrong.is_empty(), "{}", wrong.join("\n"));
}
