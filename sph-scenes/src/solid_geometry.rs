//! The geometry of a scene's solids beyond their sampled particles: the triangle mesh of a
//! mesh-based shape (read from an OBJ file, taken from the meshes shipped with this crate, or
//! generated), and the regions that carve the initial fluid out of every solid.

use crate::error::SceneError;
use crate::scene::{Placement, Shape};
use sph_boundary::{InsideTest, TriangleMesh, hull_mesh, propeller_mesh};
use sph_core::grid::UniformGrid;
use sph_core::{Aabb, Real, Vec3};
use std::path::Path;

/// The prefix of a mesh shipped with this crate (`builtin:bunny.obj`).
pub const BUILTIN_MESH_PREFIX: &str = "builtin:";

/// The meshes shipped with this crate, embedded in the binary so that a built-in scene runs
/// from any working directory: `(name, OBJ text)`. Credits in `assets/meshes/README.md`.
pub const BUILTIN_MESHES: [(&str, &str); 2] = [
    ("bunny.obj", include_str!("../assets/meshes/bunny.obj")),
    ("dragon.obj", include_str!("../assets/meshes/dragon.obj")),
];

/// The placed triangle mesh of a mesh-based shape (`mesh`, `propeller`, `boat`), or `None`
/// for the analytic shapes. A relative `path` resolves against `base_dir` (the scene file's
/// folder) or the working directory; `builtin:NAME` against [`BUILTIN_MESHES`]. A file that
/// cannot be read or parsed is an error naming `{key}.path` and the file's line.
pub fn shape_mesh(shape: &Shape, base_dir: Option<&Path>, key: &str) -> Result<Option<TriangleMesh>, SceneError> {
    let (mesh, placement) = match shape {
        Shape::Mesh { path, placement } => (read_mesh(path, base_dir, key)?, placement),
        Shape::Propeller { geometry, placement } => (propeller_mesh(geometry), placement),
        Shape::Boat { geometry, placement } => (hull_mesh(geometry), placement),
        _ => return Ok(None),
    };
    Ok(Some(place(&mesh, placement)))
}

fn place(mesh: &TriangleMesh, p: &Placement) -> TriangleMesh {
    mesh.transformed(
        p.scale,
        Vec3::from(p.rotation.axis),
        p.rotation.angle_deg,
        Vec3::from(p.translation_m),
    )
}

fn read_mesh(path: &str, base_dir: Option<&Path>, key: &str) -> Result<TriangleMesh, SceneError> {
    let error = |message: String| SceneError::invalid(format!("{key}.path"), format!("`{path}`"), message);
    let read = if let Some(name) = path.strip_prefix(BUILTIN_MESH_PREFIX) {
        let Some((_, text)) = BUILTIN_MESHES.iter().find(|(n, _)| *n == name) else {
            let names: Vec<String> = BUILTIN_MESHES
                .iter()
                .map(|(n, _)| format!("{BUILTIN_MESH_PREFIX}{n}"))
                .collect();
            return Err(error(format!("a shipped mesh: {}", names.join(", "))));
        };
        TriangleMesh::from_obj_str(text, path)
    } else {
        let file = Path::new(path);
        let resolved = match base_dir {
            Some(dir) if file.is_relative() => dir.join(file),
            _ => file.to_path_buf(),
        };
        TriangleMesh::from_obj_file(&resolved)
    };
    read.map_err(|e| error(format!("a readable OBJ file of triangles ({e})")))
}

/// The region of space a solid occupies at t = 0, where no fluid may start.
#[derive(Debug)]
pub enum SolidRegion {
    /// The walls of a box container: outside the inner box, within the walls' thickness
    /// (and below the rim when the top is open).
    Walls {
        /// The inner box (m).
        inner: Aabb,
        /// The inner box grown by the walls' thickness (m).
        outer: Aabb,
        /// `open[axis][side]`: the faces left out (beyond them is not wall).
        open: [[bool; 2]; 3],
    },
    /// A solid box.
    Box(Aabb),
    /// A solid sphere: centre and radius (m).
    Sphere(Vec3, Real),
    /// A solid cylinder: base centre, unit axis, radius and length (m).
    Cylinder(Vec3, Vec3, Real, Real),
    /// A mesh, by its generalised winding number (robust to small holes).
    Mesh(Box<InsideTest>),
}

