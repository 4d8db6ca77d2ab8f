//! `metrics.csv`: one row per step, the columns of `docs/architecture.md` section 8 (`StepMetrics::CSV_HEADER`).
//! Rows go to `metrics.csv.partial`, which is renamed to `metrics.csv` when the run ends,
//! whether it finished or stopped on an error, so the file is never seen half-written.

use crate::error::SceneError;
use crate::output::partial_path;
use sph_core::StepMetrics;
use std::io::{BufWriter, Write};
use std::path::{Path, PathBuf};

/// A streaming writer of `metrics.csv`.
#[derive(Debug)]
pub struct MetricsCsvWriter {
    path: PathBuf,
    out: BufWriter<std::fs::File>,
}

impl MetricsCsvWriter {
    /// Creates the partial file and writes the header.
    pub fn create(path: &Path) -> Result<Self, SceneError> {
        let tmp = partial_path(path);
        let file = std::fs::File::create(&tmp).map_err(|source| SceneError::Write {
            path: tmp.clone(),
            source,
        })?;
        let mut w = Self {
            path: path.to_path_buf(),
            out: BufWriter::new(file),
        };
        w.line(StepMetrics::CSV_HEADER)?;
        Ok(w)
    }

    fn line(&mut self, s: &str) -> Result<(), SceneError> {
        writeln!(self.out, "{s}").map_err(|source| SceneError::Write {
            path: self.path.clone(),
            source,
        })
    }

    /// Appends one row.
    pub fn push(&mut self, m: &StepMetrics) -> Result<(), SceneError> {
        self.line(&m.csv_row())
    }

    /// Flushes and renames the file into place.
    pub fn finish(mut self) -> Result<(), SceneError> {
        let io = |path: &Path, source| SceneError::Write {
            path: path.to_path_buf(),
            source,
        };
        self.out.flush().map_err(|e| io(&self.path, e))?;
        std::fs::rename(partial_path(&self.path), &self.path).map_err(|e| io(&self.path, e))
    }
}

/// Reads a `metrics.csv` back (for comparisons and tests).
pub fn read_metrics_csv(path: &Path) -> Result<Vec<StepMetrics>, SceneError> {
    let text = std::fs::read_to_string(path).map_err(|source| SceneError::Io {
        path: path.to_path_buf(),
        source,
    })?;
    let bad = |line: usize, what: &str| SceneError::Parse {
        origin: path.display().to_string(),
        key: format!("line {line}"),
        message: what.to_owned(),
    };
    let mut lines = text.lines();
    if lines.next() != Some(StepMetrics::CSV_HEADER) {
        return Err(bad(1, "the header is not the metrics.csv header"));
    }
    let mut out = Vec::new();
    for (n, line) in lines.enumerate() {
        let f: Vec<&str> = line.split(',').collect();
        if f.len() != 14 {
            return Err(bad(n + 2, "expected 14 columns"));
        }
        let num = |k: usize| f[k].parse::<f64>().map_err(|_| bad(n + 2, "not a number"));
        out.push(StepMetrics {
            step: num(0)? as u64,
            time: num(1)?,
            dt: num(2)?,
            fluid_particles: num(3)? as usize,
            kinetic_energy: num(4)?,
            potential_energy: num(5)?,
            total_energy: num(6)?,
            kinetic_fraction: num(7)?,
            vorticity_mean: num(8)?,
            density_error_avg_percent: num(9)?,
            density_error_max_percent: num(10)?,
            pressure_iterations: num(11)? as u32,
            divergence_iterations: num(12)? as u32,
            step_ms: num(13)?,
        });
    }
    Ok(out)
}
