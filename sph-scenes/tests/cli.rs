//! The `sph` program end to end: listings, dumps, runs and the errors of bad input.

use std::path::{Path, PathBuf};
use std::process::{Command, Output};

fn sph(args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_sph"))
        .args(args)
        .output()
        .expect("the sph binary runs")
}

fn scratch(name: &str) -> PathBuf {
    let dir = std::env::temp_dir().join(format!("sph-cli-test-{}-{name}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).unwrap();
    dir
}

fn stderr(o: &Output) -> String {
    String::from_utf8_lossy(&o.stderr).into_owned()
}

#[test]
fn scenes_lists_every_builtin_scene_with_its_particle_counts() {
    let o = sph(&["scenes"]);
    assert!(o.status.success());
    let text = String::from_utf8_lossy(&o.stdout);
    for (name, count) in [
        ("hydrostatic", "4624"),
        ("dam-break", "12800"),
        ("dam-break-cube", "59319"),
    ] {
        let line = text
            .lines()
            .find(|l| l.split_whitespace().next() == Some(name))
            .unwrap_or_else(|| panic!("{name} missing in\n{text}"));
        assert!(line.contains(count), "{line}");
    }
    // The paper's scenes: the default count, the paper's, and the figure.
    for entry in sph_scenes::builtin::CATALOGUE
        .iter()
        .filter(|e| e.paper_fluid_particles.is_some())
    {
        let line = text
            .lines()
            .find(|l| l.split_whitespace().next() == Some(entry.name))
            .unwrap_or_else(|| panic!("{} missing in\n{text}", entry.name));
        let words: Vec<&str> = line.split_whitespace().collect();
        assert_eq!(words[1], entry.scene().block_fluid_particles().to_string(), "{line}");
        assert_eq!(words[2], entry.paper_fluid_particles.unwrap().to_string(), "{line}");
        assert!(line.contains("Fig"), "{line}");
    }
}

#[test]
fn paper_scale_and_presets_reach_the_run() {
    let dir = scratch("paper-scale");
    // --scale paper on a scene that is not the paper's is refused by name.
    let o = sph(&["run", "hydrostatic", "--scale", "paper", "--steps", "1", "--quiet"]);
    assert_eq!(o.status.code(), Some(2), "{}", stderr(&o));
    assert!(stderr(&o).contains("--scale"), "{}", stderr(&o));
    // --particles sets the radius; --turbulence picks the scene's preset (the paper's c).
    let out = dir.join("run");
    let o = sph(&[
        "run",
        "falling-column",
        "--particles",
        "2000",
        "--turbulence",
        "mcvsph",
        "--steps",
        "2",
        "--fps",
        "0",
        "--quiet",
        "--out",
        out.to_str().unwrap(),
    ]);
    assert!(o.status.success(), "{}", stderr(&o));
    let ran = sph_scenes::Scene::from_json(&std::fs::read_to_string(out.join("scene.json")).unwrap(), "run").unwrap();
    let n = ran.block_fluid_particles();
    assert!((1800..=2200).contains(&n), "{n} fluid particles");
    assert_eq!(ran.turbulence.kind, "mcvsph");
    let c = ran.turbulence.params["correction"]["volume_coefficient"]
        .as_f64()
        .unwrap();
    assert!((c - 0.05).abs() < 1e-6, "c = {c}, the falling column's preset is 0.05");
}

#[test]
fn a_dumped_scene_runs_again_as_it_is() {
    let dir = scratch("dump");
    let o = sph(&["scenes", "--dump", "dam-break"]);
    assert!(o.status.success());
    let file = dir.join("dam.json");
    std::fs::write(&file, &o.stdout).unwrap();
    let scene = sph_scenes::Scene::from_json(&String::from_utf8_lossy(&o.stdout), "dump").unwrap();
    assert_eq!(scene, sph_scenes::builtin_scene("dam-break").unwrap());
    let out = dir.join("run");
    let o = sph(&[
        "run",
        file.to_str().unwrap(),
        "--steps",
        "3",
        "--quiet",
        "--out",
        out.to_str().unwrap(),
    ]);
    assert!(o.status.success(), "{}", stderr(&o));
    assert!(out.join("metrics.csv").exists());
}

#[test]
fn run_writes_metrics_scene_and_frames() {
    let dir = scratch("run");
    let out = dir.join("out");
    let o = sph(&[
        "run",
        "dam-break",
        "--steps",
        "8",
        "--fps",
        "1000",
        "--seed",
        "7",
        "--threads",
        "2",
        "--quiet",
        "--set",
        "fluid_blocks.0.velocity_m_s=[0.1,0,0]",
        "--out",
        out.to_str().unwrap(),
    ]);
    assert!(o.status.success(), "{}", stderr(&o));
    let metrics = std::fs::read_to_string(out.join("metrics.csv")).unwrap();
    let mut lines = metrics.lines();
    assert_eq!(lines.next(), Some(sph_core::StepMetrics::CSV_HEADER));
    assert_eq!(lines.count(), 9, "step 0 and 8 steps");
    let scene: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("scene.json")).unwrap()).unwrap();
    assert_eq!(scene["seed"], 7);
    assert_eq!(scene["fluid_blocks"][0]["velocity_m_s"][0], 0.1);
    // Every default of the method is written out.
    assert!(
        scene["pressure"]["max_density_error_percent"].is_number(),
        "{}",
        scene["pressure"]
    );
    let frame = std::fs::read(out.join("frame_00000.ply")).unwrap();
    let head = String::from_utf8_lossy(&frame[..400.min(frame.len())]);
    assert!(head.starts_with("ply\nformat binary_little_endian 1.0"));
    for p in ["x", "vx", "density", "vorticity"] {
        assert!(head.contains(&format!("property float {p}\n")), "{head}");
    }
    assert!(out.join("frame_00001.ply").exists());
    // No temporary file is left behind.
    for entry in std::fs::read_dir(&out).unwrap() {
        let name = entry.unwrap().file_name().to_string_lossy().into_owned();
        assert!(!name.ends_with(".partial"), "{name}");
    }
}

