//! The scene fuzzer in `cargo test` (issue #13): a few thousand generated inputs of a fixed
//! seed, none of which may be a defect (a panic, over a second, an error that is not one
//! line naming a key, non-finite metrics without an error), and hand-written regression
//! inputs for every defect the fuzzer found.
//!
//! `SPH_FUZZ_INPUTS=N` runs N generated inputs, `SPH_FUZZ_ONLY=I` input I alone (a panic then
//! shows where it happened), `SPH_FUZZ_SLOWEST=1` lists the slowest.

use rayon::prelude::*;
use sph_scenes::MethodRegistry;
use sph_scenes::scene_fuzz::{FuzzConfig, FuzzHarness, FuzzInputs, OutcomeKind, SeedCorpus, Verdict};
use std::collections::BTreeMap;
use std::time::Instant;

/// Inputs of the generated run (`SPH_FUZZ_INPUTS` overrides).
const INPUTS: u64 = 3000;
/// The run's seed.
const SEED: u64 = 13;

#[test]
fn generated_inputs_are_never_defects() {
    let started = Instant::now();
    let registry = MethodRegistry::with_builtins();
    let inputs = FuzzInputs::new(SeedCorpus::new(&registry), SEED);
    let harness = FuzzHarness::new(registry, FuzzConfig::default());
    let n = std::env::var("SPH_FUZZ_INPUTS")
        .ok()
        .and_then(|v| v.parse().ok())
        .unwrap_or(INPUTS);
    // `SPH_FUZZ_ONLY=I` runs input I alone (its panic, if any, with the location).
    let only: Option<u64> = std::env::var("SPH_FUZZ_ONLY").ok().and_then(|v| v.parse().ok());
    let indices: Vec<u64> = match only {
        Some(i) => vec![i],
        None => (0..n).collect(),
    };
    let results: Vec<_> = indices
        .into_par_iter()
        .map(|i| {
            let input = inputs.input(i);
            let outcome = harness.run(&input.bytes);
            (input, outcome)
        })
        .collect::<Vec<_>>()
        .into_iter()
        // An input over the time limit while others ran beside it runs again alone.
        .map(|(input, outcome)| {
            let outcome = harness.retime(&input.bytes, outcome);
            (input, outcome)
        })
        .collect();
    let mut counts: BTreeMap<OutcomeKind, usize> = BTreeMap::new();
    let mut defects = Vec::new();
    let mut slowest = (0.0, String::new());
    for (input, outcome) in &results {
        *counts.entry(outcome.kind()).or_default() += 1;
        let t = outcome.elapsed.as_secs_f64();
        if t > slowest.0 {
            slowest = (t, format!("input {}: {}", input.index, input.description));
        }
        if outcome.is_defect() {
            defects.push(format!(
                "input {} ({}): {}\n    {}",
                input.index,
                input.kind.label(),
                outcome.summary(),
                input.description
            ));
        }
    }
    eprintln!(
        "{n} inputs in {:.1} s: {counts:?}; slowest {:.3} s ({})",
        started.elapsed().as_secs_f64(),
        slowest.0,
        slowest.1
    );
    if std::env::var("SPH_FUZZ_SLOWEST").is_ok() {
        let mut by_time: Vec<_> = results.iter().collect();
        by_time.sort_by_key(|r| std::cmp::Reverse(r.1.elapsed));
        for (input, outcome) in by_time.iter().take(15) {
            eprintln!("{}: {}\n    {}", input.index, outcome.summary(), input.description);
        }
    }
    assert!(defects.is_empty(), "{} defects:\n{}", defects.len(), defects.join("\n"));
}

/// The harness's verdict on a built-in scene (at a coarse radius) after `patch`.
fn outcome_of(patch: impl Fn(&mut serde_json::Value)) -> sph_scenes::scene_fuzz::FuzzOutcome {
    let mut v = serde_json::to_value(sph_scenes::builtin_scene("hydrostatic").unwrap()).unwrap();
    v["particle_radius_m"] = serde_json::json!(0.02);
    patch(&mut v);
    regression_harness().run(v.to_string().as_bytes())
}

