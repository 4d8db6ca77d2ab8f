//! Ramped and composed kinematic motion (sph-boundary/src/motion.rs): the reported boundary
//! velocities are the time derivatives of the boundary positions (central finite differences
//! over a small step) during and after a ramp and for a child carried by a moving parent;
//! after the ramp the angular speed is the target; a carried rotor's axis moves with its
//! parent.

use sph_boundary::motion::{ComposedMotion, RampedMotion, add_moving_body};
use sph_boundary::{RigidMotion, sample_cylinder};
use sph_core::{BodyMotion, Boundary, CubicSpline, Real, Vec3};

const PI: Real = std::f64::consts::PI as Real;

fn rotor_points(center: Vec3) -> Vec<Vec3> {
    sample_cylinder(center, Vec3::y(), 0.2, 0.05, 0.02, 1, true)
}

fn body(motion: Box<dyn BodyMotion>, points: Vec<Vec3>) -> Boundary {
    let kernel = CubicSpline::for_particle_radius(0.01);
    let mut boundary = Boundary::new();
    add_moving_body(&mut boundary, "body", points, &kernel, motion);
    boundary
}

/// The largest difference (m/s) between the reported velocities at `t` and the central
/// difference of the positions over `t +- h`, and the largest reported speed.
fn finite_difference_error(boundary: &mut Boundary, t: Real, h: Real) -> (f64, f64) {
    boundary.update(t + h);
    let ahead = boundary.positions.clone();
    boundary.update(t - h);
    let behind = boundary.positions.clone();
    boundary.update(t);
    let mut worst: f64 = 0.0;
    let mut fastest: f64 = 0.0;
    for ((a, b), v) in ahead.iter().zip(&behind).zip(&boundary.velocities) {
        for k in 0..3 {
            let fd = (a[k] as f64 - b[k] as f64) / (2.0 * h as f64);
            worst = worst.max((fd - v[k] as f64).abs());
        }
        fastest = fastest.max(v.norm() as f64);
    }
    (worst, fastest)
}

#[test]
fn ramped_motion_velocities_are_the_derivative_of_its_pose_and_reach_the_target() {
    let center = Vec3::new(0.8, 0.1, 0.6);
    let target = RigidMotion {
        linear_velocity_m_s: Vec3::new(0.5, 0.0, -0.25),
        ..RigidMotion::rotating(center, Vec3::new(0.0, 1.0, 0.3), 4.0 * PI)
    };
    let ramp = 0.5;
    let motion = target.ramped(ramp).unwrap();
    let mut boundary = body(Box::new(motion), rotor_points(center));
    // The body starts where it was sampled, at rest.
    let sampled = rotor_points(center);
    boundary.update(0.0);
    for (x, x0) in boundary.positions.iter().zip(&sampled) {
        assert!((x - x0).norm() < 1e-6, "{x:?} vs {x0:?}");
    }
    assert!(boundary.velocities.iter().all(|v| v.norm() == 0.0));
    let mut report = Vec::new();
    for t in [0.01, 0.1, 0.25, 0.4, 0.49, 0.5, 0.51, 0.8, 1.5] {
        let (err, speed) = finite_difference_error(&mut boundary, t, 1e-3);
        report.push((t, err, speed));
        // 1 mm/s against speeds up to 2.7 m/s (f32 positions over a 2 ms difference).
        assert!(
            err < 1e-3,
            "t = {t}: finite difference off by {err} m/s (speed {speed})"
        );
    }
    eprintln!("ramp: (t, max |v - dx/dt| m/s, max speed m/s) = {report:?}");
    // During the ramp the speed grows; at and after its end it is the target's.
    let during = motion.pose(0.25);
    let s = during.angular_velocity_rad_s.norm() / target.angular_velocity_rad_s.norm();
    assert!((s - 0.5).abs() < 1e-6, "half-way fraction {s}");
    for t in [0.5, 0.8, 3.0] {
        let pose = motion.pose(t);
        assert_eq!(pose.angular_velocity_rad_s, target.angular_velocity_rad_s);
        assert_eq!(pose.linear_velocity_m_s, target.linear_velocity_m_s);
        // T/2 seconds behind the unramped motion.
        let lag = target.center_m + target.linear_velocity_m_s * (t - 0.5 * ramp);
        assert!(
            (pose.translation_m - lag).norm() < 1e-5,
            "{:?} vs {lag:?}",
            pose.translation_m
        );
        let angle = pose.rotation.angle();
        let expected = (target.angular_velocity_rad_s.norm() * (t - 0.5 * ramp)).rem_euclid(2.0 * PI);
        let expected = if expected > PI { 2.0 * PI - expected } else { expected };
        assert!((angle - expected).abs() < 1e-3, "angle {angle} vs {expected}");
    }
}

