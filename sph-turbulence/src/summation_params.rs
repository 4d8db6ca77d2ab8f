//! The JSON block `summation` of MCVSPH and the full Biot-Savart baseline: which
//! [`BiotSavartSummation`] evaluates Eq. (26), the exact [`DirectSummation`], the Barnes-Hut
//! tree code [`BarnesHutSummation`], or [`AutoSummation`], which takes the direct sum for
//! small vortex sets and the tree above a measured crossover.
//!
//! ```json
//! "summation": {"method": "auto", "opening_angle": 0.7, "leaf_size": 32, "tree_from_vortices": 4096}
//! ```

use crate::biot_savart::{BiotSavartSummation, DirectSummation, VortexParticles};
use crate::tree_summation::BarnesHutSummation;
use serde::{Deserialize, Serialize};
use sph_core::{Real, SimError, Vec3};

/// Which summation evaluates the Biot-Savart sum.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum SummationMethod {
    /// The exact `O(targets x vortices)` sum.
    Direct,
    /// The Barnes-Hut tree code, `O(targets log vortices)`, within about 1 % (relative RMS)
    /// of the exact sum at the default opening angle.
    Tree,
    /// The direct sum below `tree_from_vortices` vortex particles, the tree from there on.
    #[default]
    Auto,
}

/// The JSON block `summation` (every key optional; unknown keys are errors).
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct SummationParams {
    /// `direct`, `tree` or `auto` (default).
    pub method: SummationMethod,
    /// The tree's opening angle `theta` (dimensionless, in (0, 1]). Default 0.7: relative RMS
    /// error of the velocities against the direct sum 2e-3 to 5e-3 on random zero-mean
    /// strengths (the hardest sets measured), below 1e-3 on clustered sets, a Lamb-Oseen tube
    /// and a thin ring (`tests/tree_biot_savart.rs`).
    pub opening_angle: Real,
    /// The most vortex particles in a tree leaf (1 to 4096). Default 32.
    pub leaf_size: usize,
    /// With `auto`: the fewest vortex particles summed by the tree (at least 1). Default
    /// 4096: at 60 000 targets, 2 400 vortices took 68 ms direct and 89 ms by the tree, 6 000
    /// vortices 164 ms and 119 ms (`cargo bench -p sph-turbulence --bench biot_savart`, one
    /// run on 2 cores), so the two cost the same near 3 700.
    pub tree_from_vortices: usize,
}

impl Default for SummationParams {
    fn default() -> Self {
        Self {
            method: SummationMethod::Auto,
            opening_angle: BarnesHutSummation::DEFAULT_OPENING_ANGLE,
            leaf_size: BarnesHutSummation::DEFAULT_LEAF_SIZE,
            tree_from_vortices: 4096,
        }
    }
}

impl SummationParams {
    /// The JSON key of the block.
    pub const KEY: &'static str = "summation";

    /// Checks every value; errors name `{path}.{field}` and the allowed range.
    pub fn validate(&self, path: &str) -> Result<(), SimError> {
        self.tree(path)?;
        if self.tree_from_vortices == 0 {
            return Err(SimError::invalid(
                format!("{path}.tree_from_vortices"),
                self.tree_from_vortices,
                "at least 1 vortex particle",
            ));
        }
        Ok(())
    }

    /// The summation these parameters choose; errors as [`validate`](Self::validate).
    pub fn build(&self, path: &str) -> Result<Box<dyn BiotSavartSummation>, SimError> {
        self.validate(path)?;
        let tree = self.tree(path)?;
        Ok(match self.method {
            SummationMethod::Direct => Box::new(DirectSummation::new()),
            SummationMethod::Tree => Box::new(tree),
            SummationMethod::Auto => Box::new(AutoSummation {
                tree,
                tree_from_vortices: self.tree_from_vortices,
            }),
        })
    }

