//! `cargo xtask interop`: checks our particle frames with a reader we did not write. Installs
//! splashsurf (`cargo install splashsurf --root target/interop/splashsurf`, unless it is there
//! already or `--splashsurf PATH` names one), runs the `propeller` scene until the water is in
//! motion (0.2 s by default), writes that one fluid frame in every format of
//! [`FrameFormat::ALL`], reconstructs a surface mesh from each with
//! `splashsurf reconstruct FILE -r R -l 2.0 -c 0.5 -t 0.6 -o OUT.obj` and compares the meshes'
//! vertex and triangle counts. The files hold the same particles and splashsurf gets the same
//! parameters, so the counts must agree exactly; the command exits non-zero otherwise, or
//! when splashsurf cannot read a file. Writes `target/interop/report.md` with the formats,
//! splashsurf's version, the counts and the verdict.
//!
//! Slow (the first run builds splashsurf, several minutes on 2 cores; the simulation takes
//! about a minute), so not part of CI.

use sph_scenes::output::FrameFormat;
use sph_scenes::output::particle_frame::{FieldSelection, ParticleFrame};
use sph_scenes::output::write_atomic;
use sph_scenes::{MethodRegistry, SceneError, build_scene, builtin_scene};
use std::fmt::Write as _;
use std::path::{Path, PathBuf};
use std::process::Command;
use std::time::Instant;

/// Options of `cargo xtask interop`.
#[derive(Debug, clap::Args)]
pub struct InteropArgs {
    /// The built-in scene whose fluid is written.
    #[arg(long, default_value = "propeller")]
    scene: String,
    /// Steps to simulate before the frame is taken (default: until `--until` seconds).
    #[arg(long)]
    steps: Option<u64>,
    /// Simulated seconds to reach when `--steps` is not given.
    #[arg(long, default_value_t = 0.2)]
    until: f64,
    /// A splashsurf program to use instead of the one installed under `--out`.
    #[arg(long)]
    splashsurf: Option<PathBuf>,
    /// splashsurf's smoothing length, in particle radii (`-l`).
    #[arg(long, default_value_t = 2.0)]
    smoothing_length: f64,
    /// splashsurf's marching-cubes cell size, in particle radii (`-c`).
    #[arg(long, default_value_t = 0.5)]
    cube_size: f64,
    /// splashsurf's iso-surface threshold (`-t`).
    #[arg(long, default_value_t = 0.6)]
    threshold: f64,
    /// Output folder.
    #[arg(long, default_value = "target/interop")]
    out: PathBuf,
}

/// The input extensions `splashsurf reconstruct` picks a reader by (its `io` module).
const SPLASHSURF_EXTENSIONS: [&str; 4] = ["ply", "vtk", "vtu", "bgeo"];

/// One format's row of the report.
#[derive(Debug)]
struct Row {
    format: FrameFormat,
    file: PathBuf,
    bytes: usize,
    /// The file splashsurf was given (a copy under another name where it needs one).
    input: Option<PathBuf>,
    mesh: Result<MeshCounts, String>,
    seconds: f64,
}

/// The counts of an OBJ mesh.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
struct MeshCounts {
    vertices: usize,
    triangles: usize,
}

fn io_error(path: &Path, message: impl Into<String>) -> SceneError {
    SceneError::Io {
        path: path.to_path_buf(),
        source: std::io::Error::other(message.into()),
    }
}

fn write_error(path: &Path) -> impl FnOnce(std::io::Error) -> SceneError + '_ {
    move |source| SceneError::Write {
        path: path.to_path_buf(),
        source,
    }
}

/// The splashsurf program: `--splashsurf`, else the one under `OUT/splashsurf/bin`, installed
/// there with `cargo install` when it is missing.
fn splashsurf_program(args: &InteropArgs) -> Result<PathBuf, SceneError> {
    if let Some(path) = &args.splashsurf {
        return Ok(path.clone());
    }
    let root = args.out.join("splashsurf");
    let program = root
        .join("bin")
        .join(format!("splashsurf{}", std::env::consts::EXE_SUFFIX));
    if program.is_file() {
        println!("interop: using {}", program.display());
        return Ok(program);
    }
    let cargo = std::env::var_os("CARGO").unwrap_or_else(|| "cargo".into());
    println!(
        "interop: installing splashsurf: cargo install splashsurf --root {} (several minutes)",
        root.display()
    );
    let started = Instant::now();
    let status = Command::new(&cargo)
        .args(["install", "splashsurf", "--root"])
        .arg(&root)
        .status()
        .map_err(|e| io_error(Path::new(&cargo), format!("cannot run cargo: {e}")))?;
    if !status.success() || !program.is_file() {
        return Err(io_error(
            &program,
            format!("`cargo install splashsurf` failed ({status})"),
        ));
    }
    println!(
        "interop: installed splashsurf in {:.0} s",
        started.elapsed().as_secs_f64()
    );
    Ok(program)
}

