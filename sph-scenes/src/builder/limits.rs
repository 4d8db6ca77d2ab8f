//! The builder's limits: what it refuses once it has the meshes or a solid's particles, before
//! the simulation exists. The particle budget (`check_particle_budget`, see
//! `crate::scene::budget`), the speed the time step resolves (for rotating and carried solids,
//! which needs their particles; linear speeds are checked by `Scene::validate`), and a solid's
//! reach of the domain.

use super::{BuildOptions, rigid_motion, wall_offset};
use crate::error::SceneError;
use crate::scene::{Motion, Scene};
use sph_core::Vec3;

/// The fastest solid `i`'s `points` (as sampled, at t = 0) move at full speed (m/s, an upper
/// bound): `|v| + |omega x (x - c)|` of its own motion, plus the same of its carrier's.
pub(super) fn solid_speed(scene: &Scene, i: usize, points: &[Vec3]) -> f64 {
    let speed_at = |m: &Motion, p: &Vec3| {
        let rm = rigid_motion(m);
        let w = rm.angular_velocity_rad_s.cast::<f64>();
        let arm = p.cast::<f64>() - rm.center_m.cast::<f64>();
        w.cross(&arm).norm() + rm.linear_velocity_m_s.cast::<f64>().norm()
    };
    let s = &scene.solids[i];
    let carrier = s
        .parent
        .as_ref()
        .and_then(|name| scene.solids[..i].iter().find(|c| &c.name == name));
    points
        .iter()
        .map(|p| speed_at(&s.motion, p) + carrier.map_or(0.0, |c| speed_at(&c.motion, p)))
        .fold(0.0, f64::max)
}

/// Refuses a solid that never comes within a support radius of the domain: at t = 0 its
/// particles are farther from it than the solid can travel in the run (its fastest
/// particle's speed times `duration_s`) plus `h = 4 r`. Such a solid never meets the fluid
/// (fluid leaving the domain is removed), and particles far away make the neighbour search's
/// cells as large as the distance: every particle in one cell, a quadratic search.
pub(super) fn check_within_reach(scene: &Scene, i: usize, points: &[Vec3], speed_m_s: f64) -> Result<(), SceneError> {
    let Some(b) = sph_core::Aabb::from_points(points) else {
        return Ok(());
    };
    let reach = speed_m_s * scene.duration_s as f64 + 4.0 * scene.particle_radius_m as f64;
    let domain = scene.domain.aabb();
    // The distance from the solid's box to the domain's, in f64 (the boxes may be far apart).
    let gap = (0..3)
        .map(|k| {
            let below = domain.min[k] as f64 - b.max[k] as f64;
            let above = b.min[k] as f64 - domain.max[k] as f64;
            below.max(above).max(0.0)
        })
        .map(|g| g * g)
        .sum::<f64>()
        .sqrt();
    if gap <= reach {
        return Ok(());
    }
    Err(SceneError::invalid(
        format!("solids[{i}].shape"),
        format!(
            "particles from {:?} to {:?} m, {gap:.3e} m from the domain",
            b.min.as_slice(),
            b.max.as_slice()
        ),
        format!(
            "a solid that comes within a support radius (4 particle_radius_m) of the domain during the run (it can \
             travel {:.3e} m in duration_s); one beyond never meets the fluid",
            speed_m_s * scene.duration_s as f64
        ),
    ))
}

/// Refuses a scene whose estimated particles exceed the options' limits, naming its largest
/// part (or its largest mesh-based solid).
pub(super) fn check_particle_budget(
    scene: &Scene,
    mesh_areas_m2: &[Option<f64>],
    options: &BuildOptions,
) -> Result<(), SceneError> {
    let r = scene.particle_radius_m;
    let estimate = scene.particle_estimate(mesh_areas_m2, wall_offset(r));
    let max_mesh = options.max_mesh_particles;
    if estimate.mesh > max_mesh as f64 {
        let (key, part) = match &estimate.largest_mesh {
            Some(p) => (p.key.clone(), p.particles),
            None => ("solids".to_owned(), estimate.mesh),
        };
        return Err(SceneError::invalid(
            key,
            format!("about {part:.3e} particles"),
            format!(
                "at most {max_mesh} particles on mesh-based solids at particle_radius_m = {r} m (these would \
                 take about {:.3e}); a larger particle_radius_m, or smaller meshes (placement.scale)",
                estimate.mesh
            ),
        ));
    }
    let max_particles = options.max_particles;
    let total = estimate.total();
    if total <= max_particles as f64 {
        return Ok(());
    }
    let (key, part) = match &estimate.largest {
        Some(p) => (p.key.clone(), p.particles),
        None => ("particle_radius_m".to_owned(), total),
    };
    Err(SceneError::invalid(
        key,
        format!("about {part:.3e} particles"),
        format!(
            "at most {max_particles} particles in all at particle_radius_m = {r} m (this scene would create about \
             {total:.3e}: {:.3e} fluid, {:.3e} boundary, {:.3e} emitted in one step); a larger particle_radius_m, or \
             smaller blocks, solids or emitters",
            estimate.fluid, estimate.boundary, estimate.emitted_per_step
        ),
    ))
}
