//! From a scene to a running [`Simulation`]: fluid sampling, solids, methods; what the builder
//! refuses before the simulation exists (the particle budget, speeds, reach) is in `limits`.

use crate::error::SceneError;
use crate::registry::MethodRegistry;
use crate::scene::{
    BoxSpec, DEFAULT_MAX_PARTICLES, EmitterSpec, MAX_BOUNDARY_PARTICLES, Motion, Scene, Shape, block_positions,
    volume_matched_spacing,
};
use crate::solid_geometry::{SolidRegion, flag_overlaps, shape_mesh};
use sph_boundary::{
    ComposedMotion, RampedMotion, RigidMotion, TriangleMesh, add_moving_body, add_rigid_body, sample_box,
    sample_box_container_with_open_faces, sample_cylinder, sample_mesh_surface, sample_sphere,
};
use sph_core::{BodyMotion, Boundary, CubicSpline, Fluid, Real, Simulation, SimulationConfig, Vec3};

mod limits;

use limits::{check_particle_budget, check_within_reach, solid_speed};

/// A built scene: the simulation and the scene as it runs (every default filled in).
#[derive(Debug)]
pub struct BuiltScene {
    /// The simulation, ready to step.
    pub simulation: Simulation,
    /// The scene with the methods' parameters completed by their defaults.
    pub resolved: Scene,
}

/// The distance between a wall's first particle layer and the first layer of fluid sampled
/// up to it, in particle spacings d. An Akinci wall of two layers reads the bulk density at
/// 1.0 d on a flat face (at 0.96 d it reads 2.6 % above); edges and corners read higher, so
/// the fluid starts a little farther, where no particle starts compressed.
pub const WALL_GAP_SPACINGS: Real = 1.04;

/// The times at which the bodies' speeds are read for the scene's speed scale.
const BODY_SPEED_SAMPLES: usize = 256;

/// The span over which the bodies' speeds are read (s): the longest spin-up plus 2 s (a
/// turn of anything rotating at 0.5 r/s or faster; motions are at constant velocities after
/// their spin-up).
fn body_speed_horizon_s(scene: &Scene) -> Real {
    scene.solids.iter().map(|s| s.ramp_s).fold(0.0, Real::max) + 2.0
}

/// How far the boundary particles sit behind a solid's physical surface:
/// `WALL_GAP_SPACINGS d - s / 2` (about 1.15 r), with `s` the volume-matched spacing (about
/// 1.86 r). Fluid
/// sampled up to the surface has its first layer `s / 2` in front of it.
pub fn wall_offset(particle_radius_m: Real) -> Real {
    WALL_GAP_SPACINGS * 2.0 * particle_radius_m - 0.5 * volume_matched_spacing(particle_radius_m)
}

fn rigid_motion(m: &Motion) -> RigidMotion {
    match *m {
        Motion::Static => RigidMotion::fixed(),
        Motion::Rotating {
            center_m,
            axis,
            angular_speed_rad_s,
        } => RigidMotion::rotating(Vec3::from(center_m), Vec3::from(axis), angular_speed_rad_s),
        Motion::Translating { velocity_m_s } => RigidMotion::translating(Vec3::from(velocity_m_s)),
        Motion::RotatingTranslating {
            center_m,
            axis,
            angular_speed_rad_s,
            velocity_m_s,
        } => RigidMotion {
            linear_velocity_m_s: Vec3::from(velocity_m_s),
            ..RigidMotion::rotating(Vec3::from(center_m), Vec3::from(axis), angular_speed_rad_s)
        },
    }
}

