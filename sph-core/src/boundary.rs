//! Boundary particles (Akinci et al. 2012), grouped by rigid body, and the kinematic update
//! `x_b = R(t) x_b0 + c(t)`, `v_b = omega x (x_b - c) + v_c` (docs/methods.md section 3).
//!
//! Sampling the shapes and computing the Akinci volumes is the job of `sph-boundary`; this
//! module holds the data and moves it.

use crate::real::{Real, Vec3};
use nalgebra::UnitQuaternion;
use rayon::prelude::*;

/// The pose of a rigid body at one instant: `x = rotation * x0 + translation`, with the
/// body's angular velocity (rad/s) and the velocity of its reference point (m/s).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct BodyPose {
    /// Rotation from the rest frame.
    pub rotation: UnitQuaternion<Real>,
    /// Position of the rest frame's origin (the body's reference point c) (m).
    pub translation_m: Vec3,
    /// Angular velocity omega (rad/s).
    pub angular_velocity_rad_s: Vec3,
    /// Velocity of the reference point v_c (m/s).
    pub linear_velocity_m_s: Vec3,
}

impl BodyPose {
    /// The identity pose at rest.
    pub fn identity() -> Self {
        Self {
            rotation: UnitQuaternion::identity(),
            translation_m: Vec3::zeros(),
            angular_velocity_rad_s: Vec3::zeros(),
            linear_velocity_m_s: Vec3::zeros(),
        }
    }

    /// Where the rest-frame point `x0` is in this pose: `rotation * x0 + translation`.
    pub fn transform_point(&self, x0: &Vec3) -> Vec3 {
        self.rotation * x0 + self.translation_m
    }

    /// The rest-frame point that this pose carries to `x`: `rotation^-1 (x - translation)`.
    pub fn inverse_transform_point(&self, x: &Vec3) -> Vec3 {
        self.rotation.inverse_transform_vector(&(x - self.translation_m))
    }

    /// The rigid-body velocity at the world point `x`: `omega x (x - c) + v_c` (m/s).
    pub fn velocity_at(&self, x: &Vec3) -> Vec3 {
        self.angular_velocity_rad_s.cross(&(x - self.translation_m)) + self.linear_velocity_m_s
    }

    /// The same placement held still: the inverse transform with zero velocities, so that
    /// `self.inverse_at_rest().transform_point(&self.transform_point(&x0)) = x0`.
    pub fn inverse_at_rest(&self) -> Self {
        let rotation = self.rotation.inverse();
        Self {
            rotation,
            translation_m: -(rotation * self.translation_m),
            angular_velocity_rad_s: Vec3::zeros(),
            linear_velocity_m_s: Vec3::zeros(),
        }
    }

    /// The pose of a child carried by this (parent) pose: `x = P (C x0)`, where the child's
    /// pose `child`, its angular velocity and its reference-point velocity are expressed in the
    /// parent's rest frame. The result is the rigid motion of the pair: rotation `R_P R_C`,
    /// reference point `R_P c_C + c_P`, angular velocity `omega_P + R_P omega_C`, and
    /// reference-point velocity `omega_P x (R_P c_C) + v_P + R_P v_C`, so that
    /// [`velocity_at`](Self::velocity_at) gives `v_P(x) + R_P v_C,local` at every point.
    pub fn compose(&self, child: &BodyPose) -> Self {
        let r_p = self.rotation;
        let offset = r_p * child.translation_m;
        Self {
            rotation: r_p * child.rotation,
            translation_m: offset + self.translation_m,
            angular_velocity_rad_s: self.angular_velocity_rad_s + r_p * child.angular_velocity_rad_s,
            linear_velocity_m_s: self.angular_velocity_rad_s.cross(&offset)
                + self.linear_velocity_m_s
                + r_p * child.linear_velocity_m_s,
        }
    }
}

/// How a kinematic body moves: its pose as a function of time.
pub trait BodyMotion: Send + Sync + std::fmt::Debug {
    /// The pose at time `time_s`.
    fn pose(&self, time_s: Real) -> BodyPose;
    /// Whether the body never moves (its particles then never need updating).
    fn is_static(&self) -> bool {
        false
    }
}

/// A body that stays where it was sampled.
#[derive(Clone, Copy, Debug, Default)]
pub struct StaticMotion;

impl BodyMotion for StaticMotion {
    fn pose(&self, _time_s: Real) -> BodyPose {
        BodyPose::identity()
    }
    fn is_static(&self) -> bool {
        true
    }
}

/// One rigid body: a contiguous range of the boundary arrays, its rest positions (in the
/// frame whose origin the motion moves) and its motion.
#[derive(Debug)]
pub struct BoundaryBody {
    /// Display name.
    pub name: String,
    /// First particle of the body in the boundary arrays.
    pub start: usize,
    /// Rest positions x_b0, in the body frame (m).
    pub rest_positions: Vec<Vec3>,
    /// The body's motion.
    pub motion: Box<dyn BodyMotion>,
}

