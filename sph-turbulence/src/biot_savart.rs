//! The Biot-Savart velocity of vortex particles: Eqs. (14) and (24) to (28) of Ye et al.
//! (Monte Carlo Vortical SPH, CGF 2024), `docs/methods.md` section 10.
//!
//! Three parts, so that the summation can change without touching the models:
//! - [`VortexParticles`]: positions and strengths `s_k = V_k omega_hat_k` (weight folded
//!   in) in structure-of-arrays form, padded to blocks of [`LANES`];
//! - [`BiotSavartSummation`]: the sum `u_i = (1 / 4 pi) sum_k s_k x (x_i - x_k) / (|x_i - x_k|^2 + eps^2)^(3/2)`
//!   at a set of targets, with the Rosenhead-Moore core radius `eps` (`eps -> 0` gives
//!   Eq. (26)); [`DirectSummation`] is the exact `O(targets x vortices)` sum, a tree code can
//!   implement the same trait later;
//! - [`MonteCarloBiotSavart`]: builds the vortex particles from a vorticity loss at a set of
//!   particles (the smoothing of Eq. (28) and the volumes of Eq. (24)) and evaluates their
//!   velocity with its summation. MCVSPH uses it with its random subset, the full
//!   Biot-Savart baseline with every particle.

use crate::clustering::NearestSampleCells;
use rayon::prelude::*;
use sph_core::real::PI;
use sph_core::{Avx2, Avx512, CubicSpline, Fluid, Neighborhood, Real, SimError, Vec3};

/// The block width of the portable and AVX2 direct sum: 8 lanes of f32 fill one AVX2 register.
/// Their accumulation order depends only on this constant, so those two builds give the same
/// bits on every x86-64 machine and for any thread count ([`DirectSummation`]'s AVX-512
/// kernel is the exception, documented there). Vortex arrays are padded to a multiple of it.
pub const LANES: usize = 8;

/// Targets per parallel work item of the direct sum.
const TARGET_CHUNK: usize = 64;

/// Vortex particles in structure-of-arrays form: positions `x_k` (m) and strengths
/// `s_k = V_k omega_hat_k` (m^3/s, the volume of Eq. (24) folded in).
///
/// The arrays are padded to a multiple of [`LANES`] with zero-strength entries at the
/// origin, which contribute exactly nothing to any sum.
#[derive(Clone, Debug, Default)]
pub struct VortexParticles {
    x: Vec<Real>,
    y: Vec<Real>,
    z: Vec<Real>,
    sx: Vec<Real>,
    sy: Vec<Real>,
    sz: Vec<Real>,
    len: usize,
}

/// Borrowed padded arrays of [`VortexParticles`], for summation kernels.
#[derive(Clone, Copy, Debug)]
pub struct VortexArrays<'a> {
    /// x coordinates (m), padded.
    pub x: &'a [Real],
    /// y coordinates (m), padded.
    pub y: &'a [Real],
    /// z coordinates (m), padded.
    pub z: &'a [Real],
    /// x components of the strengths (m^3/s), padded with zeros.
    pub sx: &'a [Real],
    /// y components of the strengths (m^3/s), padded with zeros.
    pub sy: &'a [Real],
    /// z components of the strengths (m^3/s), padded with zeros.
    pub sz: &'a [Real],
}

impl VortexArrays<'_> {
    /// The entries `lo..hi` (a tree leaf's range of its sorted vortices).
    #[inline(always)]
    pub fn range(&self, lo: usize, hi: usize) -> Self {
        VortexArrays {
            x: &self.x[lo..hi],
            y: &self.y[lo..hi],
            z: &self.z[lo..hi],
            sx: &self.sx[lo..hi],
            sy: &self.sy[lo..hi],
            sz: &self.sz[lo..hi],
        }
    }
}

impl VortexParticles {
    /// No vortex particle.
    pub fn new() -> Self {
        Self::default()
    }

    /// Removes every vortex particle, keeping the allocation.
    pub fn clear(&mut self) {
        for a in [
            &mut self.x,
            &mut self.y,
            &mut self.z,
            &mut self.sx,
            &mut self.sy,
            &mut self.sz,
        ] {
            a.clear();
        }
        self.len = 0;
    }

