//! The `snare` command line: `run` a scene (the default), `check` one.

use anyhow::Result;
use clap::{Parser, Subcommand};
use std::path::PathBuf;
use std::process::ExitCode;

/// The scene `snare` runs with no arguments.
const DEFAULT_SCENE: &str = "scenes/cantilever.ron";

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
    /// Validate a scene; exit 2 with the reason if it is invalid.
    Check {
        /// The scene file (RON).
        scene: PathBuf,
    },
}

fn run(scene: PathBuf, out: PathBuf) -> Result<()> {
    let mut sim = snare::Simulation::from_file(&scene)?;
    let summary = sim.run()?;
    sim.write_outputs(&out, &summary)?;
    println!("{}", summary.to_json());
    eprintln!("wrote {}", out.display());
    Ok(())
}

fn main() -> ExitCode {
    let cli = Cli::parse();
    let command = cli.command.unwrap_or(Command::Run {
        scene: DEFAULT_SCENE.into(),
        out: "out".into(),
    });
    match command {
        Command::Run { scene, out } => match run(scene, out) {
            Ok(()) => ExitCode::SUCCESS,
            Err(e) => {
                eprintln!("error: {e:#}");
                ExitCode::FAILURE
            }
        },
        Command::Check { scene } => match snare::engine::scene::load_scene_file(&scene) {
            Ok(s) => {
                println!("{}: ok ({} threads)", scene.display(), s.threads.len());
                ExitCode::SUCCESS
            }
            Err(e) => {
                eprintln!("error: {e}");
                ExitCode::from(2)
            }
        },
    }
}
