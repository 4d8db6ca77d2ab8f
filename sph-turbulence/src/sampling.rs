//! MCVSPH's pre-sampling (Alg. 2, line 1 of Ye et al., CGF 2024; `docs/methods.md`
//! section 10): a fixed random subset of the fluid particles carries the vortex particles for
//! the whole run. Its size and seed are the JSON block `sampling` of MCVSPH's parameters
//! ([`VortexSamplingParams`]).
//!
//! The subset is stored on the fluid as the scalar field `vortex_sample` (1 for a sample,
//! 0 otherwise), so that it follows every reorder and removal like any other particle
//! state, and exporters show it. The list of sample indices is rebuilt from the field when
//! the particle count changed or a sample's stable id no longer sits at its index (a
//! reorder); a sample whose particle left the simulation is replaced by a fresh uniform
//! draw from the same generator.

use crate::validation::require;
use rand::{RngExt, SeedableRng};
use rand_pcg::Pcg64;
use serde::{Deserialize, Serialize};
use sph_core::{FieldId, Fluid, Real, SimError, StateReader, StateWriter};

/// The name of the field that marks the samples.
pub const VORTEX_SAMPLE_FIELD: &str = "vortex_sample";

/// The pre-sampling of MCVSPH (Alg. 2, line 1; the `N` of Eqs. (24) and (27) of Ye et al.,
/// CGF 2024) and what each sample's vortex particle carries: the JSON block `sampling`,
/// `{"fraction": 0.01, "samples": null, "seed": null, "strength": "smoothed"}` by default.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct VortexSamplingParams {
    /// The sample fraction `N / N_f` (fraction, in (0, 1]). Default 0.01: the paper's
    /// "N 1 %" in every scene of its Section 5 (the authors' code uses 0.1 %).
    pub fraction: Real,
    /// An absolute number of samples `N` (at least 1); when set it overrides `fraction`.
    /// Default `None`.
    pub samples: Option<usize>,
    /// The seed of the pre-sampling. Default `None`: the scene's seed
    /// (`InitContext::seed`), so that a run's `--seed` also changes the subset while one
    /// scene and seed always give the same subset.
    pub seed: Option<u64>,
    /// What a sample's vortex particle carries. Default `smoothed`, the paper's.
    pub strength: SampleStrength,
}

/// The strength of a sample's vortex particle (`docs/methods.md` sections 10.3 and 10.4).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum SampleStrength {
    /// Ye et al.'s Monte Carlo estimator: the loss smoothed over the sample's kernel support
    /// (Eq. (28)) times the Monte Carlo volume `c V0 N_f / N` (Eqs. (24), (27)).
    #[default]
    Smoothed,
    /// `c` times the loss summed over the fluid particles nearer to this sample than to any
    /// other ([`crate::clustering`]): every particle's loss counted once, so the loss's
    /// small-scale noise cancels inside each cell, at the price of a short-range bias (a
    /// cell's vorticity sits at its sample); the core radius default is then the radius of
    /// the mean cell's volume `V0 N_f / N` for every `c`. Not in the paper.
    Cluster,
}

impl Default for VortexSamplingParams {
    fn default() -> Self {
        Self {
            fraction: 0.01,
            samples: None,
            seed: None,
            strength: SampleStrength::Smoothed,
        }
    }
}

impl VortexSamplingParams {
    /// The block's key in MCVSPH's parameters.
    pub const KEY: &'static str = "sampling";

    /// Checks every value; `path` is the block's own key path (`turbulence.sampling`), and
    /// errors name `{path}.{field}` and the allowed range.
    pub fn validate(&self, path: &str) -> Result<(), SimError> {
        let f = self.fraction;
        require(
            f.is_finite() && f > 0.0 && f <= 1.0,
            path,
            "fraction",
            f,
            "a fraction in (0, 1]",
        )?;
        if let Some(n) = self.samples {
            require(n >= 1, path, "samples", n, "at least 1 sample")?;
        }
        Ok(())
    }

