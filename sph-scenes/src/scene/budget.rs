//! The particle budget: how many particles a scene would create, estimated from its keys
//! before anything is sampled, so that a typo in a radius, a spacing or a box (a million
//! times the particles meant) is refused with an error naming the key instead of filling the
//! memory or running for hours.
//!
//! The estimate counts what one step can hold at most:
//!
//! - the fluid blocks' lattice particles, exactly ([`block_particle_count`]), before solids
//!   carve any out;
//! - each solid's boundary particles: for boxes, containers, spheres and cylinders the
//!   count of the samplers of `sph_boundary::sampling` exactly (the same lattices, computed
//!   in f64 without sampling); for a mesh-based shape one particle per `d^2 / 1.08` of its
//!   placed mesh's area per layer, the count `sph_boundary::sample_mesh_surface` aims at (an
//!   upper bound: inner layers only lose particles);
//! - each emitter's particles from one step of the largest time step `time_step.max_s`: its
//!   layer's particles times the layers that step can emit, `speed max_s / s + 1` (the first
//!   step also emits every layer due since a `start_s` before t = 0). Emission
//!   over the whole run is left out: it is bounded by the duration the user asked for (and
//!   outflow removes fluid as it goes), while a single step's emission is what a spacing or
//!   speed off by orders of magnitude blows up.
//!
//! The builder refuses a scene whose total exceeds its limit (`BuildOptions::max_particles`,
//! default [`DEFAULT_MAX_PARTICLES`]) before allocating any particle, and one whose mesh-based
//! solids would take more than `BuildOptions::max_mesh_particles` (default the same): a mesh
//! particle costs about a hundred lattice particles' time (candidates, elimination, a hundred
//! relaxation sweeps, winding numbers for the inner layers), so a caller that must build
//! quickly (the fuzzer) limits those separately.

use super::{Scene, Shape, block_particle_count};
use sph_core::Real;

/// The default limit on a scene's particles, fluid and boundary together plus one step's
/// emission: ten million, about three times the largest of the paper's scenes at the paper's
/// scale (`streaming-ball`: 2.3 M fluid and about 0.7 M boundary particles), and about 10 GB
/// of simulation state.
pub const DEFAULT_MAX_PARTICLES: usize = 10_000_000;

/// Particles per `d^2` of a mesh's area in its first layer (the density
/// `sph_boundary::sample_mesh_surface` samples at).
const MESH_PARTICLES_PER_SPACING_SQUARED: f64 = 1.08;

/// One part of a scene and the particles it would create.
#[derive(Clone, Debug, PartialEq)]
pub struct BudgetPart {
    /// The part's key path (`fluid_blocks[0]`, `solids[1].shape`, `emitters[0]`).
    pub key: String,
    /// Its estimated particles.
    pub particles: f64,
}

/// The estimated particles of a scene ([`Scene::particle_estimate`]), in f64 so that an
/// absurd scene's count neither overflows nor wraps.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct ParticleEstimate {
    /// Fluid particles of the blocks (before solids carve any out).
    pub fluid: f64,
    /// Boundary particles of the solids.
    pub boundary: f64,
    /// Particles the emitters can add in one step of `time_step.max_s`.
    pub emitted_per_step: f64,
    /// The part of `boundary` on the mesh-based shapes (`mesh`, `propeller`, `boat`), whose
    /// sampling costs far more per particle than a lattice's (see `BuildOptions`).
    pub mesh: f64,
    /// The part with the most particles, if any.
    pub largest: Option<BudgetPart>,
    /// The mesh-based solid with the most particles, if any.
    pub largest_mesh: Option<BudgetPart>,
}

impl ParticleEstimate {
    /// Fluid, boundary and one step's emission together.
    pub fn total(&self) -> f64 {
        self.fluid + self.boundary + self.emitted_per_step
    }

    fn add(&mut self, key: String, particles: f64) {
        if self.largest.as_ref().is_none_or(|p| particles > p.particles) {
            self.largest = Some(BudgetPart { key, particles });
        }
    }
}