    /// Adds a vortex particle at `position_m` with strength `strength_m3_s` (`V_k omega_hat_k`).
    pub fn push(&mut self, position_m: Vec3, strength_m3_s: Vec3) {
        if self.len == self.x.len() {
            for a in [
                &mut self.x,
                &mut self.y,
                &mut self.z,
                &mut self.sx,
                &mut self.sy,
                &mut self.sz,
            ] {
                a.resize(a.len() + LANES, 0.0);
            }
        }
        let k = self.len;
        self.x[k] = position_m.x;
        self.y[k] = position_m.y;
        self.z[k] = position_m.z;
        self.sx[k] = strength_m3_s.x;
        self.sy[k] = strength_m3_s.y;
        self.sz[k] = strength_m3_s.z;
        self.len += 1;
    }

    /// The number of vortex particles (padding excluded).
    pub fn len(&self) -> usize {
        self.len
    }

    /// Whether there is no vortex particle.
    pub fn is_empty(&self) -> bool {
        self.len == 0
    }

    /// Vortex particle `k`'s position (m).
    pub fn position(&self, k: usize) -> Vec3 {
        Vec3::new(self.x[k], self.y[k], self.z[k])
    }

    /// Vortex particle `k`'s strength `V_k omega_hat_k` (m^3/s).
    pub fn strength(&self, k: usize) -> Vec3 {
        Vec3::new(self.sx[k], self.sy[k], self.sz[k])
    }

    /// The padded arrays (length a multiple of [`LANES`]).
    pub fn arrays(&self) -> VortexArrays<'_> {
        VortexArrays {
            x: &self.x,
            y: &self.y,
            z: &self.z,
            sx: &self.sx,
            sy: &self.sy,
            sz: &self.sz,
        }
    }
}

/// A way to evaluate the regularised Biot-Savart sum of vortex particles at targets
/// (Eq. (26) with the Rosenhead-Moore kernel):
///
/// `out[i] = (1 / 4 pi) sum_k s_k x (t_i - x_k) / (|t_i - x_k|^2 + eps^2)^(3/2)`,
///
/// where `eps` is the core radius. A vortex particle at exactly a target's position
/// contributes nothing (this is the `k != i` of Eq. (27)). Implementations must give the
/// same result for any thread count.
pub trait BiotSavartSummation: Send + Sync + std::fmt::Debug {
    /// A short name (`direct`, ...).
    fn name(&self) -> &'static str;

    /// Writes the velocity induced at each target into `out` (m/s); `out` and `targets`
    /// have the same length (extra entries of the longer one are left alone).
    fn velocities(&mut self, vortices: &VortexParticles, targets: &[Vec3], core_radius_m: Real, out: &mut [Vec3]);
}

/// The exact sum, `O(targets x vortices)`: parallel over targets, vortices in blocks.
///
/// Three builds, chosen at run time from what the CPU offers ([`DirectBuild::detect`]):
/// - portable: blocks of [`LANES`] vortices, one accumulator per lane, a fixed-order
///   horizontal sum, `1 / (r2 sqrt(r2))` with a square root and a division;
/// - AVX2: the same source compiled for 8-lane registers, the same bits;
/// - AVX-512 (f32 only): 16 vortices per register and `r2^(-3/2)` from the hardware's
///   reciprocal square root estimate (`vrsqrt14ps`, relative error below `2^-14`) refined by
///   one Newton step, with fused multiply-adds. Intel's dividers are 256 bits wide, so a
///   512-bit division and square root take twice as long as 256-bit ones and the portable
///   form gains nothing from the wider registers; the estimate runs on the multiply-add
///   units. Its velocities differ from the portable build's at round-off level (a relative
///   RMS difference of about `1e-7`; tested below `1e-6`, and below `1e-5` of the largest
///   velocity at every target, the 16-lane sum of cancelling terms differing most where the
///   velocity is small), so its results are the same for any thread count on one machine but
///   not bit-identical to another machine's portable or AVX2 results.
///   [`DirectSummation::portable`] and [`DirectSummation::at_most_avx2`] keep the portable
///   bits in code; in a scene (whose `summation` block builds [`DirectSummation::new`]) only
///   `SPH_DISABLE_SIMD` does.
#[derive(Clone, Copy, Debug, Default)]
pub struct DirectSummation {
    build: Option<DirectBuild>,
}

