//! Per-step diagnostics, exactly the columns of `metrics.csv` (`docs/architecture.md` section 8,
//! `docs/methods.md` section 12).

use crate::real::{Real, Vec3};
use crate::reduce::{max_f64, sum_many_f64};
use std::fmt::Write as _;

/// One row of `metrics.csv`.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct StepMetrics {
    /// Step number (1 for the first completed step).
    pub step: u64,
    /// Simulated time at the end of the step (s).
    pub time: f64,
    /// The step's dt (s).
    pub dt: f64,
    /// Fluid particles at the end of the step.
    pub fluid_particles: usize,
    /// Mean 0.5 |v|^2 (J/kg).
    pub kinetic_energy: f64,
    /// Mean |g| (height above the floor) (J/kg).
    pub potential_energy: f64,
    /// kinetic + potential (J/kg).
    pub total_energy: f64,
    /// kinetic / total (fraction; Table 1's eps_k).
    pub kinetic_fraction: f64,
    /// Mean |curl v| (1/s).
    pub vorticity_mean: f64,
    /// Mean of max(rho - rho0, 0) / rho0 (%).
    pub density_error_avg_percent: f64,
    /// Max of max(rho - rho0, 0) / rho0 (%).
    pub density_error_max_percent: f64,
    /// Pressure (density) solve iterations.
    pub pressure_iterations: u32,
    /// Divergence solve iterations.
    pub divergence_iterations: u32,
    /// Wall time of the step (ms).
    pub step_ms: f64,
}

impl StepMetrics {
    /// The CSV header, exactly as `docs/architecture.md` section 8 defines it.
    pub const CSV_HEADER: &'static str = "step,time,dt,fluid_particles,kinetic_energy,potential_energy,total_energy,kinetic_fraction,vorticity_mean,density_error_avg_percent,density_error_max_percent,pressure_iterations,divergence_iterations,step_ms";

    /// The row as CSV (no newline).
    pub fn csv_row(&self) -> String {
        let mut s = String::with_capacity(200);
        let _ = write!(
            s,
            "{},{:.9e},{:.9e},{},{:.9e},{:.9e},{:.9e},{:.9e},{:.9e},{:.9e},{:.9e},{},{},{:.4}",
            self.step,
            self.time,
            self.dt,
            self.fluid_particles,
            self.kinetic_energy,
            self.potential_energy,
            self.total_energy,
            self.kinetic_fraction,
            self.vorticity_mean,
            self.density_error_avg_percent,
            self.density_error_max_percent,
            self.pressure_iterations,
            self.divergence_iterations,
            self.step_ms
        );
        s
    }

    /// Whether every number is finite.
    pub fn is_finite(&self) -> bool {
        [
            self.time,
            self.dt,
            self.kinetic_energy,
            self.potential_energy,
            self.total_energy,
            self.kinetic_fraction,
            self.vorticity_mean,
            self.density_error_avg_percent,
            self.density_error_max_percent,
        ]
        .iter()
        .all(|v| v.is_finite())
    }
}

/// Energies and errors of a state: `[kinetic, potential, |vorticity|, compression %]` means
/// and the max compression (%). Deterministic for any thread count; accumulated in f64.
pub(crate) fn state_measures(
    velocities: &[Vec3],
    positions: &[Vec3],
    vorticity: &[Vec3],
    densities: &[Real],
    rest_density: Real,
    gravity: Vec3,
    floor_height_m: Real,
) -> ([f64; 4], f64) {
    let n = velocities.len();
    let g = gravity.norm() as f64;
    let up = if g > 0.0 { -gravity.normalize() } else { Vec3::y() };
    let rho0 = rest_density as f64;
    let sums = sum_many_f64::<4, _>(n, |i| {
        let v = velocities[i];
        let height = (up.dot(&positions[i]) - floor_height_m) as f64;
        let compression = ((densities[i] as f64 - rho0).max(0.0)) / rho0;
        [
            0.5 * (v.norm_squared() as f64),
            g * height,
            vorticity[i].norm() as f64,
            compression * 100.0,
        ]
    });
    let max = max_f64(n, |i| ((densities[i] as f64 - rho0).max(0.0)) / rho0 * 100.0);
    let inv = if n > 0 { 1.0 / n as f64 } else { 0.0 };
    ([sums[0] * inv, sums[1] * inv, sums[2] * inv, sums[3] * inv], max)
}
