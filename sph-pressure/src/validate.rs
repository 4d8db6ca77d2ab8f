//! Range checks shared by the parameter blocks; every error names the key's full path.

use sph_core::{Real, SimError};

/// A tolerance in percent: finite and positive.
pub(crate) fn tolerance_percent(path: &str, field: &str, value: Real) -> Result<(), SimError> {
    if value > 0.0 && value.is_finite() {
        Ok(())
    } else {
        Err(SimError::invalid(
            format!("{path}.{field}"),
            value,
            "a positive, finite tolerance in percent",
        ))
    }
}

/// An iteration range: `min <= max`, `max >= 1`.
/// The most iterations a solve may be given: a solve that has not converged in a thousand
/// iterations will not in a million, and an unbounded count lets one step run for hours.
pub(crate) const MAX_ITERATIONS: u32 = 1000;

pub(crate) fn iteration_range(
    path: &str,
    min_field: &str,
    min: u32,
    max_field: &str,
    max: u32,
) -> Result<(), SimError> {
    if !(1..=MAX_ITERATIONS).contains(&max) {
        return Err(SimError::invalid(
            format!("{path}.{max_field}"),
            max,
            format!("from 1 to {MAX_ITERATIONS} iterations"),
        ));
    }
    if min > max {
        return Err(SimError::invalid(
            format!("{path}.{min_field}"),
            min,
            format!("at most {max_field} ({max})"),
        ));
    }
    Ok(())
}

/// A fraction in `(lo_open, 1]` (`lo_inclusive` allows the lower end itself).
pub(crate) fn fraction(path: &str, field: &str, value: Real, lo_inclusive: bool) -> Result<(), SimError> {
    let above = if lo_inclusive { value >= 0.0 } else { value > 0.0 };
    if above && value <= 1.0 {
        Ok(())
    } else {
        Err(SimError::invalid(
            format!("{path}.{field}"),
            value,
            if lo_inclusive {
                "a fraction in [0, 1]"
            } else {
                "a fraction in (0, 1]"
            },
        ))
    }
}

/// A positive, finite number with the unit named in `what`.
pub(crate) fn positive(path: &str, field: &str, value: Real, what: &str) -> Result<(), SimError> {
    if value > 0.0 && value.is_finite() {
        Ok(())
    } else {
        Err(SimError::invalid(
            format!("{path}.{field}"),
            value,
            format!("a positive, finite {what}"),
        ))
    }
}