/// A build of the direct sum, each with the proof that the CPU runs it.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum DirectBuild {
    /// Plain Rust, any CPU.
    Portable,
    /// The portable source compiled for AVX2 (the same bits).
    Avx2(Avx2),
    /// The 16-lane AVX-512 kernel with the reciprocal square root estimate (f32 builds only).
    Avx512(Avx512),
}

impl DirectBuild {
    /// The fastest build this CPU runs (AVX-512 in f32 builds, then AVX2, then portable).
    pub fn detect() -> Self {
        if !cfg!(feature = "f64")
            && let Some(proof) = Avx512::detect()
        {
            return Self::Avx512(proof);
        }
        match Avx2::detect() {
            Some(proof) => Self::Avx2(proof),
            None => Self::Portable,
        }
    }

    /// A short name for reports: `portable`, `avx2` or `avx512`.
    pub fn name(self) -> &'static str {
        match self {
            Self::Portable => "portable",
            Self::Avx2(_) => "avx2",
            Self::Avx512(_) => "avx512",
        }
    }
}

impl DirectSummation {
    /// The direct sum with the fastest build this CPU runs (chosen at the first sum).
    pub fn new() -> Self {
        Self::default()
    }

    /// The direct sum with the portable build only (the same bits on every machine).
    pub fn portable() -> Self {
        Self {
            build: Some(DirectBuild::Portable),
        }
    }

    /// The direct sum with at most the AVX2 build (the portable build's bits).
    pub fn at_most_avx2() -> Self {
        Self {
            build: Some(Avx2::detect().map_or(DirectBuild::Portable, DirectBuild::Avx2)),
        }
    }

    /// The build this sum runs.
    pub fn build(&self) -> DirectBuild {
        self.build.unwrap_or_else(DirectBuild::detect)
    }
}

impl BiotSavartSummation for DirectSummation {
    fn name(&self) -> &'static str {
        "direct"
    }

    fn velocities(&mut self, vortices: &VortexParticles, targets: &[Vec3], core_radius_m: Real, out: &mut [Vec3]) {
        let build = *self.build.get_or_insert_with(DirectBuild::detect);
        direct_sum(vortices.arrays(), targets, core_radius_m, out, build);
    }
}

/// The direct sum with the given build, over arrays padded to a multiple of [`LANES`] (as
/// [`VortexParticles::arrays`] gives them: every build then sums the same vortices).
fn direct_sum(v: VortexArrays<'_>, targets: &[Vec3], core_radius_m: Real, out: &mut [Vec3], build: DirectBuild) {
    let eps2 = core_radius_m * core_radius_m;
    out.par_chunks_mut(TARGET_CHUNK)
        .zip(targets.par_chunks(TARGET_CHUNK))
        .for_each(|(o, t)| direct_chunk(v, t, o, eps2, build));
}

/// The direct sum at one chunk of targets on the calling thread, with the given build, over
/// arrays padded to a multiple of [`LANES`].
fn direct_chunk(v: VortexArrays<'_>, targets: &[Vec3], out: &mut [Vec3], eps2: Real, build: DirectBuild) {
    debug_assert!(v.x.len().is_multiple_of(LANES), "vortex arrays padded to {LANES}");
    match build {
        #[cfg(all(target_arch = "x86_64", not(feature = "f64")))]
        // SAFETY: an `Avx512` exists only when the CPU reports AVX-512 F and VL and AVX2
        // (`Avx512::detect`), which include the FMA the kernel uses (AVX-512 F has fused
        // multiply-adds of every width).
        DirectBuild::Avx512(_proof) => unsafe { crate::direct_avx512::sum_chunk(v, targets, out, eps2) },
        #[cfg(target_arch = "x86_64")]
        // SAFETY: an `Avx2` exists only when the CPU reports AVX2 (`Avx2::detect`).
        DirectBuild::Avx2(_proof) => unsafe { sum_chunk_avx2(v, targets, out, eps2) },
        _ => sum_chunk(v, targets, out, eps2),
    }
}

