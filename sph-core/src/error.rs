//! The error type of the simulation core.

use crate::real::Real;

/// What can go wrong while building or stepping a simulation.
#[derive(Debug, thiserror::Error)]
pub enum SimError {
    /// A particle's state became NaN or infinite.
    #[error(
        "non-finite {quantity} of fluid particle {particle} (id {id}, at {position_m:?} m) at step {step}, \
         t = {time_s} s: the run diverged"
    )]
    NonFinite {
        /// Which quantity went bad first (`velocity` before `position`).
        quantity: &'static str,
        /// The particle's index at that step.
        particle: usize,
        /// The particle's stable id.
        id: u32,
        /// Where it was (m; non-finite when the position went bad).
        position_m: [Real; 3],
        /// The step.
        step: u64,
        /// The simulated time (s).
        time_s: Real,
    },
    /// A fluid particle left every extent the simulation can resolve: a diverging run, or a
    /// scene without a `domain` whose particles fly off.
    #[error(
        "fluid particle {particle} (id {id}) at {position_m:?} m left the resolvable extent (the initial \
         scene grown by {margin_m} m on every side) at step {step}, t = {time_s} s: the run diverged, or the \
         scene needs a domain that removes leaving particles"
    )]
    Escaped {
        /// The particle's index at that step.
        particle: usize,
        /// The particle's stable id.
        id: u32,
        /// Where it was (m).
        position_m: [Real; 3],
        /// How far beyond the initial scene a particle may go (m).
        margin_m: Real,
        /// The step.
        step: u64,
        /// The simulated time (s).
        time_s: Real,
    },
    /// A fluid particle moves faster than anything in the scene can drive it: the run is
    /// exploding ([`crate::SimulationConfig::speed_bound_factor`]).
    #[error(
        "fluid particle {particle} (id {id}) at {position_m:?} m moves at {speed_m_s} m/s, above the \
         scene's bound of {bound_m_s} m/s, at step {step}, t = {time_s} s: the run diverged (a smaller \
         time step, a stricter solver tolerance or another scene set-up may help)"
    )]
    TooFast {
        /// The particle's index at that step.
        particle: usize,
        /// The particle's stable id.
        id: u32,
        /// Where it was (m).
        position_m: [Real; 3],
        /// Its speed (m/s).
        speed_m_s: Real,
        /// The bound (m/s).
        bound_m_s: Real,
        /// The step.
        step: u64,
        /// The simulated time (s).
        time_s: Real,
    },
    /// A checkpoint's state could not be read back.
    #[error("checkpoint section `{section}`: {reason}")]
    Checkpoint {
        /// The section (`fluid`, `simulation`, a solver's or model's name).
        section: &'static str,
        /// What is wrong.
        reason: String,
    },
    /// A solver stopped at its iteration limit and the caller asked for strictness.
    #[error(
        "{solver} {stage} solve stopped at its limit of {iterations} iterations with error {error_percent} % \
         (tolerance {tolerance_percent} %) at step {step}"
    )]
    SolverLimit {
        /// The solver's name.
        solver: &'static str,
        /// `density` or `divergence`.
        stage: &'static str,
        /// Iterations done.
        iterations: u32,
        /// Final error (%).
        error_percent: Real,
        /// The tolerance (%).
        tolerance_percent: Real,
        /// The step.
        step: u64,
    },
    /// A per-particle field name registered again with the other kind (scalar or vector):
    /// two plugins would otherwise read each other's state.
    #[error(
        "per-particle field `{name}` is already registered as a {registered} field; it cannot be \
         registered again as a {requested} field (give one of them another name)"
    )]
    FieldKindConflict {
        /// The field's name.
        name: String,
        /// The kind it has (`scalar` or `vector`).
        registered: &'static str,
        /// The kind asked for.
        requested: &'static str,
    },
    /// A configuration value is out of range.
    #[error("invalid configuration: `{field}` = {value}: {allowed}")]
    InvalidConfig {
        /// The key path of the field.
        field: String,
        /// The value given.
        value: String,
        /// What is allowed.
        allowed: String,
    },
}

impl SimError {
    /// An [`SimError::InvalidConfig`] from its three parts.
    pub fn invalid(field: impl Into<String>, value: impl std::fmt::Display, allowed: impl Into<String>) -> Self {
        Self::InvalidConfig {
            field: field.into(),
            value: value.to_string(),
            allowed: allowed.into(),
        }
    }
}
