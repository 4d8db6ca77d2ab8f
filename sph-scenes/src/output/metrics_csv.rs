//! `metrics.csv`: one row per step, the columns of `docs/architecture.md` section 8 (`StepMetrics::CSV_HEADER`).
//!
//! Rows are kept in memory and appended to the file whole, in one write of whole lines, when
//! about 64 KiB have gathered, after every frame, before every checkpoint and at the end, so
//! that the file holds only whole rows at any moment, also after the process is killed
//! (`kill -9`); what it holds then is the run up to its last flush. A resumed run keeps the rows up to its checkpoint's
//! step (rewritten atomically) and appends after them.

use crate::error::SceneError;
use crate::output::write_atomic;
use sph_core::StepMetrics;
use std::io::Write;
use std::path::{Path, PathBuf};

/// Rows gathered before they are appended to the file.
const FLUSH_BYTES: usize = 64 * 1024;

/// A streaming writer of `metrics.csv`.
#[derive(Debug)]
pub struct MetricsCsvWriter {
    path: PathBuf,
    file: std::fs::File,
    pending: Vec<u8>,
}

impl MetricsCsvWriter {
    /// Creates (or empties) the file and writes the header.
    pub fn create(path: &Path) -> Result<Self, SceneError> {
        write_atomic(path, format!("{}\n", StepMetrics::CSV_HEADER).as_bytes())?;
        Self::append_to(path)
    }

    /// Continues the file of a run resumed after `step`: keeps the header and the whole rows
    /// of steps up to `step` (a run killed after its checkpoint wrote more), rewritten
    /// atomically, and appends after them. A file without the current header is refused.
    pub fn resume(path: &Path, step: u64) -> Result<Self, SceneError> {
        let text = std::fs::read_to_string(path).map_err(|source| SceneError::Io {
            path: path.to_path_buf(),
            source,
        })?;
        let mut lines = text.split_inclusive('\n');
        if lines.next().map(str::trim_end) != Some(StepMetrics::CSV_HEADER) {
            return Err(SceneError::Checkpoint {
                path: path.to_path_buf(),
                reason: "the run's metrics.csv does not start with the metrics header".into(),
            });
        }
        let mut kept = format!("{}\n", StepMetrics::CSV_HEADER);
        for line in lines {
            let whole = line.ends_with('\n');
            let row_step = line.split(',').next().and_then(|s| s.parse::<u64>().ok());
            match row_step {
                Some(s) if whole && s <= step => kept.push_str(line),
                _ => break,
            }
        }
        write_atomic(path, kept.as_bytes())?;
        Self::append_to(path)
    }

    fn append_to(path: &Path) -> Result<Self, SceneError> {
        let file = std::fs::OpenOptions::new()
            .append(true)
            .open(path)
            .map_err(|source| SceneError::Write {
                path: path.to_path_buf(),
                source,
            })?;
        Ok(Self {
            path: path.to_path_buf(),
            file,
            pending: Vec::with_capacity(FLUSH_BYTES + 1024),
        })
    }

    /// Appends one row (to the file once enough have gathered).
    pub fn push(&mut self, m: &StepMetrics) -> Result<(), SceneError> {
        self.pending.extend_from_slice(m.csv_row().as_bytes());
        self.pending.push(b'\n');
        if self.pending.len() >= FLUSH_BYTES {
            self.flush()?;
        }
        Ok(())
    }

    /// Appends the gathered rows to the file in one write.
    pub fn flush(&mut self) -> Result<(), SceneError> {
        if self.pending.is_empty() {
            return Ok(());
        }
        self.file.write_all(&self.pending).map_err(|source| SceneError::Write {
            path: self.path.clone(),
            source,
        })?;
        self.pending.clear();
        Ok(())
    }

    /// Appends what is left.
    pub fn finish(mut self) -> Result<(), SceneError> {
        self.flush()
    }
}

/// The header of `metrics.csv` files written before `vorticity_interior_mean` and `enstrophy`
/// were appended: the first 14 columns of [`StepMetrics::CSV_HEADER`].
pub const METRICS_CSV_HEADER_14_COLUMNS: &str = "step,time,dt,fluid_particles,kinetic_energy,potential_energy,total_energy,kinetic_fraction,vorticity_mean,density_error_avg_percent,density_error_max_percent,pressure_iterations,divergence_iterations,step_ms";

