//! The `snare` command line: `run` a scene (the default), `resume` one from its checkpoint,
//! `check` one, measure a `tradeoff`, run a `sweep` (or a shard of one) and `merge` shards.

use anyhow::{Context, Result};
use clap::{Parser, Subcommand};
use indicatif::{ProgressBar, ProgressStyle};
use snare::checkpoint::CheckpointPlan;
use snare::simulation::RunStatus;
use snare::vtk::FrameWriter;
use std::io::IsTerminal;
use std::path::{Path, PathBuf};
use std::process::ExitCode;
use std::sync::atomic::Ordering;

/// The scene `snare` runs with no arguments.
const DEFAULT_SCENE: &str = "scenes/paper_capture.ron";

#[derive(Parser)]
#[command(
    name = "snare",
    version = snare::provenance::VERSION,
    about = "Tethered-net capture of space debris"
)]
struct Cli {
    #[command(subcommand)]
    command: Option<Command>,
}

#[derive(Subcommand)]
enum Command {
    /// Load a scene, run it, write summary.json and timeseries.csv (and frames, checkpoints).
    Run {
        /// The scene file (RON).
        #[arg(default_value = DEFAULT_SCENE)]
        scene: PathBuf,
        /// Set a field by its path before the scene is validated, as if the file said so:
        /// `--set solver.dt=5e-6 --set net.bullets.mass=5` (a JSON value or a bare variant
        /// name such as `newmark`).
        #[arg(long = "set", value_name = "PATH=VALUE")]
        sets: Vec<snare::engine::scene::set::Set>,
        #[command(flatten)]
        options: RunOptions,
    },
    /// Continue a run from its checkpoint; the results are those of an uninterrupted run.
    Resume {
        /// The checkpoint file (`checkpoint.json` in a run's output folder).
        checkpoint: PathBuf,
        #[command(flatten)]
        options: RunOptions,
    },
    /// Measure the speed–accuracy trade of a dynamic scene: every integrator at a ladder of
    /// steps; writes tradeoff.csv and tradeoff.png (error against wall time).
    Tradeoff {
        /// The scene file (RON), dynamic.
        #[arg(default_value = "scenes/pendulum.ron")]
        scene: PathBuf,
        /// Output folder (default `out/tradeoff_<scene file stem>`).
        #[arg(long)]
        out: Option<PathBuf>,
    },
    /// Run a parameter study (cases in parallel); writes sweep.csv, cases/NNN/, area plots and
    /// snapshots.
    Sweep {
        /// The study file (RON).
        study: PathBuf,
        /// Output folder (default `out/<study file stem>`).
        #[arg(long)]
        out: Option<PathBuf>,
        /// Run only shard K of N (1 ≤ K ≤ N): the cases c with c mod N = K − 1, for a
        /// cluster's job array (`--shard $SLURM_ARRAY_TASK_ID/N`); join with `snare merge`.
        #[arg(long, value_parser = parse_shard)]
        shard: Option<snare::sweep::Shard>,
    },
    /// Join the tables of sweep shards (`snare sweep --shard`) into one sweep.csv with plots.
    Merge {
        /// The shards' output folders.
        #[arg(required = true)]
        shards: Vec<PathBuf>,
        /// Output folder of the joined study (default `out/merged`).
        #[arg(long, default_value = "out/merged")]
        out: PathBuf,
    },
    /// Validate a scene; exit 2 with the reason if it is invalid.
    Check {
        /// The scene file (RON).
        scene: PathBuf,
        /// Set a field by its path first, as `run --set` does.
        #[arg(long = "set", value_name = "PATH=VALUE")]
        sets: Vec<snare::engine::scene::set::Set>,
    },
}