/// All boundary particles: positions, velocities and Akinci volumes `V_b = 1 / sum_k W_bk`.
#[derive(Debug, Default)]
pub struct Boundary {
    /// Positions x_b (m).
    pub positions: Vec<Vec3>,
    /// Velocities v_b (m/s), used by every solver where boundaries enter.
    pub velocities: Vec<Vec3>,
    /// Akinci volumes V_b (m^3), computed once per body.
    pub volumes: Vec<Real>,
    /// The weight of the boundary viscosity (the wall friction of docs/methods.md section 3) at
    /// each particle: 1 (the default) applies the configured coefficient, 0 makes the wall a
    /// free-slip one there (pressure only), for example the side walls that make a 3D tank
    /// stand in for a 2D experiment.
    pub friction: Vec<Real>,
    /// The bodies, each a contiguous range.
    pub bodies: Vec<BoundaryBody>,
}

impl Boundary {
    /// An empty boundary.
    pub fn new() -> Self {
        Self::default()
    }

    /// Adds a body whose particles sit at `rest_positions` in the body frame and have the
    /// given volumes; its current positions are set from the motion at `time_s`.
    pub fn add_body(
        &mut self,
        name: impl Into<String>,
        rest_positions: Vec<Vec3>,
        volumes: Vec<Real>,
        motion: Box<dyn BodyMotion>,
        time_s: Real,
    ) {
        let start = self.positions.len();
        let n = rest_positions.len();
        self.positions.resize(start + n, Vec3::zeros());
        self.velocities.resize(start + n, Vec3::zeros());
        self.volumes.extend_from_slice(&volumes[..n.min(volumes.len())]);
        self.volumes.resize(start + n, 0.0);
        self.friction.resize(start + n, 1.0);
        self.bodies.push(BoundaryBody {
            name: name.into(),
            start,
            rest_positions,
            motion,
        });
        let b = self.bodies.len() - 1;
        self.update_body(b, time_s);
    }

    /// Sets the friction weights of body `body`'s particles (see [`Boundary::friction`]), in
    /// the order of its rest positions; `None` when there is no such body or the length
    /// differs.
    pub fn set_body_friction(&mut self, body: usize, weights: &[Real]) -> Option<()> {
        let b = self.bodies.get(body)?;
        if weights.len() != b.rest_positions.len() {
            return None;
        }
        self.friction[b.start..b.start + weights.len()].copy_from_slice(weights);
        Some(())
    }

    /// The number of boundary particles.
    pub fn len(&self) -> usize {
        self.positions.len()
    }

    /// Whether there is no boundary particle.
    pub fn is_empty(&self) -> bool {
        self.positions.is_empty()
    }

    /// Whether any body moves.
    pub fn has_moving_bodies(&self) -> bool {
        self.bodies.iter().any(|b| !b.motion.is_static())
    }

    /// Sets every moving body's particle positions and velocities for time `time_s`.
    pub fn update(&mut self, time_s: Real) {
        for b in 0..self.bodies.len() {
            if !self.bodies[b].motion.is_static() {
                self.update_body(b, time_s);
            }
        }
    }

    fn update_body(&mut self, b: usize, time_s: Real) {
        let body = &self.bodies[b];
        let pose = body.motion.pose(time_s);
        let n = body.rest_positions.len();
        let range = body.start..body.start + n;
        let c = pose.translation_m;
        let positions = &mut self.positions[range.clone()];
        let velocities = &mut self.velocities[range];
        positions
            .par_iter_mut()
            .zip(velocities.par_iter_mut())
            .zip(body.rest_positions.par_iter())
            .for_each(|((x, v), x0)| {
                *x = pose.rotation * x0 + c;
                *v = pose.angular_velocity_rad_s.cross(&(*x - c)) + pose.linear_velocity_m_s;
            });
    }

    /// The largest boundary particle speed (m/s), for the CFL condition.
    pub fn max_speed(&self) -> Real {
        if !self.has_moving_bodies() {
            return 0.0;
        }
        self.velocities.iter().map(|v| v.norm()).fold(0.0, Real::max)
    }

    /// The fastest any moving body's particle goes at the `samples + 1` times
    /// `k horizon_s / samples` (m/s): the speed scale of the bodies over a run of
    /// `horizon_s` seconds. Exact for motions at constant velocities once any ramp is over;
    /// `samples` 0 reads t = 0 only.
    pub fn peak_body_speed_m_s(&self, horizon_s: Real, samples: usize) -> Real {
        let times: Vec<Real> = (0..=samples)
            .map(|k| {
                if samples == 0 {
                    0.0
                } else {
                    horizon_s * k as Real / samples as Real
                }
            })
            .collect();
        self.bodies
            .iter()
            .filter(|b| !b.motion.is_static())
            .flat_map(|body| times.iter().map(move |&t| (body, t)))
            .map(|(body, t)| {
                let pose = body.motion.pose(t);
                body.rest_positions
                    .par_iter()
                    .map(|x0| {
                        let r = pose.rotation * x0;
                        (pose.angular_velocity_rad_s.cross(&r) + pose.linear_velocity_m_s).norm()
                    })
                    .reduce(|| 0.0, Real::max)
            })
            .fold(0.0, Real::max)
    }
}