/// `splashsurf --version`, trimmed.
fn splashsurf_version(program: &Path) -> Result<String, SceneError> {
    let out = Command::new(program)
        .arg("--version")
        .output()
        .map_err(|e| io_error(program, format!("cannot run splashsurf: {e}")))?;
    if !out.status.success() {
        return Err(io_error(
            program,
            format!("`splashsurf --version` failed ({})", out.status),
        ));
    }
    Ok(String::from_utf8_lossy(&out.stdout).trim().to_owned())
}

/// The name splashsurf needs for a frame of `format` named `file_name`: the same where it
/// reads the extension, `STEM-gz.bgeo` for `.bgeo.gz` (its BGEO reader detects gzip by the
/// header but it picks readers by the last extension), `None` where it has no reader.
fn splashsurf_name(format: FrameFormat, stem: &str) -> Option<String> {
    let ext = format.extension();
    if SPLASHSURF_EXTENSIONS.contains(&ext) {
        Some(format!("{stem}.{ext}"))
    } else if ext == "bgeo.gz" {
        Some(format!("{stem}-gz.bgeo"))
    } else {
        None
    }
}

/// The vertex (`v`) and face (`f`) lines of an OBJ file.
fn obj_counts(text: &str) -> MeshCounts {
    let mut counts = MeshCounts {
        vertices: 0,
        triangles: 0,
    };
    for line in text.lines() {
        if line.starts_with("v ") {
            counts.vertices += 1;
        } else if line.starts_with("f ") {
            counts.triangles += 1;
        }
    }
    counts
}

/// Runs `splashsurf reconstruct` on `input` and counts the mesh it writes to `obj`; its output
/// goes to `log`.
fn reconstruct(
    program: &Path,
    args: &InteropArgs,
    radius_m: &str,
    input: &Path,
    obj: &Path,
    log: &Path,
) -> Result<MeshCounts, String> {
    let _ = std::fs::remove_file(obj);
    let out = Command::new(program)
        .arg("reconstruct")
        .arg(input)
        .arg("-r")
        .arg(radius_m)
        .arg("-l")
        .arg(format!("{:?}", args.smoothing_length))
        .arg("-c")
        .arg(format!("{:?}", args.cube_size))
        .arg("-t")
        .arg(format!("{:?}", args.threshold))
        .arg("-o")
        .arg(obj)
        .output()
        .map_err(|e| format!("cannot run splashsurf: {e}"))?;
    let mut text = String::from_utf8_lossy(&out.stdout).into_owned();
    text.push_str(&String::from_utf8_lossy(&out.stderr));
    let _ = std::fs::write(log, &text);
    if !out.status.success() {
        // Its last line is the innermost cause, after a timestamp and `caused by:`.
        let last = text.lines().rev().find(|l| !l.trim().is_empty()).unwrap_or("");
        let cause = last.rsplit("caused by: ").next().unwrap_or(last).trim();
        return Err(format!("splashsurf failed ({}): {cause}", out.status));
    }
    let mesh = std::fs::read_to_string(obj).map_err(|e| format!("no mesh at {}: {e}", obj.display()))?;
    Ok(obj_counts(&mesh))
}

/// Whether every row read and all meshes have the same, non-zero, counts.
fn agree(rows: &[Row]) -> bool {
    let mut counts = rows.iter().filter(|r| r.input.is_some()).map(|r| r.mesh.as_ref().ok());
    let Some(Some(first)) = counts.next() else {
        return false;
    };
    first.vertices > 0 && counts.all(|c| c == Some(first))
}