/// What `run` and `resume` share.
#[derive(clap::Args, Default)]
struct RunOptions {
    /// Output folder (default `out/<scene file stem>`; for `resume`, the checkpoint's folder).
    #[arg(long)]
    out: Option<PathBuf>,
    /// No progress bar (it is also off when stderr is not a terminal).
    #[arg(long, short)]
    quiet: bool,
    /// Write a restartable checkpoint (OUT/checkpoint.json) every T seconds of simulated time,
    /// and refresh summary.json and timeseries.csv with it.
    #[arg(long, value_name = "T", value_parser = positive_seconds)]
    checkpoint_every: Option<f64>,
    /// Write ParaView frames (OUT/frames.pvd, OUT/frames/*.vtp) every T seconds of simulated
    /// time (taken at the output samples: at most one per time-series row).
    #[arg(long, value_name = "T", value_parser = positive_seconds)]
    frames_every: Option<f64>,
    /// Points per element along the threads in the frames.
    #[arg(long, default_value_t = 4, value_parser = clap::value_parser!(u32).range(1..=64))]
    frame_samples: u32,
    /// Print the whole summary as JSON (what summary.json holds) instead of its brief.
    #[arg(long)]
    json: bool,
    /// Write no PNGs (by default OUT/plots/ holds the energies, the area ratio and the captured
    /// count against time, and OUT/snapshots.png, OUT/snapshots_side.png six moments of a net
    /// and the moment of its largest area).
    #[arg(long)]
    no_plots: bool,
    /// Write OUT/movie.gif: a net's run at 61 moments from the start to the end, seen obliquely
    /// (the snapshots then take those moments, and the pictures every twelfth).
    #[arg(long)]
    movie: bool,
}

/// Snapshots a run's pictures take: six moments, evenly from the start to the end (and the
/// moment of the largest area, [`snare::snapshot::SnapshotSchedule::panels`]).
const SNAPSHOTS: usize = 6;

/// The frames of `--movie`, evenly from the start to the end: every twelfth is one of the
/// pictures' [`SNAPSHOTS`].
const MOVIE_FRAMES: usize = 61;

/// Write the run's pictures into `out` (see [`RunOptions::no_plots`]), the snapshots every
/// `stride`-th of those taken.
fn pictures(sim: &snare::Simulation, out: &Path, stride: usize) -> Result<()> {
    let dir = out.join("plots");
    std::fs::create_dir_all(&dir).with_context(|| format!("creating {}", dir.display()))?;
    for (file, plot) in snare::plot::series_plots(sim.series(), &sim.scene().name) {
        plot.write_png(&dir.join(file))?;
    }
    if let (Some(shots), Some(net)) = (sim.snapshots(), &sim.scene().net) {
        let panels = shots.panels(stride);
        snare::snapshot::render_views(&panels, net.travel, &sim.scene().name, out)?;
    }
    Ok(())
}

/// Write `out/movie.gif` from every snapshot taken (see [`RunOptions::movie`]).
fn movie(sim: &snare::Simulation, out: &Path) -> Result<()> {
    if let (Some(shots), Some(net)) = (sim.snapshots(), &sim.scene().net) {
        let axes = snare::engine::net::net_axes(net.travel);
        let title = format!("{}: the net", sim.scene().name);
        let view = snare::snapshot::View::Oblique;
        snare::snapshot::render_movie(
            &shots.taken,
            axes,
            view,
            &title,
            (&out.join("movie.gif"), 10),
        )?;
    }
    Ok(())
}

/// Standard output for results and tables. A closed reader (`snare check scene.ron | true`,
/// `| head`) is not an error of the run: what it no longer reads is dropped, where `print!`
/// would panic.
macro_rules! out {
    ($($arg:tt)*) => {{
        use std::io::Write;
        let _ = std::io::stdout().lock().write_fmt(format_args!($($arg)*));
    }};
}

/// [`out!`] with a newline.
macro_rules! outln {
    () => { out!("\n") };
    ($($arg:tt)*) => {{ out!($($arg)*); out!("\n"); }};
}

/// The shortest interval `--checkpoint-every` and `--frames-every` take (s): below it the next
/// time would not advance past the current one in floating point on a long run.
const MIN_INTERVAL_S: f64 = 1e-9;

fn positive_seconds(s: &str) -> Result<f64, String> {
    match s.parse::<f64>() {
        Ok(t) if t.is_finite() && (MIN_INTERVAL_S..=1e9).contains(&t) => Ok(t),
        _ => Err(format!(
            "{s:?} is not a time in seconds in [{MIN_INTERVAL_S:e}, 1e9]"
        )),
    }
}

fn parse_shard(s: &str) -> Result<snare::sweep::Shard, String> {
    s.parse()
}

/// Exit code of a run stopped by Ctrl-C, SIGTERM or SIGHUP (128 + SIGINT, the shell's
/// convention for an interrupted command: the handler cannot tell the signals apart).
const INTERRUPTED: u8 = 130;