impl Scene {
    /// The particles this scene would create (see the module docs). `mesh_areas_m2[i]` is the
    /// area of solid `i`'s placed mesh for the mesh-based shapes (missing or `None`: not known,
    /// counted as none); `wall_offset_m` how far the builder puts the particles of boxes,
    /// containers, spheres and cylinders behind their surfaces (`builder::wall_offset`).
    pub fn particle_estimate(&self, mesh_areas_m2: &[Option<f64>], wall_offset_m: Real) -> ParticleEstimate {
        let mut estimate = ParticleEstimate::default();
        for (i, b) in self.fluid_blocks.iter().enumerate() {
            let n = block_particle_count(b, self.particle_radius_m) as f64;
            estimate.fluid += n;
            estimate.add(format!("fluid_blocks[{i}]"), n);
        }
        let d = 2.0 * self.particle_radius_m as f64;
        for (i, s) in self.solids.iter().enumerate() {
            let area = mesh_areas_m2.get(i).copied().flatten();
            let n = shape_boundary_particles(&s.shape, area, d, s.layers, wall_offset_m as f64);
            estimate.boundary += n;
            estimate.add(format!("solids[{i}].shape"), n);
            if matches!(
                s.shape,
                Shape::Mesh { .. } | Shape::Propeller { .. } | Shape::Boat { .. }
            ) {
                estimate.mesh += n;
                if estimate.largest_mesh.as_ref().is_none_or(|p| n > p.particles) {
                    estimate.largest_mesh = Some(BudgetPart {
                        key: format!("solids[{i}].shape"),
                        particles: n,
                    });
                }
            }
        }
        let max_step = self.time_step.max_s as f64;
        for (i, e) in self.emitters.iter().enumerate() {
            let s = e.spacing_m.map_or(d, f64::from);
            let per_layer: f64 = e.extent_m.iter().map(|&x| intervals(x as f64, s)).product();
            let speed = e.speed_m_s as f64;
            // One step emits the layers due over it, plus, in the first step, those due since
            // a start before t = 0; never more than the emitter's whole run.
            let start = e.start_s as f64;
            let window = (max_step + (-start).max(0.0)).min(e.end_s.map_or(f64::INFINITY, f64::from) - start);
            let layers = if speed > 0.0 {
                (speed * window.max(0.0) / s).floor() + 1.0
            } else {
                0.0
            };
            let n = per_layer * layers;
            estimate.emitted_per_step += n;
            estimate.add(format!("emitters[{i}]"), n);
        }
        // NaN (a spacing of zero, a box of infinite size) counts as too many.
        for v in [
            &mut estimate.fluid,
            &mut estimate.boundary,
            &mut estimate.emitted_per_step,
            &mut estimate.mesh,
        ] {
            if v.is_nan() {
                *v = f64::INFINITY;
            }
        }
        estimate
    }
}

/// The points of a lattice of `all[k]` points per axis that are not in its inner block, which
/// leaves out `outer[k]` of them per axis: exact while the counts are exact in f64, and
/// without the cancellation of `all - inner` for huge lattices (where the shell is a tiny
/// fraction).
fn shell(all: [f64; 3], outer: [f64; 3]) -> f64 {
    let total = all[0] * all[1] * all[2];
    if total < 2f64.powi(52) {
        return total - (all[0] - outer[0]) * (all[1] - outer[1]) * (all[2] - outer[2]);
    }
    // total (1 - prod(inner / all)), with inner / all = 1 - outer / all.
    let log_ratio: f64 = (0..3).map(|k| (-outer[k] / all[k]).ln_1p()).sum();
    total * -log_ratio.exp_m1()
}

/// `max(1, round(extent / spacing))`, the divisions of the samplers and emitters, in f64.
fn intervals(extent: f64, spacing: f64) -> f64 {
    (extent / spacing).round().max(1.0)
}

