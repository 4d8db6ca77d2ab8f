//! From a scene to a running [`Simulation`]: fluid sampling, solids, methods.

use crate::error::SceneError;
use crate::registry::MethodRegistry;
use crate::scene::{BlockSampling, FluidBlock, Motion, Scene, Shape};
use sph_boundary::{RigidMotion, add_rigid_body, sample_box, sample_box_container, sample_cylinder, sample_sphere};
use sph_core::{Boundary, CubicSpline, Fluid, Real, Simulation, SimulationConfig, Vec3};

/// A built scene: the simulation and the scene as it runs (every default filled in).
#[derive(Debug)]
pub struct BuiltScene {
    /// The simulation, ready to step.
    pub simulation: Simulation,
    /// The scene with the methods' parameters completed by their defaults.
    pub resolved: Scene,
}

/// The bulk density of a volume-matched block, as a fraction of rho0: just below 1, so that
/// no particle starts compressed (a compressed start stores elastic energy that a weakly
/// compressible solver releases as a blast, and the energy would rise above its initial value).
pub const VOLUME_MATCHED_DENSITY_FRACTION: f64 = 0.9995;

/// The spacing `s` of a cubic lattice on which particles of rest volume `0.8 d^3` read
/// [`VOLUME_MATCHED_DENSITY_FRACTION`] rho0: `0.8 d^3 sum_n W(|n| s) = 0.9995` over the lattice
/// (self included). It is `0.8^(1/3) d` to within 0.2 % (the lattice sum of the kernel is not
/// exactly `1 / s^3`), so a block of such particles holds its box's volume of water.
pub fn volume_matched_spacing(particle_radius_m: Real) -> Real {
    let d = 2.0 * particle_radius_m as f64;
    let kernel = CubicSpline::for_particle_radius(1.0);
    let h = kernel.support_radius() as f64;
    let v0 = 0.8 * (2.0f64).powi(3);
    let density = |s: f64| {
        let n = (h / s).ceil() as i64;
        let mut sum = 0.0;
        for i in -n..=n {
            for j in -n..=n {
                for k in -n..=n {
                    let r = s * ((i * i + j * j + k * k) as f64).sqrt();
                    sum += kernel.w_of_distance(r as Real) as f64;
                }
            }
        }
        v0 * sum
    };
    // Density falls as the spacing grows: bisect between 0.85 d and d (radius 1, d = 2).
    let (mut lo, mut hi) = (1.7, 2.0);
    for _ in 0..50 {
        let mid = 0.5 * (lo + hi);
        if density(mid) > VOLUME_MATCHED_DENSITY_FRACTION {
            lo = mid
        } else {
            hi = mid
        }
    }
    (0.5 * (lo + hi) / 2.0 * d) as Real
}

/// The distance between a wall's first particle layer and the first layer of fluid sampled
/// up to it, in particle spacings d. An Akinci wall of two layers reads the bulk density at
/// 1.0 d on a flat face (at 0.96 d it reads 2.6 % above); edges and corners read higher, so
/// the fluid starts a little farther, where no particle starts compressed.
pub const WALL_GAP_SPACINGS: Real = 1.04;

/// How far the boundary particles sit behind a solid's physical surface:
/// `WALL_GAP_SPACINGS d - s / 2`, with `s` the volume-matched spacing (about 1.15 r). Fluid
/// sampled up to the surface has its first layer `s / 2` in front of it.
pub fn wall_offset(particle_radius_m: Real) -> Real {
    WALL_GAP_SPACINGS * 2.0 * particle_radius_m - 0.5 * volume_matched_spacing(particle_radius_m)
}