    /// The number of samples `N` for `fluid_particles` particles: `samples`, or
    /// `fraction x N_f` rounded, at least 1, at most `N_f`.
    pub fn sample_count(&self, fluid_particles: usize) -> usize {
        let n = self
            .samples
            .unwrap_or_else(|| (self.fraction as f64 * fluid_particles as f64).round() as usize);
        n.max(1).min(fluid_particles)
    }
}

/// A fixed random subset of fluid particles that follows its particles.
#[derive(Clone, Debug)]
pub struct VortexSampleSet {
    rng: Pcg64,
    target: usize,
    field: Option<FieldId>,
    indices: Vec<u32>,
    ids: Vec<u32>,
    seen_len: usize,
    replaced_last: usize,
    replaced_total: u64,
}

impl VortexSampleSet {
    /// A set that will draw from a PCG-64 generator seeded with `seed`.
    pub fn new(seed: u64) -> Self {
        Self {
            rng: Pcg64::seed_from_u64(seed),
            target: 0,
            field: None,
            indices: Vec::new(),
            ids: Vec::new(),
            seen_len: 0,
            replaced_last: 0,
            replaced_total: 0,
        }
    }

    /// Registers the `vortex_sample` field on `fluid` and draws `count` distinct particles
    /// uniformly (all of them if `count >= fluid.len()`), by Floyd's algorithm: exactly
    /// `count` draws, every subset equally likely.
    pub fn draw(&mut self, fluid: &mut Fluid, count: usize) -> Result<(), SimError> {
        let field = fluid.register_scalar_field(VORTEX_SAMPLE_FIELD)?;
        self.field = Some(field);
        let n = fluid.len();
        self.target = count;
        let want = count.min(n);
        let flags = fluid.fields.scalar_mut(field);
        flags.fill(0.0);
        for j in (n - want)..n {
            let t = self.rng.random_range(0..=j as u64) as usize;
            if flags[t] > 0.5 {
                flags[j] = 1.0;
            } else {
                flags[t] = 1.0;
            }
        }
        self.rebuild(fluid, field);
        Ok(())
    }

    /// Sets the number of samples the set keeps from the next [`sync`](Self::sync) on: with
    /// fewer, it draws more uniformly among the particles that are not samples (emitted ones
    /// included); with more, it keeps them (a sample is never dropped while its particle is in
    /// the fluid). MCVSPH sets `fraction x N_f` ([`VortexSamplingParams::sample_count`]) before
    /// every sync, so that a fluid growing through emitters keeps its sampling density.
    pub fn set_target(&mut self, count: usize) {
        self.target = count;
    }

    /// The index list, current for the fluid's order and size; samples lost since the last
    /// call are replaced first, up to the target count. Fails if [`draw`](Self::draw) never
    /// ran.
    pub fn sync(&mut self, fluid: &mut Fluid) -> Result<&[u32], SimError> {
        let Some(field) = self.field else {
            return Err(SimError::invalid(
                "vortex_sample",
                "not drawn",
                "the model's init must run before its first step",
            ));
        };
        self.replaced_last = 0;
        let n = fluid.len();
        let unchanged = n == self.seen_len
            && self.indices.len() >= self.target.min(n)
            && self
                .indices
                .iter()
                .zip(&self.ids)
                .all(|(&i, &id)| fluid.ids[i as usize] == id);
        if unchanged {
            return Ok(&self.indices);
        }
        let have = fluid.fields.scalar(field).iter().filter(|&&s| s > 0.5).count();
        let want = self.target.min(n);
        if have < want {
            let flags = fluid.fields.scalar_mut(field);
            let mut count = have;
            // Rejection: terminates since fewer than n particles are samples.
            while count < want {
                let j = self.rng.random_range(0..n as u64) as usize;
                if flags[j] <= 0.5 {
                    flags[j] = 1.0;
                    count += 1;
                }
            }
            self.replaced_last = want - have;
            self.replaced_total += self.replaced_last as u64;
        }
        self.rebuild(fluid, field);
        Ok(&self.indices)
    }

    fn rebuild(&mut self, fluid: &Fluid, field: FieldId) {
        let flags = fluid.fields.scalar(field);
        self.indices.clear();
        self.indices.extend(
            flags
                .iter()
                .enumerate()
                .filter(|(_, s)| **s > 0.5)
                .map(|(i, _)| i as u32),
        );
        self.ids.clear();
        self.ids.extend(self.indices.iter().map(|&i| fluid.ids[i as usize]));
        self.seen_len = fluid.len();
    }

