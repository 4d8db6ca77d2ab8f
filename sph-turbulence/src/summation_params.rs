//! The JSON block `summation` of MCVSPH and the full Biot-Savart baseline: which
//! [`BiotSavartSummation`] evaluates Eq. (26), the exact [`DirectSummation`], the
//! target-clustered [`LocalExpansionSummation`], the Barnes-Hut tree code
//! [`BarnesHutSummation`], or [`AutoSummation`], which takes each where it was measured
//! fastest: the direct sum for tiny vortex sets, the local expansions for up to some
//! thousands, the tree above.
//!
//! ```json
//! "summation": {"method": "auto", "opening_angle": 0.7, "leaf_size": 32,
//!               "local_opening_angle": 0.6, "box_size": 128, "two_level_from_targets": 120000,
//!               "local_from_vortices": 200, "tree_from_vortices": 16000}
//! ```

use crate::biot_savart::{BiotSavartSummation, DirectSummation, VortexParticles};
use crate::local_expansion::{DEFAULT_BOX_SIZE, DEFAULT_TWO_LEVEL_FROM_TARGETS, LocalExpansionSummation};
use crate::tree_summation::BarnesHutSummation;
use serde::{Deserialize, Serialize};
use sph_core::{Real, SimError, Vec3};

/// Which summation evaluates the Biot-Savart sum.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum SummationMethod {
    /// The exact `O(targets x vortices)` sum.
    Direct,
    /// The target-clustered local expansions, `O(boxes x vortices)` plus the near field,
    /// within about 0.5 % (relative RMS) of the exact sum at the default opening angle.
    Local,
    /// The Barnes-Hut tree code, `O(targets log vortices)`, within about 1 % (relative RMS)
    /// of the exact sum at the default opening angle.
    Tree,
    /// The direct sum below `local_from_vortices` vortex particles, the local expansions
    /// below `tree_from_vortices`, the tree from there on.
    #[default]
    Auto,
}

/// The JSON block `summation` (every key optional; unknown keys are errors).
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct SummationParams {
    /// `direct`, `local`, `tree` or `auto` (default).
    pub method: SummationMethod,
    /// The tree's opening angle `theta` (dimensionless, in (0, 1]). Default 0.7: relative RMS
    /// error of the velocities against the direct sum 2e-3 to 5e-3 on random zero-mean
    /// strengths (the hardest sets measured), below 1e-3 on clustered sets, a Lamb-Oseen tube
    /// and a thin ring (`tests/fast_biot_savart.rs`).
    pub opening_angle: Real,
    /// The most vortex particles in a tree leaf (1 to 4096). Default 32.
    pub leaf_size: usize,
    /// The local expansions' opening angle (dimensionless, in (0, 1]). Default 0.6: relative
    /// RMS error about 4e-3 on random zero-mean strengths from 50 to 40 000 vortices
    /// (`tests/fast_biot_savart.rs`); 0.7 gives about 7.5e-3.
    pub local_opening_angle: Real,
    /// The most targets in a box of the local expansions (1 to 4096). Default 128.
    pub box_size: usize,
    /// The fewest targets (fluid particles) for which the local expansions work in two
    /// levels (at least 1): units of 16 boxes take the vortices far from them once, and
    /// their boxes see only the others. Default 120 000: on jittered lattices with vortices
    /// at 1 % to 20 % of the targets, the two levels took 0.98 to 1.11 of one level's time up
    /// to 59 319 targets, 0.85 to 0.93 at 148 877, 0.62 to 0.80 at 300 763 and about 0.4 at a
    /// million (`docs/methods.md` section 10.4).
    pub two_level_from_targets: usize,
    /// With `auto`: the fewest vortex particles summed by the local expansions (at least 1).
    /// Default 200: at 59 319 targets, 150 vortices took 1.77 ms direct and 1.94 ms by the
    /// local expansions, 593 vortices 6.4 and 3.3 ms (one run on 2 cores, `docs/methods.md`
    /// section 10.4; runs put the crossover between 100 and 200).
    pub local_from_vortices: usize,
    /// With `auto`: the fewest vortex particles summed by the tree (at least
    /// `local_from_vortices`). Default 16 000: at 59 319 targets, 12 000 vortices took 31 ms
    /// by the local expansions and 35 ms by the tree, 24 000 vortices 60 and 56 ms (one run on
    /// 2 cores; runs put the crossover between 14 000 and 22 000).
    pub tree_from_vortices: usize,
}

impl Default for SummationParams {
    fn default() -> Self {
        Self {
            method: SummationMethod::Auto,
            opening_angle: BarnesHutSummation::DEFAULT_OPENING_ANGLE,
            leaf_size: BarnesHutSummation::DEFAULT_LEAF_SIZE,
            local_opening_angle: LocalExpansionSummation::DEFAULT_OPENING_ANGLE,
            box_size: DEFAULT_BOX_SIZE,
            two_level_from_targets: DEFAULT_TWO_LEVEL_FROM_TARGETS,
            local_from_vortices: 200,
            tree_from_vortices: 16_000,
        }
    }
}

impl SummationParams {
    /// The JSON key of the block.
    pub const KEY: &'static str = "summation";

