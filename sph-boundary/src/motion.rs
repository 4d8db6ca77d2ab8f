//! Kinematic rigid motion: rotation about an axis through a moving centre at constant
//! angular velocity, and translation at constant velocity (docs/methods.md section 3:
//! `x_b = R(t) x_b0 + c(t)`, `v_b = omega x (x_b - c) + v_c`).

use nalgebra::UnitQuaternion;
use sph_core::{BodyMotion, BodyPose, Real, Vec3};

/// Constant angular and linear velocity about a centre that starts at `center_m`.
///
/// Static when both velocities are zero; rotating about an axis through a point when only
/// `angular_velocity_rad_s` is set; translating when only `linear_velocity_m_s` is set.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct RigidMotion {
    /// The body's reference point at t = 0 (m); rotation is about it.
    pub center_m: Vec3,
    /// Angular velocity: axis times speed (rad/s).
    pub angular_velocity_rad_s: Vec3,
    /// Velocity of the reference point (m/s).
    pub linear_velocity_m_s: Vec3,
}

impl RigidMotion {
    /// A body that does not move.
    pub fn fixed() -> Self {
        Self {
            center_m: Vec3::zeros(),
            angular_velocity_rad_s: Vec3::zeros(),
            linear_velocity_m_s: Vec3::zeros(),
        }
    }

    /// Rotation about `axis` (any length; normalised here) through `center_m` at
    /// `angular_speed_rad_s`.
    pub fn rotating(center_m: Vec3, axis: Vec3, angular_speed_rad_s: Real) -> Self {
        let n = axis.norm();
        let axis = if n > 0.0 { axis / n } else { Vec3::y() };
        Self {
            center_m,
            angular_velocity_rad_s: axis * angular_speed_rad_s,
            linear_velocity_m_s: Vec3::zeros(),
        }
    }

    /// Translation at `velocity_m_s`.
    pub fn translating(velocity_m_s: Vec3) -> Self {
        Self {
            linear_velocity_m_s: velocity_m_s,
            ..Self::fixed()
        }
    }
}

impl BodyMotion for RigidMotion {
    fn pose(&self, time_s: Real) -> BodyPose {
        BodyPose {
            rotation: UnitQuaternion::from_scaled_axis(self.angular_velocity_rad_s * time_s),
            translation_m: self.center_m + self.linear_velocity_m_s * time_s,
            angular_velocity_rad_s: self.angular_velocity_rad_s,
            linear_velocity_m_s: self.linear_velocity_m_s,
        }
    }

    fn is_static(&self) -> bool {
        self.angular_velocity_rad_s == Vec3::zeros() && self.linear_velocity_m_s == Vec3::zeros()
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::{add_rigid_body, sample_cylinder};
    use sph_core::{Boundary, CubicSpline};

    #[test]
    fn rotating_body_velocities_are_omega_cross_r() {
        let kernel = CubicSpline::for_particle_radius(0.01);
        let center = Vec3::new(0.8, 0.1, 0.6);
        let pts = sample_cylinder(center, Vec3::y(), 0.2, 0.05, 0.02, 1, true);
        let motion = RigidMotion::rotating(center, Vec3::y(), 4.0 * std::f64::consts::PI as Real);
        let mut boundary = Boundary::new();
        add_rigid_body(&mut boundary, "rotor", pts, &kernel, motion);
        for t in [0.0, 0.13, 0.5] {
            boundary.update(t);
            for (x, v) in boundary.positions.iter().zip(&boundary.velocities) {
                let expected = motion.angular_velocity_rad_s.cross(&(x - center));
                assert!((v - expected).norm() < 1e-5, "{v:?} vs {expected:?}");
                // The axis through the centre is fixed: the distance to it is preserved.
            }
        }
        // After a quarter turn a point on +x has moved to -z (right-handed about +y).
        let p0 = Vec3::new(0.2, 0.0, 0.0);
        let pose = motion.pose(0.125);
        let p = pose.rotation * p0;
        assert!((p - Vec3::new(0.0, 0.0, -0.2)).norm() < 1e-5, "{p:?}");
    }

    #[test]
    fn translating_body_moves_with_its_velocity() {
        let m = RigidMotion::translating(Vec3::new(1.0, 0.0, -2.0));
        let pose = m.pose(0.5);
        assert_eq!(pose.translation_m, Vec3::new(0.5, 0.0, -1.0));
        assert!(!m.is_static());
        assert!(RigidMotion::fixed().is_static());
    }
}