/// Runs `sph run` on a scene file holding `json` and checks the one-line error.
fn refused(tag: &str, json: &str, extra: &[&str], expected: &[&str]) {
    let dir = scratch(tag);
    let file = dir.join("scene.json");
    std::fs::write(&file, json).unwrap();
    let out = dir.join("out");
    let mut args = vec!["run", file.to_str().unwrap(), "--quiet", "--out", out.to_str().unwrap()];
    args.extend_from_slice(extra);
    let o = sph(&args);
    assert_eq!(o.status.code(), Some(2), "{tag}: {}", stderr(&o));
    let err = stderr(&o);
    assert_eq!(err.trim_end().lines().count(), 1, "{tag}: one line, got {err}");
    for e in expected {
        assert!(err.contains(e), "{tag}: expected `{e}` in {err}");
    }
    assert!(!out.exists(), "{tag}: no output directory is left behind");
}

fn dam_break_json() -> serde_json::Value {
    serde_json::to_value(sph_scenes::builtin_scene("dam-break").unwrap()).unwrap()
}

#[test]
fn bad_input_gets_a_one_line_error_naming_the_key() {
    refused("malformed", "{\"version\": 1,", &[], &["scene.json", "EOF"]);
    let mut v = dam_break_json();
    v["fluid_blocks"][0]["colour"] = serde_json::json!("blue");
    refused("unknown-key", &v.to_string(), &[], &["fluid_blocks[0]", "colour"]);
    let mut v = dam_break_json();
    v["particle_radius_m"] = serde_json::json!(-0.01);
    refused(
        "negative-radius",
        &v.to_string(),
        &[],
        &["particle_radius_m", "-0.01", "positive"],
    );
    let mut v = dam_break_json();
    v["fluid_blocks"][0]["max"] = serde_json::json!([10.0, 0.05, 0.01]);
    refused(
        "outside",
        &v.to_string(),
        &[],
        &["fluid_blocks[0]", "inside the domain"],
    );
    let v = dam_break_json();
    refused(
        "unknown-method",
        &v.to_string(),
        &["--pressure", "sorcery"],
        &["pressure.type", "sorcery", "dfsph", "iisph", "wcsph"],
    );
    let mut v = dam_break_json();
    v["pressure"]["max_density_error_percent"] = serde_json::json!("low");
    refused(
        "method-param-type",
        &v.to_string(),
        &[],
        &["pressure.max_density_error_percent"],
    );
    let mut v = dam_break_json();
    v["solids"][0]["motion"] = serde_json::json!({"type": "wobbling"});
    refused(
        "unknown-variant",
        &v.to_string(),
        &[],
        &["solids[0].motion", "wobbling", "rotating"],
    );
    let mut v = dam_break_json();
    v["solids"][0]["shape"]["free_slip_faces"] = serde_json::json!(["z_min", "sideways"]);
    refused(
        "unknown-face",
        &v.to_string(),
        &[],
        // (serde reports internally tagged enums at the shape, not inside it)
        &["solids[0].shape", "sideways", "z_max"],
    );
}

#[test]
fn a_missing_file_and_an_unknown_scene_are_refused() {
    let o = sph(&["run", "/nonexistent/scene.json", "--quiet"]);
    assert_eq!(o.status.code(), Some(2));
    assert!(stderr(&o).contains("/nonexistent/scene.json"));
    let o = sph(&["run", "no-such-scene", "--quiet"]);
    assert_eq!(o.status.code(), Some(2));
    assert!(
        stderr(&o).contains("dam-break-cube"),
        "lists the known scenes: {}",
        stderr(&o)
    );
    assert!(!Path::new("out/no-such-scene").exists());
}