/// Reads a `metrics.csv` back (for comparisons and tests): the current header, or the older
/// 14-column one, whose rows read `vorticity_interior_mean` and `enstrophy` as 0.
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
    let columns = match lines.next() {
        Some(StepMetrics::CSV_HEADER) => 16,
        Some(METRICS_CSV_HEADER_14_COLUMNS) => 14,
        _ => return Err(bad(1, "the header is not the metrics.csv header")),
    };
    let mut out = Vec::new();
    for (n, line) in lines.enumerate() {
        let f: Vec<&str> = line.split(',').collect();
        if f.len() != columns {
            return Err(bad(n + 2, &format!("expected {columns} columns")));
        }
        let num = |k: usize| f[k].parse::<f64>().map_err(|_| bad(n + 2, "not a number"));
        let appended = |k: usize| if k < columns { num(k) } else { Ok(0.0) };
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
            vorticity_interior_mean: appended(14)?,
            enstrophy: appended(15)?,
        });
    }
    Ok(out)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn scratch(name: &str) -> PathBuf {
        let dir = std::env::temp_dir().join(format!("sph-metrics-csv-{}-{name}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        dir.join("metrics.csv")
    }

    #[test]
    fn the_old_header_is_the_current_one_without_the_appended_columns() {
        assert_eq!(
            StepMetrics::CSV_HEADER,
            format!("{METRICS_CSV_HEADER_14_COLUMNS},vorticity_interior_mean,enstrophy")
        );
    }

    #[test]
    fn written_rows_read_back() {
        let path = scratch("roundtrip");
        let rows = [
            StepMetrics::default(),
            StepMetrics {
                step: 3,
                time: 0.25,
                dt: 1e-3,
                fluid_particles: 12,
                vorticity_mean: 1.5,
                step_ms: 2.5,
                vorticity_interior_mean: 2.0,
                enstrophy: 0.75,
                ..StepMetrics::default()
            },
        ];
        let mut w = MetricsCsvWriter::create(&path).unwrap();
        for r in &rows {
            w.push(r).unwrap();
        }
        w.finish().unwrap();
        let text = std::fs::read_to_string(&path).unwrap();
        assert!(text.lines().skip(1).all(|l| l.split(',').count() == 16), "{text}");
        assert_eq!(read_metrics_csv(&path).unwrap(), rows);
        std::fs::remove_file(&path).unwrap();
    }

    #[test]
    fn a_file_with_the_old_14_column_header_reads_with_zeros_appended() {
        let path = scratch("old");
        let text = format!(
            "{METRICS_CSV_HEADER_14_COLUMNS}\n\
             0,0.000000000e0,0.000000000e0,8,0.000000000e0,4.905000000e-1,4.905000000e-1,0.000000000e0,0.000000000e0,0.000000000e0,0.000000000e0,0,0,0.0000\n\
             1,1.000000000e-3,1.000000000e-3,8,1.000000000e-4,4.900000000e-1,4.901000000e-1,2.040000000e-4,3.500000000e-1,1.000000000e-2,2.000000000e-2,4,2,1.2500\n"
        );
        std::fs::write(&path, text).unwrap();
        let rows = read_metrics_csv(&path).unwrap();
        assert_eq!(rows.len(), 2);
        let last = rows[1];
        assert_eq!((last.step, last.fluid_particles, last.pressure_iterations), (1, 8, 4));
        assert_eq!((last.vorticity_mean, last.step_ms), (0.35, 1.25));
        assert_eq!((last.vorticity_interior_mean, last.enstrophy), (0.0, 0.0));
        // A row must match its header's width.
        std::fs::write(
            &path,
            format!(
                "{}\n{}\n",
                METRICS_CSV_HEADER_14_COLUMNS,
                StepMetrics::default().csv_row()
            ),
        )
        .unwrap();
        assert!(read_metrics_csv(&path).is_err());
        std::fs::write(&path, format!("{}\n0,0,0\n", StepMetrics::CSV_HEADER)).unwrap();
        assert!(read_metrics_csv(&path).is_err());
        std::fs::remove_file(&path).unwrap();
    }

    #[test]
    fn a_resumed_file_keeps_whole_rows_up_to_the_step_and_appends() {
        let path = scratch("resume");
        let row = |step| StepMetrics {
            step,
            ..StepMetrics::default()
        };
        let mut w = MetricsCsvWriter::create(&path).unwrap();
        for s in 0..5 {
            w.push(&row(s)).unwrap();
        }
        w.finish().unwrap();
        // A killed run may leave rows past its checkpoint, and (were a write cut) a partial one.
        let mut f = std::fs::OpenOptions::new().append(true).open(&path).unwrap();
        f.write_all(b"5,0.1").unwrap();
        drop(f);
        let mut w = MetricsCsvWriter::resume(&path, 2).unwrap();
        w.push(&row(3)).unwrap();
        w.finish().unwrap();
        let steps: Vec<u64> = read_metrics_csv(&path).unwrap().iter().map(|m| m.step).collect();
        assert_eq!(steps, [0, 1, 2, 3]);
        std::fs::write(&path, "step,time\n").unwrap();
        assert!(
            MetricsCsvWriter::resume(&path, 2)
                .unwrap_err()
                .to_string()
                .contains("metrics header")
        );
        std::fs::remove_file(&path).unwrap();
    }
}
