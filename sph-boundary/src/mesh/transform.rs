//! Placing a mesh in a scene: scale, rotation and translation, and the mesh's area and
//! bounding box (docs/methods.md section 3).

use super::TriangleMesh;
use nalgebra::{Rotation3, Unit};
use sph_core::{Aabb, Real, Vec3};

impl TriangleMesh {
    /// The mesh moved to `x' = R (s x) + t`: scaled by `scale` about the origin of the mesh's
    /// own frame, rotated by `rotation_angle_deg` degrees about `rotation_axis` (right-handed;
    /// the axis need not be unit length, and a zero axis or angle means no rotation), then
    /// translated by `translation_m`. Triangles keep their indices; a negative scale mirrors
    /// the mesh, so its triangles are re-wound to stay counter-clockwise seen from outside.
    pub fn transformed(
        &self,
        scale: Real,
        rotation_axis: Vec3,
        rotation_angle_deg: Real,
        translation_m: Vec3,
    ) -> TriangleMesh {
        let rotation = if rotation_axis.norm() > 0.0 && rotation_angle_deg != 0.0 {
            Rotation3::from_axis_angle(&Unit::new_normalize(rotation_axis), rotation_angle_deg.to_radians())
        } else {
            Rotation3::identity()
        };
        let vertices = self
            .vertices
            .iter()
            .map(|x| rotation * (x * scale) + translation_m)
            .collect();
        let triangles = if scale < 0.0 {
            self.triangles.iter().map(|&[a, b, c]| [a, c, b]).collect()
        } else {
            self.triangles.clone()
        };
        TriangleMesh { vertices, triangles }
    }

    /// The surface area (m^2), summed in f64.
    pub fn area_m2(&self) -> Real {
        self.triangles
            .iter()
            .map(|t| 0.5 * super::bvh::double_area_vector(&super::bvh::corners(self, t)).norm())
            .sum::<f64>() as Real
    }

    /// The bounding box of the vertices, or `None` for a mesh without vertices.
    pub fn bounds(&self) -> Option<Aabb> {
        Aabb::from_points(&self.vertices)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use approx::assert_relative_eq;

    /// The unit square in the plane z = 0 as two triangles facing +z.
    fn square() -> TriangleMesh {
        TriangleMesh {
            vertices: vec![
                Vec3::new(0.0, 0.0, 0.0),
                Vec3::new(1.0, 0.0, 0.0),
                Vec3::new(1.0, 1.0, 0.0),
                Vec3::new(0.0, 1.0, 0.0),
            ],
            triangles: vec![[0, 1, 2], [0, 2, 3]],
        }
    }

    #[test]
    fn scale_rotate_translate() {
        let m = square().transformed(2.0, Vec3::new(0.0, 0.0, 3.0), 90.0, Vec3::new(1.0, 0.0, 0.0));
        // (1, 0, 0) -> scaled (2, 0, 0) -> rotated (0, 2, 0) -> translated (1, 2, 0).
        assert_relative_eq!(m.vertices[1], Vec3::new(1.0, 2.0, 0.0), epsilon = 1e-5);
        assert_relative_eq!(m.area_m2(), 4.0, epsilon = 1e-5);
        let b = m.bounds().unwrap();
        assert_relative_eq!(b.min, Vec3::new(-1.0, 0.0, 0.0), epsilon = 1e-5);
        assert_relative_eq!(b.max, Vec3::new(1.0, 2.0, 0.0), epsilon = 1e-5);
        assert_eq!(m.triangles, square().triangles);
    }

    #[test]
    fn zero_axis_is_no_rotation_and_mirror_rewinds() {
        let m = square().transformed(1.0, Vec3::zeros(), 45.0, Vec3::zeros());
        assert_eq!(m, square());
        let mirrored = square().transformed(-1.0, Vec3::zeros(), 0.0, Vec3::zeros());
        assert_eq!(mirrored.triangles, vec![[0, 2, 1], [0, 3, 2]]);
        // The point reflection keeps the outward normal pointing the same way relative to
        // the surface: the mirrored square faces -z (it moved to z = 0 at negative x, y).
        let t = mirrored.triangles[0].map(|i| mirrored.vertices[i as usize]);
        let n = (t[1] - t[0]).cross(&(t[2] - t[0]));
        assert!(n.z < 0.0);
        assert!(TriangleMesh::default().bounds().is_none());
        assert_eq!(TriangleMesh::default().area_m2(), 0.0);
    }
}