/// The lattice spacing and per-axis counts of a block.
fn block_lattice(b: &FluidBlock, particle_radius_m: Real) -> (Real, [usize; 3]) {
    let d = 2.0 * particle_radius_m;
    let (spacing, less) = match b.sampling {
        BlockSampling::DiameterLattice => (d, 1.0),
        BlockSampling::VolumeMatched => (volume_matched_spacing(particle_radius_m), 0.0),
    };
    // Diameter lattice: round(L / d) - 1 per axis. Volume matched: floor(L / s + 0.1), so
    // that the lattice never overhangs the box by more than 0.05 s on a side (an overhang
    // puts the outer layer against the wall, compressed, and starts the run violently).
    let count = |k: usize| {
        let l = (b.max[k] - b.min[k]) / spacing;
        let n = match b.sampling {
            BlockSampling::DiameterLattice => l.round() - less,
            BlockSampling::VolumeMatched => (l + 0.1).floor(),
        };
        if n.is_finite() && n > 0.0 { n as usize } else { 0 }
    };
    (spacing, [count(0), count(1), count(2)])
}

/// The number of particles a block creates.
pub fn block_particle_count(b: &FluidBlock, particle_radius_m: Real) -> usize {
    let (_, n) = block_lattice(b, particle_radius_m);
    n[0].saturating_mul(n[1]).saturating_mul(n[2])
}