/// The harness of the regression inputs: the default configuration but a time limit of a
/// minute. These tests check what an input's verdict is; they run beside
/// `generated_inputs_are_never_defects`, whose rayon jobs can hold the shared thread pool for
/// seconds, so the one-second limit (which that test applies, re-timing an input over it
/// alone) would make their verdicts depend on the load.
fn regression_harness() -> &'static FuzzHarness {
    static HARNESS: std::sync::OnceLock<FuzzHarness> = std::sync::OnceLock::new();
    HARNESS.get_or_init(|| {
        let config = FuzzConfig {
            time_limit: std::time::Duration::from_secs(60),
            ..FuzzConfig::default()
        };
        FuzzHarness::new(MethodRegistry::with_builtins(), config)
    })
}

/// Asserts that `outcome` is a good rejection whose message names `key` (and holds `also`).
fn assert_rejected(outcome: &sph_scenes::scene_fuzz::FuzzOutcome, key: &str, also: &[&str]) {
    let Verdict::Rejected { error, .. } = &outcome.verdict else {
        panic!("not rejected: {}", outcome.summary());
    };
    assert!(error.contains(&format!("`{key}`")), "{error}");
    for a in also {
        assert!(error.contains(a), "{a:?} not in {error}");
    }
}

// Regression inputs, one per defect the fuzzer found (and the neighbours found with them).

/// A syntax error inside an object, before its next key was read, was reported at the key
/// path `solids[0].shape.?` (a key serde never saw): now at the object, with the position.
#[test]
fn a_syntax_error_inside_an_object_names_the_object() {
    let text = sph_scenes::builtin_scene("hydrostatic").unwrap().to_json();
    let cut = &text[..text.find("\"open_top").unwrap() + 7];
    let outcome = regression_harness().run(cut.as_bytes());
    assert_rejected(&outcome, "solids[0].shape", &["EOF", "line"]);
    let hex = text.replacen("\"floor_height_m\": 0.0", "\"floor_height_m\": 0x10", 1);
    let outcome = regression_harness().run(hex.as_bytes());
    assert_rejected(&outcome, ".", &["line"]);
}

/// An empty key was shown as the key path `` (`at \`\`: unknown field \`\``); keys that are not
/// plain names are now quoted, so the path stays readable and unambiguous.
#[test]
fn an_empty_or_dotted_key_is_shown_quoted() {
    let outcome = outcome_of(|v| v[""] = serde_json::json!(1));
    assert_rejected(&outcome, "\"\"", &["unknown field"]);
    let outcome = outcome_of(|v| v["solids"][0]["shape"]["a.b"] = serde_json::json!(1));
    assert_rejected(&outcome, "solids[0].shape.\"a.b\"", &["unknown field `a.b`"]);
    let text = sph_scenes::builtin_scene("hydrostatic").unwrap().to_json();
    let twice = text.replacen(
        "\"open_top\": true",
        "\"rotation\": {\"x y\": 1, \"x y\": 2}, \"open_top\": true",
        1,
    );
    assert_rejected(
        &regression_harness().run(twice.as_bytes()),
        "solids[0].shape.rotation",
        &["duplicate field `x y`"],
    );
}

/// A key holding DEL (0x7f, a control character JSON leaves unescaped) is shown escaped, as
/// the check of the message now expects too.
#[test]
fn a_key_with_a_del_character_is_shown_escaped() {
    let outcome = outcome_of(|v| v["d\u{7f}main"] = serde_json::json!(1));
    assert_rejected(&outcome, "\"d\\u{7f}main\"", &["unknown field"]);
}

/// A key written with a `\n` escape (a newline in it) made a two-line error (serde quotes the
/// key back); control characters in errors are escaped now, in every scene error.
#[test]
fn a_newline_in_a_key_or_a_value_keeps_the_error_on_one_line() {
    let outcome = outcome_of(|v| v["solids"][0]["shape"]["open\ntop"] = serde_json::json!(true));
    assert_rejected(
        &outcome,
        "solids[0].shape.\"open\\ntop\"",
        &["unknown field `open\\ntop`"],
    );
    let outcome = outcome_of(|v| v["pressure"]["type"] = serde_json::json!("df\nsph"));
    assert_rejected(&outcome, "pressure.type", &["df\\nsph"]);
    let outcome = outcome_of(|v| {
        v["solids"]
            .as_array_mut()
            .unwrap()
            .push(serde_json::json!({"shape": {"type": "mesh", "path": "a\rb.obj"}}));
    });
    assert_rejected(&outcome, "solids[1].shape.path", &["a\\rb.obj"]);
}