impl SolidRegion {
    /// The region of `shape` (with its placed mesh for the mesh-based shapes); walls are
    /// `wall_thickness_m` thick.
    pub fn of(shape: &Shape, mesh: Option<&TriangleMesh>, wall_thickness_m: Real) -> Self {
        match (shape, mesh) {
            (_, Some(mesh)) => Self::Mesh(Box::new(InsideTest::new(mesh))),
            (
                Shape::BoxContainer {
                    min,
                    max,
                    open_top,
                    open_faces,
                    ..
                },
                None,
            ) => {
                let inner = Aabb::new(Vec3::from(*min), Vec3::from(*max));
                let t = Vec3::repeat(wall_thickness_m);
                Self::Walls {
                    inner,
                    outer: Aabb::new(inner.min - t, inner.max + t),
                    open: crate::scene::BoxFace::open_mask(*open_top, open_faces),
                }
            }
            (Shape::Box { min, max }, None) => Self::Box(Aabb::new(Vec3::from(*min), Vec3::from(*max))),
            (Shape::Sphere { center_m, radius_m }, None) => Self::Sphere(Vec3::from(*center_m), *radius_m),
            (
                Shape::Cylinder {
                    base_center_m,
                    axis,
                    radius_m,
                    length_m,
                    ..
                },
                None,
            ) => Self::Cylinder(
                Vec3::from(*base_center_m),
                Vec3::from(*axis).normalize(),
                *radius_m,
                *length_m,
            ),
            // A mesh-based shape always comes with its mesh; without one it holds no fluid.
            (Shape::Mesh { .. } | Shape::Propeller { .. } | Shape::Boat { .. }, None) => {
                Self::Box(Aabb::new(Vec3::repeat(Real::INFINITY), Vec3::repeat(Real::INFINITY)))
            }
        }
    }

    /// Whether `p` lies in the solid (strictly inside a wall, obstacle or mesh).
    pub fn contains(&self, p: &Vec3) -> bool {
        match self {
            Self::Walls { inner, outer, open } => {
                let in_walls = outer.contains(p) && !strictly_inside(inner, p);
                let beyond_open =
                    (0..3).any(|k| (open[k][0] && p[k] < inner.min[k]) || (open[k][1] && p[k] > inner.max[k]));
                in_walls && !beyond_open
            }
            Self::Box(b) => strictly_inside(b, p),
            Self::Sphere(c, r) => (p - c).norm() < *r,
            Self::Cylinder(base, axis, r, len) => {
                let d = p - base;
                let along = d.dot(axis);
                along > 0.0 && along < *len && (d - axis * along).norm() < *r
            }
            Self::Mesh(test) => test.contains(p),
        }
    }
}

fn strictly_inside(b: &Aabb, p: &Vec3) -> bool {
    (0..3).all(|k| p[k] > b.min[k] && p[k] < b.max[k])
}