    /// Writes what a checkpoint needs beyond the `vortex_sample` field (which the fluid
    /// carries): the generator's state, the target count and the replacement counter.
    pub fn save_state(&self, out: &mut StateWriter) -> Result<(), SimError> {
        let rng = serde_json::to_string(&self.rng).map_err(|e| SimError::Checkpoint {
            section: "vortex samples",
            reason: format!("the generator's state: {e}"),
        })?;
        out.str(&rng);
        out.usize(self.target);
        out.u64(self.replaced_total);
        Ok(())
    }

    /// Reads what [`save_state`](Self::save_state) wrote, after [`draw`](Self::draw) and the
    /// restore of the fluid's fields; the next [`sync`](Self::sync) rebuilds the index list
    /// from the restored `vortex_sample` flags without drawing.
    pub fn restore_state(&mut self, state: &mut StateReader<'_>) -> Result<(), SimError> {
        let text = state.string()?;
        self.rng = serde_json::from_str(&text).map_err(|e| SimError::Checkpoint {
            section: "vortex samples",
            reason: format!("the generator's state `{text}`: {e}"),
        })?;
        self.target = state.usize()?;
        self.replaced_total = state.u64()?;
        self.replaced_last = 0;
        // Forces the next sync to rebuild the indices from the restored flags.
        self.seen_len = usize::MAX;
        Ok(())
    }

    /// The samples' particle indices (ascending) as of the last [`sync`](Self::sync) or
    /// [`draw`](Self::draw).
    pub fn indices(&self) -> &[u32] {
        &self.indices
    }

    /// The scalar field [`VORTEX_SAMPLE_FIELD`] that marks the samples (1) among the fluid
    /// particles, once [`draw`](Self::draw) ran. It follows the fluid's reordering, so it is
    /// current at any point of a step, also before [`sync`](Self::sync).
    pub fn field(&self) -> Option<FieldId> {
        self.field
    }

    /// Samples replaced by the last [`sync`](Self::sync).
    pub fn replaced_last(&self) -> usize {
        self.replaced_last
    }