/// The boundary particles of one shape at spacing `d` with `layers` layers (see the module
/// docs): analytic shapes as their samplers count them, with their surfaces moved
/// `wall_offset` inward as the builder samples them; mesh-based ones from `mesh_area_m2`.
pub fn shape_boundary_particles(
    shape: &Shape,
    mesh_area_m2: Option<f64>,
    d: f64,
    layers: usize,
    wall_offset: f64,
) -> f64 {
    let layers = layers.max(1) as f64;
    let n = match shape {
        Shape::BoxContainer {
            min,
            max,
            open_top,
            open_faces,
            ..
        } => {
            let open = super::BoxFace::open_mask(*open_top, open_faces);
            let l = layers - 1.0;
            let (mut all, mut outer) = ([0.0; 3], [0.0; 3]);
            for k in 0..3 {
                let lo = min[k] as f64 - if open[k][0] { 0.0 } else { wall_offset };
                let hi = max[k] as f64 + if open[k][1] { 0.0 } else { wall_offset };
                let n = intervals(hi - lo, d);
                // Lattice indices lo..=hi per axis: the walls' layers beyond closed faces.
                let first = if open[k][0] { 0.0 } else { -l };
                let last = if open[k][1] { n } else { n + l };
                all[k] = last - first + 1.0;
                // Indices not strictly between the walls (an open face's plane counts as
                // between): the closed faces' layers, `-l..=0` and `n..=n + l`.
                let walls = [open[k][0], open[k][1]].iter().filter(|o| !**o).count() as f64;
                outer[k] = (walls * (l + 1.0)).min(all[k]);
            }
            shell(all, outer)
        }
        Shape::Box { min, max } => {
            let (mut all, mut outer) = ([0.0; 3], [0.0; 3]);
            for k in 0..3 {
                let lo = min[k] as f64 + wall_offset;
                let hi = (max[k] as f64 - wall_offset).max(lo);
                let n = intervals(hi - lo, d);
                all[k] = n + 1.0;
                outer[k] = (2.0 * layers).min(all[k]);
            }
            shell(all, outer)
        }
        Shape::Sphere { radius_m, .. } => {
            let radius = (*radius_m as f64 - wall_offset).max(wall_offset);
            let mut n = 0.0;
            for layer in 0..layers as usize {
                let r = radius - layer as f64 * d;
                if r <= 0.0 {
                    n += 1.0;
                    break;
                }
                n += (4.0 * std::f64::consts::PI * r * r / (d * d)).round().max(1.0);
            }
            n
        }
        Shape::Cylinder {
            radius_m,
            length_m,
            caps,
            ..
        } => {
            let (radius, length) = if *caps {
                (
                    (*radius_m as f64 - wall_offset).max(wall_offset),
                    (*length_m as f64 - 2.0 * wall_offset).max(wall_offset),
                )
            } else {
                ((*radius_m as f64 - wall_offset).max(wall_offset), *length_m as f64)
            };
            cylinder_particles(radius, length, d, layers as usize, *caps)
        }
        Shape::Mesh { .. } | Shape::Propeller { .. } | Shape::Boat { .. } => match mesh_area_m2 {
            Some(a) if a > 0.0 => (MESH_PARTICLES_PER_SPACING_SQUARED * a / (d * d)).round().max(1.0) * layers,
            // An empty mesh, one of zero area or one not read yet.
            Some(_) | None => 0.0,
        },
    };
    if n.is_nan() { f64::INFINITY } else { n }
}

