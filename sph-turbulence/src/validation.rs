//! Small helpers for parameter validation: every error names the key path and the allowed range.

use sph_core::{Real, SimError};

/// `Ok` if `ok`, else [`SimError::invalid`] for `{path}.{field}`.
pub(crate) fn require(
    ok: bool,
    path: &str,
    field: &str,
    value: impl std::fmt::Display,
    allowed: &str,
) -> Result<(), SimError> {
    if ok {
        Ok(())
    } else {
        Err(SimError::invalid(format!("{path}.{field}"), value, allowed))
    }
}

/// A finite value `>= 0`.
pub(crate) fn non_negative(path: &str, field: &str, value: Real) -> Result<(), SimError> {
    require(
        value.is_finite() && value >= 0.0,
        path,
        field,
        value,
        "a finite number >= 0",
    )
}
