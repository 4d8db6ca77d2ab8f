//! The `sph` command line (clap derive). [`main_with_registry`] is public so that a
//! downstream crate can ship the same program with its own methods registered.

use crate::builder::build_scene;
use crate::builtin::{BUILTIN_SCENES, CATALOGUE, builtin, builtin_scene, radius_for_fluid_particles};
use crate::checkpoint::{latest_checkpoint, resume_from_file};
use crate::error::SceneError;
use crate::output::FrameFormat;
use crate::output::particle_frame::FieldSelection;
use crate::overrides::apply_override;
use crate::registry::MethodRegistry;
use crate::runner::{ProgressMode, RunOptions, run_scene};
use crate::scene::{MethodSpec, Scene};
use clap::{Parser, Subcommand};
use std::path::{Path, PathBuf};
use std::process::ExitCode;
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::{Arc, OnceLock};

/// Turbulent free-surface liquids with SPH: MCVSPH and the methods it is compared with.
#[derive(Debug, Parser)]
#[command(name = "sph", version, about)]
pub struct Cli {
    /// What to do.
    #[command(subcommand)]
    pub command: Command,
}

/// The subcommands.
#[derive(Debug, Subcommand)]
pub enum Command {
    /// List the built-in scenes with their particle counts, or print one as JSON.
    Scenes {
        /// Print this scene's JSON (edit it and run it with `sph run FILE.json`).
        #[arg(long, value_name = "NAME")]
        dump: Option<String>,
    },
    /// List the registered pressure solvers and turbulence models.
    Methods,
    /// Run a scene and write metrics.csv, scene.json and particle frames.
    Run(RunArgs),
    /// Continue a run from its newest checkpoint (written by `--checkpoint-every` or on
    /// Ctrl-C), appending to its metrics.csv and frames.
    Resume(ResumeArgs),
    /// Run one scene with several methods and compare the paper's measures.
    Compare(CompareArgs),
}

/// The options of `sph resume`.
#[derive(Debug, clap::Args)]
pub struct ResumeArgs {
    /// The run's output directory (holding `checkpoint_*.bin`), or one checkpoint file.
    pub dir: PathBuf,
    /// Run this many more simulated seconds (default: to the run's own end).
    #[arg(long, conflicts_with = "until")]
    pub duration: Option<f64>,
    /// Run until this simulated time (s).
    #[arg(long)]
    pub until: Option<f64>,
    /// Worker threads (default: all cores). Results do not depend on it.
    #[arg(long)]
    pub threads: Option<usize>,
    /// No progress output.
    #[arg(long)]
    pub quiet: bool,
}

/// The options of `sph compare`.
#[derive(Debug, clap::Args)]
pub struct CompareArgs {
    /// A built-in scene name or a scene JSON file.
    pub scene: String,
    /// Pressure solvers (comma-separated); every one runs under every turbulence model.
    #[arg(long, default_value = "dfsph", value_delimiter = ',')]
    pub pressure: Vec<String>,
    /// Turbulence models (comma-separated); the first pair is the baseline of the ratios.
    #[arg(
        long,
        default_value = "none,mcvsph,micropolar,vrsph,confinement",
        value_delimiter = ','
    )]
    pub turbulence: Vec<String>,
    /// Simulated duration (s); default the scene's.
    #[arg(long, conflicts_with = "steps")]
    pub duration: Option<f64>,
    /// Run this many steps instead of a duration.
    #[arg(long)]
    pub steps: Option<u64>,
    /// Override one scene key, as for `sph run`.
    #[arg(long = "set", value_name = "PATH=JSON")]
    pub set: Vec<String>,
    /// The resolution of a built-in scene, as for `sph run`.
    #[arg(long, value_enum, default_value_t = Scale::Default, conflicts_with = "particles")]
    pub scale: Scale,
    /// About this many fluid particles, as for `sph run`.
    #[arg(long, value_name = "N")]
    pub particles: Option<usize>,
    /// Output directory; default `out/compare-SCENE`.
    #[arg(long)]
    pub out: Option<PathBuf>,
    /// Worker threads.
    #[arg(long)]
    pub threads: Option<usize>,
}

