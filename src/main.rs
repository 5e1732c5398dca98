//! The `snare` command line: `run` a scene (the default), `check` one.

use anyhow::Result;
use clap::{Parser, Subcommand};
use std::path::PathBuf;
use std::process::ExitCode;

/// The scene `snare` runs with no arguments.
const DEFAULT_SCENE: &str = "scenes/paper_capture.ron";

#[derive(Parser)]
#[command(
    name = "snare",
    version,
    about = "Tethered-net capture of space debris"
)]
struct Cli {
    #[command(subcommand)]
    command: Option<Command>,
}

#[derive(Subcommand)]
enum Command {
    /// Load a scene, run it, write summary.json and timeseries.csv.
    Run {
        /// The scene file (RON).
        #[arg(default_value = DEFAULT_SCENE)]
        scene: PathBuf,
        /// Output folder.
        #[arg(long, default_value = "out")]
        out: PathBuf,
    },
    /// Measure the speed–accuracy trade of a dynamic scene: every integrator at a ladder of
    /// steps; writes tradeoff.csv and tradeoff.png (error against wall time).
    Tradeoff {
        /// The scene file (RON), dynamic.
        #[arg(default_value = "scenes/pendulum.ron")]
        scene: PathBuf,
        /// Output folder.
        #[arg(long, default_value = "out")]
        out: PathBuf,
    },
    /// Run a parameter study (cases in parallel); writes sweep.csv, cases/NNN/, area plots and
    /// snapshots.
    Sweep {
        /// The study file (RON).
        study: PathBuf,
        /// Output folder.
        #[arg(long, default_value = "out")]
        out: PathBuf,
    },
    /// Validate a scene; exit 2 with the reason if it is invalid.
    Check {
        /// The scene file (RON).
        scene: PathBuf,
    },
}

fn run(scene: PathBuf, out: PathBuf) -> Result<()> {
    let mut sim = snare::Simulation::from_file(&scene)?;
    match sim.run() {
        Ok(summary) => {
            sim.write_outputs(&out, &summary)?;
            println!("{}", summary.to_json());
            eprintln!("wrote {}", out.display());
            Ok(())
        }
        Err(e) => {
            // A blow-up still leaves valid outputs for the part that ran.
            if let Some(failed) = e.downcast_ref::<snare::simulation::RunFailed>() {
                sim.write_outputs(&out, &failed.summary)?;
                eprintln!("wrote {} (up to the failure)", out.display());
            }
            Err(e)
        }
    }
}

fn tradeoff(scene: PathBuf, out: PathBuf) -> Result<()> {
    let parsed = snare::engine::scene::load_scene_file(&scene)?;
    let rows = snare::tradeoff::study(&parsed)?;
    let csv = snare::tradeoff::to_csv(&rows);
    snare::output::write_atomic(&out.join("tradeoff.csv"), csv.as_bytes())?;
    snare::tradeoff::plot(&rows, &parsed.name).write_png(&out.join("tradeoff.png"))?;
    print!("{csv}");
    eprintln!("wrote {}/tradeoff.csv and tradeoff.png", out.display());
    Ok(())
}

fn sweep(study: PathBuf, out: PathBuf) -> Result<()> {
    let (parsed, base) = snare::sweep::load(&study)?;
    let results = snare::sweep::run(&parsed, &base, &out)?;
    print!("{}", snare::sweep::table(&parsed, &results));
    eprintln!("wrote {}", out.display());
    Ok(())
}

/// Exit 0, or print the error chain and exit 1.
fn report(result: Result<()>) -> ExitCode {
    match result {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("error: {e:#}");
            ExitCode::FAILURE
        }
    }
}

fn main() -> ExitCode {
    let cli = Cli::parse();
    let command = cli.command.unwrap_or(Command::Run {
        scene: DEFAULT_SCENE.into(),
        out: "out".into(),
    });
    match command {
        Command::Run { scene, out } => report(run(scene, out)),
        Command::Tradeoff { scene, out } => report(tradeoff(scene, out)),
        Command::Sweep { study, out } => report(sweep(study, out)),
        Command::Check { scene } => match snare::Simulation::from_file(&scene) {
            Ok(sim) => {
                print!(
                    "{}: ok ({} threads, {} elements, {} DOFs)",
                    scene.display(),
                    sim.state.thread_nodes.len(),
                    sim.state.elements.slots.len(),
                    sim.state.n_dofs()
                );
                match sim.critical {
                    Some(c) => println!(", explicit critical step {:.3e} s", c.dt),
                    None => println!(),
                }
                ExitCode::SUCCESS
            }
            Err(e) => {
                eprintln!("error: {e:#}");
                ExitCode::from(2)
            }
        },
    }
}