    fn tree(&self, path: &str) -> Result<BarnesHutSummation, SimError> {
        BarnesHutSummation::new(self.opening_angle, self.leaf_size).map_err(|e| match e {
            SimError::InvalidConfig { field, value, allowed } => SimError::InvalidConfig {
                field: format!("{path}.{field}"),
                value,
                allowed,
            },
            other => other,
        })
    }
}

/// The direct sum below `tree_from_vortices` vortex particles, the tree code from there on:
/// the choice depends on the vortex count alone, so it is the same for any thread count.
#[derive(Clone, Debug)]
pub struct AutoSummation {
    tree: BarnesHutSummation,
    tree_from_vortices: usize,
}

impl AutoSummation {
    /// The summation for `vortex_count` vortex particles: `direct` or `tree`.
    pub fn method_for(&self, vortex_count: usize) -> SummationMethod {
        if vortex_count >= self.tree_from_vortices {
            SummationMethod::Tree
        } else {
            SummationMethod::Direct
        }
    }
}

impl BiotSavartSummation for AutoSummation {
    fn name(&self) -> &'static str {
        "auto"
    }

    fn velocities(&mut self, vortices: &VortexParticles, targets: &[Vec3], core_radius_m: Real, out: &mut [Vec3]) {
        match self.method_for(vortices.len()) {
            SummationMethod::Tree => self.tree.velocities(vortices, targets, core_radius_m, out),
            _ => DirectSummation::new().velocities(vortices, targets, core_radius_m, out),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_block_reads_refuses_and_names_its_keys() {
        let p: SummationParams = serde_json::from_str(r#"{"method": "tree", "opening_angle": 0.5}"#).unwrap();
        assert_eq!(
            (p.method, p.opening_angle, p.leaf_size),
            (SummationMethod::Tree, 0.5, 32)
        );
        assert!(serde_json::from_str::<SummationParams>(r#"{"theta": 0.5}"#).is_err());
        assert!(serde_json::from_str::<SummationParams>(r#"{"method": "fmm"}"#).is_err());
        for (bad, key) in [
            (
                SummationParams {
                    opening_angle: 1.5,
                    ..Default::default()
                },
                "mcvsph.summation.opening_angle",
            ),
            (
                SummationParams {
                    leaf_size: 0,
                    ..Default::default()
                },
                "mcvsph.summation.leaf_size",
            ),
            (
                SummationParams {
                    tree_from_vortices: 0,
                    ..Default::default()
                },
                "mcvsph.summation.tree_from_vortices",
            ),
        ] {
            let err = bad.build("mcvsph.summation").unwrap_err().to_string();
            assert!(err.contains(key), "{err}");
        }
    }

    /// `auto` is the direct sum, bit for bit, below the crossover and the tree above it.
    #[test]
    fn auto_takes_the_direct_sum_for_small_sets_and_the_tree_for_large_ones() {
        let params = SummationParams {
            tree_from_vortices: 100,
            ..Default::default()
        };
        let mut auto = params.build("s").unwrap();
        let mut tree = BarnesHutSummation::default();
        let targets: Vec<Vec3> = (0..300)
            .map(|i| {
                let f = i as Real;
                Vec3::new((f * 0.37).sin(), (f * 0.53).cos(), (f * 0.11).sin()) * 0.5
            })
            .collect();
        for count in [99, 100] {
            let mut vortices = VortexParticles::new();
            for (k, t) in targets.iter().take(count).enumerate() {
                let f = k as Real;
                vortices.push(*t, Vec3::new(f.sin(), f.cos(), 0.3) * 1e-3);
            }
            let mut got = vec![Vec3::zeros(); targets.len()];
            let mut want = got.clone();
            auto.velocities(&vortices, &targets, 0.01, &mut got);
            if count < 100 {
                DirectSummation::new().velocities(&vortices, &targets, 0.01, &mut want);
            } else {
                tree.velocities(&vortices, &targets, 0.01, &mut want);
            }
            assert_eq!(got, want, "{count} vortices");
        }
    }
}