/// [`sum_chunk`] compiled for AVX2 (8-lane f32 registers).
///
/// # Safety
/// The CPU must support AVX2.
#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2")]
unsafe fn sum_chunk_avx2(v: VortexArrays<'_>, targets: &[Vec3], out: &mut [Vec3], eps2: Real) {
    sum_chunk(v, targets, out, eps2);
}

/// The Biot-Savart velocity at each target of a chunk.
#[inline(always)]
fn sum_chunk(v: VortexArrays<'_>, targets: &[Vec3], out: &mut [Vec3], eps2: Real) {
    for (o, t) in out.iter_mut().zip(targets) {
        *o = sum_at(v, t.x, t.y, t.z, eps2) * (1.0 / (4.0 * PI));
    }
}

/// `sum_k s_k x (t - x_k) / (|t - x_k|^2 + eps^2)^(3/2)` over padded arrays, one
/// accumulator per lane, then a fixed-order horizontal sum. No branch in the inner loop: the
/// zero-distance case is a select (it only matters for `eps = 0`; with `eps > 0` the cross
/// product with a zero distance is exactly zero anyway).
#[inline(always)]
fn sum_at(v: VortexArrays<'_>, tx: Real, ty: Real, tz: Real, eps2: Real) -> Vec3 {
    let mut ax = [0.0 as Real; LANES];
    let mut ay = [0.0 as Real; LANES];
    let mut az = [0.0 as Real; LANES];
    let blocks =
        v.x.chunks_exact(LANES)
            .zip(v.y.chunks_exact(LANES))
            .zip(v.z.chunks_exact(LANES))
            .zip(v.sx.chunks_exact(LANES))
            .zip(v.sy.chunks_exact(LANES))
            .zip(v.sz.chunks_exact(LANES));
    for (((((x, y), z), sx), sy), sz) in blocks {
        for l in 0..LANES {
            let dx = tx - x[l];
            let dy = ty - y[l];
            let dz = tz - z[l];
            let r2 = dx * dx + dy * dy + dz * dz + eps2;
            let inv = 1.0 / (r2 * r2.sqrt());
            let inv = if r2 > 0.0 { inv } else { 0.0 };
            ax[l] += (sy[l] * dz - sz[l] * dy) * inv;
            ay[l] += (sz[l] * dx - sx[l] * dz) * inv;
            az[l] += (sx[l] * dy - sy[l] * dx) * inv;
        }
    }
    Vec3::new(horizontal_sum(&ax), horizontal_sum(&ay), horizontal_sum(&az))
}

/// A fixed-order pairwise sum of the lanes (also the local expansions' coefficient sums).
#[inline(always)]
pub(crate) fn horizontal_sum(a: &[Real; LANES]) -> Real {
    ((a[0] + a[4]) + (a[2] + a[6])) + ((a[1] + a[5]) + (a[3] + a[7]))
}

/// How the volume `V_k` of each vortex particle of Eq. (24) is set.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum VortexVolume {
    /// The same volume for every vortex particle (m^3): MCVSPH's `c V0 N_f / N`, the
    /// Monte Carlo weight of Eq. (27) (`docs/methods.md` section 10).
    Uniform(Real),
    /// `coefficient x V_k` with the particle's SPH volume `V_k = m / rho_k`: the full
    /// Biot-Savart sum over every particle.
    ParticleVolume(Real),
    /// No volume and no smoothing: each vortex particle carries `coefficient` times the
    /// loss summed over the fluid particles nearest to its sample,
    /// `s_k = c sum_{j in C_k} V_j loss_j` (MCVSPH's `sampling.strength: "cluster"`,
    /// [`crate::clustering`]). `mean_volume_m3` is the mean cell's volume `V0 N_f / N` (m^3),
    /// the blob a vortex particle stands for.
    Cluster {
        /// `c` (dimensionless).
        coefficient: Real,
        /// `V0 N_f / N` (m^3).
        mean_volume_m3: Real,
    },
}

impl VortexVolume {
    /// The volume (m^3) of the blob a vortex particle stands for, for fluid of rest volume
    /// `rest_volume_m3` per particle: the uniform volume, the coefficient times the rest
    /// volume, or a cluster's mean volume.
    pub fn typical_m3(self, rest_volume_m3: Real) -> Real {
        match self {
            Self::Uniform(v) => v,
            Self::ParticleVolume(c) => c * rest_volume_m3,
            Self::Cluster { mean_volume_m3, .. } => mean_volume_m3,
        }
    }
}