#[test]
fn a_zero_ramp_is_the_unramped_motion_bit_for_bit() {
    let m = RigidMotion {
        linear_velocity_m_s: Vec3::new(0.1, 0.2, 0.3),
        ..RigidMotion::rotating(Vec3::new(0.3, 0.2, 0.1), Vec3::z(), 2.5)
    };
    let r = RampedMotion::new(m, 0.0).unwrap();
    for t in [0.0, 0.013, 0.7, 12.0] {
        assert_eq!(r.pose(t), m.pose(t));
    }
    assert!(RampedMotion::new(RigidMotion::fixed(), 1.0).unwrap().is_static());
    assert!(!r.is_static());
}

#[test]
fn a_negative_or_non_finite_ramp_is_refused_naming_it() {
    for bad in [-1.0, Real::NAN, Real::INFINITY] {
        let e = RigidMotion::fixed().ramped(bad).unwrap_err().to_string();
        assert!(e.contains("ramp_s") && e.contains("non-negative"), "{e}");
    }
}

#[test]
fn a_rotor_on_a_translating_parent_keeps_its_axis_moving_with_the_parent() {
    let hub = Vec3::new(0.8, 0.1, 0.6);
    let boat_velocity = Vec3::new(1.0, 0.0, 0.2);
    let boat = RigidMotion {
        center_m: Vec3::new(0.5, 0.0, 0.5),
        ..RigidMotion::translating(boat_velocity)
    };
    let spin = 4.0 * PI;
    let rotor = RigidMotion::rotating(hub, Vec3::y(), spin);
    let motion = ComposedMotion::new(boat.ramped(0.2).unwrap(), rotor.ramped(0.3).unwrap());
    let mut boundary = body(Box::new(motion), rotor_points(hub));
    let mut report = Vec::new();
    for t in [0.05, 0.2, 0.3, 0.6, 1.1] {
        let (err, speed) = finite_difference_error(&mut boundary, t, 1e-3);
        report.push((t, err, speed));
        assert!(
            err < 1e-3,
            "t = {t}: finite difference off by {err} m/s (speed {speed})"
        );
    }
    eprintln!("rotor on a boat: (t, max |v - dx/dt| m/s, max speed m/s) = {report:?}");
    // The axis through the hub moves with the boat: points on it sit at the hub's carried
    // position, with the boat's velocity, and every particle keeps its distance to the axis.
    let composed = ComposedMotion::new(boat.ramped(0.2).unwrap(), rotor.ramped(0.3).unwrap());
    let boat_ramped = boat.ramped(0.2).unwrap();
    for t in [0.1, 0.6, 1.1] {
        let pose = composed.pose(t);
        let carried = boat_ramped.pose(t).translation_m - boat.center_m;
        let on_axis = composed
            .pose(0.0)
            .inverse_transform_point(&(hub + Vec3::new(0.0, 0.07, 0.0)));
        let x = pose.transform_point(&on_axis);
        let expected = hub + Vec3::new(0.0, 0.07, 0.0) + carried;
        assert!((x - expected).norm() < 1e-5, "t = {t}: {x:?} vs {expected:?}");
        let v = pose.velocity_at(&x);
        let v_boat = boat_ramped.pose(t).linear_velocity_m_s;
        assert!((v - v_boat).norm() < 1e-5, "t = {t}: {v:?} vs {v_boat:?}");
        boundary.update(t);
        let moved_hub = hub + carried;
        for (xb, x0) in boundary.positions.iter().zip(&rotor_points(hub)) {
            let r_now = (xb - moved_hub).xz().norm();
            let r_then = (x0 - hub).xz().norm();
            assert!((r_now - r_then).abs() < 1e-5, "radius {r_now} vs {r_then}");
            assert!(((xb - moved_hub).y - (x0 - hub).y).abs() < 1e-5);
        }
    }
    // After both ramps the rotor spins at its target speed about the (untilted) axis.
    let late = composed.pose(2.0);
    assert!((late.angular_velocity_rad_s - Vec3::y() * spin).norm() < 1e-5);
}