/// Samples a shape with boundary particles at spacing `spacing_m = 2r`. The shape's
/// dimensions are the solid's physical surface; its particles sit [`wall_offset`] behind it,
/// inside the solid, so that fluid sampled up to a face starts one spacing from the wall
/// particles, where the first fluid layer's Akinci density matches the bulk.
///
/// The mesh-based shapes (`mesh`, `propeller`, `boat`) come with their placed `mesh`
/// ([`shape_mesh`]); their particles lie on the mesh's surface
/// ([`sph_boundary::sample_mesh_surface`], further layers inward), and [`build_scene`] keeps
/// the initial fluid one spacing away from them instead.
pub fn shape_points(
    shape: &Shape,
    mesh: Option<&TriangleMesh>,
    spacing_m: Real,
    layers: usize,
) -> Result<Vec<Vec3>, SceneError> {
    if let Some(mesh) = mesh {
        return Ok(sample_mesh_surface(mesh, spacing_m, layers)?);
    }
    let r = wall_offset(0.5 * spacing_m);
    Ok(match *shape {
        Shape::BoxContainer {
            min,
            max,
            open_top,
            ref open_faces,
            ..
        } => {
            // Closed faces' walls stand half a spacing behind the inner face; an open face
            // is the end of the walls.
            let open = crate::scene::BoxFace::open_mask(open_top, open_faces);
            let mut lo = Vec3::from(min) - Vec3::repeat(r);
            let mut hi = Vec3::from(max) + Vec3::repeat(r);
            for k in 0..3 {
                if open[k][0] {
                    lo[k] = min[k];
                }
                if open[k][1] {
                    hi[k] = max[k];
                }
            }
            sample_box_container_with_open_faces(lo, hi, spacing_m, layers, open)
        }
        Shape::Box { min, max } => {
            let lo = Vec3::from(min) + Vec3::repeat(r);
            let hi = Vec3::from(max) - Vec3::repeat(r);
            sample_box(lo, hi.sup(&lo), spacing_m, layers)
        }
        Shape::Sphere { center_m, radius_m } => {
            sample_sphere(Vec3::from(center_m), (radius_m - r).max(r), spacing_m, layers)
        }
        Shape::Cylinder {
            base_center_m,
            axis,
            radius_m,
            length_m,
            caps,
        } => {
            let a = Vec3::from(axis).normalize();
            let (base, length) = if caps {
                (Vec3::from(base_center_m) + a * r, (length_m - 2.0 * r).max(r))
            } else {
                (Vec3::from(base_center_m), length_m)
            };
            sample_cylinder(base, a, (radius_m - r).max(r), length, spacing_m, layers, caps)
        }
        // Sampled from their mesh above; without one they have no particles.
        Shape::Mesh { .. } | Shape::Propeller { .. } | Shape::Boat { .. } => Vec::new(),
    })
}

/// The motion of solid `i` when it is not a plain [`RigidMotion`]: ramped up over its
/// `ramp_s` ([`RampedMotion`]), or carried by its `parent` ([`ComposedMotion`]). `None` for a
/// plain motion, which keeps the exact path of [`add_rigid_body`].
fn body_motion(scene: &Scene, i: usize) -> Result<Option<Box<dyn BodyMotion>>, SceneError> {
    let s = &scene.solids[i];
    let ramp_key = |j: usize| format!("solids[{j}].ramp_s");
    let ramped = |j: usize| -> Result<RampedMotion, SceneError> {
        let solid = &scene.solids[j];
        RampedMotion::new(rigid_motion(&solid.motion), solid.ramp_s)
            .map_err(|e| SceneError::invalid(ramp_key(j), solid.ramp_s, e.to_string()))
    };
    match &s.parent {
        Some(parent) => {
            let j = scene.solids[..i]
                .iter()
                .position(|c| &c.name == parent)
                .ok_or_else(|| SceneError::invalid(format!("solids[{i}].parent"), parent, "an earlier solid's name"))?;
            Ok(Some(Box::new(ComposedMotion::new(ramped(j)?, ramped(i)?))))
        }
        None if s.ramp_s > 0.0 => Ok(Some(Box::new(ramped(i)?))),
        None => Ok(None),
    }
}

/// The friction weights ([`sph_core::Boundary::friction`]) of a shape's sampled `points`, or
/// `None` when every particle has friction: a box container's particle is free-slip (0) when
/// every wall it lies on is one of its `free_slip_faces`, so edges with a wall that has
/// friction keep it (1).
pub fn shape_friction(shape: &Shape, points: &[Vec3]) -> Option<Vec<Real>> {
    let Shape::BoxContainer {
        min,
        max,
        free_slip_faces,
        ..
    } = shape
    else {
        return None;
    };
    if free_slip_faces.is_empty() {
        return None;
    }
    // Wall particles sit about half a spacing behind the inner faces; a particle within
    // rounding of a face's plane (the rim of an open top) is not on that face.
    let tolerance = 1e-5 * (0..3).map(|k| max[k] - min[k]).fold(0.0, Real::max);
    let weights = points
        .iter()
        .map(|p| {
            // The walls a particle lies on: its coordinate is outside the inner box there.
            let mut has_friction = false;
            for k in 0..3 {
                let sides = [(p[k] < min[k] - tolerance, false), (p[k] > max[k] + tolerance, true)];
                for (outside, upper) in sides {
                    if outside && !free_slip_faces.iter().any(|f| f.axis_and_side() == (k, upper)) {
                        has_friction = true;
                    }
                }
            }
            if has_friction { 1.0 } else { 0.0 }
        })
        .collect();
    Some(weights)
}

