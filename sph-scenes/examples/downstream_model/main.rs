//! How a downstream crate adds a turbulence model: implement `sph_core::TurbulenceModel`
//! (see `toy_model.rs`), register it by name in a `MethodRegistry`, and select it from a
//! scene file (`{"turbulence": {"type": "linear_drag", "rate_per_s": 5}}`) or from the
//! command line (`--turbulence linear_drag`) through `sph_scenes::cli::main_with_registry`.
//!
//! Run: `cargo run --release -p sph-scenes --example downstream_model` (or with
//! `--no-default-features`, as a crate that depends on sph-scenes without its `cli` feature
//! builds: no clap, plotters or font; then the `sph` program part below is left out).

mod toy_model;

use sph_core::TurbulenceModel;
use sph_scenes::runner::{RunOptions, run_scene};
use sph_scenes::scene::MethodSpec;
use sph_scenes::{MethodRegistry, build_scene, builtin_scene};
use toy_model::{LinearDrag, LinearDragParams};

fn registry() -> MethodRegistry {
    let mut registry = MethodRegistry::with_builtins();
    registry.register_turbulence(
        "linear_drag",
        "toy linear drag (downstream example)",
        |p: LinearDragParams, path: &str| Ok(Box::new(LinearDrag::new(p, path)?) as Box<dyn TurbulenceModel>),
    );
    registry
}

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let registry = registry();
    // Selected from scene data exactly like a built-in model.
    let mut scene = builtin_scene("dam-break").ok_or("no dam-break scene")?;
    scene.turbulence = MethodSpec::named("linear_drag");
    scene
        .turbulence
        .params
        .insert("rate_per_s".into(), serde_json::json!(5.0));
    let mut with_drag = build_scene(&scene, &registry)?;
    scene.turbulence = MethodSpec::named("none");
    let mut without = build_scene(&scene, &registry)?;
    let opts = RunOptions::in_memory(f64::INFINITY, Some(60));
    let a = run_scene(&mut with_drag, &opts, |_, _| {})?;
    let b = run_scene(&mut without, &opts, |_, _| {})?;
    println!(
        "linear_drag: kinetic energy after {} steps {:.4e} J/kg (without: {:.4e} J/kg); field drag_work exported: {}",
        a.steps,
        a.last.kinetic_energy,
        b.last.kinetic_energy,
        with_drag.simulation.fluid.fields.find("drag_work").is_some()
    );
    if a.last.kinetic_energy >= b.last.kinetic_energy {
        return Err("the drag model did not act".into());
    }
    // The same registry drives the whole `sph` program when arguments are given:
    // `cargo run -p sph-scenes --example downstream_model -- run dam-break --turbulence linear_drag`.
    #[cfg(feature = "cli")]
    if std::env::args().len() > 1 {
        return match sph_scenes::cli::main_with_registry(registry) {
            code if code == std::process::ExitCode::SUCCESS => Ok(()),
            _ => Err("sph failed".into()),
        };
    }
    Ok(())
}
