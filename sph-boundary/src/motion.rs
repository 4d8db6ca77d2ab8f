//! Kinematic rigid motion: rotation about an axis through a moving centre at constant
//! angular velocity, and translation at constant velocity (docs/methods.md section 3:
//! `x_b = R(t) x_b0 + c(t)`, `v_b = omega x (x_b - c) + v_c`); the same motion reaching its
//! speed over a smooth ramp ([`RampedMotion`]); and a motion carried by another body's
//! motion ([`ComposedMotion`], a propeller on a moving boat).
//!
//! Every pose here is the exact time integral of the velocities it reports, so boundary
//! velocities are the true rigid-body velocities of the boundary positions at every time.

use crate::volumes::akinci_volumes;
use nalgebra::UnitQuaternion;
use sph_core::{BodyMotion, BodyPose, Boundary, CubicSpline, Real, SimError, Vec3};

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

impl RigidMotion {
    /// This motion reaching its velocities over `ramp_s` seconds ([`RampedMotion::new`]);
    /// a negative or non-finite `ramp_s` is an error naming `ramp_s`.
    pub fn ramped(self, ramp_s: Real) -> Result<RampedMotion, SimError> {
        RampedMotion::new(self, ramp_s)
    }
}

/// A [`RigidMotion`] that starts from rest and reaches its angular and linear velocity over
/// `ramp_s` seconds, both scaled by the speed fraction
/// `s(t) = t/T - sin(2 pi t/T) / (2 pi)` for `0 <= t < T = ramp_s` (1 afterwards, 0 before
/// t = 0): `s` and its derivative are continuous, so the acceleration starts and ends at 0.
///
/// The pose is the exact integral of that velocity: with `S(t) = int_0^t s`
/// (`T (u^2/2 + (cos(2 pi u) - 1) / (4 pi^2))`, `u = t/T`, during the ramp, `t - T/2` after
/// it), the rotation is by `omega S(t)` about the fixed axis of `omega` and the centre is at
/// `c0 + v_c S(t)`; the reported velocities are `omega s(t)` and `v_c s(t)`. After the ramp
/// the body moves at exactly the target velocities, `T/2` seconds' worth of motion behind the
/// unramped one. `ramp_s = 0` is the unramped motion, bit for bit.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct RampedMotion {
    /// The target motion (its velocities are reached at the end of the ramp).
    pub motion: RigidMotion,
    /// The ramp's duration T (s), at least 0.
    pub ramp_s: Real,
}

impl RampedMotion {
    /// `motion` ramped up over `ramp_s` seconds; a negative or non-finite `ramp_s` is
    /// [`SimError::InvalidConfig`] naming `ramp_s`.
    pub fn new(motion: RigidMotion, ramp_s: Real) -> Result<Self, SimError> {
        if !(ramp_s.is_finite() && ramp_s >= 0.0) {
            return Err(SimError::invalid(
                "ramp_s",
                ramp_s,
                "a finite, non-negative number of seconds",
            ));
        }
        Ok(Self { motion, ramp_s })
    }

    /// The speed fraction `s(t)` and its integral `S(t)` (s), in f64.
    pub fn profile(&self, time_s: Real) -> (f64, f64) {
        ramp_profile(time_s as f64, self.ramp_s as f64)
    }
}

/// `(s(t), S(t))` of [`RampedMotion`] for a ramp of `ramp_s` seconds.
fn ramp_profile(t: f64, ramp_s: f64) -> (f64, f64) {
    use std::f64::consts::PI;
    if t <= 0.0 {
        return (0.0, 0.0);
    }
    if t >= ramp_s {
        return (1.0, t - 0.5 * ramp_s);
    }
    let u = t / ramp_s;
    let fraction = u - (2.0 * PI * u).sin() / (2.0 * PI);
    let integral = ramp_s * (0.5 * u * u + ((2.0 * PI * u).cos() - 1.0) / (4.0 * PI * PI));
    (fraction, integral)
}

impl BodyMotion for RampedMotion {
    fn pose(&self, time_s: Real) -> BodyPose {
        if self.ramp_s == 0.0 {
            return self.motion.pose(time_s);
        }
        let (fraction, integral) = self.profile(time_s);
        let m = &self.motion;
        let w = m.angular_velocity_rad_s.map(|c| c as f64);
        let v = m.linear_velocity_m_s.map(|c| c as f64);
        BodyPose {
            rotation: UnitQuaternion::from_scaled_axis((w * integral).map(|c| c as Real)),
            translation_m: m.center_m + (v * integral).map(|c| c as Real),
            angular_velocity_rad_s: (w * fraction).map(|c| c as Real),
            linear_velocity_m_s: (v * fraction).map(|c| c as Real),
        }
    }

    fn is_static(&self) -> bool {
        self.motion.is_static()
    }
}

/// A child motion carried by a parent body: a propeller spinning on a boat that moves.
///
/// Both motions are written in world coordinates at t = 0 (the child as if the parent stood
/// still in its initial pose), and the child is carried by the parent's displacement since
/// t = 0: `x(t) = P(t) P(0)^-1 C(t) x0`, with `P` the parent's and `C` the child's pose. The
/// velocity is `v = v_P(x) + R v_C,local` with `R` the parent's rotation since t = 0
/// ([`BodyPose::compose`]), so that a child rotating about an axis through a point keeps that
/// axis moving (and turning) with the parent. Either part may itself be ramped or composed.
#[derive(Debug)]
pub struct ComposedMotion {
    /// The carrying body's motion.
    pub parent: Box<dyn BodyMotion>,
    /// The carried body's motion, relative to the parent's initial pose.
    pub child: Box<dyn BodyMotion>,
}

impl ComposedMotion {
    /// `child` carried by `parent`.
    pub fn new(parent: impl BodyMotion + 'static, child: impl BodyMotion + 'static) -> Self {
        Self {
            parent: Box::new(parent),
            child: Box::new(child),
        }
    }
}

impl BodyMotion for ComposedMotion {
    fn pose(&self, time_s: Real) -> BodyPose {
        let carried = self
            .parent
            .pose(time_s)
            .compose(&self.parent.pose(0.0).inverse_at_rest());
        carried.compose(&self.child.pose(time_s))
    }

    fn is_static(&self) -> bool {
        self.parent.is_static() && self.child.is_static()
    }
}

impl RigidMotion {
    /// This motion carried by `parent` ([`ComposedMotion`]).
    pub fn attached_to(self, parent: impl BodyMotion + 'static) -> ComposedMotion {
        ComposedMotion::new(parent, self)
    }
}

/// Adds a body sampled at `world_points` (its placement at t = 0) moving with any
/// [`BodyMotion`] to the boundary, computing its Akinci volumes. The rest positions are the
/// points carried back through the motion's pose at t = 0, so the body starts where it was
/// sampled; for a [`RigidMotion`] this is [`add_rigid_body`](crate::add_rigid_body).
pub fn add_moving_body(
    boundary: &mut Boundary,
    name: impl Into<String>,
    world_points: Vec<Vec3>,
    kernel: &CubicSpline,
    motion: Box<dyn BodyMotion>,
) {
    let volumes = akinci_volumes(&world_points, kernel);
    let start = motion.pose(0.0);
    let rest: Vec<Vec3> = world_points.iter().map(|p| start.inverse_transform_point(p)).collect();
    boundary.add_body(name, rest, volumes, motion, 0.0);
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
