//! Sampling a fluid block on a cubic lattice: the spacing, the particle count (which scene
//! validation needs before anything is built) and the positions.

use super::{BlockSampling, FluidBlock};
use sph_core::{CubicSpline, Real, Vec3};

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
            BlockSampling::DiameterLattice => (l.round() - less) as f64,
            BlockSampling::VolumeMatched => (l + 0.1).floor() as f64,
        };
        // In f64 when the f32 quotient overflows (a block spanning most of f32's range), so
        // that such a block counts as huge (the count saturates), not as empty.
        let n = if l.is_finite() {
            n
        } else {
            let l = (b.max[k] as f64 - b.min[k] as f64) / spacing as f64;
            match b.sampling {
                BlockSampling::DiameterLattice => l.round() - less as f64,
                BlockSampling::VolumeMatched => (l + 0.1).floor(),
            }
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
/// block filling a container up to its walls starts [`WALL_GAP_SPACINGS`](crate::builder::WALL_GAP_SPACINGS) d from the wall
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
}
