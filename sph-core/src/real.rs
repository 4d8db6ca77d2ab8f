//! The scalar type of the whole workspace and the small geometric types built on it.

/// The floating-point type of every crate: `f32` by default, `f64` with the `f64` feature.
#[cfg(not(feature = "f64"))]
pub type Real = f32;
/// The floating-point type of every crate: `f32` by default, `f64` with the `f64` feature.
#[cfg(feature = "f64")]
pub type Real = f64;

/// A 3-vector of [`Real`].
pub type Vec3 = nalgebra::Vector3<Real>;
/// A 3x3 matrix of [`Real`] (velocity gradients; rows are the components of the field).
pub type Mat3 = nalgebra::Matrix3<Real>;

/// pi in [`Real`].
pub const PI: Real = std::f64::consts::PI as Real;

/// An axis-aligned box `[min, max]` in metres.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Aabb {
    /// Lower corner (m).
    pub min: Vec3,
    /// Upper corner (m).
    pub max: Vec3,
}

impl Aabb {
    /// A box from its two corners.
    pub fn new(min: Vec3, max: Vec3) -> Self {
        Self { min, max }
    }

    /// The smallest box holding every point, or `None` for an empty set.
    pub fn from_points(points: &[Vec3]) -> Option<Self> {
        let first = *points.first()?;
        let mut b = Self::new(first, first);
        for p in points {
            b.min = b.min.inf(p);
            b.max = b.max.sup(p);
        }
        Some(b)
    }

    /// Whether `p` lies inside or on the box.
    pub fn contains(&self, p: &Vec3) -> bool {
        (0..3).all(|k| p[k] >= self.min[k] && p[k] <= self.max[k])
    }

    /// Whether `other` lies entirely inside this box.
    pub fn contains_box(&self, other: &Aabb) -> bool {
        self.contains(&other.min) && self.contains(&other.max)
    }

    /// The box's edge lengths (m).
    pub fn extent(&self) -> Vec3 {
        self.max - self.min
    }

    /// The box's volume (m^3); zero for an inverted box.
    pub fn volume(&self) -> Real {
        let e = self.extent();
        e.x.max(0.0) * e.y.max(0.0) * e.z.max(0.0)
    }
}
