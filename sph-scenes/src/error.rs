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
    #[error("{origin}: at `{key}`: {message}")]
    Parse {
        /// Where the JSON came from (a file name, or the built-in scene).
        origin: String,
        /// The key path (`fluid_blocks[0].velocity_m_s`), `.` for the document.
        key: String,
        /// What serde said.
        message: String,
    },
    /// A value is out of its allowed range.
    #[error("invalid scene: `{field}` = {value}: {allowed}")]
    Invalid {
        /// The key path.
        field: String,
        /// The value given.
        value: String,
        /// What is allowed.
        allowed: String,
    },
    /// A method name that the registry does not know.
    #[error("unknown {kind} `{name}` at `{field}`; known: {}", known.join(", "))]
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
    #[error("unknown scene `{name}`: not a built-in scene ({}) and not a .json file", known.join(", "))]
    UnknownScene {
        /// The argument.
        name: String,
        /// The built-in scenes.
        known: Vec<String>,
    },
    /// A `--set PATH=JSON` override that does not apply.
    #[error("--set `{spec}`: {message}")]
    Override {
        /// The override as given.
        spec: String,
        /// Why it does not apply.
        message: String,
    },
    /// The simulation refused its configuration or failed while running.
    #[error(transparent)]
    Simulation(#[from] SimError),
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
            Self::Simulation(_) | Self::Write { .. } => false,
            Self::Io { .. }
            | Self::Parse { .. }
            | Self::Invalid { .. }
            | Self::UnknownMethod { .. }
            | Self::UnknownScene { .. }
            | Self::Override { .. } => true,
        }
    }
}

/// Converts a JSON error with its key path into a [`SceneError::Parse`].
pub(crate) fn parse_error(origin: &str, err: serde_path_to_error::Error<serde_json::Error>) -> SceneError {
    let key = err.path().to_string();
    let inner = err.into_inner();
    let message = inner.to_string();
    // serde_json appends " at line L column C"; keep it, it helps in files.
    SceneError::Parse {
        origin: origin.to_owned(),
        key,
        message,
    }
}