fn compare(args: &CompareArgs, registry: &MethodRegistry) -> Result<(), SceneError> {
    let (mut doc, origin) = load_scene_document_at(&args.scene, args.scale, args.particles)?;
    for spec in &args.set {
        apply_override(&mut doc, spec)?;
    }
    let mut scene = Scene::from_value(doc, &origin)?;
    scene.base_dir = scene_base_dir(&args.scene);
    scene.validate()?;
    let mut methods = Vec::new();
    for p in &args.pressure {
        for t in &args.turbulence {
            methods.push((p.clone(), t.clone()));
        }
    }
    let name = if scene.name.is_empty() {
        "scene".to_owned()
    } else {
        scene.name.clone()
    };
    let duration = if args.steps.is_some() {
        f64::INFINITY
    } else {
        args.duration.unwrap_or(scene.duration_s as f64)
    };
    let runs = crate::compare::compare_methods(&scene, registry, &methods, duration, args.steps, |label| {
        eprintln!("sph compare: {name} with {label} ...");
    })?;
    let out = args
        .out
        .clone()
        .unwrap_or_else(|| PathBuf::from("out").join(format!("compare-{name}")));
    crate::compare::write_comparison(&out, &name, &runs)?;
    println!("{}", crate::compare::comparison_markdown(&name, &runs));
    eprintln!("sph compare: written to {}", out.display());
    Ok(())
}

/// The options of `sph run`.
#[derive(Debug, clap::Args)]
pub struct RunArgs {
    /// A built-in scene name (see `sph scenes`) or a scene JSON file.
    pub scene: String,
    /// Pressure solver (e.g. dfsph, iisph, wcsph); keeps the scene's parameters when the
    /// scene already uses this solver.
    #[arg(long)]
    pub pressure: Option<String>,
    /// Turbulence model (e.g. none, mcvsph, micropolar, vrsph, confinement).
    #[arg(long)]
    pub turbulence: Option<String>,
    /// Simulated duration (s); default the scene's.
    #[arg(long, conflicts_with = "steps")]
    pub duration: Option<f64>,
    /// Run this many steps instead of a duration.
    #[arg(long)]
    pub steps: Option<u64>,
    /// Particle radius (m); default the scene's.
    #[arg(long, conflicts_with_all = ["scale", "particles"])]
    pub radius: Option<f64>,
    /// The resolution of a built-in scene: `default`, or `paper` for the particle count of the
    /// paper's run (see `sph scenes`).
    #[arg(long, value_enum, default_value_t = Scale::Default, conflicts_with = "particles")]
    pub scale: Scale,
    /// Set the particle radius so that the fluid blocks hold about this many particles.
    #[arg(long, value_name = "N")]
    pub particles: Option<usize>,
    /// Seed of every random choice.
    #[arg(long)]
    pub seed: Option<u64>,
    /// Output directory; default `out/SCENE`.
    #[arg(long)]
    pub out: Option<PathBuf>,
    /// Particle frames per simulated second (0: none).
    #[arg(long, default_value_t = 30.0)]
    pub fps: f64,
    /// Frame formats, comma-separated: `ply` (binary little-endian PLY), `vtk` (ParaView's
    /// XML `.vtu`, with `fluid.pvd` listing the frames' times), `vtk-legacy` (`.vtk`), `bgeo`
    /// (Houdini's classic binary geometry, as partio and splashsurf read it), `bgeo.gz`.
    #[arg(long, default_value = "ply", value_name = "LIST")]
    pub format: String,
    /// Fluid attributes the frames carry, comma-separated (`all`, or from `velocity`,
    /// `density`, `vorticity` (|curl v|), `vorticity_vector`, `id` and the fields the
    /// turbulence model registers, e.g. `micro_rotation`); positions are always written.
    #[arg(long, default_value = "all", value_name = "LIST")]
    pub fields: String,
    /// Also write the boundary particles of every frame (`boundary_NNNNN.EXT`: velocity,
    /// volume and the index of the body), so that moving bodies show in a viewer.
    #[arg(long)]
    pub export_boundary: bool,
    /// Worker threads (default: all cores). Results do not depend on it.
    #[arg(long)]
    pub threads: Option<usize>,
    /// No progress output.
    #[arg(long)]
    pub quiet: bool,
    /// Stop with an error (exit status 1) when a solver reaches its iteration limit without
    /// reaching its tolerance; the message names the solver, the stage, the step and the error.
    #[arg(long)]
    pub strict: bool,
    /// Override one scene key by its dotted path, e.g. `--set fluid_blocks.0.velocity_m_s=[1,0,0]`.
    #[arg(long = "set", value_name = "PATH=JSON")]
    pub set: Vec<String>,
    /// Write a checkpoint every this many simulated seconds (`checkpoint_SSSSSSSS.bin`, for
    /// `sph resume`); Ctrl-C always writes one after the current step.
    #[arg(long, value_name = "S")]
    pub checkpoint_every: Option<f64>,
}

