//! Loading a scene from RON text: syntax errors carry file, line, column and the offending line;
//! meaning errors carry the field path, the value and the allowed range (from [`validate()`](super::validate())).

use super::{BodyShape, Cloud, Scene, ValidatedScene, ValidationError};
use std::fmt;
use std::path::Path;

/// Why a scene could not be loaded.
#[derive(Debug, thiserror::Error)]
pub enum SceneError {
    /// The file could not be read.
    #[error("{file}: cannot read: {cause}")]
    Io {
        /// The file.
        file: String,
        /// The cause, in the message (not also a `source`, which error chains would print a
        /// second time).
        cause: std::io::Error,
    },
    /// RON syntax or schema (unknown field, unknown variant, wrong type) error.
    #[error("{file}:{line}:{column}: {message}\n{excerpt}")]
    Syntax {
        /// The file.
        file: String,
        /// 1-based line.
        line: usize,
        /// 1-based column.
        column: usize,
        /// What the parser said.
        message: String,
        /// The offending line with a caret under the column.
        excerpt: Excerpt,
    },
    /// A `--set` that names no field, or a value its field cannot take.
    #[error("{file}: {message}")]
    Set {
        /// The file.
        file: String,
        /// The path, the value and what is wrong.
        message: String,
    },
    /// The scene parsed but means something impossible.
    #[error("{file}: invalid scene:\n{}", list(.errors))]
    Invalid {
        /// The file.
        file: String,
        /// Every problem found, not just the first.
        errors: Vec<ValidationError>,
    },
}

fn list(errors: &[ValidationError]) -> String {
    errors
        .iter()
        .map(|e| format!("  - {e}"))
        .collect::<Vec<_>>()
        .join("\n")
}

/// A source line with a caret, for syntax errors.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Excerpt {
    line: String,
    column: usize,
}

/// Characters of a source line shown on either side of an error's column: a syntax error on
/// a 50 MB line echoed the whole line.
const EXCERPT_HALF_WIDTH: usize = 60;

impl Excerpt {
    /// The excerpt of `line` at 1-based `column`: the line itself if short, else the
    /// [`EXCERPT_HALF_WIDTH`] characters either side of the column, elided with `…`.
    fn new(line: &str, column: usize) -> Self {
        let n = line.chars().count();
        if n <= 2 * EXCERPT_HALF_WIDTH {
            return Excerpt {
                line: line.to_string(),
                column,
            };
        }
        let at = column.saturating_sub(1).min(n);
        let start = at.saturating_sub(EXCERPT_HALF_WIDTH);
        let end = (at + EXCERPT_HALF_WIDTH).min(n);
        let (head, tail) = (
            if start > 0 { "…" } else { "" },
            if end < n { "…" } else { "" },
        );
        let shown: String = line.chars().skip(start).take(end - start).collect();
        Excerpt {
            line: format!("{head}{shown}{tail}"),
            column: at - start + 1 + head.chars().count(),
        }
    }
}

impl fmt::Display for Excerpt {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        let pad: String = self
            .line
            .chars()
            .take(self.column.saturating_sub(1))
            .map(|c| if c == '\t' { '\t' } else { ' ' })
            .collect();
        write!(f, "  | {}\n  | {pad}^", self.line)
    }
}

/// At most [`EXCERPT_HALF_WIDTH`] × 4 characters of a parser's message (it may quote the
/// offending token whole).
fn clipped(message: String) -> String {
    let limit = 4 * EXCERPT_HALF_WIDTH;
    if message.chars().count() <= limit {
        return message;
    }
    let mut short: String = message.chars().take(limit).collect();
    short.push('…');
    short
}

/// Parse RON `text` into any schema type; a syntax or shape error names `file`, line and column
/// and shows the line (used for scenes and for study files).
/// A UTF-8 byte-order mark (some Windows editors write one) is skipped: it is not RON.
pub fn parse_ron<T: serde::de::DeserializeOwned>(text: &str, file: &str) -> Result<T, SceneError> {
    let text = text.strip_prefix('\u{feff}').unwrap_or(text);
    ron::Options::default()
        .from_str(text)
        .map_err(|e: ron::error::SpannedError| {
            let (line, column) = (e.span.start.line.max(1), e.span.start.col.max(1));
            SceneError::Syntax {
                file: file.to_string(),
                line,
                column,
                message: clipped(e.code.to_string()),
                excerpt: Excerpt::new(text.lines().nth(line - 1).unwrap_or(""), column),
            }
        })
}