/// Samples a block on a cubic lattice (see [`BlockSampling`]), centred in the box. For
/// `volume_matched` the lattice fills the box to within a fraction of a spacing, so that a
/// block filling a container up to its walls starts [`WALL_GAP_SPACINGS`] d from the wall
/// particles, or slightly more (the first layer's density is that sensitive: 2.5 % of d
/// closer reads 1.5 % above rho0).
pub fn block_positions(b: &FluidBlock, particle_radius_m: Real) -> Vec<Vec3> {
    let (s, n) = block_lattice(b, particle_radius_m);
    let (lo, hi) = (Vec3::from(b.min), Vec3::from(b.max));
    let first = |k: usize| 0.5 * (lo[k] + hi[k]) - (n[k] as Real - 1.0) * 0.5 * s;
    let origin = Vec3::new(first(0), first(1), first(2));
    let mut out = Vec::with_capacity(n[0] * n[1] * n[2]);
    for k in 0..n[2] {
        for j in 0..n[1] {
            for i in 0..n[0] {
                out.push(origin + Vec3::new(i as Real, j as Real, k as Real) * s);
            }
        }
    }
    out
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
pub fn shape_points(shape: &Shape, spacing_m: Real, layers: usize) -> Vec<Vec3> {
    let r = wall_offset(0.5 * spacing_m);
    match *shape {
        Shape::BoxContainer { min, max, open_top, .. } => {
            let lo = Vec3::from(min) - Vec3::repeat(r);
            let mut hi = Vec3::from(max) + Vec3::repeat(r);
            if open_top {
                hi.y = max[1];
            }
            sample_box_container(lo, hi, spacing_m, layers, open_top)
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

/// Validates a scene and builds its simulation with the registry's methods.
pub fn build_scene(scene: &Scene, registry: &MethodRegistry) -> Result<BuiltScene, SceneError> {
    scene.validate()?;
    let r = scene.particle_radius_m;
    let kernel = CubicSpline::for_particle_radius(r);
    let mut fluid = Fluid::new(r, scene.rest_density_kg_m3);
    for b in &scene.fluid_blocks {
        let v = Vec3::from(b.velocity_m_s);
        for p in block_positions(b, r) {
            fluid.push(p, v);
        }
    }
    let mut boundary = Boundary::new();
    for (i, s) in scene.solids.iter().enumerate() {
        let points = shape_points(&s.shape, 2.0 * r, s.layers);
        let name = if s.name.is_empty() {
            format!("solid{i}")
        } else {
            s.name.clone()
        };
        let friction = shape_friction(&s.shape, &points);
        add_rigid_body(&mut boundary, name, points, &kernel, rigid_motion(&s.motion));
        if let Some(weights) = friction {
            let body = boundary.bodies.len() - 1;
            boundary.set_body_friction(body, &weights).ok_or_else(|| {
                SceneError::invalid(
                    format!("solids.{i}.shape"),
                    "friction weights",
                    "one weight per sampled particle",
                )
            })?;
        }
    }
    let (pressure, pressure_spec) = registry.build_pressure(&scene.pressure, "pressure")?;
    let (turbulence, turbulence_spec) = registry.build_turbulence(&scene.turbulence, "turbulence")?;
    let config = SimulationConfig {
        gravity_m_s2: Vec3::from(scene.gravity_m_s2),
        viscosity_m2_s: scene.viscosity.kinematic_m2_s,
        boundary_viscosity_m2_s: scene.viscosity.boundary_m2_s,
        time_step: scene.time_step_config(),
        domain: Some(scene.domain.aabb()),
        floor_height_m: scene.floor_height_m,
        seed: scene.seed,
        ..SimulationConfig::default()
    };
    let simulation = Simulation::new(fluid, boundary, config, pressure, turbulence)?;
    let mut resolved = scene.clone();
    resolved.pressure = pressure_spec;
    resolved.turbulence = turbulence_spec;
    Ok(BuiltScene { simulation, resolved })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_benchmark_cube_has_39_particles_per_axis() {
        let b = FluidBlock {
            min: [-1.95, 0.05, -0.5],
            max: [-0.95, 1.05, 0.5],
            velocity_m_s: [0.0; 3],
            sampling: BlockSampling::DiameterLattice,
        };
        assert_eq!(block_particle_count(&b, 0.0125), 59_319);
        let pts = block_positions(&b, 0.0125);
        assert_eq!(pts.len(), 59_319);
        let lo = pts.iter().fold(Vec3::repeat(Real::MAX), |a, p| a.inf(p));
        assert!((lo.x - (-1.925)).abs() < 1e-4, "{lo:?}");
    }

    #[test]
    fn volume_matched_lattice_reads_rest_density_and_is_near_the_cube_root_spacing() {
        let r: Real = 0.01;
        let s = volume_matched_spacing(r);
        let d = 2.0 * r;
        assert!((s / (d * (0.8 as Real).cbrt()) - 1.0).abs() < 0.002, "{s}");
        let kernel = CubicSpline::for_particle_radius(r);
        let mut sum = 0.0;
        for i in -3i32..=3 {
            for j in -3i32..=3 {
                for k in -3i32..=3 {
                    sum += kernel.w(&(Vec3::new(i as Real, j as Real, k as Real) * s));
                }
            }
        }
        let rho = 1000.0 * 0.8 * d * d * d * sum;
        assert!((rho - 999.5).abs() < 0.1, "{rho}");
    }

    #[test]
    fn volume_matched_blocks_hold_their_volume_of_water() {
        // A box of 20 x 30 x 10 lattice spacings holds that many particles, whose rest
        // volumes add up to the box's volume.
        let r: Real = 0.005;
        let s = volume_matched_spacing(r);
        let b = FluidBlock {
            min: [0.0; 3],
            max: [20.0 * s, 30.0 * s, 10.0 * s],
            velocity_m_s: [0.0; 3],
            sampling: BlockSampling::VolumeMatched,
        };
        assert_eq!(block_particle_count(&b, r), 6000);
        let v0 = 0.8 * (2.0 * r as f64).powi(3);
        let water = 6000.0 * v0;
        let volume = 6000.0 * (s as f64).powi(3);
        assert!((water / volume - 1.0).abs() < 0.005, "{water} vs {volume}");
        let pts = block_positions(&b, r);
        assert!(
            (pts[0].x - 0.5 * s).abs() < 1e-6,
            "anchored half a spacing from the lower faces"
        );
    }

    /// Free-slip side walls: the particles of the z walls have no friction, the floor's and
    /// the end walls' keep it, and so do the edges where a z wall meets them; without
    /// `free_slip_faces` every particle has friction.
    #[test]
    fn free_slip_faces_take_the_friction_off_their_walls_only() {
        let shape = |faces: Vec<crate::scene::BoxFace>| Shape::BoxContainer {
            min: [0.0, 0.0, 0.0],
            max: [0.2, 0.1, 0.04],
            open_top: true,
            free_slip_faces: faces,
        };
        use crate::scene::BoxFace::{ZMax, ZMin};
        let slip = shape(vec![ZMin, ZMax]);
        let points = shape_points(&slip, 0.01, 2);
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