#[test]
fn a_child_on_a_rotating_parent_has_the_composed_rigid_velocity() {
    // A turning boat (yaw about a vertical axis) carrying a rotor spinning about a tilted
    // axis: the angular velocities add, the rotor's axis turns with the boat.
    let boat = RigidMotion {
        linear_velocity_m_s: Vec3::new(0.4, 0.0, 0.0),
        ..RigidMotion::rotating(Vec3::new(0.2, 0.0, 0.3), Vec3::y(), 0.8)
    };
    let hub = Vec3::new(0.9, 0.1, 0.4);
    let rotor = RigidMotion::rotating(hub, Vec3::new(1.0, 0.2, 0.0), 10.0);
    let composed = rotor.attached_to(boat.ramped(0.25).unwrap());
    let mut boundary = body(Box::new(composed), rotor_points(hub));
    let mut report = Vec::new();
    for t in [0.1, 0.25, 0.7, 1.3] {
        let (err, speed) = finite_difference_error(&mut boundary, t, 1e-3);
        report.push((t, err, speed));
        assert!(
            err < 2e-3,
            "t = {t}: finite difference off by {err} m/s (speed {speed})"
        );
    }
    eprintln!("rotor on a turning boat: (t, max |v - dx/dt| m/s, max speed m/s) = {report:?}");
    let motion = rotor.attached_to(boat);
    let pose = motion.pose(1.0);
    let r_boat = boat.pose(1.0).rotation;
    let expected = boat.angular_velocity_rad_s + r_boat * rotor.angular_velocity_rad_s;
    assert!((pose.angular_velocity_rad_s - expected).norm() < 1e-5);
    assert!(!motion.is_static());
    assert!(ComposedMotion::new(RigidMotion::fixed(), RigidMotion::fixed()).is_static());
}

/// The bodies' speed scale over a run (`Boundary::peak_body_speed_m_s`) is the fastest
/// particle speed after the spin-up, and counts a carried rotor's own speed and its
/// carrier's: equal to the largest speed `Boundary::update` reports over the same times.
#[test]
fn peak_body_speed_is_the_fastest_reported_speed_over_the_run() {
    let center = Vec3::new(0.8, 0.1, 0.6);
    let omega = 4.0 * PI;
    let spinning = RigidMotion::rotating(center, Vec3::y(), omega).ramped(0.5).unwrap();
    let mut boundary = body(Box::new(spinning), rotor_points(center));
    let radius = rotor_points(center)
        .iter()
        .map(|x| Vec3::new(x.x - center.x, 0.0, x.z - center.z).norm())
        .fold(0.0, Real::max);
    // At t = 0 the rotor is at rest; over the run its rim reaches omega r.
    assert_eq!(boundary.peak_body_speed_m_s(0.0, 0), 0.0);
    let peak = boundary.peak_body_speed_m_s(2.0, 64);
    assert!(
        (peak - omega * radius).abs() < 1e-4 * peak,
        "{peak} vs {}",
        omega * radius
    );
    let mut reported: Real = 0.0;
    for k in 0..=64 {
        boundary.update(2.0 * k as Real / 64.0);
        reported = reported.max(boundary.max_speed());
    }
    assert!((peak - reported).abs() < 1e-5 * peak, "{peak} vs {reported}");
    // Carried by a hull at 0.4 m/s along x: at most omega r + 0.4, at least either alone.
    let hull = RigidMotion::translating(Vec3::new(0.4, 0.0, 0.0));
    let carried = ComposedMotion::new(hull, RigidMotion::rotating(center, Vec3::x(), omega));
    let boundary = body(Box::new(carried), rotor_points(center));
    let peak = boundary.peak_body_speed_m_s(2.0, 256);
    let rim = rotor_points(center)
        .iter()
        .map(|x| Vec3::new(0.0, x.y - center.y, x.z - center.z).norm())
        .fold(0.0, Real::max);
    assert!(peak <= omega * rim + 0.4 + 1e-4, "{peak}");
    assert!(peak >= (omega * rim).hypot(0.4) - 1e-4, "{peak}");
}
