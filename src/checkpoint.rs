//! Checkpoints: the restartable state of a dynamic run, so a long run survives being killed and
//! `snare resume` continues it with results identical, bit for bit, to an uninterrupted run.
//!
//! A checkpoint holds the scene, `q`, `v`, `t` and everything the run loop carries between
//! steps that is not rebuilt identically from the scene: the stepper's accelerations and
//! counters, the contact pattern the implicit Newton matrix had grown to, the broadphase's
//! last search point (so the Verlet-skin test makes the same decisions), the power iterate of
//! the critical-step estimate, the guard, the tunnelling watch, the audit's sums, the observers
//! and the time series so far. Everything else (world, packed topology, mass matrix,
//! factorizations, trees) is rebuilt from the scene, deterministically.
//!
//! Format: JSON (serde), with [`FORMAT`] in the field `format`; floats are written in their
//! shortest round-trip form and read back exactly (serde_json's `float_roundtrip`). A file of
//! another format is refused with both numbers named. Files are written atomically (temporary
//! file, then rename), so a run killed mid-write leaves the previous checkpoint. The file opens
//! with `{"checksum":N,`: the CRC-32 of the rest of its text (the checkpoint's JSON), so a
//! file changed by hand or damaged on disk (a `q`, a penalty) is refused instead of resumed
//! into another history.

use crate::output::{TimeSeries, write_atomic};
use crate::simulation::RunState;
use crate::snapshot::SnapshotSchedule;
use anyhow::{Context, Result, bail};
use serde::{Deserialize, Serialize};
use snare_engine::scene::Scene;
use snare_systems::integrate::stepper::StepperState;
use snare_systems::metrics::capture::CaptureObserver;
use snare_systems::metrics::deployment::DeploymentObserver;
use std::path::{Path, PathBuf};

/// The checkpoint format this build writes and reads.
pub const FORMAT: u32 = 4;

/// When and where a run writes checkpoints.
#[derive(Debug, Clone, PartialEq)]
pub struct CheckpointPlan {
    /// Simulated time between checkpoints (s), > 0.
    pub every_s: f64,
    /// The checkpoint file (overwritten each time, atomically).
    pub path: PathBuf,
    /// Where the run's outputs (`summary.json`, `timeseries.csv`) are refreshed at each
    /// checkpoint, so a killed run leaves them readable up to its last checkpoint.
    pub outputs: Option<PathBuf>,
}

impl CheckpointPlan {
    /// The first checkpoint time after `t`.
    pub fn next_after(&self, t: f64) -> f64 {
        ((t / self.every_s).floor() + 1.0) * self.every_s
    }
}

/// A saved run.
#[derive(Debug, Clone, Serialize, Deserialize)]
pub struct Checkpoint {
    /// [`FORMAT`] of the writer.
    pub format: u32,
    /// The snare version that wrote it.
    pub version: String,
    /// The scene (validated when it was first loaded; validated again on resume).
    pub scene: Scene,
    /// Simulated time (s).
    pub time: f64,
    /// Generalized coordinates.
    pub q: Vec<f64>,
    /// Generalized velocities.
    pub v: Vec<f64>,
    pub(crate) run: RunState,
    pub(crate) stepper: StepperState,
    pub(crate) couplings: Vec<(u32, u32)>,
    pub(crate) anchor: Option<Vec<f64>>,
    /// The spheres' anchor of their own pair list (checkpoints before it had one: `anchor`'s).
    #[serde(default)]
    pub(crate) sphere_anchor: Option<Vec<f64>>,
    pub(crate) estimator: Option<Vec<f64>>,
    pub(crate) deployment: Option<DeploymentObserver>,
    pub(crate) capture: Option<CaptureObserver>,
    pub(crate) snapshots: Option<SnapshotSchedule>,
    pub(crate) frames: Option<crate::vtk::FrameWriter>,
    pub(crate) series: TimeSeries,
    /// The broadphase's element–sphere and sphere–sphere search counts so far (its trees are
    /// re-optimized on the count, and the summary reports the whole run's).
    #[serde(default)]
    pub(crate) pair_searches: Option<(usize, usize)>,
    /// The CRC-32 of the scene's CSV cloud file when the checkpoint was written (a cloud file
    /// changed since would resume into another cloud's masses and radii).
    #[serde(default)]
    pub(crate) cloud_crc: Option<u32>,
    /// The tether's brake's slip so far (m; scenes with a tether).
    #[serde(default)]
    pub(crate) tether_slip: Option<f64>,
    /// The self-contact's candidate pairs' last closest points (scenes with self-contact).
    #[serde(default)]
    pub(crate) self_contact_starts: Option<Vec<snare_systems::contact::threads::WarmStart>>,
    /// The rigid bodies' rotations, angular momenta and last torques (scenes with bodies).
    #[serde(default)]
    pub(crate) bodies: Option<SavedBodies>,
}

