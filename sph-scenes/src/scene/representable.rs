//! The ranges a scene's scales must stay in for the simulation's arithmetic (in [`Real`],
//! f32 by default) to stay finite: a value that passes the unit checks (positive, finite)
//! can still make a kernel, a particle mass or a squared length overflow to infinity or
//! underflow to zero, and the first step would then report NaN metrics or stop far from the
//! cause. These checks name the key instead.

use crate::error::SceneError;
use sph_core::Real;

/// The highest power of the support radius `h` the SPH sums take: the kernel scales as
/// `h^-3`, its gradient as `h^-4`, the viscosity term as `h^-5`; lengths squared and cubed as
/// `h^2`, `h^3`.
const KERNEL_POWER: i32 = 5;

/// The particle radii (m) for which every power `h^k`, `|k| <= 5`, of the support radius
/// `h = 4 r` is a normal, finite [`Real`]: about 5e-9 to 1e7 m for f32.
pub fn radius_range_m() -> (f64, f64) {
    let tiny = (Real::MIN_POSITIVE as f64).powf(1.0 / KERNEL_POWER as f64);
    let huge = (Real::MAX as f64).powf(1.0 / KERNEL_POWER as f64);
    // h = 4 r; a small margin keeps the bounds themselves inside.
    (1.01 * tiny / 4.0, 0.99 * huge / 4.0)
}

/// Checks `particle_radius_m` against [`radius_range_m`].
pub(super) fn check_radius(r: Real) -> Result<(), SceneError> {
    let (lo, hi) = radius_range_m();
    let v = r as f64;
    if v >= lo && v <= hi {
        Ok(())
    } else {
        Err(SceneError::invalid(
            "particle_radius_m",
            r,
            format!(
                "a radius from {lo:.3e} to {hi:.3e} m (the kernel's powers of the support radius 4 r, up to the \
                 fifth, must be finite, non-zero numbers)"
            ),
        ))
    }
}

/// Checks that `rest_density_kg_m3` gives a particle mass `0.8 rho0 (2 r)^3` that is a
/// normal, finite [`Real`], and that `rho0^2` (in the pressure terms) is finite and non-zero.
pub(super) fn check_rest_density(rho0: Real, r: Real) -> Result<(), SceneError> {
    let (rho, d) = (rho0 as f64, 2.0 * r as f64);
    let mass = 0.8 * rho * d * d * d;
    let (lo, hi) = (Real::MIN_POSITIVE as f64, Real::MAX as f64);
    let ok = |x: f64| x >= lo && x <= hi;
    if ok(mass) && ok(rho * rho) {
        return Ok(());
    }
    // The range of rho0 for which both hold at this radius.
    let volume = 0.8 * d * d * d;
    let min = (lo / volume).max(lo.sqrt());
    let max = (hi / volume).min(hi.sqrt());
    Err(SceneError::invalid(
        "rest_density_kg_m3",
        rho0,
        format!(
            "a density from {min:.3e} to {max:.3e} kg/m^3 at particle_radius_m = {r} m (the particle mass \
             0.8 rho0 (2 r)^3 and rho0^2 must be finite, non-zero numbers)"
        ),
    ))
}

/// Checks that a vector's length squared is finite in [`Real`] (norms and energies square
/// it): every component below about 1.8e19 in f32.
pub(super) fn check_squared_norm(key: &str, v: &[Real; 3], what: &str) -> Result<(), SceneError> {
    let squared: Real = v.iter().map(|c| c * c).sum();
    if squared.is_finite() {
        Ok(())
    } else {
        Err(SceneError::invalid(
            key,
            format!("{v:?}"),
            format!(
                "{what} whose length squared is finite (components of magnitude below {:.3e})",
                (Real::MAX / 3.0).sqrt()
            ),
        ))
    }
}

/// The smallest `time_step.min_s` (s) whose inverse square, in the pressure solvers'
/// `1 / dt^2`, stays a million times below the largest [`Real`] (room for the factors it
/// multiplies): about 5.4e-17 s for f32. (At 9e-20 s, a viscosity's stable step, the first
/// step's velocities overflowed.)
pub fn min_time_step_s() -> f64 {
    1.0e3 / (Real::MAX as f64).sqrt()
}

/// Checks `time_step.min_s` against [`min_time_step_s`] (every step is at least `min_s` but
/// for a stability limit, and `max_s >= min_s`).
pub(super) fn check_min_time_step(min_s: Real) -> Result<(), SceneError> {
    let lo = min_time_step_s();
    if min_s as f64 >= lo {
        Ok(())
    } else {
        Err(SceneError::invalid(
            "time_step.min_s",
            min_s,
            format!("at least {lo:.3e} s (the pressure solvers divide by dt^2, which must be finite)"),
        ))
    }
}

/// Checks that a viscosity (`key`: `viscosity.kinematic_m2_s` or `viscosity.boundary_m2_s`,
/// the step takes the larger) keeps the explicit viscosity's stable step
/// `VISCOUS_STABILITY_NUMBER d^2 / nu` (which the step takes even below `time_step.min_s`)
/// at or above [`min_time_step_s`].
pub(super) fn check_viscosity(key: &str, nu: Real, r: Real) -> Result<(), SceneError> {
    let d = 2.0 * r as f64;
    let max = sph_core::time_step::VISCOUS_STABILITY_NUMBER as f64 * d * d / min_time_step_s();
    if (nu as f64) <= max {
        Ok(())
    } else {
        Err(SceneError::invalid(
            key,
            nu,
            format!(
                "at most {max:.3e} m^2/s at particle_radius_m = {r} m (the viscosity's stable step 0.1 (2 r)^2 / nu \
                 must be at least {:.3e} s, the pressure solvers dividing by dt^2)",
                min_time_step_s()
            ),
        ))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn ranges_hold_the_paper_scales_and_refuse_what_overflows() {
        let (lo, hi) = radius_range_m();
        assert!(lo < 1e-6 && hi > 1e3, "{lo} {hi}");
        assert!(check_radius(0.01).is_ok());
        assert!(check_radius(1e-20).is_err());
        assert!(check_rest_density(1000.0, 0.01).is_ok());
        let e = check_rest_density(1e-45, 0.01).unwrap_err().to_string();
        assert!(e.contains("rest_density_kg_m3") && e.contains("kg/m^3"), "{e}");
        assert!(check_squared_norm("gravity_m_s2", &[0.0, -9.81, 0.0], "an acceleration").is_ok());
        assert!(check_squared_norm("gravity_m_s2", &[0.0, 3e38, 0.0], "an acceleration").is_err());
        assert!(check_min_time_step(1e-4).is_ok() && check_min_time_step(1e-30).is_err());
        let nu = |v: Real| check_viscosity("viscosity.kinematic_m2_s", v, 0.01);
        assert!(nu(1.0).is_ok() && nu(3e38).is_err());
    }
}
