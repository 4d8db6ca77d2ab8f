//! Checkpoints (`checkpoint_SSSSSSSS.bin`): everything a run needs to continue bit for bit
//! from a step, in one versioned, checksummed file.
//!
//! Layout (little-endian):
//!
//! | bytes | content |
//! |---|---|
//! | 8 | magic `SPHCKPT\n` |
//! | 4 | file format version ([`CHECKPOINT_VERSION`]) |
//! | 1 | bytes per `Real` of the build that wrote it (4, or 8 with the `f64` feature) |
//! | 8 | payload length |
//! | 4 | CRC-32 of the payload |
//! | ... | payload: the resolved scene (JSON), the run's progress ([`RunProgress`]), then the simulation's state ([`sph_core::Simulation::save_state`]: time, step, last time step, counters, every fluid array and registered field, each plugin's own state) |
//!
//! A resumed run rebuilds the scene from the JSON (same boundary, same plugins), reads the
//! state into it and recomputes the neighbour lists, densities and vorticity as the end of
//! a step does; `cargo test -p sph-scenes --test checkpoint_resume` checks that it then takes
//! exactly the steps the uninterrupted run took.

use crate::builder::{BuiltScene, build_scene};
use crate::error::SceneError;
use crate::registry::MethodRegistry;
use crate::scene::Scene;
use sph_core::{Real, StateReader, StateWriter};
use std::path::{Path, PathBuf};

/// The file's magic bytes.
const MAGIC: &[u8; 8] = b"SPHCKPT\n";

/// The version of the checkpoint layout this build writes and reads.
pub const CHECKPOINT_VERSION: u32 = 1;

const HEADER_LEN: usize = 8 + 4 + 1 + 8 + 4;

/// The output settings of a run, kept in its checkpoints so that `sph resume` writes what
/// the run wrote.
#[derive(Clone, Debug, Default, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct OutputSettings {
    /// `--format`, as given.
    pub formats: String,
    /// `--fields`, as given.
    pub fields: String,
    /// `--fps`.
    pub frames_per_second: f64,
    /// `--export-boundary`.
    pub export_boundary: bool,
    /// `--checkpoint-every` (s).
    pub checkpoint_every_s: Option<f64>,
    /// The simulated time the run was to stop at (s); `None` for no time limit (`--steps`).
    pub end_s: Option<f64>,
    /// The step the run was to stop at (`--steps`).
    pub max_steps: Option<u64>,
    /// `--strict`.
    pub strict: bool,
}

/// Where a run's output stands at a checkpoint: what the runner needs to go on writing
/// frames and collections as the uninterrupted run would.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct RunProgress {
    /// The run's output settings.
    pub settings: OutputSettings,
    /// Frames written so far (the next frame's index).
    pub frames_written: usize,
    /// The simulated time of the next frame (s).
    pub next_frame_s: f64,
    /// The simulated time of the next checkpoint (s).
    pub next_checkpoint_s: f64,
    /// The fluid frames listed in `fluid.pvd`: (time, file).
    pub fluid_pvd: Vec<(f64, String)>,
    /// The boundary frames listed in `boundary.pvd`.
    pub boundary_pvd: Vec<(f64, String)>,
}

impl RunProgress {
    fn save(&self, out: &mut StateWriter) {
        out.str(&serde_json::to_string(&self.settings).unwrap_or_default());
        out.usize(self.frames_written);
        out.f64(self.next_frame_s);
        out.f64(self.next_checkpoint_s);
        for list in [&self.fluid_pvd, &self.boundary_pvd] {
            out.usize(list.len());
            for (t, file) in list {
                out.f64(*t);
                out.str(file);
            }
        }
    }

    fn restore(state: &mut StateReader<'_>) -> Result<Self, sph_core::SimError> {
        let text = state.string()?;
        let settings = serde_json::from_str(&text).map_err(|e| sph_core::SimError::Checkpoint {
            section: "output settings",
            reason: format!("`{text}`: {e}"),
        })?;
        let frames_written = state.usize()?;
        let next_frame_s = state.f64()?;
        let next_checkpoint_s = state.f64()?;
        let mut lists = [Vec::new(), Vec::new()];
        for list in &mut lists {
            let n = state.usize()?;
            for _ in 0..n {
                let t = state.f64()?;
                list.push((t, state.string()?));
            }
        }
        let [fluid_pvd, boundary_pvd] = lists;
        Ok(Self {
            settings,
            frames_written,
            next_frame_s,
            next_checkpoint_s,
            fluid_pvd,
            boundary_pvd,
        })
    }
}

/// The file name of the checkpoint at `step`.
pub fn checkpoint_file_name(step: u64) -> String {
    format!("checkpoint_{step:08}.bin")
}