    /// Samples replaced since the draw.
    pub fn replaced_total(&self) -> u64 {
        self.replaced_total
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use sph_core::Vec3;

    fn fluid(n: usize) -> Fluid {
        let mut f = Fluid::new(0.01, 1000.0);
        for i in 0..n {
            f.push(Vec3::new(i as Real, 0.0, 0.0), Vec3::zeros());
        }
        f
    }

    fn sample_ids(s: &VortexSampleSet, f: &Fluid) -> Vec<u32> {
        let mut ids: Vec<u32> = s.indices().iter().map(|&i| f.ids[i as usize]).collect();
        ids.sort_unstable();
        ids
    }

    #[test]
    fn a_raised_target_draws_new_samples_among_the_others_and_a_lowered_one_keeps_them() {
        let mut f = fluid(1000);
        let mut s = VortexSampleSet::new(11);
        s.draw(&mut f, 10).unwrap();
        let first: Vec<u32> = s.indices().to_vec();
        for k in 0..1000 {
            f.push(Vec3::new(10.0 + k as Real, 0.0, 0.0), Vec3::zeros());
        }
        s.set_target(20);
        let now = s.sync(&mut f).unwrap().to_vec();
        assert_eq!(now.len(), 20);
        assert!(first.iter().all(|i| now.contains(i)), "the first samples stay");
        assert_eq!(s.replaced_last(), 10);
        s.set_target(5);
        assert_eq!(s.sync(&mut f).unwrap().len(), 20, "samples are not dropped");
    }

    #[test]
    fn draws_distinct_samples_and_all_when_asked_for_more() {
        let mut f = fluid(1000);
        let mut s = VortexSampleSet::new(5);
        s.draw(&mut f, 100).unwrap();
        assert_eq!(s.indices().len(), 100);
        assert!(s.indices().windows(2).all(|w| w[0] < w[1]));
        let mut all = VortexSampleSet::new(5);
        all.draw(&mut f, 5000).unwrap();
        assert_eq!(all.indices().len(), 1000);
    }

    #[test]
    fn floyd_draw_is_uniform() {
        // Each of 20 particles is drawn with probability 5/20 = 1/4; 4000 draws.
        let mut hits = [0u32; 20];
        for seed in 0..4000 {
            let mut f = fluid(20);
            let mut s = VortexSampleSet::new(seed);
            s.draw(&mut f, 5).unwrap();
            for &i in s.indices() {
                hits[i as usize] += 1;
            }
        }
        // Binomial(4000, 1/4): mean 1000, sd 27.4; 5 sd bounds.
        for (i, &h) in hits.iter().enumerate() {
            assert!((863..=1137).contains(&h), "particle {i} drawn {h} times");
        }
    }

    #[test]
    fn samples_follow_reorders_and_lost_ones_are_replaced() {
        let mut f = fluid(500);
        let mut s = VortexSampleSet::new(11);
        s.draw(&mut f, 50).unwrap();
        let before = sample_ids(&s, &f);
        // Reverse the order: the same particles stay samples.
        let perm: Vec<u32> = (0..500u32).rev().collect();
        f.permute(&perm);
        s.sync(&mut f).unwrap();
        assert_eq!(sample_ids(&s, &f), before);
        assert_eq!(s.replaced_last(), 0);
        // Remove three samples and 100 other particles: three fresh draws keep the count.
        let mut keep = vec![true; f.len()];
        for &i in &s.indices()[..3] {
            keep[i as usize] = false;
        }
        let mut removed_others = 0;
        for (i, k) in keep.iter_mut().enumerate() {
            if *k && removed_others < 100 && !s.indices().contains(&(i as u32)) {
                *k = false;
                removed_others += 1;
            }
        }
        f.retain(&keep);
        s.sync(&mut f).unwrap();
        assert_eq!(s.indices().len(), 50);
        assert_eq!(s.replaced_last(), 3);
        let after = sample_ids(&s, &f);
        let kept = after.iter().filter(|id| before.contains(id)).count();
        assert_eq!(kept, 47);
    }

    #[test]
    fn sampling_defaults_round_trip_and_bad_values_name_their_path() {
        let p = VortexSamplingParams::default();
        assert_eq!((p.fraction, p.samples, p.seed), (0.01, None, None));
        let json = serde_json::to_string(&p).unwrap();
        assert_eq!(serde_json::from_str::<VortexSamplingParams>(&json).unwrap(), p);
        p.validate("turbulence.sampling").unwrap();
        let err = serde_json::from_str::<VortexSamplingParams>(r#"{"sample_fraction": 0.1}"#)
            .unwrap_err()
            .to_string();
        assert!(err.contains("unknown field `sample_fraction`"), "{err}");
        for (bad, key) in [
            (
                VortexSamplingParams {
                    fraction: 1.5,
                    ..Default::default()
                },
                "`turbulence.sampling.fraction`",
            ),
            (
                VortexSamplingParams {
                    fraction: Real::NAN,
                    ..Default::default()
                },
                "`turbulence.sampling.fraction`",
            ),
            (
                VortexSamplingParams {
                    samples: Some(0),
                    ..Default::default()
                },
                "`turbulence.sampling.samples`",
            ),
        ] {
            let err = bad.validate("turbulence.sampling").unwrap_err().to_string();
            assert!(err.contains(key), "{err}");
        }
    }

    #[test]
    fn sample_count_rounds_and_clamps() {
        let p = VortexSamplingParams::default();
        assert_eq!(p.sample_count(59_319), 593);
        assert_eq!(p.sample_count(10), 1);
        assert_eq!(p.sample_count(0), 0);
        let q = VortexSamplingParams {
            samples: Some(1000),
            ..Default::default()
        };
        assert_eq!(q.sample_count(500), 500);
    }

    #[test]
    fn sync_before_draw_is_an_error() {
        let mut f = fluid(10);
        assert!(VortexSampleSet::new(0).sync(&mut f).is_err());
    }
}
