//! The stopping rule shared by the iterative solves, and their deterministic error average.

use sph_core::Real;
use sph_core::reduce::sum_f64;

/// When an iterative solve stops: as soon as the error of the current iterate is at most
/// `tolerance` and at least `min_iterations` updates were made, or after `max_iterations`
/// updates, whichever comes first.
#[derive(Clone, Copy, Debug, PartialEq)]
pub(crate) struct StopRule {
    /// Updates made at least.
    pub min_iterations: u32,
    /// Updates made at most.
    pub max_iterations: u32,
    /// The error to reach, in the units `evaluate` returns.
    pub tolerance: f64,
}

/// What an iterative solve did.
#[derive(Clone, Copy, Debug, PartialEq)]
pub(crate) struct Outcome {
    /// Updates made.
    pub iterations: u32,
    /// The error of the final iterate (the one the solver applies).
    pub error: f64,
    /// Whether that error met the tolerance.
    pub converged: bool,
}

/// One iterative solve: the residual and error of the current iterate, and one relaxation
/// sweep.
pub(crate) trait Relaxation {
    /// Computes the residual of the current iterate (and everything derived from it, such as
    /// the pressure accelerations) and returns its error.
    fn evaluate(&mut self) -> f64;
    /// One relaxation sweep from the residual of the last evaluation.
    fn update(&mut self);
}

/// Runs `solve` until `rule` says stop. The error is always that of the iterate that is
/// returned: the last call is to [`Relaxation::evaluate`], so the quantities it computed
/// (pressure accelerations) belong to the final pressures. A non-finite error never counts
/// as converged, so a diverging state runs to the limit and is reported, never hidden.
pub(crate) fn iterate(rule: StopRule, solve: &mut impl Relaxation) -> Outcome {
    let mut iterations = 0;
    loop {
        let error = solve.evaluate();
        let converged = error <= rule.tolerance;
        if (converged && iterations >= rule.min_iterations) || iterations >= rule.max_iterations {
            return Outcome {
                iterations,
                error,
                converged,
            };
        }
        solve.update();
        iterations += 1;
    }
}

/// `(1/n) sum_i max(value(i), 0)` in f64, bit-identical for any thread count (0 for n = 0).
/// A NaN value makes the mean NaN (`f64::max` would drop it and report a diverging state as
/// converged).
pub(crate) fn mean_positive(n: usize, value: impl Fn(usize) -> Real + Sync) -> f64 {
    if n == 0 {
        return 0.0;
    }
    let sum = sum_f64(n, |i| {
        let v = value(i) as f64;
        if v > 0.0 || v.is_nan() { v } else { 0.0 }
    });
    sum / n as f64
}

#[cfg(test)]
mod tests {
    use super::*;

    /// An error that shrinks by `factor` per update, counting evaluations.
    struct Geometric {
        error: f64,
        factor: f64,
        evaluations: u32,
    }

    impl Relaxation for Geometric {
        fn evaluate(&mut self) -> f64 {
            self.evaluations += 1;
            self.error
        }
        fn update(&mut self) {
            self.error *= self.factor;
        }
    }

    fn geometric(error: f64, factor: f64) -> Geometric {
        Geometric {
            error,
            factor,
            evaluations: 0,
        }
    }

    #[test]
    fn stops_at_tolerance_after_the_minimum_and_reports_the_last_evaluation() {
        let rule = StopRule {
            min_iterations: 2,
            max_iterations: 100,
            tolerance: 0.1,
        };
        // Error halves per update from 1: 1, 0.5, 0.25, 0.125, 0.0625 -> 4 updates.
        let mut g = geometric(1.0, 0.5);
        let out = iterate(rule, &mut g);
        assert_eq!(out.iterations, 4);
        assert_eq!(out.error, 0.0625);
        assert!(out.converged);
        assert_eq!(g.evaluations, 5);
    }

    #[test]
    fn honours_the_minimum_and_the_limit() {
        let rule = StopRule {
            min_iterations: 2,
            max_iterations: 5,
            tolerance: 0.1,
        };
        let out = iterate(rule, &mut geometric(0.0, 1.0));
        assert_eq!((out.iterations, out.converged), (2, true));
        let out = iterate(rule, &mut geometric(1.0, 1.0));
        assert_eq!((out.iterations, out.converged), (5, false));
        let out = iterate(rule, &mut geometric(f64::NAN, 1.0));
        assert_eq!((out.iterations, out.converged), (5, false));
    }

    #[test]
    fn mean_positive_ignores_expansion() {
        let v = [1.0, -3.0, 2.0, 0.0];
        assert_eq!(mean_positive(4, |i| v[i]), 0.75);
        assert_eq!(mean_positive(0, |_| 1.0), 0.0);
        assert!(mean_positive(4, |i| if i == 2 { Real::NAN } else { 0.0 }).is_nan());
    }
}
