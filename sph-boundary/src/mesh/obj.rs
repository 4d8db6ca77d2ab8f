//! Reading triangle meshes from Wavefront OBJ files with the `tobj` crate, strictly: only
//! clean triangle meshes are accepted (docs/methods.md section 3). A face with more or fewer
//! than three vertices, a vertex index out of range, a non-finite coordinate, a degenerate
//! triangle (a repeated vertex index or zero area) and a file without triangles are errors,
//! never silently repaired: a boundary sampled from a broken mesh leaks.
//!
//! `tobj` reports no line numbers, so the reader also makes one light pass over the text that
//! finds the offending line for every error it can attribute.

use super::TriangleMesh;
use super::bvh::{V3, double_area_vector};
use sph_core::{Real, Vec3};
use std::path::Path;
use thiserror::Error;

/// A triangle whose height is below this fraction of its longest edge (or whose corners
/// coincide) has zero area for our purposes.
const DEGENERATE_HEIGHT_RATIO: f64 = 1e-7;

/// Why a mesh could not be read. Its `Display` is one line that starts with the file (and
/// the line of the file, where known) as `PATH:LINE: message`, so that a caller can prefix
/// the scene key: `solids[2].shape.path: assets/boat.obj:12: face has 4 vertices, ...`.
#[derive(Clone, Debug, PartialEq, Eq, Error)]
pub enum MeshError {
    /// The file could not be read (missing, unreadable, not UTF-8 text).
    #[error("{path}: cannot read the mesh file: {message}")]
    Io {
        /// The file.
        path: String,
        /// The operating system's reason.
        message: String,
    },
    /// The text is not valid OBJ (an unparsable vertex, face or material line).
    #[error("{}: malformed OBJ: {message}", at(path, *line))]
    Malformed {
        /// The file.
        path: String,
        /// The 1-based line, where it could be found.
        line: Option<usize>,
        /// What is wrong.
        message: String,
    },
    /// A face (`f`) or line (`l`) element with other than three vertices.
    #[error(
        "{}: face has {vertices} vertices; only triangles are accepted (triangulate the mesh when exporting it)",
        at(path, *line)
    )]
    NonTriangleFace {
        /// The file.
        path: String,
        /// The 1-based line, where it could be found.
        line: Option<usize>,
        /// The face's vertex count.
        vertices: usize,
    },
    /// A face refers to a vertex that does not exist.
    #[error("{}: face vertex index {index} is out of range (the file has {vertices} vertices)", at(path, *line))]
    IndexOutOfRange {
        /// The file.
        path: String,
        /// The 1-based line, where it could be found.
        line: Option<usize>,
        /// The index as written in the file (1-based, or negative for relative).
        index: i64,
        /// The number of vertices in the file.
        vertices: usize,
    },
    /// A vertex coordinate is NaN or infinite.
    #[error("{}: vertex {vertex} has a non-finite coordinate", at(path, *line))]
    NonFinite {
        /// The file.
        path: String,
        /// The 1-based line, where it could be found.
        line: Option<usize>,
        /// The vertex's 1-based OBJ index.
        vertex: usize,
    },
    /// A triangle with zero area or a repeated vertex index.
    #[error("{}: degenerate triangle {triangle}: {reason}", at(path, *line))]
    DegenerateTriangle {
        /// The file.
        path: String,
        /// The 1-based line, where it could be found.
        line: Option<usize>,
        /// The triangle's 0-based index in the file's face order.
        triangle: usize,
        /// A repeated vertex index or zero area.
        reason: String,
    },
    /// The file holds no triangle.
    #[error("{path}: the mesh has no triangles")]
    Empty {
        /// The file.
        path: String,
    },
}

/// `PATH:LINE` or `PATH`.
fn at(path: &str, line: Option<usize>) -> String {
    match line {
        Some(l) => format!("{path}:{l}"),
        None => path.to_string(),
    }
}