/// A progress bar over the `unit`s of a command: a dynamic run's steps, a trade-off study's
/// runs (hidden when quiet or not on a terminal).
fn progress_bar(quiet: bool, unit: &str) -> ProgressBar {
    if quiet || !std::io::stderr().is_terminal() {
        return ProgressBar::hidden();
    }
    let bar = ProgressBar::new(0);
    let template =
        format!("{{bar:30}} {{human_pos}}/{{human_len}} {unit}, {{elapsed}} < {{eta}} | {{msg}}");
    bar.set_style(ProgressStyle::with_template(&template).expect("a valid template"));
    bar
}

/// The files a run writes into its output folder, which a scene inside it must not be.
const OUTPUTS: [&str; 5] = [
    "scene.ron",
    "summary.json",
    "timeseries.csv",
    "checkpoint.json",
    "frames.pvd",
];

/// Run `sim` into `out`, held for the run; a `fresh` run (not a resumed one) first removes a
/// checkpoint an earlier run left there, which is not this run's.
fn execute(
    mut sim: snare::Simulation,
    options: RunOptions,
    out: PathBuf,
    fresh: bool,
) -> Result<ExitCode> {
    let _lock = snare::output::ready_dir(&out)?;
    let stale = out.join("checkpoint.json");
    if fresh && stale.exists() {
        std::fs::remove_file(&stale)
            .with_context(|| format!("removing the earlier run's {}", stale.display()))?;
        eprintln!("removed {}: an earlier run's checkpoint", stale.display());
    }
    if let Some(every_s) = options.checkpoint_every {
        sim.set_checkpoints(Some(CheckpointPlan {
            every_s,
            path: out.join("checkpoint.json"),
            outputs: Some(out.clone()),
        }));
    }
    // Frames are written into the absolute folder (a checkpoint stores it), and a resumed
    // run's go where its other outputs go, the earlier ones copied there.
    let frames_dir = std::path::absolute(&out).unwrap_or_else(|_| out.clone());
    if let Some(frames) = sim.frames_mut() {
        frames.move_to(frames_dir.clone())?;
    }
    if let Some(every) = options.frames_every {
        match sim.frames_mut() {
            Some(f) => f.every_s = every,
            None => sim.set_frames(Some(FrameWriter::new(
                frames_dir,
                every,
                options.frame_samples as usize,
            ))),
        }
    }
    // Ctrl-C, SIGTERM (a batch scheduler's time limit) or SIGHUP: the first stops the run after
    // its step (outputs and, if asked, a checkpoint written), a second one exits.
    let stop = sim.stop_flag();
    ctrlc::set_handler(move || {
        if stop.swap(true, Ordering::Relaxed) {
            std::process::exit(INTERRUPTED.into());
        }
    })
    .context("installing the Ctrl-C / SIGTERM handler")?;
    let dynamic_net = matches!(sim.scene().solver, snare::engine::scene::Solver::Dynamic(_))
        && sim.scene().net.is_some();
    if options.movie && !dynamic_net {
        anyhow::bail!("--movie draws a net's run: the scene needs a net and a dynamic solver");
    }
    // A fresh run of a net takes its snapshots (a resumed one continues its own).
    let wanted = options.movie || !options.no_plots;
    let fresh_net = wanted && sim.snapshots().is_none() && sim.scene().net.is_some();
    let moments = if options.movie {
        MOVIE_FRAMES
    } else {
        SNAPSHOTS
    };
    let stride = (moments - 1) / (SNAPSHOTS - 1);
    let times = match (fresh_net, &sim.scene().solver) {
        (true, snare::engine::scene::Solver::Dynamic(d)) => Some(
            (0..moments)
                .map(|k| d.duration * k as f64 / (moments - 1) as f64)
                .collect(),
        ),
        _ => None,
    };
    if let Some(times) = times {
        sim.set_snapshots(Some(snare::snapshot::SnapshotSchedule::new(times)));
    }
    let bar = progress_bar(options.quiet, "steps");
    let mut first_step = None;
    let column = |name: &str| (sim.series().header.iter()).position(|h| h.starts_with(name));
    let (total, captured) = (column("total_energy ["), column("captured ["));
    // The energy's change since the start over the largest mechanical energy so far (the
    // audit's error once nothing dissipates).
    // A resumed run's rows are the earlier process's.
    let earlier = &sim.series().rows;
    let mut initial = total.and_then(|k| earlier.first().map(|r| r[k]));
    let mut scale = (earlier.iter()).fold(0.0f64, |m, r| m.max(r[1] + r[2] + r[3]));
    let result = sim.run_with(&mut |s| {
        bar.set_length(s.steps as u64);
        bar.set_position(s.step as u64);
        let newton = s
            .newton_iterations
            .map(|n| format!(", Newton {n}"))
            .unwrap_or_default();
        // Steps of this process (a resumed run starts past 0).
        let first = *first_step.get_or_insert(s.step);
        let rate = (s.step - first) as f64 / bar.elapsed().as_secs_f64().max(1e-9);
        scale = scale.max(s.row[1] + s.row[2] + s.row[3]);
        let energy = total.map_or(String::new(), |k| {
            let e0 = *initial.get_or_insert(s.row[k]);
            format!(
                ", ΔE {:+.3} %",
                100.0 * (s.row[k] - e0) / scale.max(f64::MIN_POSITIVE)
            )
        });
        let held = captured.map_or(String::new(), |k| format!(", {} held", s.row[k]));
        bar.set_message(format!(
            "{rate:.0} steps/s, t = {:.4} s, dt = {:.2e} s{newton}{energy}{held}",
            s.row[0], s.dt
        ));
    });
    bar.finish_and_clear();
    match result {
        Ok(summary) => {
            sim.write_outputs(&out, &summary)?;
            if !options.no_plots {
                pictures(&sim, &out, stride)?;
            }
            if options.movie {
                movie(&sim, &out)?;
            }
            if options.json {
                outln!("{}", summary.to_json());
            } else {
                out!("{}", summary.brief());
            }
            if summary.status == RunStatus::Interrupted {
                eprintln!(
                    "interrupted at t = {:.6e} s; wrote {} (valid up to there{})",
                    summary.sim_time_s,
                    out.display(),
                    if sim.checkpoints().is_some() {
                        "; continue with `snare resume`"
                    } else {
                        ""
                    }
                );
                return Ok(ExitCode::from(INTERRUPTED));
            }
            eprintln!(
                "wrote {0}/summary.json (every figure), {0}/timeseries.csv and {0}/scene.ron",
                out.display()
            );
            Ok(ExitCode::SUCCESS)
        }
        Err(e) => {
            // A blow-up still leaves valid outputs for the part that ran.
            if let snare::Error::Run(failed) = &e {
                sim.write_outputs(&out, &failed.summary)?;
                eprintln!("wrote {} (up to the failure)", out.display());
            }
            Err(e.into())
        }
    }
}