/// Parse JSON `text` into any schema type (a scene file named `*.json`: the same schema, enum
/// variants as `{"dynamic": {…}}` or `"velocity_verlet"`, vectors as `[x, y, z]`); errors as
/// [`parse_ron`]'s.
pub fn parse_json<T: serde::de::DeserializeOwned>(text: &str, file: &str) -> Result<T, SceneError> {
    let text = text.strip_prefix('\u{feff}').unwrap_or(text);
    serde_json::from_str(text).map_err(|e| {
        let (line, column) = (e.line().max(1), e.column().max(1));
        SceneError::Syntax {
            file: file.to_string(),
            line,
            column,
            message: clipped(e.to_string()),
            excerpt: Excerpt::new(text.lines().nth(line - 1).unwrap_or(""), column),
        }
    })
}

/// Parse and validate a scene from RON `text`; `file` names it in errors (relative file names in
/// the scene are taken from the current folder).
pub fn parse_scene(text: &str, file: &str) -> Result<Scene, SceneError> {
    parse_validated(text, file).map(ValidatedScene::into_scene)
}

/// [`parse_scene`], keeping what validation built (the cloud).
pub fn parse_validated(text: &str, file: &str) -> Result<ValidatedScene, SceneError> {
    check(parse_ron(text, file)?, file)
}

fn check(scene: Scene, file: &str) -> Result<ValidatedScene, SceneError> {
    ValidatedScene::new(scene).map_err(|errors| SceneError::Invalid {
        file: file.to_string(),
        errors,
    })
}

/// The largest scene or study file read (bytes): the shipped scenes are a few kB, and without a
/// cap `/dev/zero` given as a scene grew to gigabytes in seconds. Clouds of many spheres belong
/// in a CSV file.
pub const MAX_TEXT_BYTES: u64 = 16 << 20;

/// `path`'s text, or an error if it is longer than `limit` bytes (read no further) or not
/// UTF-8.
pub fn read_text(path: &Path, limit: u64) -> std::io::Result<String> {
    use std::io::Read;
    let mut text = String::new();
    std::fs::File::open(path)?
        .take(limit + 1)
        .read_to_string(&mut text)?;
    if text.len() as u64 > limit {
        return Err(std::io::Error::other(format!(
            "longer than {limit} bytes, the most snare reads from such a file"
        )));
    }
    Ok(text)
}

/// `file`, named in the scene file at `scene`, as an absolute path: a relative one is taken
/// from the scene file's folder.
fn relative_to(scene: &Path, file: &str) -> String {
    if Path::new(file).is_absolute() {
        return file.to_string();
    }
    let joined = scene.parent().unwrap_or(Path::new(".")).join(file);
    (std::path::absolute(&joined).unwrap_or(joined))
        .display()
        .to_string()
}

/// Read, parse and validate a scene file.
pub fn load_scene_file(path: &Path) -> Result<Scene, SceneError> {
    load_validated(path).map(ValidatedScene::into_scene)
}

/// [`load_scene_file`], keeping what validation built (the cloud).
pub fn load_validated(path: &Path) -> Result<ValidatedScene, SceneError> {
    load_with(path, &[])
}

/// [`load_validated`] with fields set by their paths first ([`super::set`]): the scene is
/// validated as set.
pub fn load_with(path: &Path, sets: &[super::set::Set]) -> Result<ValidatedScene, SceneError> {
    let file = path.display().to_string();
    let text = read_text(path, MAX_TEXT_BYTES).map_err(|cause| SceneError::Io {
        file: file.clone(),
        cause,
    })?;
    // A `.json` file is the same schema in JSON; anything else is RON.
    let mut scene: Scene = if path
        .extension()
        .is_some_and(|e| e.eq_ignore_ascii_case("json"))
    {
        parse_json(&text, &file)?
    } else {
        parse_ron(&text, &file)?
    };
    // Files a scene names are relative to the scene file; kept absolute, so a checkpoint of
    // the scene resumed from another folder reads the same file.
    if let Some(Cloud::Csv { path: csv }) = scene.debris.as_mut().map(|d| &mut d.cloud) {
        *csv = relative_to(path, csv);
    }
    if let Some(r) = scene.rigid.as_mut() {
        if let Some(file) = &mut r.file {
            *file = relative_to(path, file);
        }
        for b in &mut r.bodies {
            if let BodyShape::Mesh { path: mesh, .. } = &mut b.shape {
                *mesh = relative_to(path, mesh);
            }
        }
    }
    for set in sets {
        scene = super::set::apply(&scene, set).map_err(|message| SceneError::Set {
            file: file.clone(),
            message,
        })?;
    }
    check(scene, &file)
}