/// The rigid bodies' part of a checkpoint: what their slots' `q` and `v` do not hold.
#[derive(Debug, Clone, Serialize, Deserialize)]
pub(crate) struct SavedBodies {
    pub(crate) rotation: Vec<snare_engine::body::Quat>,
    pub(crate) momentum: Vec<snare_engine::Vec3>,
    /// The torques of the last evaluation, which the next step's first kick applies.
    pub(crate) torques: Vec<snare_engine::Vec3>,
    /// The deepest press so far (the summary's warning).
    pub(crate) deepest: f64,
    /// The largest friction deceleration so far (the summary's warning).
    #[serde(default)]
    pub(crate) grip: f64,
}

#[derive(Deserialize)]
struct Header {
    format: u32,
}

/// The longest checkpoint read (bytes): a scene at its default budget (1e5 elements, 1e6 rows)
/// writes a few hundred MB; without a cap `/dev/zero` given as a checkpoint grew to gigabytes.
pub const MAX_CHECKPOINT_BYTES: u64 = 4 << 30;

/// What a checkpoint file opens with, before its checksum's digits.
const CHECKSUM_KEY: &str = "{\"checksum\":";

impl Checkpoint {
    /// Write to `path` atomically, its checksum first.
    pub fn save(&self, path: &Path) -> Result<()> {
        let body = serde_json::to_string(self).context("serializing the checkpoint")?;
        let rest = body
            .strip_prefix('{')
            .context("a checkpoint is a JSON object")?;
        let text = format!("{CHECKSUM_KEY}{},{rest}", crc32fast::hash(body.as_bytes()));
        write_atomic(path, text.as_bytes())
    }

    /// Read `path`; refuses another format and names both, and a file whose checksum is not
    /// its text's.
    pub fn load(path: &Path) -> Result<Self> {
        let text = snare_engine::scene::read_text(path, MAX_CHECKPOINT_BYTES)
            .with_context(|| format!("reading checkpoint {}", path.display()))?;
        let header: Header = serde_json::from_str(&text)
            .with_context(|| format!("{} is not a snare checkpoint", path.display()))?;
        if header.format != FORMAT {
            bail!(
                "{}: checkpoint format {} (this snare reads format {FORMAT}); resume it with the \
                 snare version that wrote it",
                path.display(),
                header.format
            );
        }
        // The checkpoint's own JSON is the text after the checksum, `{` restored.
        let body = text.strip_prefix(CHECKSUM_KEY).and_then(|after| {
            let (digits, rest) = after.split_once(',')?;
            Some((digits.parse::<u32>().ok()?, format!("{{{rest}")))
        });
        let Some((sum, body)) = body else {
            bail!(
                "{}: damaged checkpoint: it does not open with its checksum",
                path.display()
            );
        };
        if sum != crc32fast::hash(body.as_bytes()) {
            bail!(
                "{}: damaged checkpoint: its checksum does not match its contents (changed \
                 since it was written)",
                path.display()
            );
        }
        serde_json::from_str(&body)
            .with_context(|| format!("{}: damaged checkpoint", path.display()))
    }
}