/// A command's own output folder when `--out` is not given, `out/<prefix><file stem>`, so
/// that `run`, `tradeoff` and `sweep` never mix their files in one folder.
fn default_out(file: &Path, prefix: &str) -> PathBuf {
    let stem = file
        .file_stem()
        .map_or("scene".into(), |s| s.to_string_lossy());
    Path::new("out").join(format!("{prefix}{stem}"))
}

fn run(
    scene: PathBuf,
    sets: &[snare::engine::scene::set::Set],
    options: RunOptions,
) -> Result<ExitCode> {
    let out = options
        .out
        .clone()
        .unwrap_or_else(|| default_out(&scene, ""));
    // The scene would be overwritten by an output of the same name in the same folder (refused
    // before the file is read: `summary.json` would be read as JSON).
    if let Some(name) = OUTPUTS
        .iter()
        .find(|name| snare::output::same_path(&scene, &out.join(name)))
    {
        anyhow::bail!(
            "the scene {} is the run's own {name} in {}: the run would overwrite it; choose \
             another --out",
            scene.display(),
            out.display()
        );
    }
    let sim = snare::Simulation::from_file_with(&scene, sets)?;
    execute(sim, options, out, true)
}

fn resume(checkpoint: PathBuf, options: RunOptions) -> Result<ExitCode> {
    let sim = snare::Simulation::resume(&checkpoint)?;
    let out = options.out.clone().unwrap_or_else(|| {
        checkpoint
            .parent()
            .map(Path::to_path_buf)
            .unwrap_or_default()
    });
    execute(sim, options, out, false)
}