/// The particles `sph_boundary::sample_cylinder` creates (rings of `max(3, round(2 pi r /
/// d))`, a single point for a ring within `d / 4` of the axis).
fn cylinder_particles(radius: f64, length: f64, d: f64, layers: usize, caps: bool) -> f64 {
    let ring = |r: f64| {
        if r <= 0.25 * d {
            1.0
        } else {
            (2.0 * std::f64::consts::PI * r / d).round().max(3.0)
        }
    };
    let rings_along = intervals(length, d) + 1.0;
    let mut n = 0.0;
    for layer in 0..layers {
        let r = radius - layer as f64 * d;
        if r <= 0.0 {
            break;
        }
        n += ring(r) * rings_along;
    }
    if caps {
        // Each cap is the rings m * sr for m in 0..nr, sr = radius / nr.
        let nr = intervals(radius, d);
        let sr = radius / nr;
        let disc = if nr <= 100_000.0 {
            (0..nr as usize).map(|m| ring(m as f64 * sr)).sum::<f64>()
        } else {
            // About pi nr^2 sr / d: the exact sum would take as long as sampling it.
            std::f64::consts::PI * nr * nr * sr / d
        };
        n += 2.0 * layers as f64 * disc;
    }
    n
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::scene::BoxFace;
    use sph_boundary::{sample_box, sample_box_container_with_open_faces, sample_cylinder, sample_sphere};
    use sph_core::Vec3;

    /// The estimate equals what the samplers create, for every analytic shape, layer count
    /// and a few awkward sizes (thinner than a spacing, not a multiple of it).
    #[test]
    fn analytic_estimates_count_exactly_what_the_samplers_create() {
        let d: Real = 0.02;
        let off: Real = 0.0115;
        for layers in 1..=3 {
            for (min, max) in [
                ([0.0, 0.0, 0.0], [0.3, 0.2, 0.1]),
                ([0.0, 0.0, 0.0], [0.013, 0.5, 0.2]),
                ([-1.0, 0.0, 0.0], [1.0, 0.001, 0.35]),
            ] {
                for faces in [vec![], vec![BoxFace::YMax], vec![BoxFace::XMin, BoxFace::XMax]] {
                    let shape = Shape::BoxContainer {
                        min,
                        max,
                        open_top: false,
                        open_faces: faces.clone(),
                        free_slip_faces: vec![],
                    };
                    let open = BoxFace::open_mask(false, &faces);
                    let mut lo = Vec3::from(min) - Vec3::repeat(off);
                    let mut hi = Vec3::from(max) + Vec3::repeat(off);
                    for k in 0..3 {
                        if open[k][0] {
                            lo[k] = min[k];
                        }
                        if open[k][1] {
                            hi[k] = max[k];
                        }
                    }
                    let n = sample_box_container_with_open_faces(lo, hi, d, layers, open).len();
                    let e = shape_boundary_particles(&shape, None, d as f64, layers, off as f64);
                    assert_eq!(e, n as f64, "container {min:?} {max:?} {faces:?} {layers}");
                }
                let shape = Shape::Box { min, max };
                let lo = Vec3::from(min) + Vec3::repeat(off);
                let hi = (Vec3::from(max) - Vec3::repeat(off)).sup(&lo);
                let n = sample_box(lo, hi, d, layers).len();
                let e = shape_boundary_particles(&shape, None, d as f64, layers, off as f64);
                assert_eq!(e, n as f64, "box {min:?} {max:?} {layers}");
            }
            for radius in [0.005, 0.03, 0.2] {
                let shape = Shape::Sphere {
                    center_m: [0.0; 3],
                    radius_m: radius,
                };
                let n = sample_sphere(Vec3::zeros(), (radius - off).max(off), d, layers).len();
                let e = shape_boundary_particles(&shape, None, d as f64, layers, off as f64);
                assert_eq!(e, n as f64, "sphere {radius} {layers}");
                for (length, caps) in [(0.3, true), (0.3, false), (0.004, true), (1.0, false)] {
                    let shape = Shape::Cylinder {
                        base_center_m: [0.0; 3],
                        axis: [0.0, 1.0, 0.0],
                        radius_m: radius,
                        length_m: length,
                        caps,
                    };
                    let (r, l) = if caps {
                        ((radius - off).max(off), (length - 2.0 * off).max(off))
                    } else {
                        ((radius - off).max(off), length)
                    };
                    let n = sample_cylinder(Vec3::zeros(), Vec3::y(), r, l, d, layers, caps).len();
                    let e = shape_boundary_particles(&shape, None, d as f64, layers, off as f64);
                    assert_eq!(e, n as f64, "cylinder {radius} {length} {caps} {layers}");
                }
            }
        }
    }

    /// A box of an absurd size is counted without overflow; a zero spacing counts as infinite.
    #[test]
    fn absurd_sizes_count_as_huge_not_as_zero() {
        let shape = Shape::Box {
            min: [-3.0e38; 3],
            max: [3.0e38; 3],
        };
        assert!(shape_boundary_particles(&shape, None, 0.02, 1, 0.0) > 1e80);
        assert_eq!(shape_boundary_particles(&shape, Some(1.0), 0.0, 1, 0.0), f64::INFINITY);
    }
}