impl MeshError {
    /// The 1-based line of the file the error was found on, where known.
    pub fn line(&self) -> Option<usize> {
        match self {
            MeshError::Malformed { line, .. }
            | MeshError::NonTriangleFace { line, .. }
            | MeshError::IndexOutOfRange { line, .. }
            | MeshError::NonFinite { line, .. }
            | MeshError::DegenerateTriangle { line, .. } => *line,
            MeshError::Io { .. } | MeshError::Empty { .. } => None,
        }
    }

    /// The file (or the `origin` given to [`TriangleMesh::from_obj_str`]).
    pub fn path(&self) -> &str {
        match self {
            MeshError::Io { path, .. }
            | MeshError::Malformed { path, .. }
            | MeshError::NonTriangleFace { path, .. }
            | MeshError::IndexOutOfRange { path, .. }
            | MeshError::NonFinite { path, .. }
            | MeshError::DegenerateTriangle { path, .. }
            | MeshError::Empty { path } => path,
        }
    }
}

impl TriangleMesh {
    /// Reads a triangle mesh from the Wavefront OBJ file at `path` (see
    /// [`TriangleMesh::from_obj_str`]); errors name the file as given. Only a regular file is
    /// read: a directory, a device (`/dev/zero` would never end) or a pipe (which may never
    /// deliver) is an [`MeshError::Io`] error.
    pub fn from_obj_file(path: impl AsRef<Path>) -> Result<Self, MeshError> {
        let path = path.as_ref();
        let origin = path.display().to_string();
        let io = |message: String| MeshError::Io {
            path: origin.clone(),
            message,
        };
        let metadata = std::fs::metadata(path).map_err(|e| io(e.to_string()))?;
        if !metadata.is_file() {
            return Err(io("not a regular file".into()));
        }
        let text = std::fs::read_to_string(path).map_err(|e| io(e.to_string()))?;
        Self::from_obj_str(&text, &origin)
    }

    /// Parses Wavefront OBJ `text` with `tobj` (no triangulation, no merging) into a
    /// triangle mesh: every object and group of the file, in file order, as one mesh; normals,
    /// texture coordinates and materials are ignored. `origin` names the text in errors (a
    /// path). Vertex coordinates are taken as metres; the OBJ convention (counter-clockwise
    /// seen from outside) is the mesh's.
    pub fn from_obj_str(text: &str, origin: &str) -> Result<Self, MeshError> {
        let scan = Scan::new(text);
        let options = tobj::LoadOptions {
            single_index: false,
            triangulate: false,
            ignore_points: false,
            ignore_lines: false,
        };
        let loaded = tobj::load_obj_buf(&mut text.as_bytes(), &options, |_| Err(tobj::LoadError::OpenFileFailed));
        let models = match loaded {
            Ok((models, _materials)) => models,
            Err(e) => return Err(scan.explain(origin, e)),
        };
        // Errors tobj lets pass, in the order of the file.
        if let Some(e) = scan.first_problem(origin) {
            return Err(e);
        }
        let mut mesh = TriangleMesh::default();
        for model in &models {
            let m = &model.mesh;
            if m.face_arities.iter().any(|&a| a != 3) || m.indices.len() % 3 != 0 {
                // The scan finds every such face first; this is a safety net.
                let vertices = m.face_arities.iter().copied().find(|&a| a != 3).unwrap_or(0) as usize;
                return Err(MeshError::NonTriangleFace {
                    path: origin.to_string(),
                    line: None,
                    vertices,
                });
            }
            let offset = mesh.vertices.len() as u32;
            mesh.vertices.extend(
                m.positions
                    .chunks_exact(3)
                    .map(|c| Vec3::new(c[0] as Real, c[1] as Real, c[2] as Real)),
            );
            mesh.triangles.extend(
                m.indices
                    .chunks_exact(3)
                    .map(|c| [c[0] + offset, c[1] + offset, c[2] + offset]),
            );
        }
        if mesh.triangles.is_empty() {
            return Err(MeshError::Empty {
                path: origin.to_string(),
            });
        }
        if let Some(v) = mesh.vertices.iter().position(|v| !v.iter().all(|c| c.is_finite())) {
            return Err(MeshError::NonFinite {
                path: origin.to_string(),
                line: None,
                vertex: v + 1,
            });
        }
        // The face order of tobj's models is the file's, so triangle k is the scan's face k.
        let face_line = |k: usize| (scan.faces.len() == mesh.triangles.len()).then(|| scan.faces[k].line);
        for (k, t) in mesh.triangles.iter().enumerate() {
            let c: [V3; 3] = t.map(|i| mesh.vertices[i as usize].map(|x| x as f64));
            let longest = (0..3)
                .map(|e| (c[(e + 1) % 3] - c[e]).norm_squared())
                .fold(0.0, f64::max);
            let twice_area = double_area_vector(&c).norm();
            // height / longest edge = twice_area / longest^2.
            if longest == 0.0 || twice_area <= DEGENERATE_HEIGHT_RATIO * longest {
                return Err(MeshError::DegenerateTriangle {
                    path: origin.to_string(),
                    line: face_line(k),
                    triangle: k,
                    reason: "zero area (collinear or coincident corners)".to_string(),
                });
            }
        }
        Ok(mesh)
    }
}