/// The smoothed vorticity loss of Eq. (28) at particle `k`:
/// `omega_hat_k = V_k loss_k W(0) + sum_j V_j loss_j W_kj` (fluid neighbours; boundary
/// particles carry no loss), `W_kj` evaluated from the distance (the fluid pair list keeps
/// no kernel values).
#[inline]
pub fn smoothed_loss_at(k: usize, fluid: &Fluid, nb: &Neighborhood, kernel: &CubicSpline, loss: &[Vec3]) -> Vec3 {
    // `V_j = m / rho_j`, cached with the densities.
    let (vol, x) = (&fluid.volumes, &fluid.positions);
    let mut s = loss[k] * (vol[k] * kernel.w_zero());
    for &j in nb.fluid.neighbors(k) {
        let j = j as usize;
        s += loss[j] * (vol[j] * kernel.w(&(x[k] - x[j])));
    }
    s
}

/// The Monte Carlo Biot-Savart velocity of a vorticity loss (Eqs. (24) to (28)): vortex
/// particles at a set of fluid particles carry the smoothed loss of Eq. (28) times a volume,
/// and their regularised Biot-Savart velocity is summed by an interchangeable
/// [`BiotSavartSummation`].
#[derive(Debug)]
pub struct MonteCarloBiotSavart {
    summation: Box<dyn BiotSavartSummation>,
    vortices: VortexParticles,
    smoothed: Vec<Vec3>,
    cells: NearestSampleCells,
}

impl Default for MonteCarloBiotSavart {
    fn default() -> Self {
        Self::new(Box::new(DirectSummation::new()))
    }
}

impl MonteCarloBiotSavart {
    /// With the given summation.
    pub fn new(summation: Box<dyn BiotSavartSummation>) -> Self {
        Self {
            summation,
            vortices: VortexParticles::new(),
            smoothed: Vec::new(),
            cells: NearestSampleCells::new(),
        }
    }

