//! The adaptive CFL time step (docs/methods.md section 2), with the explicit-viscosity limit.

/// The explicit viscosity of Eq. (8) is stable for `dt <= VISCOUS_STABILITY_NUMBER d^2 / nu`
/// (a diffusion number). Measured on the hydrostatic tank with nu = 0.01 m^2/s: d = 1 cm
/// grows an instability at dt = 2 ms (number 0.2) and d = 1.4 cm is stable (0.1); 0.1 keeps a
/// margin. The original plan had no such limit (`docs/methods.md` section 2); without it a refined scene with the same
/// viscosity blows up.
pub const VISCOUS_STABILITY_NUMBER: Real = 0.1;

use crate::error::SimError;
use crate::real::Real;

/// CFL condition `dt = cfl * 0.4 * d / u_max`, clamped to `[min_s, max_s]`; a stability limit
/// passed to [`TimeStepConfig::choose`] (viscous, acoustic, growth) is applied after the
/// clamp and may take the step below `min_s`: stability wins over the floor.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct TimeStepConfig {
    /// The CFL factor (fraction; default 0.5).
    pub cfl: Real,
    /// The smallest step (s; default 1e-4).
    pub min_s: Real,
    /// The largest step (s; default 5e-3).
    pub max_s: Real,
    /// The first step (s; default 1e-3), before any velocity is known.
    pub initial_s: Real,
}

impl Default for TimeStepConfig {
    fn default() -> Self {
        Self {
            cfl: 0.5,
            min_s: 1.0e-4,
            max_s: 5.0e-3,
            initial_s: 1.0e-3,
        }
    }
}

impl TimeStepConfig {
    /// Checks the ranges: `0 < cfl <= 1`, `0 < min_s <= max_s`.
    pub fn validate(&self, path: &str) -> Result<(), SimError> {
        if !(self.cfl > 0.0 && self.cfl <= 1.0) {
            return Err(SimError::invalid(format!("{path}.cfl"), self.cfl, "a number in (0, 1]"));
        }
        if !(self.min_s > 0.0 && self.min_s.is_finite()) {
            return Err(SimError::invalid(
                format!("{path}.min_s"),
                self.min_s,
                "a positive number of seconds",
            ));
        }
        if !(self.max_s >= self.min_s && self.max_s.is_finite()) {
            return Err(SimError::invalid(
                format!("{path}.max_s"),
                self.max_s,
                format!("a number of seconds >= min_s ({})", self.min_s),
            ));
        }
        if !(self.initial_s > 0.0 && self.initial_s.is_finite()) {
            return Err(SimError::invalid(
                format!("{path}.initial_s"),
                self.initial_s,
                "a positive number of seconds",
            ));
        }
        Ok(())
    }

    /// The viscous limit `VISCOUS_STABILITY_NUMBER d^2 / nu` (s), `None` without viscosity.
    pub fn viscous_limit(particle_spacing_m: Real, viscosity_m2_s: Real) -> Option<Real> {
        (viscosity_m2_s > 0.0)
            .then(|| VISCOUS_STABILITY_NUMBER * particle_spacing_m * particle_spacing_m / viscosity_m2_s)
    }

    /// `cfl * 0.4 * d / max(u_max, 1e-9)`, clamped to `[min_s, max_s]`, then at most
    /// `extra_limit_s` (even below `min_s`).
    pub fn choose(&self, particle_spacing_m: Real, max_speed_m_s: Real, extra_limit_s: Option<Real>) -> Real {
        let dt = self.cfl * 0.4 * particle_spacing_m / max_speed_m_s.max(1.0e-9);
        let dt = dt.clamp(self.min_s, self.max_s);
        match extra_limit_s {
            Some(limit) => dt.min(limit),
            None => dt,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn cfl_and_bounds() {
        let c = TimeStepConfig::default();
        assert!((c.choose(0.02, 1.0, None) - 0.5 * 0.4 * 0.02).abs() < 1e-9);
        assert_eq!(c.choose(0.02, 0.0, None), c.max_s);
        assert_eq!(c.choose(0.02, 1e6, None), c.min_s);
        assert_eq!(c.choose(0.02, 0.0, Some(1e-3)), 1e-3);
        // A stability limit below the floor wins.
        assert_eq!(c.choose(0.02, 1.0, Some(1e-5)), 1e-5);
        assert!(TimeStepConfig { cfl: 0.0, ..c }.validate("time_step").is_err());
    }
}