/// A face (`f`) or line (`l`) element as the light scan saw it.
#[derive(Debug)]
struct ScanFace {
    /// The 1-based line.
    line: usize,
    /// Each vertex's position index as written (1-based or negative relative), `None` when
    /// it does not parse.
    written: Vec<Option<i64>>,
    /// The number of vertices defined before this line (for relative indices).
    vertices_before: usize,
}

/// A `v` line as the light scan saw it.
#[derive(Debug)]
struct ScanVertex {
    line: usize,
    /// Whether the line follows tobj's rules: three floats, then nothing, a non-zero `w`, or
    /// three colour components.
    well_formed: bool,
    /// Whether the three coordinates parsed and are finite.
    finite: bool,
}

/// The light pass over the text: every vertex and face line with its line number.
#[derive(Debug)]
struct Scan {
    vertices: Vec<ScanVertex>,
    faces: Vec<ScanFace>,
    /// Lines of `vt`, `vn` and `usemtl` elements that tobj would refuse.
    bad_texcoord: Option<usize>,
    bad_normal: Option<usize>,
    bad_material: Option<usize>,
}

/// Whether the next `n` words are floats (tobj's `parse_floatn`).
fn floats(words: &mut std::str::SplitWhitespace, n: usize) -> Option<Vec<Real>> {
    (0..n)
        .map(|_| words.next().and_then(|w| w.parse::<Real>().ok()))
        .collect()
}

impl Scan {
    fn new(text: &str) -> Self {
        let mut s = Scan {
            vertices: Vec::new(),
            faces: Vec::new(),
            bad_texcoord: None,
            bad_normal: None,
            bad_material: None,
        };
        for (i, line) in text.lines().enumerate() {
            let line_no = i + 1;
            let mut words = line.split_whitespace();
            match words.next() {
                Some("v") => {
                    let xyz = floats(&mut words, 3);
                    let finite = xyz.as_ref().is_some_and(|c| c.iter().all(|x| x.is_finite()));
                    let rest: Vec<&str> = words.collect();
                    let tail_ok = match rest.len() {
                        0 => true,
                        1 => rest[0].parse::<Real>().is_ok_and(|w| w != 0.0),
                        3 => true,
                        _ => false,
                    };
                    s.vertices.push(ScanVertex {
                        line: line_no,
                        well_formed: xyz.is_some() && tail_ok,
                        finite,
                    });
                }
                Some("vt") if floats(&mut words, 2).is_none() && s.bad_texcoord.is_none() => {
                    s.bad_texcoord = Some(line_no);
                }
                Some("vn") if floats(&mut words, 3).is_none() && s.bad_normal.is_none() => {
                    s.bad_normal = Some(line_no);
                }
                Some("usemtl") if words.next().is_none() && s.bad_material.is_none() => {
                    s.bad_material = Some(line_no);
                }
                Some("f") | Some("l") => {
                    let written = words
                        .map(|w| {
                            let parts: Vec<&str> = w.split('/').collect();
                            let ok =
                                parts.len() <= 3 && parts.iter().all(|p| p.is_empty() || p.parse::<isize>().is_ok());
                            if ok { parts[0].parse::<i64>().ok() } else { None }
                        })
                        .collect();
                    s.faces.push(ScanFace {
                        line: line_no,
                        written,
                        vertices_before: s.vertices.len(),
                    });
                }
                _ => {}
            }
        }
        s
    }

