//! Adding a vortex method's velocity correction, Eq. (29) of Ye et al. (CGF 2024),
//! `u_i += u_corr_i`, with the optional limiter of the authors' code (`docs/methods.md`
//! section 10, "decisions"). Where in the step and with which sign it is added are the
//! parameters of [`crate::VortexCorrectionParams`] (`stage` is sph-core's
//! [`CorrectionStage`](sph_core::CorrectionStage)).

use rayon::prelude::*;
use sph_core::{Real, Vec3};

/// `velocities[i] += sign * correction[i]`. With `limiter`, a correction whose magnitude
/// exceeds the particle's current speed `|u_i|` is skipped (the authors' code does this).
/// Returns the number of skipped corrections (an integer sum: the same for any thread count).
pub fn add_correction(velocities: &mut [Vec3], correction: &[Vec3], sign: Real, limiter: bool) -> usize {
    velocities
        .par_iter_mut()
        .zip(correction.par_iter())
        .map(|(v, c)| {
            if limiter && c.norm_squared() > v.norm_squared() {
                1usize
            } else {
                *v += c * sign;
                0
            }
        })
        .sum()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn limiter_skips_corrections_larger_than_the_speed() {
        let mut v = vec![Vec3::new(1.0, 0.0, 0.0), Vec3::new(0.1, 0.0, 0.0)];
        let c = vec![Vec3::new(0.0, 0.5, 0.0); 2];
        assert_eq!(add_correction(&mut v, &c, 1.0, true), 1);
        assert_eq!(v[0], Vec3::new(1.0, 0.5, 0.0));
        assert_eq!(v[1], Vec3::new(0.1, 0.0, 0.0));
        assert_eq!(add_correction(&mut v, &c, -1.0, false), 0);
        assert_eq!(v[1], Vec3::new(0.1, -0.5, 0.0));
    }
}