#[test]
fn an_unknown_frame_format_and_oversized_walls_are_refused() {
    let v = dam_break_json();
    refused(
        "format",
        &v.to_string(),
        &["--format", "vtkx"],
        &["--format", "vtkx", "ply"],
    );
    refused(
        "fields",
        &v.to_string(),
        &["--fields", "density,pressure_x"],
        &["--fields", "pressure_x", "vorticity_vector", "kappa"],
    );
    refused(
        "checkpoint-every",
        &v.to_string(),
        &["--checkpoint-every", "0"],
        &["--checkpoint-every", "0", "positive"],
    );
    // Walls of a 300 m box at the dam break's radius would take about 1e11 particles.
    let mut v = dam_break_json();
    v["solids"][0]["shape"]["max"] = serde_json::json!([300.0, 300.0, 300.0]);
    refused(
        "boundary-cap",
        &v.to_string(),
        &[],
        &["particle_radius_m", "boundary particles"],
    );
}

/// Every frame format, a field selection and the boundary frames: each file is there, the
/// PLY carries only the selected fields, the collections list the VTK frames with times.
#[test]
fn every_format_the_field_selection_and_boundary_frames_are_written() {
    let out = scratch("formats").join("out");
    let o = sph(&[
        "run",
        "hydrostatic",
        "--steps",
        "3",
        "--fps",
        "1000",
        "--format",
        "ply,vtk,vtk-legacy,bgeo,bgeo.gz",
        "--fields",
        "density,id",
        "--export-boundary",
        "--quiet",
        "--out",
        out.to_str().unwrap(),
    ]);
    assert!(o.status.success(), "{}", stderr(&o));
    for stem in ["frame_00000", "frame_00001", "boundary_00000", "boundary_00001"] {
        for ext in ["ply", "vtu", "vtk", "bgeo", "bgeo.gz"] {
            assert!(out.join(format!("{stem}.{ext}")).exists(), "{stem}.{ext}");
        }
    }
    let ply = std::fs::read(out.join("frame_00000.ply")).unwrap();
    let head = String::from_utf8_lossy(&ply[..300.min(ply.len())]);
    let end = head.find("end_header").unwrap();
    let properties: Vec<&str> = head[..end]
        .lines()
        .filter_map(|l| l.strip_prefix("property "))
        .collect();
    assert_eq!(
        properties,
        ["float x", "float y", "float z", "float density", "int id"],
        "{head}"
    );
    let boundary = std::fs::read(out.join("boundary_00000.ply")).unwrap();
    let head = String::from_utf8_lossy(&boundary[..400.min(boundary.len())]);
    assert!(
        head.contains("property float volume\n") && head.contains("property int body\n"),
        "{head}"
    );
    for (pvd, stem) in [("fluid.pvd", "frame"), ("boundary.pvd", "boundary")] {
        let text = std::fs::read_to_string(out.join(pvd)).unwrap();
        assert_eq!(text.matches("<DataSet ").count(), 4, "{pvd}: frames 0 to 3\n{text}");
        assert!(text.contains(&format!("file=\"{stem}_00003.vtu\"")), "{text}");
    }
    let gz = std::fs::read(out.join("frame_00000.bgeo.gz")).unwrap();
    assert_eq!(&gz[..2], [0x1f, 0x8b], "gzip magic");
    let bgeo = std::fs::read(out.join("frame_00000.bgeo")).unwrap();
    assert_eq!(&bgeo[..5], b"BgeoV");
}

/// `--strict`: a solver that stops at its iteration limit ends the run with exit status 1 and
/// one line naming the solver, the stage, the step and the error; without `--strict` the same
/// run completes and reports the iterations in its metrics. The metrics written so far stay.
#[test]
fn strict_turns_a_solver_limit_into_a_failed_run() {
    let dir = scratch("strict");
    let limited = [
        "--set",
        "pressure.min_iterations=1",
        "--set",
        "pressure.max_iterations=1",
        "--set",
        "pressure.max_density_error_percent=0.000001",
    ];
    for strict in [false, true] {
        let out = dir.join(format!("out-{strict}"));
        let mut args = vec!["run", "dam-break", "--steps", "3", "--quiet", "--fps", "0"];
        args.extend_from_slice(&limited);
        args.extend_from_slice(&["--out", out.to_str().unwrap()]);
        if strict {
            args.push("--strict");
        }
        let o = sph(&args);
        if strict {
            assert_eq!(o.status.code(), Some(1), "{}", stderr(&o));
            let err = stderr(&o);
            assert_eq!(err.trim_end().lines().count(), 1, "one line, got {err}");
            for e in ["dfsph", "density", "at step", "1 iterations", "tolerance 0.000001"] {
                assert!(err.contains(e), "expected `{e}` in {err}");
            }
            // The steps before the failing one (numbered from 0) stay in metrics.csv, after the
            // header and the initial state.
            let step: usize = err.trim_end().rsplit(' ').next().unwrap().parse().unwrap();
            let metrics = std::fs::read_to_string(out.join("metrics.csv")).unwrap();
            assert_eq!(metrics.lines().count(), step + 2, "{metrics}");
        } else {
            assert!(o.status.success(), "{}", stderr(&o));
            let metrics = std::fs::read_to_string(out.join("metrics.csv")).unwrap();
            assert_eq!(metrics.lines().count(), 5, "{metrics}");
        }
    }
}