/// Flags the `fluid` particles that start inside `region`, or closer than `clearance_m` to
/// one of the solid's `boundary_points` (a mesh's particles lie on its surface, so fluid just
/// outside would start compressed against them). Returns how many were flagged.
pub fn flag_overlaps(
    fluid: &[Vec3],
    region: &SolidRegion,
    boundary_points: &[Vec3],
    clearance_m: Real,
    remove: &mut [bool],
) -> usize {
    let mut grid = UniformGrid::default();
    let near = clearance_m > 0.0 && !boundary_points.is_empty();
    // Only fluid within the clearance of the particles' bounds is looked up in the grid (a
    // point far from the grid would take cell coordinates beyond any integer).
    let reach = Aabb::from_points(boundary_points).map(|b| {
        let c = Vec3::repeat(clearance_m);
        Aabb::new(b.min - c, b.max + c)
    });
    if near {
        grid.build(boundary_points, clearance_m);
    }
    let c2 = clearance_m * clearance_m;
    let mut flagged = 0;
    for (p, r) in fluid.iter().zip(remove.iter_mut()) {
        if *r {
            continue;
        }
        let mut hit = region.contains(p);
        if !hit && near && reach.is_some_and(|b| b.contains(p)) {
            grid.for_each_candidate(grid.raw_coords(p), |j| {
                hit |= (boundary_points[j as usize] - p).norm_squared() < c2;
            });
        }
        if hit {
            *r = true;
            flagged += 1;
        }
    }
    flagged
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn shipped_meshes_resolve_and_unknown_ones_are_named() {
        for (name, _) in BUILTIN_MESHES {
            let shape = Shape::Mesh {
                path: format!("builtin:{name}"),
                placement: Placement::default(),
            };
            let mesh = shape_mesh(&shape, None, "solids[0].shape").unwrap().unwrap();
            let b = mesh.bounds().unwrap();
            assert!((b.max.y - 1.0).abs() < 0.01 && b.min.y.abs() < 0.01, "{name}: {b:?}");
        }
        let shape = Shape::Mesh {
            path: "builtin:teapot.obj".into(),
            placement: Placement::default(),
        };
        let e = shape_mesh(&shape, None, "solids[2].shape").unwrap_err().to_string();
        assert!(
            e.contains("solids[2].shape.path") && e.contains("builtin:bunny.obj"),
            "{e}"
        );
    }

    #[test]
    fn a_bad_file_is_one_line_naming_the_key_and_the_line() {
        let dir = std::env::temp_dir().join(format!("sph-mesh-test-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        std::fs::write(dir.join("quad.obj"), "v 0 0 0\nv 1 0 0\nv 1 1 0\nv 0 1 0\nf 1 2 3 4\n").unwrap();
        let shape = Shape::Mesh {
            path: "quad.obj".into(),
            placement: Placement::default(),
        };
        let e = shape_mesh(&shape, Some(&dir), "solids[1].shape").unwrap_err();
        assert!(e.is_input_error());
        let text = e.to_string();
        assert_eq!(text.lines().count(), 1, "{text}");
        assert!(text.contains("solids[1].shape.path") && text.contains(":5"), "{text}");
        let missing = Shape::Mesh {
            path: "nowhere.obj".into(),
            placement: Placement::default(),
        };
        let text = shape_mesh(&missing, Some(&dir), "solids[1].shape")
            .unwrap_err()
            .to_string();
        assert!(text.contains("nowhere.obj"), "{text}");
    }

    #[test]
    fn regions_contain_what_their_shapes_enclose() {
        let sphere = SolidRegion::of(
            &Shape::Sphere {
                center_m: [0.0; 3],
                radius_m: 0.5,
            },
            None,
            0.02,
        );
        assert!(sphere.contains(&Vec3::new(0.3, 0.0, 0.0)) && !sphere.contains(&Vec3::new(0.6, 0.0, 0.0)));
        let walls = SolidRegion::of(
            &Shape::BoxContainer {
                min: [0.0; 3],
                max: [1.0; 3],
                open_top: true,
                open_faces: vec![crate::scene::BoxFace::XMax],
                free_slip_faces: vec![],
            },
            None,
            0.05,
        );
        assert!(
            !walls.contains(&Vec3::new(0.5, 0.5, 0.5)),
            "the inside of a container is free"
        );
        assert!(walls.contains(&Vec3::new(-0.02, 0.5, 0.5)), "in the wall");
        assert!(!walls.contains(&Vec3::new(0.5, 1.02, 0.5)), "above an open top");
        assert!(!walls.contains(&Vec3::new(1.02, 0.5, 0.5)), "beyond an open end");
        assert!(!walls.contains(&Vec3::new(-0.2, 0.5, 0.5)), "beyond the wall");
        let bunny = shape_mesh(
            &Shape::Mesh {
                path: "builtin:bunny.obj".into(),
                placement: Placement::default(),
            },
            None,
            "k",
        )
        .unwrap();
        let region = SolidRegion::of(
            &Shape::Box {
                min: [0.0; 3],
                max: [0.0; 3],
            },
            bunny.as_ref(),
            0.0,
        );
        assert!(region.contains(&Vec3::new(0.0, 0.3, 0.0)), "the bunny's body");
        assert!(!region.contains(&Vec3::new(0.0, 1.5, 0.0)));
    }
}