/// The resolution `--scale` asks for.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, clap::ValueEnum)]
pub enum Scale {
    /// The scene's own particle radius.
    #[default]
    Default,
    /// The paper's particle count (the paper's scenes only).
    Paper,
}

/// Loads a scene argument as a JSON document: a built-in name or a `.json` file.
pub fn load_scene_document(arg: &str) -> Result<(serde_json::Value, String), SceneError> {
    load_scene_document_at(arg, Scale::Default, None)
}

/// Loads a scene argument as a JSON document at a resolution: a built-in scene is built at
/// the paper's count (`Scale::Paper`) or at about `particles` fluid particles; a file's
/// radius is set for `particles` (a file has no paper scale).
pub fn load_scene_document_at(
    arg: &str,
    scale: Scale,
    particles: Option<usize>,
) -> Result<(serde_json::Value, String), SceneError> {
    if let Some(entry) = builtin(arg) {
        let scene = match (scale, particles) {
            (_, Some(n)) => entry.scene_with_fluid_particles(n, "--particles")?,
            (Scale::Paper, None) => entry.paper_scene("--scale")?,
            (Scale::Default, None) => entry.scene(),
        };
        let value = serde_json::to_value(&scene).map_err(|e| SceneError::Parse {
            origin: arg.to_owned(),
            key: ".".into(),
            message: e.to_string(),
        })?;
        return Ok((value, arg.to_owned()));
    }
    let path = PathBuf::from(arg);
    if !arg.ends_with(".json") && !path.exists() {
        return Err(SceneError::UnknownScene {
            name: arg.to_owned(),
            known: BUILTIN_SCENES.iter().map(|s| s.to_string()).collect(),
        });
    }
    let text = std::fs::read_to_string(&path).map_err(|source| SceneError::Io {
        path: path.clone(),
        source,
    })?;
    // Refuses duplicate keys at any depth, as `Scene::from_json` does.
    let mut value = Scene::document_from_json(&text, arg)?;
    if scale == Scale::Paper {
        return Err(SceneError::invalid(
            "--scale",
            "paper",
            format!(
                "`default` for a scene file; `paper` is for the built-in scenes of the paper ({})",
                crate::builtin::paper_scene_names().join(", ")
            ),
        ));
    }
    if let Some(n) = particles {
        let scene = Scene::from_value(value.clone(), arg)?;
        let r = radius_for_fluid_particles(
            |r| {
                let mut s = scene.clone();
                s.particle_radius_m = r;
                s
            },
            scene.particle_radius_m,
            n,
            "--particles",
        )?;
        if let Some(map) = value.as_object_mut() {
            map.insert("particle_radius_m".into(), serde_json::json!(r));
        }
    }
    Ok((value, arg.to_owned()))
}

/// The folder a scene argument's relative mesh paths resolve against: the scene file's
/// folder, or `None` for a built-in scene (whose meshes are `builtin:` names).
pub fn scene_base_dir(arg: &str) -> Option<PathBuf> {
    if builtin_scene(arg).is_some() {
        return None;
    }
    let parent = Path::new(arg).parent()?;
    Some(if parent.as_os_str().is_empty() {
        PathBuf::from(".")
    } else {
        parent.to_path_buf()
    })
}

/// Applies the run options that change the scene (`--set`, `--pressure`, ...).
pub fn scene_for_run(args: &RunArgs) -> Result<(Scene, String), SceneError> {
    let (mut doc, origin) = load_scene_document_at(&args.scene, args.scale, args.particles)?;
    // A method named on the command line replaces the scene's (keeping its parameters when it
    // is the same method; a turbulence model takes the scene's preset for it when there is
    // one); `--set` applies after, so it can tune the method chosen here.
    for (key, chosen) in [("pressure", &args.pressure), ("turbulence", &args.turbulence)] {
        let Some(name) = chosen else { continue };
        let same = doc.get(key).and_then(|m| m.get("type")).and_then(|t| t.as_str()) == Some(name.as_str());
        if !same {
            let preset = match key {
                "turbulence" => doc
                    .get("turbulence_presets")
                    .and_then(|p| p.get(name.as_str()))
                    .cloned(),
                _ => None,
            };
            let spec = preset.unwrap_or_else(|| serde_json::to_value(MethodSpec::named(name)).unwrap_or_default());
            if let Some(map) = doc.as_object_mut() {
                map.insert(key.to_owned(), spec);
            }
        }
    }
    for spec in &args.set {
        apply_override(&mut doc, spec)?;
    }
    let mut scene = Scene::from_value(doc, &origin)?;
    scene.base_dir = scene_base_dir(&args.scene);
    if let Some(d) = args.duration {
        scene.duration_s = d as sph_core::Real;
    }
    if let Some(r) = args.radius {
        scene.particle_radius_m = r as sph_core::Real;
    }
    if let Some(s) = args.seed {
        scene.seed = s;
    }
    let name = if scene.name.is_empty() {
        PathBuf::from(&args.scene)
            .file_stem()
            .map(|s| s.to_string_lossy().into_owned())
            .unwrap_or_else(|| "scene".into())
    } else {
        scene.name.clone()
    };
    Ok((scene, name))
}

