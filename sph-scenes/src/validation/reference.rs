//! Reading the public reference data kept in `sph-scenes/data/validation/`: CSV files that
//! start with `#` comment lines naming their source, then one header row.

use crate::error::SceneError;
use std::path::{Path, PathBuf};

/// A reference table: its column names and rows, every row as long as the header.
#[derive(Clone, Debug, PartialEq)]
pub struct ReferenceTable {
    /// The header row.
    pub columns: Vec<String>,
    /// The data rows.
    pub rows: Vec<Vec<f64>>,
}

impl ReferenceTable {
    /// Reads a reference CSV from a file.
    pub fn read(path: &Path) -> Result<Self, SceneError> {
        let text = std::fs::read_to_string(path).map_err(|source| SceneError::Io {
            path: path.to_path_buf(),
            source,
        })?;
        Self::parse(&text, &path.display().to_string())
    }

    /// Parses reference CSV text; `origin` names it in errors. A table without a header or
    /// rows, a row whose length differs from the header's, or a cell that is not a finite
    /// number is an error naming the line.
    pub fn parse(text: &str, origin: &str) -> Result<Self, SceneError> {
        let error = |line: usize, message: String| SceneError::Parse {
            origin: origin.to_owned(),
            key: format!("line {line}"),
            message,
        };
        let mut lines = text
            .lines()
            .enumerate()
            .map(|(n, l)| (n + 1, l))
            .filter(|(_, l)| !l.trim().is_empty() && !l.starts_with('#'));
        let (header_line, header) = lines
            .next()
            .ok_or_else(|| error(1, "no header row (the table is empty)".into()))?;
        let columns: Vec<String> = header.split(',').map(|c| c.trim().to_owned()).collect();
        if let Some(empty) = columns.iter().position(String::is_empty) {
            return Err(error(header_line, format!("header column {} has no name", empty + 1)));
        }
        let mut rows = Vec::new();
        for (line, text) in lines {
            let cells: Vec<&str> = text.split(',').collect();
            if cells.len() != columns.len() {
                return Err(error(
                    line,
                    format!("{} cells, the header has {} columns", cells.len(), columns.len()),
                ));
            }
            let row = cells
                .iter()
                .map(|c| match c.trim().parse::<f64>() {
                    Ok(v) if v.is_finite() => Ok(v),
                    _ => Err(error(line, format!("`{}` is not a finite number", c.trim()))),
                })
                .collect::<Result<Vec<f64>, _>>()?;
            rows.push(row);
        }
        if rows.is_empty() {
            return Err(error(header_line, "the table has a header but no data rows".into()));
        }
        Ok(Self { columns, rows })
    }

    /// Two columns as `(x, y)` pairs; an error names a column the table lacks.
    pub fn pairs(&self, x: &str, y: &str) -> Result<Vec<(f64, f64)>, SceneError> {
        let i = self.column(x)?;
        let j = self.column(y)?;
        Ok(self.rows.iter().map(|r| (r[i], r[j])).collect())
    }

    /// The index of a named column.
    pub fn column(&self, name: &str) -> Result<usize, SceneError> {
        self.columns
            .iter()
            .position(|c| c == name)
            .ok_or_else(|| SceneError::Parse {
                origin: "reference table".into(),
                key: name.to_owned(),
                message: format!("no such column; the table has {}", self.columns.join(", ")),
            })
    }
}

/// The folder of the validation data: `$SPH_VALIDATION_DIR` when set, else the copy kept in
/// this crate (`sph-scenes/data/validation`).
pub fn validation_dir() -> PathBuf {
    if let Some(dir) = std::env::var_os("SPH_VALIDATION_DIR") {
        return PathBuf::from(dir);
    }
    Path::new(env!("CARGO_MANIFEST_DIR")).join("data/validation")
}

/// The folder of the mesh assets kept in this crate (`sph-scenes/assets/meshes`).
pub fn mesh_assets_dir() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("assets/meshes")
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn reads_a_table_with_comments() {
        let t = ReferenceTable::parse("# source\nT,Z\n0,1\n0.5, 1.2\n", "t").unwrap();
        assert_eq!(t.columns, ["T", "Z"]);
        assert_eq!(t.pairs("T", "Z").unwrap(), [(0.0, 1.0), (0.5, 1.2)]);
    }

    #[test]
    fn a_ragged_row_is_an_error_naming_its_line() {
        let e = ReferenceTable::parse("# c\nT,Z\n0,1\n0.5\n", "f.csv")
            .unwrap_err()
            .to_string();
        assert!(e.contains("line 4") && e.contains("1 cells"), "{e}");
        let e = ReferenceTable::parse("T,Z\n0,1,2\n", "f.csv").unwrap_err().to_string();
        assert!(e.contains("line 2") && e.contains("3 cells"), "{e}");
    }

    #[test]
    fn a_missing_column_an_empty_table_or_a_bad_cell_is_an_error() {
        let t = ReferenceTable::parse("T,Z\n0,1\n", "f").unwrap();
        let e = t.pairs("T", "H").unwrap_err().to_string();
        assert!(e.contains("H") && e.contains("T, Z"), "{e}");
        assert!(ReferenceTable::parse("# only comments\n", "f").is_err());
        assert!(ReferenceTable::parse("T,Z\n", "f").is_err());
        let e = ReferenceTable::parse("T,Z\n0,nan\n", "f").unwrap_err().to_string();
        assert!(e.contains("line 2") && e.contains("nan"), "{e}");
    }

    #[test]
    fn the_shipped_data_is_in_the_repository() {
        let dir = Path::new(env!("CARGO_MANIFEST_DIR")).join("data/validation");
        for name in [
            "mm1952_n2_1_a2.25in_front.csv",
            "mm1952_n2_1_a2.25in_height.csv",
            "analytic_lamb_oseen_profile.csv",
            "analytic_rankine_profile.csv",
            "analytic_thin_vortex_ring_speed.csv",
        ] {
            let t = ReferenceTable::read(&dir.join(name)).unwrap();
            assert!(t.rows.len() > 3, "{name}");
        }
        for mesh in ["bunny.obj", "dragon.obj", "README.md"] {
            assert!(mesh_assets_dir().join(mesh).is_file(), "{mesh}");
        }
    }
}
