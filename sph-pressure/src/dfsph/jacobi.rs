//! The linear system both DFSPH solves share, and its relaxed Jacobi iteration (Bender and
//! Koschier 2017, Algorithms 2 and 3, in the robust form of `docs/methods.md` section 6).
//!
//! Unknown per particle: `kappa_i = rho0 p_i / rho_i^2` (m^2/s^2), the paper's `kappa / rho`
//! made independent of the time step. With rest volumes `V0 = m / rho0`, the pressure
//! acceleration
//!
//! ```text
//! a_i(kappa) = -sum_j V0 (kappa_i + kappa_j) ∇W_ij - sum_b V_b kappa_i ∇W_ib
//! ```
//!
//! is the symmetric SPH pressure force `-sum_j m (p_i / rho_i^2 + p_j / rho_j^2) ∇W_ij` with
//! Akinci's one-sided boundary term `-sum_b rho0 V_b (p_i / rho_i^2) ∇W_ib`
//! (`docs/methods.md` section 3). A velocity change `tau a(kappa)` changes the density rate
//! by `tau (A kappa)_i` with
//!
//! ```text
//! (A kappa)_i = sum_j V0 (a_i - a_j) . ∇W_ij + sum_b V_b a_i . ∇W_ib,
//! ```
//!
//! whose diagonal is `-1 / f_i` (the DFSPH factor). Both solves seek `tau (A kappa)_i = s_i`:
//! the density solve with `tau = dt^2` and `s_i = 1 - rho_adv_i`, the divergence solve with
//! `tau = dt` and `s_i = -max(d(rho_i/rho0)/dt, 0)`. The relaxed Jacobi sweep is
//! `kappa_i <- max(kappa_i - omega (s_i - tau (A kappa)_i) f_i / tau, 0)`, and the error is
//! `mean_i max(tau (A kappa)_i - s_i, 0)`: the compression (or compression rate) left after the
//! pressure acceleration is applied.
//!
//! The sweeps take each particle's own terms out of the pair loop. With
//! `S_i = sum_j V0 ∇W_ij + sum_b V_b ∇W_ib` (the step's gradient sums, constant through both
//! solves),
//!
//! ```text
//! a_i(kappa)  = -(kappa_i S_i + V0 sum_j kappa_j ∇W_ij)
//! (A kappa)_i = a_i . S_i - V0 sum_j a_j . ∇W_ij
//! ```
//!
//! are the same sums regrouped, so that a pair costs a gathered value times its gradient
//! without a difference (the sums agree to rounding, not bit for bit).

use crate::advection::DensityRate;
use crate::iteration::{Relaxation, mean_positive};
use rayon::prelude::*;
use sph_core::reduce::pair_sum;
use sph_core::{Neighborhood, Real, Vec3};

/// Two sums over the same pairs, added lane by lane ([`pair_sum`] of both at once).
#[derive(Clone, Copy, Debug)]
struct Pair([Real; 2]);

impl std::ops::Add for Pair {
    type Output = Self;
    #[inline(always)]
    fn add(self, o: Self) -> Self {
        Pair([self.0[0] + o.0[0], self.0[1] + o.0[1]])
    }
}

impl std::ops::AddAssign for Pair {
    #[inline(always)]
    fn add_assign(&mut self, o: Self) {
        *self = *self + o;
    }
}

/// The geometry of the system: pair lists, Akinci volumes and the rest volume.
#[derive(Clone, Copy, Debug)]
pub(crate) struct KappaOperator<'a> {
    /// Pair lists with cached gradients.
    pub neighbors: &'a Neighborhood,
    /// `S_i = sum_j V0 grad W_ij + sum_b V_b grad W_ib` per particle (1/m), computed once per
    /// step with the factors.
    pub gradient_sums: &'a [Vec3],
    /// The fluid's rest volume `V0` (m^3).
    pub rest_volume: Real,
}

impl KappaOperator<'_> {
    /// `out_i = a_i(kappa)`, the pressure acceleration of the module docs (m/s^2).
    pub fn pressure_accelerations(&self, kappa: &[Real], out: &mut [Vec3]) {
        let nb = self.neighbors;
        let own = self.gradient_sums;
        let v0 = self.rest_volume;
        out.par_iter_mut().enumerate().for_each(|(i, a)| {
            let r = nb.fluid.range(i);
            let (idx, grad) = (&nb.fluid.indices[r.clone()], &nb.fluid.gradients[r]);
            let fluid = pair_sum(idx, grad, Vec3::zeros(), |j, g| g * kappa[j]);
            *a = -(own[i] * kappa[i] + fluid * v0);
        });
    }

    /// `out_i = (A kappa)_i` from the accelerations `a = a(kappa)` (1/s^2).
    pub fn apply(&self, accel: &[Vec3], out: &mut [Real]) {
        let nb = self.neighbors;
        let own = self.gradient_sums;
        let v0 = self.rest_volume;
        out.par_iter_mut().enumerate().for_each(|(i, o)| {
            let r = nb.fluid.range(i);
            let (idx, grad) = (&nb.fluid.indices[r.clone()], &nb.fluid.gradients[r]);
            let fluid = pair_sum(idx, grad, 0.0, |j, g| accel[j].dot(g));
            *o = accel[i].dot(&own[i]) - v0 * fluid;
        });
    }
}

