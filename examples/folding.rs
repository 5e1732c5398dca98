//! Draws the initial configurations of the net's folds (docs/folding.md):
//! `cargo run --release --example folding -- docs/img/folding.png`.

use snare::Simulation;
use snare::engine::net::net_axes;
use snare::engine::scene::{Fold, parse_scene};
use snare::snapshot::{Snapshot, View, render};

fn main() -> anyhow::Result<()> {
    let out = std::env::args().nth(1).unwrap_or("folding.png".into());
    let text = std::fs::read_to_string("scenes/paper_deploy.ron")?;
    let base = parse_scene(&text, "scenes/paper_deploy.ron")?;
    let mut shots = vec![];
    for (fold, per, label) in [
        (Fold::Flat, 1, "flat (design)"),
        (Fold::Compact { scale: 0.3 }, 1, "compact(scale: 0.3)"),
        (
            Fold::Accordion {
                angle_deg: 60.0,
                wavelength: 1.0,
            },
            8,
            "accordion(60°, 1 m), 8 el/cell",
        ),
    ] {
        let mut scene = base.clone();
        let net = scene.net.as_mut().expect("the paper scene has a net");
        net.fold = fold;
        net.elements_per_cell = per;
        if !matches!(fold, Fold::Compact { .. }) {
            scene.thread.axial = snare::engine::ancf::AxialLaw::Full;
        }
        if let snare::engine::scene::Solver::Dynamic(d) = &mut scene.solver {
            d.dt = 1e-7;
        }
        let sim = Simulation::from_scene(scene)?;
        let mut shot = Snapshot::take(sim.state(), None);
        shot.label = label.to_string();
        shots.push(shot);
    }
    render(
        &shots,
        net_axes(base.net.as_ref().unwrap().travel),
        View::Oblique,
        "initial configurations of the 4 m net (oblique view, travel up)",
        out.as_ref(),
    )?;
    eprintln!("wrote {out}");
    Ok(())
}
