//! Triangle meshes as solids: the mesh type every mesh-based shape produces (an OBJ file, a
//! procedural propeller or hull), its surface sampling into Akinci boundary particles, and the
//! inside test that carves initial fluid out of solids.
//!
//! - [`TriangleMesh::from_obj_file`] / [`TriangleMesh::from_obj_str`] read Wavefront OBJ
//!   triangle meshes (module `obj`), refusing anything that is not a clean triangle mesh
//!   with a one-line [`MeshError`] naming the file and line.
//! - [`TriangleMesh::transformed`], [`TriangleMesh::area_m2`], [`TriangleMesh::bounds`]
//!   place a mesh in a scene (module `transform`).
//! - [`sample_mesh_surface`] samples the surface into Akinci et al. 2012 boundary particles
//!   (module `surface_sampling`; docs/methods.md section 3).
//! - [`winding_numbers`], [`inside`] and [`InsideTest`] classify points by the generalised
//!   winding number of Jacobson et al. 2013 (module `inside`), robust to the small holes
//!   of scanned meshes.

mod bvh;
mod inside;
mod obj;
mod surface_sampling;
mod transform;

pub use inside::{InsideTest, inside, winding_numbers};
pub use obj::MeshError;
pub use surface_sampling::sample_mesh_surface;

/// A triangle mesh in metres: vertices and counter-clockwise (seen from outside) triangles.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct TriangleMesh {
    /// Vertex positions (m).
    pub vertices: Vec<sph_core::Vec3>,
    /// Triangles as vertex indices, wound counter-clockwise seen from outside.
    pub triangles: Vec<[u32; 3]>,
}
