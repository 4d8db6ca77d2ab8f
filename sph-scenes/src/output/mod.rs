//! Output files: written whole or not at all (write to a temporary name, then rename).

pub mod bgeo;
pub mod frame_format;
pub mod metrics_csv;
pub mod particle_frame;
pub mod ply;
pub mod vtk;

pub use frame_format::FrameFormat;

use crate::error::SceneError;
use std::path::{Path, PathBuf};

/// The temporary name a file is written under before it is renamed into place.
pub fn partial_path(path: &Path) -> PathBuf {
    let mut name = path.file_name().map(|n| n.to_os_string()).unwrap_or_default();
    name.push(".partial");
    path.with_file_name(name)
}

/// Writes `bytes` to `path` atomically: to a temporary file beside it, then renamed.
pub fn write_atomic(path: &Path, bytes: &[u8]) -> Result<(), SceneError> {
    let tmp = partial_path(path);
    let io = |source| SceneError::Write {
        path: path.to_path_buf(),
        source,
    };
    std::fs::write(&tmp, bytes).map_err(io)?;
    std::fs::rename(&tmp, path).map_err(io)
}