    /// A face's vertex indices resolved to 0-based, `None` for one out of range.
    fn resolve(&self, f: &ScanFace, w: i64) -> Option<usize> {
        let total = self.vertices.len() as i64;
        let i = if w < 0 { f.vertices_before as i64 + w } else { w - 1 };
        (0..total).contains(&i).then_some(i as usize)
    }

    /// The first face with an index out of range, as an error.
    fn out_of_range(&self, origin: &str) -> Option<MeshError> {
        self.faces.iter().find_map(|f| {
            f.written
                .iter()
                .flatten()
                .find(|&&w| self.resolve(f, w).is_none())
                .map(|&index| MeshError::IndexOutOfRange {
                    path: origin.to_string(),
                    line: Some(f.line),
                    index,
                    vertices: self.vertices.len(),
                })
        })
    }

    /// The error for a tobj failure, with the line found by the scan where possible.
    fn explain(&self, origin: &str, e: tobj::LoadError) -> MeshError {
        use tobj::LoadError as L;
        let malformed = |line: Option<usize>, message: &str| MeshError::Malformed {
            path: origin.to_string(),
            line,
            message: message.to_string(),
        };
        match e {
            L::PositionParseError | L::ScalingByZeroError | L::ColorParseError => malformed(
                self.vertices.iter().find(|v| !v.well_formed).map(|v| v.line),
                "a vertex line must be `v x y z` with numbers (optionally a non-zero w or an r g b colour)",
            ),
            L::TexcoordParseError => malformed(
                self.bad_texcoord,
                "a texture coordinate line must be `vt u v` with numbers",
            ),
            L::NormalParseError => malformed(self.bad_normal, "a normal line must be `vn x y z` with numbers"),
            L::MaterialParseError => malformed(self.bad_material, "`usemtl` needs a material name"),
            L::FaceParseError => malformed(
                self.faces
                    .iter()
                    .find(|f| f.written.iter().any(Option::is_none))
                    .map(|f| f.line),
                "a face line must be `f i j k` with vertex indices (optionally `i/t/n`)",
            ),
            L::FaceVertexOutOfBounds => self.out_of_range(origin).unwrap_or(MeshError::IndexOutOfRange {
                path: origin.to_string(),
                line: None,
                index: 0,
                vertices: self.vertices.len(),
            }),
            L::ReadError => malformed(None, "the text could not be read"),
            other => malformed(None, &other.to_string()),
        }
    }