/// The report's verdict: agreement, or what failed.
fn verdict(rows: &[Row]) -> String {
    if agree(rows) {
        return "the meshes agree: every format gives the same vertex and triangle counts".into();
    }
    let compared = || rows.iter().filter(|r| r.input.is_some());
    let unread: Vec<&str> = compared()
        .filter(|r| r.mesh.is_err())
        .map(|r| r.format.name())
        .collect();
    let mut counts: Vec<(usize, usize)> = compared()
        .filter_map(|r| r.mesh.as_ref().ok())
        .map(|m| (m.vertices, m.triangles))
        .collect();
    counts.sort_unstable();
    counts.dedup();
    let mut why = Vec::new();
    if !unread.is_empty() {
        why.push(format!("splashsurf could not read {}", unread.join(", ")));
    }
    if counts.len() > 1 {
        let list: Vec<String> = counts
            .iter()
            .map(|(v, t)| format!("{v} vertices / {t} triangles"))
            .collect();
        why.push(format!("the counts differ ({})", list.join(", ")));
    }
    if counts.first().is_some_and(|c| c.0 == 0) {
        why.push("a mesh is empty".into());
    }
    if why.is_empty() {
        why.push("no format was compared".into());
    }
    format!("FAILED: {}", why.join("; "))
}

