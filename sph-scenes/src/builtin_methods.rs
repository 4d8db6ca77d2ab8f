//! The registry of every pressure solver and turbulence model of the workspace,
//! [`MethodRegistry::with_builtins`]. This module depends on [`crate::registry`], never the
//! other way round: the registry knows no method.

use crate::registry::MethodRegistry;
use sph_core::{NoTurbulence, PressureSolver, TurbulenceModel};

/// Parameters of the `none` model: there are none.
#[derive(Clone, Copy, Debug, Default, serde::Serialize, serde::Deserialize)]
#[serde(deny_unknown_fields)]
pub struct NoParams {}

impl MethodRegistry {
    /// A registry with every method of the workspace; a downstream crate registers its own
    /// on top (`register_turbulence`, `register_pressure`).
    pub fn with_builtins() -> Self {
        let mut r = Self::empty();
        register(&mut r);
        r
    }
}

/// Registers the workspace's methods in `r`.
fn register(r: &mut MethodRegistry) {
    use sph_pressure::{DfsphParams, DfsphSolver, IisphParams, IisphSolver, WcsphParams, WcsphSolver};
    r.register_pressure(
        "dfsph",
        "divergence-free SPH (Bender and Koschier 2017)",
        |p: DfsphParams, path: &str| {
            p.validate(path)?;
            Ok(Box::new(DfsphSolver::new(p)?) as Box<dyn PressureSolver>)
        },
    );
    r.register_pressure(
        "iisph",
        "implicit incompressible SPH (Ihmsen et al. 2014)",
        |p: IisphParams, path: &str| {
            p.validate(path)?;
            Ok(Box::new(IisphSolver::new(p)?) as Box<dyn PressureSolver>)
        },
    );
    r.register_pressure(
        "wcsph",
        "weakly compressible SPH (Becker and Teschner 2007)",
        |p: WcsphParams, path: &str| {
            p.validate(path)?;
            Ok(Box::new(WcsphSolver::new(p)?) as Box<dyn PressureSolver>)
        },
    );
    r.register_turbulence("none", "no turbulence model", |_: NoParams, _: &str| {
        Ok(Box::new(NoTurbulence) as Box<dyn TurbulenceModel>)
    });
    use sph_turbulence::{
        FullBiotSavartModel, FullBiotSavartParams, McvsphModel, McvsphParams, MicropolarModel, MicropolarParams,
        VorticityConfinementModel, VorticityConfinementParams, VorticityRefinementModel, VorticityRefinementParams,
    };
    r.register_turbulence(
        McvsphModel::NAME,
        "Monte Carlo vortical SPH (Ye et al. 2024)",
        |p: McvsphParams, path: &str| {
            p.validate(path)?;
            Ok(Box::new(McvsphModel::new(p)?) as Box<dyn TurbulenceModel>)
        },
    );
    r.register_turbulence(
        FullBiotSavartModel::NAME,
        "MCVSPH's sum with every fluid particle a vortex particle (the paper's costly baseline)",
        |p: FullBiotSavartParams, path: &str| {
            p.validate(path)?;
            Ok(Box::new(FullBiotSavartModel::new(p)?) as Box<dyn TurbulenceModel>)
        },
    );
    r.register_turbulence(
        MicropolarModel::NAME,
        "micropolar SPH (Bender et al. 2019)",
        |p: MicropolarParams, path: &str| {
            p.validate(path)?;
            Ok(Box::new(MicropolarModel::new(p)?) as Box<dyn TurbulenceModel>)
        },
    );
    r.register_turbulence(
        VorticityRefinementModel::NAME,
        "vorticity refinement (Liu et al. 2021)",
        |p: VorticityRefinementParams, path: &str| {
            p.validate(path)?;
            Ok(Box::new(VorticityRefinementModel::new(p)?) as Box<dyn TurbulenceModel>)
        },
    );
    r.register_turbulence(
        VorticityConfinementModel::NAME,
        "vorticity confinement (Fedkiw et al. 2001; Macklin and Mueller 2013)",
        |p: VorticityConfinementParams, path: &str| {
            p.validate(path)?;
            Ok(Box::new(VorticityConfinementModel::new(p)?) as Box<dyn TurbulenceModel>)
        },
    );
}