/// The density solve's source `s_i = 1 - (rho_i / rho0 + dt D_i(v*))`, measured in the first
/// evaluation's pass over the pairs instead of a pass of its own.
#[derive(Clone, Copy, Debug)]
pub(crate) struct DensitySource<'a> {
    /// The density rate `D_i` of the predicted velocities `v*`.
    pub rate: DensityRate<'a>,
    /// The summation densities `rho_i` (kg/m^3).
    pub densities: &'a [Real],
    /// The rest density `rho0` (kg/m^3).
    pub rest_density: Real,
    /// The time step (s).
    pub dt: Real,
}

impl KappaOperator<'_> {
    /// [`KappaOperator::apply`], and in the same pass over the pairs the source of `src` into
    /// `source` (the sums are those of [`DensityRate::at`], term for term and in the order of
    /// [`pair_sum`]).
    pub fn apply_measuring_source(
        &self,
        accel: &[Vec3],
        out: &mut [Real],
        src: &DensitySource<'_>,
        source: &mut [Real],
    ) {
        let nb = self.neighbors;
        let own = self.gradient_sums;
        let v0 = self.rest_volume;
        let v = src.rate.velocities;
        let (rho, rho0, dt) = (src.densities, src.rest_density, src.dt);
        out.par_iter_mut()
            .zip(source.par_iter_mut())
            .enumerate()
            .for_each(|(i, (o, s))| {
                let (ai, vi) = (accel[i], v[i]);
                let r = nb.fluid.range(i);
                let (idx, grad) = (&nb.fluid.indices[r.clone()], &nb.fluid.gradients[r]);
                let [fluid, fluid_rate] = pair_sum(idx, grad, Pair([0.0; 2]), |j, g| {
                    Pair([accel[j].dot(g), (vi - v[j]).dot(g)])
                })
                .0;
                *o = ai.dot(&own[i]) - v0 * fluid;
                *s = 1.0 - (rho[i] / rho0 + dt * (v0 * fluid_rate + src.rate.boundary_term(i)));
            });
    }
}

/// One DFSPH solve in progress: the system, its right-hand side, and the buffers it works in.
#[derive(Debug)]
pub(crate) struct KappaSolve<'a> {
    /// The operator.
    pub op: KappaOperator<'a>,
    /// The right-hand side `s_i`.
    pub source: &'a mut [Real],
    /// When set, `source` is not yet filled: the first evaluation measures it (and clears this).
    pub pending_source: Option<DensitySource<'a>>,
    /// The DFSPH factors `f_i`.
    pub factors: &'a [Real],
    /// `dt^2` (density solve) or `dt` (divergence solve).
    pub tau: Real,
    /// The Jacobi relaxation omega.
    pub relaxation: Real,
    /// The unknowns (warm start in, solution out).
    pub kappa: &'a mut [Real],
    /// `a(kappa)` of the last evaluation.
    pub accel: &'a mut [Vec3],
    /// `(A kappa)` of the last evaluation.
    pub a_kappa: &'a mut [Real],
}

impl Relaxation for KappaSolve<'_> {
    fn evaluate(&mut self) -> f64 {
        self.op.pressure_accelerations(self.kappa, self.accel);
        match self.pending_source.take() {
            Some(src) => self
                .op
                .apply_measuring_source(self.accel, self.a_kappa, &src, self.source),
            None => self.op.apply(self.accel, self.a_kappa),
        }
        let (tau, a_kappa, source) = (self.tau, &*self.a_kappa, &*self.source);
        mean_positive(a_kappa.len(), |i| tau * a_kappa[i] - source[i])
    }

    fn update(&mut self) {
        let (tau, omega) = (self.tau, self.relaxation);
        let (a_kappa, source, factors) = (&*self.a_kappa, &*self.source, self.factors);
        self.kappa.par_iter_mut().enumerate().for_each(|(i, k)| {
            let residual = source[i] - tau * a_kappa[i];
            *k = (*k - omega * residual * factors[i] / tau).max(0.0);
        });
    }
}