    /// Checks every value; errors name `{path}.{field}` and the allowed range.
    pub fn validate(&self, path: &str) -> Result<(), SimError> {
        self.tree(path)?;
        self.local(path)?;
        if self.two_level_from_targets == 0 {
            return Err(SimError::invalid(
                format!("{path}.two_level_from_targets"),
                self.two_level_from_targets,
                "at least 1 target",
            ));
        }
        if self.local_from_vortices == 0 {
            return Err(SimError::invalid(
                format!("{path}.local_from_vortices"),
                self.local_from_vortices,
                "at least 1 vortex particle",
            ));
        }
        if self.tree_from_vortices < self.local_from_vortices {
            return Err(SimError::invalid(
                format!("{path}.tree_from_vortices"),
                self.tree_from_vortices,
                format!("at least local_from_vortices ({})", self.local_from_vortices),
            ));
        }
        Ok(())
    }

    /// The summation these parameters choose; errors as [`validate`](Self::validate).
    pub fn build(&self, path: &str) -> Result<Box<dyn BiotSavartSummation>, SimError> {
        self.validate(path)?;
        let (tree, local) = (self.tree(path)?, self.local(path)?);
        Ok(match self.method {
            SummationMethod::Direct => Box::new(DirectSummation::new()),
            SummationMethod::Local => Box::new(local),
            SummationMethod::Tree => Box::new(tree),
            SummationMethod::Auto => Box::new(AutoSummation {
                direct: DirectSummation::new(),
                local,
                tree,
                local_from_vortices: self.local_from_vortices,
                tree_from_vortices: self.tree_from_vortices,
            }),
        })
    }

    fn local(&self, path: &str) -> Result<LocalExpansionSummation, SimError> {
        let local = LocalExpansionSummation::new(self.local_opening_angle, self.box_size).map_err(|e| match e {
            SimError::InvalidConfig { field, value, allowed } => SimError::InvalidConfig {
                field: format!(
                    "{path}.{}",
                    if field == "opening_angle" {
                        "local_opening_angle"
                    } else {
                        field.as_str()
                    }
                ),
                value,
                allowed,
            },
            other => other,
        })?;
        Ok(local.with_two_levels_from(self.two_level_from_targets))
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

/// The direct sum below `local_from_vortices` vortex particles, the local expansions below
/// `tree_from_vortices`, the tree code from there on: the choice depends on the vortex count
/// alone, so it is the same for any thread count.
#[derive(Clone, Debug)]
pub struct AutoSummation {
    direct: DirectSummation,
    local: LocalExpansionSummation,
    tree: BarnesHutSummation,
    local_from_vortices: usize,
    tree_from_vortices: usize,
}

impl AutoSummation {
    /// The summation for `vortex_count` vortex particles: `direct`, `local` or `tree`.
    pub fn method_for(&self, vortex_count: usize) -> SummationMethod {
        if vortex_count >= self.tree_from_vortices {
            SummationMethod::Tree
        } else if vortex_count >= self.local_from_vortices {
            SummationMethod::Local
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
            SummationMethod::Local => self.local.velocities(vortices, targets, core_radius_m, out),
            _ => self.direct.velocities(vortices, targets, core_radius_m, out),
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
                    tree_from_vortices: 50,
                    ..Default::default()
                },
                "mcvsph.summation.tree_from_vortices",
            ),
            (
                SummationParams {
                    local_from_vortices: 0,
                    ..Default::default()
                },
                "mcvsph.summation.local_from_vortices",
            ),
            (
                SummationParams {
                    local_opening_angle: 0.0,
                    ..Default::default()
                },
                "mcvsph.summation.local_opening_angle",
            ),
            (
                SummationParams {
                    box_size: 0,
                    ..Default::default()
                },
                "mcvsph.summation.box_size",
            ),
            (
                SummationParams {
                    two_level_from_targets: 0,
                    ..Default::default()
                },
                "mcvsph.summation.two_level_from_targets",
            ),
        ] {
            let err = bad.build("mcvsph.summation").unwrap_err().to_string();
            assert!(err.contains(key), "{err}");
        }
    }

    /// `auto` is the direct sum, bit for bit, below `local_from_vortices`, the local
    /// expansions below `tree_from_vortices` and the tree from there on.
    #[test]
    fn auto_takes_direct_local_and_tree_by_the_vortex_count() {
        let params = SummationParams {
            local_from_vortices: 40,
            tree_from_vortices: 100,
            ..Default::default()
        };
        let mut auto = params.build("s").unwrap();
        let targets: Vec<Vec3> = (0..300)
            .map(|i| {
                let f = i as Real;
                Vec3::new((f * 0.37).sin(), (f * 0.53).cos(), (f * 0.11).sin()) * 0.5
            })
            .collect();
        for count in [39, 40, 99, 100] {
            let mut vortices = VortexParticles::new();
            for (k, t) in targets.iter().take(count).enumerate() {
                let f = k as Real;
                vortices.push(*t, Vec3::new(f.sin(), f.cos(), 0.3) * 1e-3);
            }
            let mut got = vec![Vec3::zeros(); targets.len()];
            let mut want = got.clone();
            auto.velocities(&vortices, &targets, 0.01, &mut got);
            let mut expected: Box<dyn BiotSavartSummation> = match count {
                ..40 => Box::new(DirectSummation::new()),
                40..100 => Box::new(LocalExpansionSummation::default()),
                _ => Box::new(BarnesHutSummation::default()),
            };
            expected.velocities(&vortices, &targets, 0.01, &mut want);
            assert_eq!(got, want, "{count} vortices");
        }
    }
}
