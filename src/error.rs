//! What the library's calls fail with: [`Error`], one variant per kind of failure, each with a
//! message that names what to change (the file, line and column, the field and its allowed
//! range, the time and place of a blow-up).

use crate::simulation::RunFailed;
use snare_engine::scene::SceneError;

/// A failure of [`crate::Simulation`]'s calls.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum Error {
    /// The scene cannot be run as written: its syntax (file, line, column), a field outside its
    /// allowed range, a cloud file that does not read, or an explicit step above the stable
    /// limit.
    #[error("{0}")]
    Scene(String),
    /// A run that stopped before its end (blow-up, Newton failure at the smallest step), with
    /// the summary of the part that ran.
    #[error(transparent)]
    Run(#[from] RunFailed),
    /// A checkpoint that cannot be resumed (another format, damaged, another scene).
    #[error("{0}")]
    Checkpoint(String),
    /// A file that could not be read or written.
    #[error("{0}")]
    Io(String),
    /// A call the simulation's state does not allow (a NaN pause time, a run that is over).
    #[error("{0}")]
    Usage(String),
}

impl Error {
    /// `e` as a run failure or a file error if it is one, else as `kind` (with its context
    /// chain as the message).
    pub(crate) fn from_anyhow(e: anyhow::Error, kind: fn(String) -> Error) -> Error {
        match e.downcast::<RunFailed>() {
            Ok(failed) => Error::Run(failed),
            Err(e) if e.chain().any(is_io) => Error::Io(format!("{e:#}")),
            Err(e) => kind(format!("{e:#}")),
        }
    }
}

/// Whether `e` is a file that could not be read or written.
fn is_io(e: &(dyn std::error::Error + 'static)) -> bool {
    e.is::<std::io::Error>()
        || matches!(e.downcast_ref::<SceneError>(), Some(SceneError::Io { .. }))
}
