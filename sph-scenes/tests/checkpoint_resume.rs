//! Checkpoint and resume (issue #13): a run interrupted after a step and resumed from its
//! checkpoint is bit-identical to the uninterrupted run, in every `metrics.csv` column but
//! `step_ms` and in every frame's bytes (every format, fluid and boundary), for every
//! pressure solver under every turbulence model, with the interrupted part on 1 thread and
//! the resumed part on 2; and bad checkpoints are refused with one line, changing nothing.

use sph_scenes::builtin::builtin;
use sph_scenes::checkpoint::{latest_checkpoint, resume_from_bytes, resume_from_file};
use sph_scenes::error::SceneError;
use sph_scenes::output::FrameFormat;
use sph_scenes::output::particle_frame::FieldSelection;
use sph_scenes::runner::{ProgressMode, RunOptions, run_scene};
use sph_scenes::scene::{MethodSpec, Scene};
use sph_scenes::{MethodRegistry, build_scene};
use std::path::{Path, PathBuf};
use std::sync::Arc;
use std::sync::atomic::{AtomicBool, Ordering};

const STEPS: u64 = 10;
const INTERRUPT_AT: u64 = 4;

fn scratch(tag: &str) -> PathBuf {
    let dir = std::env::temp_dir().join(format!("sph-checkpoint-{}-{tag}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    dir
}

fn pool(threads: usize) -> rayon::ThreadPool {
    rayon::ThreadPoolBuilder::new().num_threads(threads).build().unwrap()
}

fn options(dir: &Path) -> RunOptions {
    RunOptions {
        out_dir: Some(dir.to_path_buf()),
        // A frame about every other step.
        frames_per_second: 5000.0,
        formats: FrameFormat::ALL.to_vec(),
        fields: FieldSelection::All,
        export_boundary: true,
        max_steps: Some(STEPS),
        duration_s: f64::INFINITY,
        progress: ProgressMode::Quiet,
        keep_metrics: false,
        checkpoint_every_s: None,
        resume: None,
        interrupt: None,
    }
}

/// Every file of `dir` but checkpoints, with `metrics.csv` without its `step_ms` column.
fn outputs(dir: &Path) -> Vec<(String, Vec<u8>)> {
    let mut files: Vec<(String, Vec<u8>)> = std::fs::read_dir(dir)
        .unwrap()
        .map(|e| e.unwrap())
        .map(|e| (e.file_name().to_string_lossy().into_owned(), e.path()))
        .filter(|(name, _)| !name.starts_with("checkpoint_"))
        .map(|(name, path)| {
            let bytes = std::fs::read(&path).unwrap();
            if name == "metrics.csv" {
                let text = String::from_utf8(bytes).unwrap();
                let header: Vec<&str> = text.lines().next().unwrap().split(',').collect();
                let ms = header.iter().position(|c| *c == "step_ms").unwrap();
                let kept: Vec<String> = text
                    .lines()
                    .map(|l| {
                        let mut f: Vec<&str> = l.split(',').collect();
                        f.remove(ms);
                        f.join(",")
                    })
                    .collect();
                return (name, kept.join("\n").into_bytes());
            }
            (name, bytes)
        })
        .collect();
    files.sort();
    files
}

fn small_scene(name: &str, fluid_particles: usize, pressure: &str, model: &MethodSpec) -> Scene {
    let mut scene = builtin(name)
        .unwrap()
        .scene_with_fluid_particles(fluid_particles, "test")
        .unwrap();
    scene.pressure = MethodSpec::named(pressure);
    scene.turbulence = model.clone();
    scene
}

/// Runs `scene` whole into one folder, and interrupted at step [`INTERRUPT_AT`] (1 thread)
/// then resumed (2 threads) into another, and compares the two folders.
fn check_resume_is_bit_identical(registry: &MethodRegistry, scene: &Scene, label: &str) {
    let whole = scratch(&format!("{label}-whole"));
    let split = scratch(&format!("{label}-split"));
    let mut built = build_scene(scene, registry).unwrap();
    pool(2)
        .install(|| run_scene(&mut built, &options(&whole), |_, _| {}))
        .unwrap_or_else(|e| panic!("{label}: {e}"));

    let mut built = build_scene(scene, registry).unwrap();
    let flag = Arc::new(AtomicBool::new(false));
    let opts = RunOptions {
        interrupt: Some(Arc::clone(&flag)),
        ..options(&split)
    };
    let stop = Arc::clone(&flag);
    let e = pool(1)
        .install(|| {
            run_scene(&mut built, &opts, |sim, _| {
                if sim.steps_done() == INTERRUPT_AT {
                    stop.store(true, Ordering::SeqCst);
                }
            })
        })
        .unwrap_err();
    let SceneError::Interrupted { checkpoint, step, .. } = e else {
        panic!("{label}: expected an interrupt, got {e}");
    };
    assert_eq!(step, INTERRUPT_AT, "{label}");
    assert_eq!(
        latest_checkpoint(&split).unwrap().as_deref(),
        Some(checkpoint.as_path())
    );
    let resumed = resume_from_file(&checkpoint, registry).unwrap_or_else(|e| panic!("{label}: {e}"));
    let mut built = resumed.built;
    let opts = RunOptions::resumed(split.clone(), resumed.progress, true).unwrap();
    pool(2)
        .install(|| run_scene(&mut built, &opts, |_, _| {}))
        .unwrap_or_else(|e| panic!("{label}: resumed: {e}"));
    assert_eq!(built.simulation.steps_done(), STEPS);

    let (a, b) = (outputs(&whole), outputs(&split));
    let names = |v: &[(String, Vec<u8>)]| v.iter().map(|(n, _)| n.clone()).collect::<Vec<_>>();
    assert_eq!(names(&a), names(&b), "{label}: the same files");
    assert!(
        a.iter().any(|(n, _)| n == "frame_00002.vtu"),
        "{label}: {:?}",
        names(&a)
    );
    for ((name, x), (_, y)) in a.iter().zip(&b) {
        assert!(x == y, "{label}: {name} differs after the resume");
    }
    let _ = std::fs::remove_dir_all(&whole);
    let _ = std::fs::remove_dir_all(&split);
}

#[test]
fn every_solver_under_every_model_resumes_bit_for_bit() {
    let registry = MethodRegistry::with_builtins();
    let mut models: Vec<MethodSpec> = registry
        .turbulence_names()
        .iter()
        .map(|m| MethodSpec::named(m))
        .collect();
    // The readings that carry state across steps in fields.
    for reading in ["lagrangian", "projected"] {
        let mut m = MethodSpec::named("mcvsph");
        m.params.insert("loss".into(), serde_json::json!(reading));
        models.push(m);
    }
    for pressure in ["dfsph", "iisph", "wcsph"] {
        for model in &models {
            let scene = small_scene("dam-break", 1500, pressure, model);
            let label = format!("{pressure}-{}-{}", model.kind, model.params.len());
            check_resume_is_bit_identical(&registry, &scene, &label);
        }
    }
}

#[test]
fn moving_bodies_and_emitters_resume_bit_for_bit() {
    let registry = MethodRegistry::with_builtins();
    for name in ["propeller", "streaming-ball"] {
        let scene = small_scene(name, 3000, "dfsph", &MethodSpec::named("mcvsph"));
        check_resume_is_bit_identical(&registry, &scene, name);
    }
}

#[test]
fn truncated_corrupted_or_foreign_checkpoints_are_refused_in_one_line() {
    let registry = MethodRegistry::with_builtins();
    let dir = scratch("refused");
    let scene = small_scene("dam-break", 1500, "dfsph", &MethodSpec::named("mcvsph"));
    let mut built = build_scene(&scene, &registry).unwrap();
    let opts = RunOptions {
        max_steps: Some(3),
        frames_per_second: 0.0,
        checkpoint_every_s: Some(1e-9),
        ..options(&dir)
    };
    run_scene(&mut built, &opts, |_, _| {}).unwrap();
    let path = latest_checkpoint(&dir).unwrap().expect("a checkpoint per step");
    let good = std::fs::read(&path).unwrap();
    resume_from_bytes(&path, &good, &registry).unwrap();
    let mut cases: Vec<(&str, Vec<u8>)> = vec![
        ("truncated", good[..good.len() / 2].to_vec()),
        ("empty", Vec::new()),
        ("not a checkpoint", b"ply\nformat".to_vec()),
    ];
    let mut flipped = good.clone();
    let mid = flipped.len() / 2;
    flipped[mid] ^= 0x10;
    cases.push(("corrupted", flipped));
    let mut version = good.clone();
    version[8] = 99;
    cases.push(("version", version));
    let mut extended = good.clone();
    extended.push(0);
    cases.push(("extended", extended));
    for (what, bytes) in cases {
        let e = resume_from_bytes(&path, &bytes, &registry).unwrap_err();
        let text = e.to_string();
        assert!(matches!(e, SceneError::Checkpoint { .. }), "{what}: {text}");
        assert!(e.is_input_error(), "{what}");
        assert_eq!(text.lines().count(), 1, "{what}: {text}");
        assert!(text.contains("checkpoint"), "{what}: {text}");
    }
    // Nothing was changed by the refusals.
    assert_eq!(std::fs::read(&path).unwrap(), good);
    let _ = std::fs::remove_dir_all(&dir);
}
