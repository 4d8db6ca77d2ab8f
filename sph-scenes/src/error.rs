//! The error type of scene loading, building and running.

use sph_core::SimError;
use std::path::PathBuf;

/// What can go wrong between a scene name on the command line and the last frame written.
#[derive(Debug, thiserror::Error)]
pub enum SceneError {
    /// An input file (a scene, reference data) could not be read.
    #[error("{}: {source}", path.display())]
    Io {
        /// The file.
        path: PathBuf,
        /// The cause.
        source: std::io::Error,
    },
    /// An output file or directory could not be written.
    #[error("writing {}: {source}", path.display())]
    Write {
        /// The file or directory.
        path: PathBuf,
        /// The cause.
        source: std::io::Error,
    },
    /// The scene JSON is malformed or has a key of the wrong type or an unknown key.
    #[error("{}: at `{}`: {}", one_line(origin), one_line(key), one_line(message))]
    Parse {
        /// Where the JSON came from (a file name, or the built-in scene).
        origin: String,
        /// The key path (`fluid_blocks[0].velocity_m_s`), `.` for the document.
        key: String,
        /// What serde said.
        message: String,
    },
    /// A value is out of its allowed range.
    #[error("invalid scene: `{}` = {}: {}", one_line(field), one_line(value), one_line(allowed))]
    Invalid {
        /// The key path.
        field: String,
        /// The value given.
        value: String,
        /// What is allowed.
        allowed: String,
    },
    /// A method name that the registry does not know.
    #[error("unknown {kind} `{}` at `{}`; known: {}", one_line(name), one_line(field), known.join(", "))]
    UnknownMethod {
        /// `pressure solver` or `turbulence model`.
        kind: &'static str,
        /// The name given.
        name: String,
        /// The key path.
        field: String,
        /// The registered names.
        known: Vec<String>,
    },
    /// A scene argument that is neither a built-in scene nor a JSON file.
    #[error("unknown scene `{}`: not a built-in scene ({}) and not a .json file", one_line(name), known.join(", "))]
    UnknownScene {
        /// The argument.
        name: String,
        /// The built-in scenes.
        known: Vec<String>,
    },
    /// A `--set PATH=JSON` override that does not apply.
    #[error("--set `{}`: {}", one_line(spec), one_line(message))]
    Override {
        /// The override as given.
        spec: String,
        /// Why it does not apply.
        message: String,
    },
    /// A checkpoint that cannot be resumed: truncated, corrupted, of another version or
    /// build, or not matching its run folder.
    #[error("checkpoint {}: {reason}; nothing was changed", path.display())]
    Checkpoint {
        /// The file.
        path: PathBuf,
        /// What is wrong with it.
        reason: String,
    },
    /// The run was stopped by an interrupt (Ctrl-C) after a whole step; the checkpoint it
    /// wrote resumes it (`sph resume`).
    #[error("interrupted at step {step}, t = {time_s} s; checkpoint {} written (continue with `sph resume`)", checkpoint.display())]
    Interrupted {
        /// The checkpoint written.
        checkpoint: PathBuf,
        /// The last whole step.
        step: u64,
        /// Its simulated time (s).
        time_s: f64,
    },
    /// The simulation refused its configuration or failed while running.
    #[error(transparent)]
    Simulation(#[from] SimError),
}

/// `text` with its control characters escaped (`\n` for a newline): an error is one line, also
/// when it quotes a key or a value that holds a newline.
pub(crate) fn one_line(text: &str) -> std::borrow::Cow<'_, str> {
    if text.chars().any(char::is_control) {
        text.chars()
            .map(|c| {
                if c.is_control() {
                    c.escape_default().to_string()
                } else {
                    c.to_string()
                }
            })
            .collect::<String>()
            .into()
    } else {
        text.into()
    }
}

impl SceneError {
    /// An [`SceneError::Invalid`] from its parts.
    pub fn invalid(field: impl Into<String>, value: impl std::fmt::Display, allowed: impl Into<String>) -> Self {
        Self::Invalid {
            field: field.into(),
            value: value.to_string(),
            allowed: allowed.into(),
        }
    }

    /// Whether the error is the user's input (exit status 2: a scene, key, value, method,
    /// option or input file the program cannot use) rather than a failure of the run itself
    /// (exit status 1: a diverging state, a solver limit under `--strict`, an output that could
    /// not be written).
    pub fn is_input_error(&self) -> bool {
        match self {
            Self::Simulation(SimError::InvalidConfig { .. }) => true,
            Self::Simulation(_) | Self::Write { .. } | Self::Interrupted { .. } => false,
            Self::Io { .. }
            | Self::Parse { .. }
            | Self::Invalid { .. }
            | Self::UnknownMethod { .. }
            | Self::UnknownScene { .. }
            | Self::Override { .. }
            | Self::Checkpoint { .. } => true,
        }
    }
}

/// A key as a key path shows it: as it is when it is a plain name (letters, digits, `_`,
/// `-`), else quoted as a JSON string, so that an empty key or one holding `.`, `[` or a
/// backtick stays readable and unambiguous (`solids[0]."a.b"`).
pub(crate) fn key_segment(key: &str) -> std::borrow::Cow<'_, str> {
    let plain = !key.is_empty() && key.chars().all(|c| c.is_ascii_alphanumeric() || c == '_' || c == '-');
    if plain {
        key.into()
    } else {
        serde_json::Value::String(key.to_owned()).to_string().into()
    }
}

/// A `serde_path_to_error` path as errors show it (`fluid_blocks[0].min`, `.` for the
/// document), keys as [`key_segment`] shows them. Trailing `?` segments (a key serde had not
/// read yet, in a syntax error inside an object) are left out: the path is the object's.
pub(crate) fn key_path(path: &serde_path_to_error::Path) -> String {
    use serde_path_to_error::Segment;
    let segments: Vec<&Segment> = path.iter().collect();
    let known = segments
        .iter()
        .rposition(|s| !matches!(s, Segment::Unknown))
        .map_or(0, |i| i + 1);
    let mut out = String::new();
    for segment in &segments[..known] {
        match segment {
            Segment::Seq { index } => out.push_str(&format!("[{index}]")),
            Segment::Map { key } | Segment::Enum { variant: key } => {
                if !out.is_empty() {
                    out.push('.');
                }
                out.push_str(&key_segment(key));
            }
            Segment::Unknown => {
                if !out.is_empty() {
                    out.push('.');
                }
                out.push('?');
            }
        }
    }
    if out.is_empty() { ".".to_owned() } else { out }
}

/// Converts a JSON error with its key path into a [`SceneError::Parse`].
pub(crate) fn parse_error(origin: &str, err: serde_path_to_error::Error<serde_json::Error>) -> SceneError {
    let mut key = key_path(err.path());
    let inner = err.into_inner();
    let mut message = inner.to_string();
    // An error inside a tagged object (a shape, a motion, a method) carries its key there.
    if let Some((inner_key, rest)) = crate::scene::split_inner_key(&message) {
        key = match (key.as_str(), inner_key) {
            (".", k) => k.to_owned(),
            (outer, k) if k.starts_with('[') => format!("{outer}{k}"),
            (outer, k) => format!("{outer}.{k}"),
        };
        message = rest.to_owned();
    }
    // serde_json appends " at line L column C"; keep it, it helps in files.
    SceneError::Parse {
        origin: origin.to_owned(),
        key,
        message,
    }
}