fn tradeoff(scene: PathBuf, out: Option<PathBuf>) -> Result<ExitCode> {
    let out = out.unwrap_or_else(|| default_out(&scene, "tradeoff_"));
    let parsed = snare::engine::scene::load_scene_file(&scene)?;
    let _lock = snare::output::ready_dir(&out)?;
    // The table is written again after every rung (a long study stopped early keeps its rows),
    // and a bar counts the rungs.
    let bar = progress_bar(false, "runs");
    let table = out.join("tradeoff.csv");
    let mut written = Ok(());
    let rows = snare::tradeoff::study_with(&parsed, &mut |rows, planned| {
        bar.set_length(planned as u64);
        bar.set_position(rows.len() as u64);
        if let Some(r) = rows.last() {
            bar.set_message(format!("{} at dt = {:.3e} s", r.integrator, r.dt_s));
        }
        if written.is_ok() {
            let csv = snare::tradeoff::to_csv(rows);
            written = snare::output::write_atomic(&table, csv.as_bytes());
        }
    })?;
    bar.finish_and_clear();
    written?;
    let csv = snare::tradeoff::to_csv(&rows);
    snare::tradeoff::plot(&rows, &parsed.name).write_png(&out.join("tradeoff.png"))?;
    out!("{csv}");
    eprintln!("wrote {}/tradeoff.csv and tradeoff.png", out.display());
    Ok(ExitCode::SUCCESS)
}

fn sweep(
    study: PathBuf,
    out: Option<PathBuf>,
    shard: Option<snare::sweep::Shard>,
) -> Result<ExitCode> {
    let out = out.unwrap_or_else(|| default_out(&study, ""));
    let (parsed, base) = snare::sweep::load(&study)?;
    let _lock = snare::output::ready_dir(&out)?;
    let results = snare::sweep::run(&parsed, &base, &out, shard)
        .with_context(|| study.display().to_string())?;
    out!("{}", snare::sweep::table(&parsed, &results)?);
    eprintln!("wrote {}", out.display());
    Ok(ExitCode::SUCCESS)
}

fn merge(shards: Vec<PathBuf>, out: PathBuf) -> Result<ExitCode> {
    let table = snare::sweep::merge(&shards, &out)?;
    out!("{table}");
    eprintln!("wrote {}", out.display());
    Ok(ExitCode::SUCCESS)
}

/// The command's exit code, or print the error chain and exit: 2 for a scene that cannot run
/// as written (what `check` exits with), 1 for everything else (a blow-up, a file error).
fn report(result: Result<ExitCode>) -> ExitCode {
    match result {
        Ok(code) => code,
        Err(e) => {
            eprintln!("error: {e:#}");
            match e.downcast_ref::<snare::Error>() {
                Some(snare::Error::Scene(_)) => ExitCode::from(2),
                _ => ExitCode::FAILURE,
            }
        }
    }
}

fn main() -> ExitCode {
    let cli = Cli::parse();
    // The main thread is one of rayon's workers, so the run loop's parallel stages share it
    // (and its caches) instead of handing every stage to other threads and waiting.
    // RAYON_NUM_THREADS still sets the count.
    if let Err(e) = rayon::ThreadPoolBuilder::new()
        .use_current_thread()
        .build_global()
    {
        eprintln!("warning: rayon's thread pool: {e}");
    }
    let Some(command) = cli.command else {
        // `snare` alone runs the paper's capture scene (no frames, no checkpoints).
        return report(run(DEFAULT_SCENE.into(), &[], RunOptions::default()));
    };
    match command {
        Command::Run {
            scene,
            sets,
            options,
        } => report(run(scene, &sets, options)),
        Command::Resume {
            checkpoint,
            options,
        } => report(resume(checkpoint, options)),
        Command::Tradeoff { scene, out } => report(tradeoff(scene, out)),
        Command::Sweep { study, out, shard } => report(sweep(study, out, shard)),
        Command::Merge { shards, out } => report(merge(shards, out)),
        Command::Check { scene, sets } => match snare::Simulation::from_file_with(&scene, &sets) {
            Ok(sim) => {
                out!(
                    "{}: ok ({} threads, {} elements, {} DOFs)",
                    scene.display(),
                    sim.state().thread_nodes.len(),
                    sim.state().elements.slots.len(),
                    sim.state().n_dofs()
                );
                match sim.critical() {
                    Some(c) if c.dt.is_finite() => {
                        out!(", explicit critical step {:.3e} s", c.dt)
                    }
                    Some(_) => out!(", no thread to limit an explicit step"),
                    None => {}
                }
                match sim.contact_step() {
                    Some(c) => outln!(", penalty contact ({}) limit {:.3e} s", c.pair, c.dt),
                    None => outln!(),
                }
                if let Some(note) = sim.step_note() {
                    outln!("{note}");
                }
                let stages = sim.assembler().schedule.stages().iter().map(|s| s.name());
                outln!("schedule: {}", stages.collect::<Vec<_>>().join(" → "));
                ExitCode::SUCCESS
            }
            Err(e) => {
                eprintln!("error: {e:#}");
                ExitCode::from(2)
            }
        },
    }
}