/// The bytes of a checkpoint of `built` (its resolved scene and simulation) with `progress`.
pub fn checkpoint_bytes(built: &BuiltScene, progress: &RunProgress) -> Result<Vec<u8>, SceneError> {
    let mut payload = StateWriter::new();
    payload.str(&built.resolved.to_json());
    let base_dir = built
        .resolved
        .base_dir
        .as_ref()
        .map(|p| p.to_string_lossy().into_owned());
    payload.str(base_dir.as_deref().unwrap_or(""));
    progress.save(&mut payload);
    built.simulation.save_state(&mut payload)?;
    let payload = payload.into_bytes();
    let mut out = Vec::with_capacity(HEADER_LEN + payload.len());
    out.extend_from_slice(MAGIC);
    out.extend_from_slice(&CHECKPOINT_VERSION.to_le_bytes());
    out.push(std::mem::size_of::<Real>() as u8);
    out.extend_from_slice(&(payload.len() as u64).to_le_bytes());
    out.extend_from_slice(&crc32fast::hash(&payload).to_le_bytes());
    out.extend_from_slice(&payload);
    Ok(out)
}

/// A checkpoint read back: the simulation rebuilt from its scene with the saved state, and
/// the run's progress.
#[derive(Debug)]
pub struct Resumed {
    /// The scene, built and restored to the saved step.
    pub built: BuiltScene,
    /// Where the output stood.
    pub progress: RunProgress,
}

/// Reads the checkpoint `bytes` (from `path`, named in errors): checks the header, the
/// length and the checksum, rebuilds the scene with `registry` and restores the state.
/// Every failure is a one-line [`SceneError::Checkpoint`].
pub fn resume_from_bytes(path: &Path, bytes: &[u8], registry: &MethodRegistry) -> Result<Resumed, SceneError> {
    let refuse = |reason: String| SceneError::Checkpoint {
        path: path.to_path_buf(),
        reason,
    };
    if bytes.len() < HEADER_LEN || &bytes[..8] != MAGIC {
        return Err(refuse("not an sph checkpoint (no `SPHCKPT` header)".into()));
    }
    let version = u32::from_le_bytes([bytes[8], bytes[9], bytes[10], bytes[11]]);
    if version != CHECKPOINT_VERSION {
        return Err(refuse(format!(
            "format version {version}, this build reads version {CHECKPOINT_VERSION}"
        )));
    }
    let real = bytes[12] as usize;
    if real != std::mem::size_of::<Real>() {
        return Err(refuse(format!(
            "written by a build with {}-bit reals, this build uses {}-bit reals",
            8 * real,
            8 * std::mem::size_of::<Real>()
        )));
    }
    let mut len = [0u8; 8];
    len.copy_from_slice(&bytes[13..21]);
    let len = u64::from_le_bytes(len);
    let payload = &bytes[HEADER_LEN..];
    if payload.len() as u64 != len {
        return Err(refuse(format!(
            "truncated or extended: {} payload bytes where the header says {len}",
            payload.len()
        )));
    }
    let crc = u32::from_le_bytes([bytes[21], bytes[22], bytes[23], bytes[24]]);
    if crc32fast::hash(payload) != crc {
        return Err(refuse("corrupted: the checksum does not match".into()));
    }
    let mut state = StateReader::new(payload, "checkpoint");
    let sim_error = |e: sph_core::SimError| refuse(e.to_string());
    let json = state.string().map_err(sim_error)?;
    let mut scene =
        Scene::from_json(&json, &path.display().to_string()).map_err(|e| refuse(format!("its scene: {e}")))?;
    let base_dir = state.string().map_err(sim_error)?;
    scene.base_dir = (!base_dir.is_empty()).then(|| PathBuf::from(base_dir));
    let progress = RunProgress::restore(&mut state).map_err(sim_error)?;
    let mut built = build_scene(&scene, registry).map_err(|e| refuse(format!("its scene: {e}")))?;
    built.simulation.restore_state(&mut state).map_err(sim_error)?;
    Ok(Resumed { built, progress })
}

/// Reads the checkpoint file at `path` (see [`resume_from_bytes`]).
pub fn resume_from_file(path: &Path, registry: &MethodRegistry) -> Result<Resumed, SceneError> {
    let bytes = std::fs::read(path).map_err(|source| SceneError::Io {
        path: path.to_path_buf(),
        source,
    })?;
    resume_from_bytes(path, &bytes, registry)
}

/// The newest checkpoint in `dir` (the largest step in its name), if any.
pub fn latest_checkpoint(dir: &Path) -> Result<Option<PathBuf>, SceneError> {
    let entries = std::fs::read_dir(dir).map_err(|source| SceneError::Io {
        path: dir.to_path_buf(),
        source,
    })?;
    let mut best: Option<(u64, PathBuf)> = None;
    for entry in entries.flatten() {
        let name = entry.file_name().to_string_lossy().into_owned();
        let step = name
            .strip_prefix("checkpoint_")
            .and_then(|s| s.strip_suffix(".bin"))
            .and_then(|s| s.parse::<u64>().ok());
        if let Some(step) = step
            && best.as_ref().is_none_or(|(b, _)| step > *b)
        {
            best = Some((step, entry.path()));
        }
    }
    Ok(best.map(|(_, p)| p))
}