fn run(args: &RunArgs, registry: &MethodRegistry) -> Result<(), SceneError> {
    if !(args.fps >= 0.0 && args.fps.is_finite()) {
        return Err(SceneError::invalid(
            "--fps",
            args.fps,
            "a non-negative number of frames per second",
        ));
    }
    let formats = FrameFormat::parse_list("--format", &args.format)?;
    let fields = FieldSelection::parse("--fields", &args.fields)?;
    let (scene, name) = scene_for_run(args)?;
    // Everything is validated and built before the output directory is created.
    let mut built = build_scene(&scene, registry)?;
    fields.check("--fields", &built.simulation.fluid)?;
    built.simulation.set_strict_solver_limits(args.strict);
    let out = args.out.clone().unwrap_or_else(|| PathBuf::from("out").join(&name));
    let opts = RunOptions {
        out_dir: Some(out.clone()),
        frames_per_second: args.fps,
        formats,
        fields,
        export_boundary: args.export_boundary,
        max_steps: args.steps,
        duration_s: if args.steps.is_some() {
            f64::INFINITY
        } else {
            scene.duration_s as f64
        },
        progress: if args.quiet {
            ProgressMode::Quiet
        } else {
            ProgressMode::Auto
        },
        keep_metrics: false,
        checkpoint_every_s: args.checkpoint_every,
        resume: None,
        interrupt: Some(interrupt_flag()),
    };
    let fluid = built.simulation.fluid.len();
    let boundary = built.simulation.boundary.len();
    if !args.quiet {
        eprintln!(
            "sph: {name}: {fluid} fluid and {boundary} boundary particles, pressure {}, turbulence {} -> {}",
            built.resolved.pressure.kind,
            built.resolved.turbulence.kind,
            out.display()
        );
    }
    let summary = run_scene(&mut built, &opts, |_, _| {})?;
    if !args.quiet {
        let rate = summary.steps as f64 * fluid as f64 / summary.wall_s.max(1e-9);
        eprintln!(
            "sph: done: {} steps, {:.4} s simulated in {:.2} s wall ({:.3} M particle-steps/s), {} frames, {} particles left the domain",
            summary.steps,
            summary.simulated_s,
            summary.wall_s,
            rate * 1e-6,
            summary.frames_written,
            summary.removed_particles
        );
    }
    Ok(())
}

/// A flag that Ctrl-C (SIGINT) sets: the run stops after its current step with a
/// checkpoint. Installed once per process; a second Ctrl-C while the step finishes does
/// nothing more.
fn interrupt_flag() -> Arc<AtomicBool> {
    static FLAG: OnceLock<Arc<AtomicBool>> = OnceLock::new();
    FLAG.get_or_init(|| {
        let flag = Arc::new(AtomicBool::new(false));
        let set = Arc::clone(&flag);
        // Without a handler (another one is installed) Ctrl-C ends the process as usual;
        // every file on disk is whole either way.
        let _ = ctrlc::set_handler(move || set.store(true, Ordering::SeqCst));
        flag
    })
    .clone()
}