/// How [`build_scene_with`] builds a scene.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct BuildOptions {
    /// The most particles the scene may create, estimated before any is allocated
    /// ([`Scene::particle_estimate`]: fluid, boundary and one step's emission). Default
    /// [`DEFAULT_MAX_PARTICLES`]; a scene above it is refused with an error naming its largest
    /// part and the estimate.
    pub max_particles: usize,
    /// The most particles the mesh-based solids (`mesh`, `propeller`, `boat`) may take,
    /// estimated from their meshes' areas (part of `max_particles`). A mesh particle costs
    /// about a hundred lattice particles' time to sample, so a caller that must build quickly
    /// limits these separately. Default [`DEFAULT_MAX_PARTICLES`].
    pub max_mesh_particles: usize,
}

impl Default for BuildOptions {
    fn default() -> Self {
        Self {
            max_particles: DEFAULT_MAX_PARTICLES,
            max_mesh_particles: DEFAULT_MAX_PARTICLES,
        }
    }
}

/// Validates a scene and builds its simulation with the registry's methods, with the
/// default [`BuildOptions`].
pub fn build_scene(scene: &Scene, registry: &MethodRegistry) -> Result<BuiltScene, SceneError> {
    build_scene_with(scene, registry, &BuildOptions::default())
}

/// Validates a scene and builds its simulation with the registry's methods. The particle
/// budget ([`BuildOptions::max_particles`]) is checked once the meshes are read, before any
/// particle is allocated.
pub fn build_scene_with(
    scene: &Scene,
    registry: &MethodRegistry,
    options: &BuildOptions,
) -> Result<BuiltScene, SceneError> {
    scene.validate()?;
    let r = scene.particle_radius_m;
    let d = 2.0 * r;
    let meshes = scene
        .solids
        .iter()
        .enumerate()
        .map(|(i, s)| shape_mesh(&s.shape, scene.base_dir.as_deref(), &format!("solids[{i}].shape")))
        .collect::<Result<Vec<_>, _>>()?;
    let mesh_areas: Vec<Option<f64>> = meshes.iter().map(|m| m.as_ref().map(|m| m.area_m2() as f64)).collect();
    check_particle_budget(scene, &mesh_areas, options)?;
    let kernel = CubicSpline::for_particle_radius(r);
    let mut fluid = Fluid::new(r, scene.rest_density_kg_m3);
    for b in &scene.fluid_blocks {
        let v = Vec3::from(b.velocity_m_s);
        for p in block_positions(b, r) {
            fluid.push(p, v);
        }
    }
    let mut boundary = Boundary::new();
    let mut carve = vec![false; fluid.len()];
    let mut mesh_particles = 0.0f64;
    for ((i, s), mesh) in scene.solids.iter().enumerate().zip(meshes) {
        let key = format!("solids[{i}].shape");
        if let Some(m) = &mesh {
            mesh_particles += m.area_m2() as f64 * s.layers as f64 / (d as f64 * d as f64);
            if mesh_particles > MAX_BOUNDARY_PARTICLES as f64 {
                return Err(SceneError::invalid(
                    "particle_radius_m",
                    r,
                    format!(
                        "a radius giving at most {MAX_BOUNDARY_PARTICLES} boundary particles (the meshes up to \
                         {key} would take about {mesh_particles:.3e})"
                    ),
                ));
            }
        }
        let points = shape_points(&s.shape, mesh.as_ref(), d, s.layers)?;
        let speed = solid_speed(scene, i, &points);
        if speed > scene.resolvable_speed_m_s() {
            return Err(SceneError::invalid(
                format!("solids[{i}].motion"),
                format!("{speed:.3e} m/s at its fastest particle"),
                scene.speed_allowed(),
            ));
        }
        check_within_reach(scene, i, &points, speed)?;
        // No fluid starts inside a solid, nor (for a mesh, whose particles lie on its
        // surface) closer than one spacing to its particles.
        let region = SolidRegion::of(&s.shape, mesh.as_ref(), wall_offset(r) + s.layers as Real * d);
        let clearance = if mesh.is_some() { d } else { 0.0 };
        flag_overlaps(&fluid.positions, &region, &points, clearance, &mut carve);
        let name = if s.name.is_empty() {
            format!("solid{i}")
        } else {
            s.name.clone()
        };
        let friction = shape_friction(&s.shape, &points);
        match body_motion(scene, i)? {
            Some(motion) => add_moving_body(&mut boundary, name, points, &kernel, motion),
            None => add_rigid_body(&mut boundary, name, points, &kernel, rigid_motion(&s.motion)),
        }
        if let Some(weights) = friction {
            let body = boundary.bodies.len() - 1;
            boundary.set_body_friction(body, &weights).ok_or_else(|| {
                SceneError::invalid(
                    format!("solids[{i}].shape"),
                    "friction weights",
                    "one weight per sampled particle",
                )
            })?;
        }
    }
    let sampled = fluid.len();
    if carve.iter().any(|&c| c) {
        let keep: Vec<bool> = carve.iter().map(|&c| !c).collect();
        fluid.retain(&keep);
    }
    // A run needs fluid at its start (the step refuses an empty fluid): say so now, and why.
    if fluid.is_empty() {
        return Err(SceneError::invalid(
            "fluid_blocks",
            format!("{sampled} particles, every one inside a solid or within a spacing of a mesh's particles"),
            "blocks with some fluid outside the solids",
        ));
    }
    let (pressure, pressure_spec) = registry.build_pressure(&scene.pressure, "pressure")?;
    let (turbulence, turbulence_spec) = registry.build_turbulence(&scene.turbulence, "turbulence")?;
    let config = SimulationConfig {
        gravity_m_s2: Vec3::from(scene.gravity_m_s2),
        viscosity_m2_s: scene.viscosity.kinematic_m2_s,
        boundary_viscosity_m2_s: scene.viscosity.boundary_m2_s,
        time_step: scene.time_step_config(),
        domain: Some(scene.domain.aabb()),
        outflow: scene.outflow.iter().map(BoxSpec::aabb).collect(),
        emitters: scene.emitters.iter().map(EmitterSpec::emitter).collect(),
        floor_height_m: scene.floor_height_m,
        seed: scene.seed,
        // The bodies' speed scale (WCSPH's sound speed follows it), read over a span that
        // does not depend on the run's duration, so that a resumed, longer run sees the same.
        body_speed_m_s: boundary.peak_body_speed_m_s(body_speed_horizon_s(scene), BODY_SPEED_SAMPLES),
        ..SimulationConfig::default()
    };
    let before = fluid.len();
    let simulation = Simulation::new(fluid, boundary, config, pressure, turbulence)?;
    if simulation.fluid.is_empty() {
        return Err(SceneError::invalid(
            "fluid_blocks",
            format!("{before} particles, none inside the domain and outside every outflow box"),
            "blocks with some fluid inside the domain and outside the outflow boxes",
        ));
    }
    let mut resolved = scene.clone();
    resolved.pressure = pressure_spec;
    resolved.turbulence = turbulence_spec;
    Ok(BuiltScene { simulation, resolved })
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Free-slip side walls: the particles of the z walls have no friction, the floor's and
    /// the end walls' keep it, and so do the edges where a z wall meets them; without
    /// `free_slip_faces` every particle has friction.
    #[test]
    fn free_slip_faces_take_the_friction_off_their_walls_only() {
        let shape = |faces: Vec<crate::scene::BoxFace>| Shape::BoxContainer {
            min: [0.0, 0.0, 0.0],
            max: [0.2, 0.1, 0.04],
            open_top: true,
            open_faces: Vec::new(),
            free_slip_faces: faces,
        };
        use crate::scene::BoxFace::{ZMax, ZMin};
        let slip = shape(vec![ZMin, ZMax]);
        let points = shape_points(&slip, None, 0.01, 2).unwrap();
        let weights = shape_friction(&slip, &points).expect("weights for free-slip faces");
        assert_eq!(weights.len(), points.len());
        let (mut slip_count, mut floor_count) = (0, 0);
        for (p, &w) in points.iter().zip(&weights) {
            let on_side = p.z < -1e-4 || p.z > 0.04 + 1e-4;
            let on_other = p.x < -1e-4 || p.x > 0.2 + 1e-4 || p.y < -1e-4;
            let expected = if on_side && !on_other { 0.0 } else { 1.0 };
            assert_eq!(w, expected, "particle at {p:?}");
            slip_count += usize::from(w == 0.0);
            floor_count += usize::from(p.y < 0.0 && !on_side);
        }
        assert!(
            slip_count > 100 && floor_count > 100,
            "{slip_count} slip, {floor_count} floor"
        );
        assert_eq!(shape_friction(&shape(Vec::new()), &points), None);
        // The weights reach the simulation's boundary through the scene.
        let registry = MethodRegistry::with_builtins();
        let mut scene = crate::builtin::builtin_scene("hydrostatic").expect("built-in scene");
        if let Shape::BoxContainer { free_slip_faces, .. } = &mut scene.solids[0].shape {
            *free_slip_faces = vec![ZMin, ZMax];
        }
        let built = build_scene(&scene, &registry).expect("scene builds");
        let friction = &built.simulation.boundary.friction;
        assert_eq!(friction.len(), built.simulation.boundary.len());
        assert!(friction.contains(&0.0) && friction.contains(&1.0));
    }
}
