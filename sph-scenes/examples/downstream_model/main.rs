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

/// What the example shows, measured: the registered model runs from scene data, acts (the
/// kinetic energy after `steps` steps of `dam-break` with the drag, and without it, J/kg) and
/// exports its field.
struct DragOutcome {
    steps: u64,
    with_drag_j_kg: f64,
    without_j_kg: f64,
    field_exported: bool,
}

fn run_with_and_without_drag(registry: &MethodRegistry, steps: u64) -> Result<DragOutcome, Box<dyn std::error::Error>> {
    // Selected from scene data exactly like a built-in model.
    let mut scene = builtin_scene("dam-break").ok_or("no dam-break scene")?;
    scene.turbulence = MethodSpec::named("linear_drag");
    scene
        .turbulence
        .params
        .insert("rate_per_s".into(), serde_json::json!(5.0));
    let mut with_drag = build_scene(&scene, registry)?;
    scene.turbulence = MethodSpec::named("none");
    let mut without = build_scene(&scene, registry)?;
    let opts = RunOptions::in_memory(f64::INFINITY, Some(steps));
    let a = run_scene(&mut with_drag, &opts, |_, _| {})?;
    let b = run_scene(&mut without, &opts, |_, _| {})?;
    Ok(DragOutcome {
        steps: a.steps,
        with_drag_j_kg: a.last.kinetic_energy,
        without_j_kg: b.last.kinetic_energy,
        field_exported: with_drag.simulation.fluid.fields.find("drag_work").is_some(),
    })
}

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let registry = registry();
    let out = run_with_and_without_drag(&registry, 60)?;
    println!(
        "linear_drag: kinetic energy after {} steps {:.4e} J/kg (without: {:.4e} J/kg); field drag_work exported: {}",
        out.steps, out.with_drag_j_kg, out.without_j_kg, out.field_exported
    );
    if out.with_drag_j_kg >= out.without_j_kg {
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

/// `cargo test` runs this (the example is built with `test = true`): the downstream model is
/// found by name, acts and exports its field.
#[test]
fn the_registered_model_runs_acts_and_exports_its_field() {
    let out = run_with_and_without_drag(&registry(), 30).unwrap();
    assert_eq!(out.steps, 30);
    assert!(out.field_exported, "drag_work is not exported");
    assert!(
        out.with_drag_j_kg < out.without_j_kg,
        "the drag did not act: {} J/kg with it, {} without",
        out.with_drag_j_kg,
        out.without_j_kg
    );
}
