//! The small subset of `cargo xtask validate` that CI runs: the same cases and measures at a
//! few thousand particles and a few hundred steps, with the looser bounds written next to the
//! strict ones (`validation::hydrostatic::pressure_bound`, `validation::dam_break::bounds`).

use sph_scenes::MethodRegistry;
use sph_scenes::validation::Level;
use sph_scenes::validation::dam_break::run_dam_break;
use sph_scenes::validation::hydrostatic::run_hydrostatic;

fn report(r: &sph_scenes::validation::CaseResult) {
    for c in &r.checks {
        eprintln!(
            "{} / {}: {} = {:.5} (bound {:.5})",
            r.case, r.solver, c.name, c.value, c.bound
        );
    }
    assert!(r.passed(), "{:#?}", r.failures());
}

#[test]
fn hydrostatic_tank_quick() {
    let registry = MethodRegistry::with_builtins();
    for solver in ["dfsph", "iisph", "wcsph"] {
        report(&run_hydrostatic(&registry, solver, Level::Quick, 1.0).unwrap().result);
    }
}

#[test]
fn martin_moyce_dam_break_quick() {
    let registry = MethodRegistry::with_builtins();
    for solver in ["dfsph", "iisph", "wcsph"] {
        report(&run_dam_break(&registry, solver, Level::Quick).unwrap().result);
    }
}