fn resume(args: &ResumeArgs, registry: &MethodRegistry) -> Result<(), SceneError> {
    let (dir, file) = if args.dir.is_file() {
        let dir = args
            .dir
            .parent()
            .map(Path::to_path_buf)
            .unwrap_or_else(|| PathBuf::from("."));
        (dir, args.dir.clone())
    } else {
        let file = latest_checkpoint(&args.dir)?.ok_or_else(|| {
            SceneError::invalid(
                "DIR",
                args.dir.display(),
                "a run directory holding checkpoint_*.bin (written by `sph run --checkpoint-every S` or on Ctrl-C)",
            )
        })?;
        (args.dir.clone(), file)
    };
    let resumed = resume_from_file(&file, registry)?;
    // Writes a killed run cut short under their temporary names, never renamed into place.
    if let Ok(entries) = std::fs::read_dir(&dir) {
        for entry in entries.flatten() {
            if entry.file_name().to_string_lossy().ends_with(".partial") {
                let _ = std::fs::remove_file(entry.path());
            }
        }
    }
    let mut built = resumed.built;
    let t0 = built.simulation.time();
    built
        .simulation
        .set_strict_solver_limits(resumed.progress.settings.strict);
    let mut opts = RunOptions::resumed(dir.clone(), resumed.progress, args.quiet)?;
    for (key, v) in [("--duration", args.duration), ("--until", args.until)] {
        if let Some(v) = v
            && !(v.is_finite() && v >= 0.0)
        {
            return Err(SceneError::invalid(
                key,
                v,
                "a non-negative number of simulated seconds",
            ));
        }
    }
    if let Some(d) = args.duration {
        opts.duration_s = t0 + d;
        opts.max_steps = None;
    }
    if let Some(u) = args.until {
        opts.duration_s = u;
        opts.max_steps = None;
    }
    opts.interrupt = Some(interrupt_flag());
    if !args.quiet {
        eprintln!(
            "sph: resuming {} at step {}, t = {t0:.4} s, until t = {} s",
            file.display(),
            built.simulation.steps_done(),
            opts.duration_s
        );
    }
    let summary = run_scene(&mut built, &opts, |_, _| {})?;
    if !args.quiet {
        eprintln!(
            "sph: done: step {}, {:.4} s simulated in {:.2} s wall, {} frames in all",
            summary.steps, summary.simulated_s, summary.wall_s, summary.frames_written
        );
    }
    Ok(())
}

fn list_scenes() -> Result<(), SceneError> {
    println!("{:<16} {:>9} {:>9}  description", "scene", "default", "paper");
    for entry in CATALOGUE {
        let count = entry.scene().block_fluid_particles();
        let paper = entry
            .paper_fluid_particles
            .map(|n| format!("{n}"))
            .unwrap_or_else(|| "-".into());
        println!("{:<16} {count:>9} {paper:>9}  {}", entry.name, entry.description);
    }
    println!(
        "\nfluid particles the blocks sample at the default resolution and at the paper's (`sph run SCENE \
         --scale paper`), before solids carve fluid out; `--particles N` sets any count"
    );
    Ok(())
}

fn dispatch(cli: Cli, registry: &MethodRegistry) -> Result<(), SceneError> {
    match cli.command {
        Command::Scenes { dump: Some(name) } => {
            let scene = builtin_scene(&name).ok_or_else(|| SceneError::UnknownScene {
                name: name.clone(),
                known: BUILTIN_SCENES.iter().map(|s| s.to_string()).collect(),
            })?;
            println!("{}", scene.to_json());
            Ok(())
        }
        Command::Scenes { dump: None } => list_scenes(),
        Command::Methods => {
            println!("pressure solvers (--pressure, {{\"pressure\": {{\"type\": ...}}}}):");
            for (n, d) in registry.pressure_descriptions() {
                println!("  {n:<18} {d}");
            }
            println!("turbulence models (--turbulence, {{\"turbulence\": {{\"type\": ...}}}}):");
            for (n, d) in registry.turbulence_descriptions() {
                println!("  {n:<18} {d}");
            }
            Ok(())
        }
        Command::Compare(args) => with_threads(args.threads, || compare(&args, registry)),
        Command::Run(args) => with_threads(args.threads, || run(&args, registry)),
        Command::Resume(args) => with_threads(args.threads, || resume(&args, registry)),
    }
}

fn with_threads(
    threads: Option<usize>,
    work: impl FnOnce() -> Result<(), SceneError> + Send,
) -> Result<(), SceneError> {
    match threads {
        Some(0) => Err(SceneError::invalid("--threads", 0, "at least 1")),
        Some(n) => rayon::ThreadPoolBuilder::new()
            .num_threads(n)
            .build()
            .map_err(|e| SceneError::invalid("--threads", n, format!("a thread count the system allows ({e})")))?
            .install(work),
        None => work(),
    }
}

/// The whole `sph` program with the methods of `registry`. Exit status 2 for bad input
/// (unknown keys, out-of-range values, missing files, a checkpoint that cannot be resumed),
/// 1 for a run that failed (a diverging state, a solver limit under `--strict`, a write
/// error), 130 for a run stopped by Ctrl-C (after writing a checkpoint).
pub fn main_with_registry(registry: MethodRegistry) -> ExitCode {
    let cli = Cli::parse();
    match dispatch(cli, &registry) {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => {
            if matches!(e, SceneError::Interrupted { .. }) {
                eprintln!("sph: {e}");
                return ExitCode::from(130);
            }
            eprintln!("sph: error: {e}");
            if e.is_input_error() {
                ExitCode::from(2)
            } else {
                ExitCode::from(1)
            }
        }
    }
}