/// A solid moving at 1e30 m/s gave infinite vorticity in the first metrics, with no error.
/// Speeds the time step cannot resolve (a kernel support per `time_step.min_s`) are refused.
#[test]
fn speeds_beyond_what_the_time_step_resolves_are_refused_by_key() {
    let outcome = outcome_of(|v| {
        v["solids"][0]["motion"] = serde_json::json!({"type": "translating", "velocity_m_s": [1e30, 0, 0]})
    });
    assert_rejected(&outcome, "solids[0].motion.velocity_m_s", &["m/s", "time_step.min_s"]);
    let outcome = outcome_of(|v| {
        v["solids"][0]["motion"] = serde_json::json!({"type": "rotating", "center_m": [0, 0, 0], "axis": [0, 1, 0], "angular_speed_rad_s": 1e6})
    });
    assert_rejected(&outcome, "solids[0].motion", &["fastest particle"]);
    let outcome = outcome_of(|v| v["fluid_blocks"][0]["velocity_m_s"] = serde_json::json!([0, -1e9, 0]));
    assert_rejected(&outcome, "fluid_blocks[0].velocity_m_s", &["m/s"]);
}

/// A rest density of 1e-45 kg/m^3 (an f32 subnormal) made the particle mass zero and the
/// first metrics NaN, with no error.
#[test]
fn a_rest_density_whose_particle_mass_underflows_is_refused() {
    let outcome = outcome_of(|v| v["rest_density_kg_m3"] = serde_json::json!(1e-45));
    assert_rejected(&outcome, "rest_density_kg_m3", &["kg/m^3"]);
}

/// An emitter centred at -3.5e38 m (infinite in f32) passed validation, and the first step
/// panicked in the neighbour grid (`attempt to subtract with overflow`).
#[test]
fn an_emitter_centre_beyond_f32_is_refused() {
    let outcome = outcome_of(|v| {
        v["emitters"] = serde_json::json!([{"center_m": [0.1, 0.1, -3.5e38], "normal": [1, 0, 0],
                                           "extent_m": [0.1, 0.1], "speed_m_s": 0.5}])
    });
    assert_rejected(&outcome, "emitters[0].center_m", &["finite"]);
}

/// A mesh placed at 3.4e38 m (finite, far from the fluid) panicked while the builder carved
/// the fluid near it (the grid of its particles queried at the fluid, 1e40 cells away); with
/// that fixed, its steps took seconds (the neighbour grid's cells as large as the distance).
/// A solid that never comes within reach of the domain is refused.
#[test]
fn a_solid_far_from_the_domain_is_refused() {
    let far = |translation: f64| {
        outcome_of(move |v| {
            let solids = v["solids"].as_array_mut().unwrap();
            solids.push(
                serde_json::json!({"name": "far", "shape": {"type": "mesh", "path": "builtin:bunny.obj",
                "placement": {"translation_m": [0, 0, translation], "scale": 0.1}}}),
            );
        })
    };
    assert_rejected(&far(3.4028235e38), "solids[1].shape", &["from the domain"]);
    assert_rejected(&far(1e3), "solids[1].shape", &["support radius"]);
    // Just outside the domain (0.42 m) but within a support radius: kept.
    let near = far(0.42 + 0.05);
    assert!(matches!(near.verdict, Verdict::Ran { .. }), "{}", near.summary());
    // A solid moving toward the domain from afar is kept when it can arrive within the run.
    let arriving = outcome_of(|v| {
        v["duration_s"] = serde_json::json!(10.0);
        v["solids"].as_array_mut().unwrap().push(serde_json::json!({"name": "ball", "shape": {"type": "sphere",
            "center_m": [0.16, 0.2, -2.0], "radius_m": 0.05}, "motion": {"type": "translating", "velocity_m_s": [0, 0, 1]}}));
    });
    assert!(
        matches!(arriving.verdict, Verdict::Ran { .. }),
        "{}",
        arriving.summary()
    );
}