/// Runs the check and writes the report; `Ok(false)` when the meshes disagree or a file could
/// not be read.
pub fn run(args: &InteropArgs) -> Result<bool, SceneError> {
    if args.steps.is_none() && !(args.until.is_finite() && args.until > 0.0) {
        return Err(SceneError::invalid(
            "--until",
            args.until,
            "a positive number of simulated seconds",
        ));
    }
    let started = Instant::now();
    std::fs::create_dir_all(&args.out).map_err(write_error(&args.out))?;
    let program = splashsurf_program(args)?;
    let version = splashsurf_version(&program)?;
    println!("interop: {version}");

    let scene = builtin_scene(&args.scene).ok_or_else(|| SceneError::UnknownScene {
        name: args.scene.clone(),
        known: sph_scenes::BUILTIN_SCENES.iter().map(|s| (*s).to_owned()).collect(),
    })?;
    let mut built = build_scene(&scene, &MethodRegistry::with_builtins())?;
    let sim = &mut built.simulation;
    println!(
        "interop: {}: {} fluid particles, stepping {}",
        args.scene,
        sim.fluid.len(),
        match args.steps {
            Some(n) => format!("{n} steps"),
            None => format!("to {} s", args.until),
        }
    );
    let sim_started = Instant::now();
    loop {
        let done = match args.steps {
            Some(n) => sim.steps_done() >= n,
            None => sim.time() >= args.until,
        };
        if done {
            break;
        }
        sim.step()?;
        if sim.steps_done() % 50 == 0 {
            println!(
                "interop:   step {} t = {:.3} s ({:.0} s)",
                sim.steps_done(),
                sim.time(),
                sim_started.elapsed().as_secs_f64()
            );
        }
    }
    let sim_seconds = sim_started.elapsed().as_secs_f64();
    let frame = ParticleFrame::of_fluid(&sim.fluid, sim.time(), &FieldSelection::All);
    // As a person would type it: the radius the scene was built with, not its f64 widening.
    let radius_m = sim.fluid.particle_radius().to_string();
    let speed_max = sim
        .fluid
        .velocities
        .iter()
        .map(|v| f64::from(v.norm()))
        .fold(0.0, f64::max);
    println!(
        "interop: frame at t = {:.3} s after {} steps ({sim_seconds:.0} s): {} particles, max speed {speed_max:.2} m/s",
        sim.time(),
        sim.steps_done(),
        frame.len()
    );

    let mut rows = Vec::new();
    for format in FrameFormat::ALL {
        let stem = args.scene.as_str();
        let file = args.out.join(format!("{stem}.{}", format.extension()));
        let bytes = format.encode(&frame);
        write_atomic(&file, &bytes)?;
        let input = splashsurf_name(format, stem).map(|name| args.out.join(name));
        let t = Instant::now();
        let mesh = match &input {
            None => Err(format!("splashsurf reads no .{} file", format.extension())),
            Some(input) => {
                if input != &file {
                    write_atomic(input, &bytes)?;
                }
                let tag = format.name().replace('.', "-");
                let obj = args.out.join(format!("{stem}-{tag}.obj"));
                let log = args.out.join(format!("{stem}-{tag}.log"));
                println!("interop: splashsurf reconstruct {} ...", input.display());
                reconstruct(&program, args, &radius_m, input, &obj, &log)
            }
        };
        let seconds = t.elapsed().as_secs_f64();
        match &mesh {
            Ok(m) => println!(
                "interop:   {}: {} vertices, {} triangles ({seconds:.1} s)",
                format.name(),
                m.vertices,
                m.triangles
            ),
            Err(e) => println!("interop:   {}: {e}", format.name()),
        }
        rows.push(Row {
            format,
            file,
            bytes: bytes.len(),
            input,
            mesh,
            seconds,
        });
    }

    let ok = agree(&rows);
    let mut md = String::new();
    let _ = writeln!(md, "# Interoperability: splashsurf on our particle frames\n");
    let _ = writeln!(md, "- splashsurf: `{version}` (`{}`)", program.display());
    let _ = writeln!(
        md,
        "- frame: `{}` fluid at t = {:.3} s after {} steps, {} particles, max speed {speed_max:.2} m/s",
        args.scene,
        frame.time_s,
        sim.steps_done(),
        frame.len()
    );
    let _ = writeln!(
        md,
        "- `splashsurf reconstruct FILE -r {radius_m} -l {:?} -c {:?} -t {:?} -o FILE.obj`\n",
        args.smoothing_length, args.cube_size, args.threshold
    );
    let _ = writeln!(
        md,
        "| format | file | bytes | splashsurf input | vertices | triangles | s |"
    );
    let _ = writeln!(md, "|---|---|---|---|---|---|---|");
    for r in &rows {
        let name = |p: &Path| {
            p.file_name()
                .map(|n| n.to_string_lossy().into_owned())
                .unwrap_or_default()
        };
        let (v, t) = match &r.mesh {
            Ok(m) => (m.vertices.to_string(), m.triangles.to_string()),
            Err(e) => (format!("error: {}", e.replace('|', "\\|")), String::new()),
        };
        let _ = writeln!(
            md,
            "| {} | `{}` | {} | {} | {v} | {t} | {:.1} |",
            r.format.name(),
            name(&r.file),
            r.bytes,
            r.input
                .as_deref()
                .map(|p| format!("`{}`", name(p)))
                .unwrap_or_else(|| "-".into()),
            r.seconds
        );
    }
    let _ = writeln!(
        md,
        "\n**Verdict: {}** (total {:.0} s)",
        verdict(&rows),
        started.elapsed().as_secs_f64()
    );
    let report = args.out.join("report.md");
    write_atomic(&report, md.as_bytes())?;
    println!("\n{md}");
    println!("interop: wrote {}", report.display());
    Ok(ok)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn obj_lines_are_counted_and_names_fit_splashsurf() {
        let obj = "# comment\no mesh\nv 0 0 0\nv 1 0 0\nv 0 1 0\nvn 0 0 1\nf 1 2 3\n";
        assert_eq!(
            obj_counts(obj),
            MeshCounts {
                vertices: 3,
                triangles: 1
            }
        );
        for format in FrameFormat::ALL {
            let name = splashsurf_name(format, "p").expect("splashsurf reads every format");
            let ext = name.rsplit('.').next().unwrap();
            assert!(SPLASHSURF_EXTENSIONS.contains(&ext), "{name}");
        }
        assert_eq!(splashsurf_name(FrameFormat::BgeoGz, "p").unwrap(), "p-gz.bgeo");
    }

    #[test]
    fn counts_must_agree_and_be_non_zero() {
        let row = |vertices, triangles| Row {
            format: FrameFormat::Ply,
            file: PathBuf::new(),
            bytes: 0,
            input: Some(PathBuf::new()),
            mesh: Ok(MeshCounts { vertices, triangles }),
            seconds: 0.0,
        };
        assert!(agree(&[row(10, 16), row(10, 16)]));
        assert!(!agree(&[row(10, 16), row(11, 16)]));
        assert!(!agree(&[row(10, 16), row(10, 17)]));
        assert!(!agree(&[row(0, 0), row(0, 0)]));
        let mut failed = row(10, 16);
        failed.mesh = Err("unreadable".into());
        assert!(!agree(&[row(10, 16), failed]));
        assert!(!agree(&[]));
        let mut failed = row(10, 16);
        failed.format = FrameFormat::Vtk;
        failed.mesh = Err("unreadable".into());
        assert_eq!(
            verdict(&[row(10, 16), row(11, 16), failed]),
            concat!(
                "FAILED: splashsurf could not read vtk; ",
                "the counts differ (10 vertices / 16 triangles, 11 vertices / 16 triangles)"
            )
        );
        assert!(verdict(&[row(10, 16), row(10, 16)]).starts_with("the meshes agree"));
    }
}