    /// The summation's name.
    pub fn summation_name(&self) -> &'static str {
        self.summation.name()
    }

    /// The vortex particles of the last [`build_vortices`](Self::build_vortices).
    pub fn vortices(&self) -> &VortexParticles {
        &self.vortices
    }

    /// Builds one vortex particle at each fluid particle of `samples` (indices, each below
    /// `fluid.len()`), carrying the smoothed loss of Eq. (28) times the volume of Eq. (24),
    /// or, with [`VortexVolume::Cluster`], the loss summed over its nearest-sample cell.
    pub fn build_vortices(
        &mut self,
        fluid: &Fluid,
        nb: &Neighborhood,
        kernel: &CubicSpline,
        loss: &[Vec3],
        samples: &[u32],
        volume: VortexVolume,
    ) -> Result<(), SimError> {
        let n = fluid.len();
        if loss.len() != n || nb.fluid.num_particles() != n {
            return Err(SimError::invalid(
                "vorticity_loss",
                format!("{} values and {} neighbour lists", loss.len(), nb.fluid.num_particles()),
                format!("one per fluid particle ({n})"),
            ));
        }
        if let Some(&bad) = samples.iter().find(|&&k| k as usize >= n) {
            return Err(SimError::invalid(
                "vortex_samples",
                bad,
                format!("particle indices below {n}"),
            ));
        }
        let m = fluid.particle_mass();
        let smooth = |out: &mut Vec<Vec3>, weight: &(dyn Fn(usize) -> Real + Sync)| {
            out.resize(samples.len(), Vec3::zeros());
            out.par_iter_mut().zip(samples.par_iter()).for_each(|(s, &k)| {
                let k = k as usize;
                *s = smoothed_loss_at(k, fluid, nb, kernel, loss) * weight(k);
            });
        };
        match volume {
            VortexVolume::Uniform(v) => smooth(&mut self.smoothed, &|_| v),
            VortexVolume::ParticleVolume(c) => smooth(&mut self.smoothed, &|k| c * (m / fluid.densities[k])),
            VortexVolume::Cluster {
                coefficient,
                mean_volume_m3,
            } => {
                self.cells.assign(&fluid.positions, samples, mean_volume_m3);
                self.cells.cell_strengths(fluid, loss, coefficient, &mut self.smoothed);
            }
        }
        self.vortices.clear();
        for (&k, s) in samples.iter().zip(&self.smoothed) {
            self.vortices.push(fluid.positions[k as usize], *s);
        }
        Ok(())
    }

    /// The Biot-Savart velocity of the vortex particles at every target (Eqs. (26), (27)),
    /// with Rosenhead-Moore core radius `core_radius_m`.
    pub fn velocities(&mut self, targets: &[Vec3], core_radius_m: Real, out: &mut [Vec3]) {
        self.summation.velocities(&self.vortices, targets, core_radius_m, out);
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::{RngExt, SeedableRng};

    fn random_vortices(n: usize, seed: u64) -> VortexParticles {
        let mut rng = rand_pcg::Pcg64::seed_from_u64(seed);
        let mut v = VortexParticles::new();
        for _ in 0..n {
            let p = Vec3::new(rng.random(), rng.random(), rng.random());
            let s = Vec3::new(rng.random(), rng.random(), rng.random()) - Vec3::repeat(0.5);
            v.push(p, s);
        }
        v
    }

    /// The oracle: a plain f64 loop over the unpadded particles.
    fn reference(v: &VortexParticles, t: &Vec3, eps: f64) -> [f64; 3] {
        let mut u = [0.0f64; 3];
        for k in 0..v.len() {
            let x = v.position(k);
            let s = v.strength(k);
            let d = [(t.x - x.x) as f64, (t.y - x.y) as f64, (t.z - x.z) as f64];
            let r2 = d[0] * d[0] + d[1] * d[1] + d[2] * d[2] + eps * eps;
            if r2 == 0.0 {
                continue;
            }
            let inv = 1.0 / (r2 * r2.sqrt());
            let s = [s.x as f64, s.y as f64, s.z as f64];
            u[0] += (s[1] * d[2] - s[2] * d[1]) * inv;
            u[1] += (s[2] * d[0] - s[0] * d[2]) * inv;
            u[2] += (s[0] * d[1] - s[1] * d[0]) * inv;
        }
        u.map(|c| c / (4.0 * std::f64::consts::PI))
    }

    #[test]
    fn padding_keeps_blocks_full_and_contributes_nothing() {
        let v = random_vortices(13, 1);
        assert_eq!(v.len(), 13);
        assert_eq!(v.arrays().x.len(), 16);
        assert!(v.arrays().sx[13..].iter().all(|&s| s == 0.0));
    }

    #[test]
    fn direct_sum_matches_an_f64_oracle() {
        let v = random_vortices(203, 2);
        let mut rng = rand_pcg::Pcg64::seed_from_u64(9);
        let mut targets: Vec<Vec3> = (0..150)
            .map(|_| Vec3::new(rng.random(), rng.random(), rng.random()))
            .collect();
        // Targets on vortex particles: their own contribution must vanish (k != i).
        targets.push(v.position(0));
        targets.push(v.position(200));
        for (eps, build) in [0.0, 0.02, 0.1]
            .into_iter()
            .flat_map(|e| builds().into_iter().map(move |b| (e, b)))
        {
            let mut out = vec![Vec3::zeros(); targets.len()];
            direct_sum(v.arrays(), &targets, eps as Real, &mut out, build);
            for (t, o) in targets.iter().zip(&out) {
                let r = reference(&v, t, eps);
                let scale = r.iter().map(|c| c.abs()).fold(0.0, f64::max).max(1e-3);
                for c in 0..3 {
                    let tol = if cfg!(feature = "f64") { 1e-10 } else { 2e-4 };
                    assert!(
                        (o[c] as f64 - r[c]).abs() < tol * scale,
                        "eps {eps}, {}, component {c}: {} vs {}",
                        build.name(),
                        o[c],
                        r[c]
                    );
                }
            }
        }
    }

    /// Every build this CPU runs.
    fn builds() -> Vec<DirectBuild> {
        let mut b = vec![DirectBuild::Portable];
        b.extend(Avx2::detect().map(DirectBuild::Avx2));
        if !cfg!(feature = "f64") {
            b.extend(Avx512::detect().map(DirectBuild::Avx512));
        }
        b
    }

    #[test]
    fn avx2_and_portable_builds_agree_bit_for_bit() {
        let v = random_vortices(333, 3);
        let mut rng = rand_pcg::Pcg64::seed_from_u64(4);
        let targets: Vec<Vec3> = (0..500)
            .map(|_| Vec3::new(rng.random(), rng.random(), rng.random()))
            .collect();
        let mut a = vec![Vec3::zeros(); targets.len()];
        let mut b = vec![Vec3::zeros(); targets.len()];
        direct_sum(v.arrays(), &targets, 0.02, &mut a, DirectSummation::portable().build());
        direct_sum(
            v.arrays(),
            &targets,
            0.02,
            &mut b,
            DirectSummation::at_most_avx2().build(),
        );
        assert_eq!(a, b);
    }

    /// The AVX-512 build (where this CPU has it) against the portable one: a relative RMS
    /// difference of the velocities below 1e-6 and no velocity more than 1e-5 of the largest
    /// off, for vortex counts whose padded arrays (multiples of 8) leave both remainders of
    /// 16 (0 and 8) and a single block, with and without a core, and with targets on vortices
    /// (whose own term must vanish in both).
    #[test]
    fn every_build_agrees_with_the_portable_one() {
        let mut rng = rand_pcg::Pcg64::seed_from_u64(5);
        for (count, seed) in [(1, 1), (7, 2), (16, 3), (203, 4), (333, 5), (600, 6)] {
            let v = random_vortices(count, seed);
            let mut targets: Vec<Vec3> = (0..300)
                .map(|_| Vec3::new(rng.random(), rng.random(), rng.random()))
                .collect();
            targets.push(v.position(0));
            targets.push(v.position(count - 1));
            for eps in [0.0, 0.02] {
                let mut want = vec![Vec3::zeros(); targets.len()];
                direct_sum(v.arrays(), &targets, eps, &mut want, DirectBuild::Portable);
                let scale = want.iter().fold(0.0 as Real, |m, u| m.max(u.norm()));
                let norm2: f64 = want.iter().map(|u| u.norm_squared() as f64).sum();
                for build in builds() {
                    let mut got = vec![Vec3::zeros(); targets.len()];
                    direct_sum(v.arrays(), &targets, eps, &mut got, build);
                    let err2: f64 = got.iter().zip(&want).map(|(g, w)| (g - w).norm_squared() as f64).sum();
                    let rms = (err2 / norm2.max(1e-30)).sqrt();
                    let worst = got
                        .iter()
                        .zip(&want)
                        .fold(0.0 as Real, |m, (g, w)| m.max((g - w).norm()));
                    assert!(got.iter().all(|u| u.iter().all(|c| c.is_finite())), "{}", build.name());
                    assert!(
                        rms < 1e-6,
                        "{} vortices, eps {eps}, {}: relative RMS {rms:e}",
                        count,
                        build.name()
                    );
                    assert!(
                        worst <= 1e-5 * scale,
                        "{} vortices, eps {eps}, {}: {worst:e} of {scale:e}",
                        count,
                        build.name()
                    );
                }
            }
        }
    }

    #[test]
    fn a_single_blob_gives_the_rosenhead_moore_swirl() {
        // One vortex of strength s along z at the origin: u = s x r / (4 pi (r^2 + eps^2)^(3/2)).
        let mut v = VortexParticles::new();
        v.push(Vec3::zeros(), Vec3::new(0.0, 0.0, 2.0));
        let eps: Real = 0.1;
        let t = [Vec3::new(0.3, 0.0, 0.0)];
        let mut out = [Vec3::zeros()];
        DirectSummation::new().velocities(&v, &t, eps, &mut out);
        let expected = 2.0 * 0.3 / (4.0 * PI * (0.09 + 0.01 as Real).powf(1.5));
        assert!(out[0].x.abs() < 1e-7 && out[0].z.abs() < 1e-7);
        assert!(
            (out[0].y - expected).abs() < 1e-5 * expected,
            "{:?} vs {expected}",
            out[0]
        );
    }
}