/// Errors inside a shape or a motion (serde's internally tagged enums) named the shape or the
/// motion, not the key: `at solids[0].shape: invalid type: string "x", expected an array`.
#[test]
fn errors_inside_shapes_motions_and_methods_name_the_key() {
    let outcome = outcome_of(|v| v["solids"][0]["shape"]["min"] = serde_json::json!("x"));
    assert_rejected(&outcome, "solids[0].shape.min", &["expected an array of length 3"]);
    let outcome = outcome_of(|v| {
        v["solids"][0]["motion"] =
            serde_json::json!({"type": "rotating", "center_m": [0, 0, 0], "axis": "y", "angular_speed_rad_s": 1})
    });
    assert_rejected(&outcome, "solids[0].motion.axis", &[]);
    let outcome = outcome_of(|v| v["solids"][0]["shape"]["colour"] = serde_json::json!("blue"));
    assert_rejected(&outcome, "solids[0].shape.colour", &["unknown field"]);
    let outcome = outcome_of(|v| v["pressure"]["type"] = serde_json::json!(7));
    assert_rejected(&outcome, "pressure.type", &["expected a string"]);
    let text = sph_scenes::builtin_scene("hydrostatic").unwrap().to_json();
    let twice = text.replacen("\"open_top\": true", "\"open_top\": true, \"open_top\": false", 1);
    assert_rejected(
        &regression_harness().run(twice.as_bytes()),
        "solids[0].shape",
        &["duplicate field `open_top`"],
    );
}

/// A block spanning most of f32's range was refused as narrower than two particle spacings
/// (its size overflowed to infinity): it is counted as huge instead.
#[test]
fn a_block_spanning_f32s_range_counts_as_huge() {
    let outcome = outcome_of(|v| {
        v["domain"] = serde_json::json!({"min": [-3.4e38, -3.4e38, -3.4e38], "max": [3.4e38, 3.4e38, 3.4e38]});
        v["fluid_blocks"][0]["min"] = serde_json::json!([-3e38, 0, 0]);
        v["fluid_blocks"][0]["max"] = serde_json::json!([3e38, 0.3, 0.32]);
    });
    assert_rejected(&outcome, "particle_radius_m", &["fluid particles"]);
}

/// A time step of 1e-41 s (subnormal in f32), or a viscosity whose stable step is that short,
/// made the pressure solve divide by zero and the run stop with a NaN velocity, blamed on
/// divergence; an acceleration whose length overflows f32 (3e38 m/s^2) made the potential
/// energy infinite; a radius of 1e-12 m overflows the kernel's powers.
#[test]
fn scales_the_arithmetic_cannot_hold_are_refused_by_key() {
    let outcome = outcome_of(|v| v["time_step"] = serde_json::json!({"min_s": 1e-41, "max_s": 1e-41}));
    assert_rejected(&outcome, "time_step.min_s", &["dt^2"]);
    // The same through the viscous step limit (which may go below `min_s`): 3.4e38 m^2/s.
    let outcome = outcome_of(|v| v["viscosity"]["kinematic_m2_s"] = serde_json::json!(3.4e38));
    assert_rejected(&outcome, "viscosity.kinematic_m2_s", &["stable step"]);
    let outcome = outcome_of(|v| v["viscosity"]["boundary_m2_s"] = serde_json::json!(3.4e38));
    assert_rejected(&outcome, "viscosity.boundary_m2_s", &["stable step"]);
    // A stable step of 9e-20 s (1e15 m^2/s at r = 1.5 cm) still overflowed the first step.
    let outcome = outcome_of(|v| {
        v["particle_radius_m"] = serde_json::json!(0.015);
        v["viscosity"]["kinematic_m2_s"] = serde_json::json!(1e15);
    });
    assert_rejected(&outcome, "viscosity.kinematic_m2_s", &["stable step"]);
    let outcome = outcome_of(|v| v["gravity_m_s2"] = serde_json::json!([3e38, 0, 0]));
    assert_rejected(&outcome, "gravity_m_s2", &["length squared"]);
    let outcome = outcome_of(|v| {
        v["particle_radius_m"] = serde_json::json!(1e-12);
        v["fluid_blocks"][0]["max"] = serde_json::json!([1e-11, 1e-11, 1e-11]);
    });
    assert_rejected(&outcome, "particle_radius_m", &["support radius"]);
}

/// A mesh path naming a device would be read for ever (`/dev/zero`): only regular files are.
#[test]
fn a_mesh_path_to_a_device_is_refused() {
    let outcome = outcome_of(|v| {
        v["solids"]
            .as_array_mut()
            .unwrap()
            .push(serde_json::json!({"name": "dev", "shape": {"type": "mesh", "path": "/dev/zero"}}));
    });
    assert_rejected(&outcome, "solids[1].shape.path", &["not a regular file"]);
}