    /// The first problem tobj does not refuse, in file order: a non-finite vertex, a face with
    /// other than three vertices, an index out of range, or a repeated vertex index.
    fn first_problem(&self, origin: &str) -> Option<MeshError> {
        let path = origin.to_string();
        let vertex = self.vertices.iter().enumerate().find(|(_, v)| !v.finite);
        let face = self.faces.iter().enumerate().find_map(|(k, f)| {
            if f.written.len() != 3 {
                return Some((
                    f.line,
                    MeshError::NonTriangleFace {
                        path: path.clone(),
                        line: Some(f.line),
                        vertices: f.written.len(),
                    },
                ));
            }
            let mut resolved = [0usize; 3];
            for (slot, w) in resolved.iter_mut().zip(&f.written) {
                let w = (*w)?;
                match self.resolve(f, w) {
                    Some(i) => *slot = i,
                    None => {
                        let e = MeshError::IndexOutOfRange {
                            path: path.clone(),
                            line: Some(f.line),
                            index: w,
                            vertices: self.vertices.len(),
                        };
                        return Some((f.line, e));
                    }
                }
            }
            let [a, b, c] = resolved;
            if a == b || b == c || a == c {
                let e = MeshError::DegenerateTriangle {
                    path: path.clone(),
                    line: Some(f.line),
                    triangle: k,
                    reason: "a vertex index is repeated".to_string(),
                };
                return Some((f.line, e));
            }
            None
        });
        let vertex = vertex.map(|(i, v)| {
            (
                v.line,
                MeshError::NonFinite {
                    path: path.clone(),
                    line: Some(v.line),
                    vertex: i + 1,
                },
            )
        });
        match (vertex, face) {
            (Some(v), Some(f)) => Some(if v.0 <= f.0 { v.1 } else { f.1 }),
            (v, f) => v.or(f).map(|(_, e)| e),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    const TETRA: &str = "# a tetrahedron\nv 0 0 0\nv 1 0 0\nv 0 1 0\nv 0 0 1\nf 1 3 2\nf 1 2 4\nf 1 4 3\nf 2 3 4\n";

    fn err(text: &str) -> MeshError {
        TriangleMesh::from_obj_str(text, "t.obj").expect_err("should be refused")
    }

    #[test]
    fn reads_a_tetrahedron_with_groups_and_attributes() {
        let m = TriangleMesh::from_obj_str(TETRA, "t.obj").unwrap();
        assert_eq!(m.vertices.len(), 4);
        assert_eq!(m.triangles.len(), 4);
        assert!((m.area_m2() - (1.5 + (0.75 as Real).sqrt())).abs() < 1e-5);
        // Two groups, texture coordinates, normals and relative indices.
        let text = "mtllib x.mtl\nv 0 0 0\nv 1 0 0\nv 0 1 0\nv 0 0 1\nvt 0 0\nvn 0 0 1\ng a\nusemtl m\nf 1/1/1 3/1/1 2/1/1\nf 1//1 2//1 4//1\ng b\nf -4 -1 -2\nf 2 3 4\n";
        let m = TriangleMesh::from_obj_str(text, "t.obj").unwrap();
        assert_eq!(m.triangles.len(), 4);
        assert!((m.area_m2() - (1.5 + (0.75 as Real).sqrt())).abs() < 1e-5);
    }

    #[test]
    fn missing_file_names_the_path() {
        let e = TriangleMesh::from_obj_file("/nonexistent/dir/boat.obj").unwrap_err();
        assert!(matches!(e, MeshError::Io { .. }));
        assert_eq!(e.path(), "/nonexistent/dir/boat.obj");
        assert_eq!(e.line(), None);
        let s = e.to_string();
        assert!(s.starts_with("/nonexistent/dir/boat.obj: cannot read"), "{s}");
        assert!(!s.contains('\n'));
    }

    #[test]
    fn malformed_lines_are_found() {
        let e = err("v 0 0 0\nv 1 zero 0\nv 0 1 0\nf 1 2 3\n");
        assert!(matches!(e, MeshError::Malformed { .. }), "{e}");
        assert_eq!(e.line(), Some(2));
        assert!(e.to_string().starts_with("t.obj:2: malformed OBJ"), "{e}");
        let e = err("v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 x\n");
        assert_eq!(e.line(), Some(4), "{e}");
        let e = err("v 0 0 0\nv 1 0 0\nv 0 1 0\nvn 0 0\nf 1 2 3\n");
        assert_eq!(e.line(), Some(4), "{e}");
        let e = err("v 0 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 3\n");
        assert_eq!(e.line(), Some(1), "{e}");
    }

    #[test]
    fn a_quad_is_an_error_not_split() {
        let e = err("v 0 0 0\nv 1 0 0\nv 1 1 0\nv 0 1 0\n\nf 1 2 3 4\n");
        assert_eq!(
            e,
            MeshError::NonTriangleFace {
                path: "t.obj".into(),
                line: Some(6),
                vertices: 4
            }
        );
        assert_eq!(
            e.to_string(),
            "t.obj:6: face has 4 vertices; only triangles are accepted (triangulate the mesh when exporting it)"
        );
        let e = err("v 0 0 0\nv 1 0 0\nv 1 1 0\nf 1 2 3\nl 1 2\n");
        assert_eq!(e.line(), Some(5));
    }

    #[test]
    fn index_out_of_range() {
        let e = err("v 0 0 0\nv 1 0 0\nv 1 1 0\nf 1 2 3\nf 1 2 7\n");
        assert_eq!(
            e,
            MeshError::IndexOutOfRange {
                path: "t.obj".into(),
                line: Some(5),
                index: 7,
                vertices: 3
            }
        );
        let e = err("v 0 0 0\nv 1 0 0\nv 1 1 0\nf 0 2 3\n");
        assert_eq!(e.line(), Some(4), "{e}");
        let e = err("v 0 0 0\nv 1 0 0\nf -3 -2 -1\nv 1 1 0\n");
        assert_eq!(e.line(), Some(3), "{e}");
    }

    #[test]
    fn empty_meshes() {
        assert_eq!(err(""), MeshError::Empty { path: "t.obj".into() });
        let e = err("# only vertices\nv 0 0 0\nv 1 0 0\nv 1 1 0\n");
        assert_eq!(e.to_string(), "t.obj: the mesh has no triangles");
    }

    #[test]
    fn degenerate_triangles() {
        let e = err("v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 3\nf 1 2 2\n");
        assert!(matches!(e, MeshError::DegenerateTriangle { triangle: 1, .. }), "{e}");
        assert_eq!(e.line(), Some(5));
        assert!(e.to_string().contains("repeated"));
        // Collinear corners.
        let e = err("v 0 0 0\nv 1 0 0\nv 0 1 0\nv 2 0 0\nf 1 2 3\nf 1 2 4\n");
        assert!(matches!(e, MeshError::DegenerateTriangle { triangle: 1, .. }), "{e}");
        assert_eq!(e.line(), Some(6));
        assert!(
            e.to_string().starts_with("t.obj:6: degenerate triangle 1: zero area"),
            "{e}"
        );
        // Coincident corners with distinct indices.
        let e = err("v 0 0 0\nv 1 0 0\nv 1 0 0\nf 1 2 3\n");
        assert_eq!(e.line(), Some(4), "{e}");
    }

    #[test]
    fn non_finite_coordinates() {
        for bad in ["nan", "inf", "-inf", "NaN", "1e400"] {
            let e = err(&format!("v 0 0 0\nv 1 0 0\nv 0 {bad} 0\nf 1 2 3\n"));
            assert!(matches!(e, MeshError::NonFinite { vertex: 3, .. }), "{bad}: {e}");
            assert_eq!(e.line(), Some(3));
        }
    }

    #[test]
    fn the_shipped_meshes_read() {
        for (name, tris) in [("bunny", 3998), ("dragon", 9998)] {
            let path = format!("{}/../sph-scenes/assets/meshes/{name}.obj", env!("CARGO_MANIFEST_DIR"));
            let m = TriangleMesh::from_obj_file(&path).unwrap();
            assert_eq!(m.triangles.len(), tris);
            let b = m.bounds().unwrap();
            assert!(b.min.y.abs() < 1e-4 && (b.max.y - 1.0).abs() < 1e-4, "{name}: {b:?}");
        }
    }
}
