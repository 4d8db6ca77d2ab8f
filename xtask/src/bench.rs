//! `cargo xtask bench`: runs `dam-break-cube` with each requested pressure solver (under no
//! turbulence model) and each requested turbulence model (under DFSPH) for a fixed simulated
//! time, and prints particle-steps per second, iterations, ms per step, the ratio of each to
//! DFSPH alone, and where the step's time goes.

use sph_core::StepTimings;
use sph_scenes::runner::{RunOptions, run_scene};
use sph_scenes::scene::MethodSpec;
use sph_scenes::{MethodRegistry, SceneError, build_scene, builtin_scene};
use std::fmt::Write as _;
use std::path::PathBuf;

/// Options of `cargo xtask bench`.
#[derive(Debug, clap::Args)]
pub struct BenchArgs {
    /// Simulated seconds per configuration.
    #[arg(long, default_value_t = 1.0)]
    duration: f64,
    /// Pressure solvers to measure under no turbulence model (comma-separated).
    #[arg(long, default_value = "dfsph,iisph,wcsph", value_delimiter = ',')]
    pressure: Vec<String>,
    /// Turbulence models to measure under DFSPH (comma-separated; `none` is always measured).
    #[arg(long, default_value = "", value_delimiter = ',')]
    turbulence: Vec<String>,
    /// Steps (instead of the duration) for models whose cost is quadratic (full_biot_savart).
    #[arg(long, default_value_t = 5)]
    quadratic_model_steps: u64,
    /// Worker threads.
    #[arg(long, default_value_t = 2)]
    threads: usize,
    /// The scene.
    #[arg(long, default_value = "dam-break-cube")]
    scene: String,
    /// Where the Markdown report goes.
    #[arg(long, default_value = "target/bench/report.md")]
    report: PathBuf,
}