/// Fluid wholly inside a solid built, and the first step stopped: `fluid_blocks` = no
/// particles. The builder says so, and why.
#[test]
fn fluid_wholly_inside_a_solid_is_refused_at_build() {
    let outcome = outcome_of(|v| {
        v["solids"]
            .as_array_mut()
            .unwrap()
            .push(serde_json::json!({"name": "plug", "shape": {"type": "box",
            "min": [-0.01, -0.01, -0.01], "max": [0.33, 0.31, 0.33]}}));
    });
    assert_rejected(&outcome, "fluid_blocks", &["inside a solid"]);
}

/// Huge particle counts are refused from the keys, before anything is allocated, naming the
/// largest part and the estimate: fluid, a solid, an emitter, and the separate mesh budget.
#[test]
fn the_particle_budget_refuses_huge_scenes_by_their_largest_part() {
    let outcome = outcome_of(|v| v["particle_radius_m"] = serde_json::json!(0.004));
    assert_rejected(&outcome, "fluid_blocks[0]", &["at most 8000 particles", "fluid"]);
    let outcome = outcome_of(|v| {
        v["solids"][0]["shape"]["max"] = serde_json::json!([30.0, 0.6, 30.0]);
        v["domain"]["max"] = serde_json::json!([31.0, 1.0, 31.0]);
    });
    assert_rejected(&outcome, "solids[0].shape", &["boundary"]);
    let outcome = outcome_of(|v| {
        v["emitters"] = serde_json::json!([{"center_m": [0.1, 0.1, 0.1], "normal": [1, 0, 0],
                                           "extent_m": [0.1, 0.1], "speed_m_s": 0.5, "spacing_m": 1e-6}])
    });
    assert_rejected(&outcome, "emitters[0]", &["emitted in one step"]);
    let outcome = outcome_of(|v| {
        v["solids"]
            .as_array_mut()
            .unwrap()
            .push(serde_json::json!({"name": "big", "shape": {"type": "mesh",
            "path": "builtin:dragon.obj", "placement": {"translation_m": [0.16, 0, 0.16], "scale": 2.0}}}));
    });
    assert_rejected(&outcome, "solids[1].shape", &["mesh-based solids"]);
    // The default budget (ten million) lets the paper's scenes at the paper's scale through.
    let scene = sph_scenes::builtin::builtin("streaming-ball")
        .unwrap()
        .paper_scene("--scale")
        .unwrap();
    let estimate = scene.particle_estimate(&[], sph_scenes::builder::wall_offset(scene.particle_radius_m));
    assert!(
        estimate.total() < sph_scenes::scene::DEFAULT_MAX_PARTICLES as f64 / 2.0,
        "{estimate:?}"
    );
}

/// An emitter started a second before t = 0 at 50 m/s emitted every layer due since then in
/// the first step (about 5 million particles): the budget counts that backlog.
#[test]
fn an_emitters_backlog_from_a_start_before_zero_counts_in_the_budget() {
    let outcome = outcome_of(|v| {
        v["emitters"] = serde_json::json!([{"center_m": [0.04, 0.04, 0.03], "normal": [0, -1, 0],
                                           "extent_m": [0.2, 0.1], "speed_m_s": 50.0, "start_s": -1.0}])
    });
    assert_rejected(&outcome, "emitters[0]", &["emitted in one step"]);
    // A start a little before zero is a layer or two, and runs.
    let outcome = outcome_of(|v| {
        v["emitters"] = serde_json::json!([{"center_m": [0.1, 0.2, 0.1], "normal": [0, -1, 0],
                                           "extent_m": [0.1, 0.1], "speed_m_s": 0.5, "start_s": -0.01}])
    });
    assert!(matches!(outcome.verdict, Verdict::Ran { .. }), "{}", outcome.summary());
}

/// Found by the fuzzer: a solver's iteration counts were not bounded, so `min_iterations` =
/// `max_iterations` = 20 000 took seconds per step (and 4 294 967 295 hours); sph-pressure now
/// allows at most 1 000 and refuses more, naming the key.
#[test]
fn unbounded_solver_iterations_are_refused() {
    let outcome = outcome_of(|v| {
        v["pressure"] = serde_json::json!({"type": "dfsph", "min_iterations": 20000, "max_iterations": 20000})
    });
    assert!(!outcome.is_defect(), "{}", outcome.summary());
    assert_rejected(&outcome, "pressure.max_iterations", &["1000"]);
}