/// One measured configuration.
#[derive(Debug, Clone)]
struct Measured {
    pressure: String,
    turbulence: String,
    particles: usize,
    steps: u64,
    simulated_s: f64,
    wall_s: f64,
    mean_density_iterations: f64,
    mean_divergence_iterations: f64,
    mean_ms_per_step: f64,
    profile: StepTimings,
    model_counters: Vec<(&'static str, f64)>,
}

impl Measured {
    fn particle_steps_per_s(&self) -> f64 {
        self.particles as f64 * self.steps as f64 / self.wall_s.max(1e-12)
    }
}

fn measure(
    registry: &MethodRegistry,
    scene_name: &str,
    pressure: &str,
    turbulence: &str,
    duration: f64,
    steps: Option<u64>,
) -> Result<Measured, SceneError> {
    let mut scene = builtin_scene(scene_name).ok_or_else(|| SceneError::UnknownScene {
        name: scene_name.to_owned(),
        known: sph_scenes::BUILTIN_SCENES.iter().map(|s| s.to_string()).collect(),
    })?;
    if scene.pressure.kind != pressure {
        scene.pressure = MethodSpec::named(pressure);
    }
    scene.turbulence = MethodSpec::named(turbulence);
    let mut built = build_scene(&scene, registry)?;
    let particles = built.simulation.fluid.len();
    let mut profile = StepTimings::default();
    let opts = RunOptions::in_memory(if steps.is_some() { f64::INFINITY } else { duration }, steps);
    let summary = run_scene(&mut built, &opts, |sim, _| {
        let t = sim.last_timings();
        profile.prepare_ms += t.prepare_ms;
        profile.divergence_ms += t.divergence_ms;
        profile.forces_ms += t.forces_ms;
        profile.turbulence_ms += t.turbulence_ms;
        profile.projection_ms += t.projection_ms;
        profile.advance_ms += t.advance_ms;
        profile.neighbors_ms += t.neighbors_ms;
        profile.diagnostics_ms += t.diagnostics_ms;
    })?;
    let n = summary.steps.max(1) as f64;
    let mean = |f: fn(&sph_core::StepMetrics) -> f64| summary.metrics.iter().skip(1).map(f).sum::<f64>() / n;
    for slot in [
        &mut profile.prepare_ms,
        &mut profile.divergence_ms,
        &mut profile.forces_ms,
        &mut profile.turbulence_ms,
        &mut profile.projection_ms,
        &mut profile.advance_ms,
        &mut profile.neighbors_ms,
        &mut profile.diagnostics_ms,
    ] {
        *slot /= n;
    }
    Ok(Measured {
        pressure: pressure.to_owned(),
        turbulence: turbulence.to_owned(),
        particles,
        steps: summary.steps,
        simulated_s: summary.simulated_s,
        wall_s: summary.wall_s,
        mean_density_iterations: mean(|m| m.pressure_iterations as f64),
        mean_divergence_iterations: mean(|m| m.divergence_iterations as f64),
        mean_ms_per_step: mean(|m| m.step_ms),
        profile,
        model_counters: summary.model_counters.iter().map(|(k, v)| (*k, v / n)).collect(),
    })
}

/// Runs the benchmark and prints (and writes) its report.
pub fn run(args: &BenchArgs) -> Result<(), SceneError> {
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(args.threads)
        .build()
        .map_err(|e| SceneError::invalid("--threads", args.threads, e.to_string()))?;
    pool.install(|| run_in_pool(args))
}

fn run_in_pool(args: &BenchArgs) -> Result<(), SceneError> {
    let registry = MethodRegistry::with_builtins();
    let mut rows: Vec<Measured> = Vec::new();
    let mut configs: Vec<(String, String)> = args.pressure.iter().map(|p| (p.clone(), "none".to_owned())).collect();
    if !configs.iter().any(|(p, _)| p == "dfsph") {
        configs.insert(0, ("dfsph".into(), "none".into()));
    }
    for t in args.turbulence.iter().filter(|t| !t.is_empty() && *t != "none") {
        configs.push(("dfsph".into(), t.clone()));
    }
    for (p, t) in &configs {
        let steps = (t == "full_biot_savart").then_some(args.quadratic_model_steps);
        eprintln!("xtask bench: {} with {p} / {t} ...", args.scene);
        let m = measure(&registry, &args.scene, p, t, args.duration, steps)?;
        eprintln!(
            "  {} steps, {:.1} ms/step, {:.3} M particle-steps/s",
            m.steps,
            m.mean_ms_per_step,
            m.particle_steps_per_s() * 1e-6
        );
        rows.push(m);
    }
    let report = format_report(args, &rows);
    println!("{report}");
    if let Some(dir) = args.report.parent() {
        std::fs::create_dir_all(dir).map_err(|source| SceneError::Write {
            path: dir.to_path_buf(),
            source,
        })?;
    }
    std::fs::write(&args.report, &report).map_err(|source| SceneError::Write {
        path: args.report.clone(),
        source,
    })?;
    eprintln!("xtask bench: report written to {}", args.report.display());
    Ok(())
}

fn format_report(args: &BenchArgs, rows: &[Measured]) -> String {
    let mut s = String::new();
    let base = rows.iter().find(|r| r.pressure == "dfsph" && r.turbulence == "none");
    let _ = writeln!(
        s,
        "# cargo xtask bench: {} ({} threads, {} s simulated per configuration)\n",
        args.scene, args.threads, args.duration
    );
    let _ = writeln!(
        s,
        "| pressure | turbulence | fluid particles | steps | simulated s | mean density it. | mean divergence it. | wall s / simulated s | ms / step | M particle-steps / s | ms / step vs DFSPH | iterations vs DFSPH |"
    );
    let _ = writeln!(s, "|---|---|---|---|---|---|---|---|---|---|---|---|");
    for r in rows {
        let (ratio_ms, ratio_it) = match base {
            Some(b) => (
                format!("{:.2}", r.mean_ms_per_step / b.mean_ms_per_step),
                format!("{:.2}", r.mean_density_iterations / b.mean_density_iterations.max(1e-9)),
            ),
            None => ("-".into(), "-".into()),
        };
        let _ = writeln!(
            s,
            "| {} | {} | {} | {} | {:.3} | {:.2} | {:.2} | {:.1} | {:.1} | {:.3} | {} | {} |",
            r.pressure,
            r.turbulence,
            r.particles,
            r.steps,
            r.simulated_s,
            r.mean_density_iterations,
            r.mean_divergence_iterations,
            r.wall_s / r.simulated_s.max(1e-12),
            r.mean_ms_per_step,
            r.particle_steps_per_s() * 1e-6,
            ratio_ms,
            ratio_it
        );
    }
    let _ = writeln!(s, "\n## Where a step's time goes (mean ms per step)\n");
    let _ = writeln!(
        s,
        "| pressure | turbulence | neighbours + density | prepare | divergence solve | forces + prediction | turbulence model | density solve | advance | diagnostics |"
    );
    let _ = writeln!(s, "|---|---|---|---|---|---|---|---|---|---|");
    for r in rows {
        let p = &r.profile;
        let _ = writeln!(
            s,
            "| {} | {} | {:.2} | {:.2} | {:.2} | {:.2} | {:.2} | {:.2} | {:.2} | {:.2} |",
            r.pressure,
            r.turbulence,
            p.neighbors_ms,
            p.prepare_ms,
            p.divergence_ms,
            p.forces_ms,
            p.turbulence_ms,
            p.projection_ms,
            p.advance_ms,
            p.diagnostics_ms
        );
    }
    let with_counters: Vec<&Measured> = rows.iter().filter(|r| !r.model_counters.is_empty()).collect();
    if !with_counters.is_empty() {
        let _ = writeln!(s, "\n## Turbulence model counters (mean per step)\n");
        for r in with_counters {
            let items: Vec<String> = r.model_counters.iter().map(|(k, v)| format!("{k} = {v:.4}")).collect();
            let _ = writeln!(s, "- {} / {}: {}", r.pressure, r.turbulence, items.join(", "));
        }
    }
    s
}
