//! `cargo xtask bench --scaling`: time per fluid particle-step, peak memory per fluid
//! particle and wall time per simulated second of DFSPH alone and under MCVSPH on the
//! benchmark geometry (`dam-break-cube`) from about 10 k to 1 M fluid particles, and of the
//! `propeller` scene at its default and its paper size.
//!
//! Every point runs in a process of its own (this program, with the hidden
//! `--scaling-point`), so that the peak resident size (`VmHWM` of `/proc/self/status`) is that
//! point's alone: the binary, the particles, the boundary, the pair lists and every buffer. A
//! point builds the scene, takes `--scaling-warmup` steps (the buffers grow to their size),
//! then times `--scaling-steps` steps; the wall time per simulated second is extrapolated
//! from those steps' mean time step (labelled so in the table), since the first steps of a
//! run are not its average.

use super::measure::{PHASE_NAMES, phases};
use super::report::{cpu_model, simd_in_use};
use sph_scenes::builtin::builtin;
use sph_scenes::scene::MethodSpec;
use sph_scenes::{MethodRegistry, SceneError, build_scene};
use std::fmt::Write as _;
use std::path::Path;
use std::process::Command;
use std::time::Instant;

/// Options of the scaling table.
#[derive(Debug, Clone, clap::Args)]
pub struct ScalingArgs {
    /// Fluid particle counts of the benchmark geometry.
    #[arg(long, default_value = "10000,30000,100000,300000,1000000", value_delimiter = ',')]
    scaling_sizes: Vec<usize>,
    /// Turbulence models under DFSPH (`none`: DFSPH alone).
    #[arg(long, default_value = "none,mcvsph", value_delimiter = ',')]
    scaling_models: Vec<String>,
    /// Steps taken before the timed ones.
    #[arg(long, default_value_t = 3)]
    scaling_warmup: u64,
    /// Timed steps per point.
    #[arg(long, default_value_t = 10)]
    scaling_steps: u64,
    /// Timed steps at the propeller's paper size.
    #[arg(long, default_value_t = 3)]
    scaling_paper_steps: u64,
    /// Leave out the propeller rows.
    #[arg(long)]
    scaling_no_propeller: bool,
    /// One point, run in this process: `SCENE:FLUID_PARTICLES:MODEL:STEPS` (0 particles: the
    /// scene's default size). Used by the table itself.
    #[arg(long, hide = true)]
    scaling_point: Option<String>,
}

impl ScalingArgs {
    /// Whether these options ask for one point (the table's own subprocess).
    pub fn is_point(&self) -> bool {
        self.scaling_point.is_some()
    }
}

/// What one point measured.
#[derive(Debug, Clone)]
struct Point {
    scene: String,
    model: String,
    fluid_particles: usize,
    boundary_particles: usize,
    build_s: f64,
    steps: u64,
    ms_per_step: f64,
    mean_dt_s: f64,
    mean_density_iterations: f64,
    mean_divergence_iterations: f64,
    peak_rss_bytes: u64,
    /// The resident size before the scene was built (the binary, its libraries, the thread
    /// pool), bytes.
    start_rss_bytes: u64,
    /// Mean ms per step of each phase, in the order of [`PHASE_NAMES`].
    phase_ms: Vec<f64>,
}

impl Point {
    fn ns_per_particle_step(&self) -> f64 {
        self.ms_per_step * 1e6 / self.fluid_particles.max(1) as f64
    }

    fn bytes_per_fluid_particle(&self) -> f64 {
        self.peak_rss_bytes as f64 / self.fluid_particles.max(1) as f64
    }

    /// The peak over the fluid particles, less what the process held before the scene.
    fn scene_bytes_per_fluid_particle(&self) -> f64 {
        self.peak_rss_bytes.saturating_sub(self.start_rss_bytes) as f64 / self.fluid_particles.max(1) as f64
    }

    fn wall_s_per_simulated_s(&self) -> f64 {
        self.ms_per_step * 1e-3 / self.mean_dt_s.max(1e-12)
    }

    fn to_line(&self) -> String {
        format!(
            "SCALING_POINT {}",
            serde_json::json!({
                "scene": self.scene,
                "model": self.model,
                "fluid_particles": self.fluid_particles,
                "boundary_particles": self.boundary_particles,
                "build_s": self.build_s,
                "steps": self.steps,
                "ms_per_step": self.ms_per_step,
                "mean_dt_s": self.mean_dt_s,
                "mean_density_iterations": self.mean_density_iterations,
                "mean_divergence_iterations": self.mean_divergence_iterations,
                "peak_rss_bytes": self.peak_rss_bytes,
                "start_rss_bytes": self.start_rss_bytes,
                "phase_ms": self.phase_ms,
            })
        )
    }

    fn from_line(line: &str) -> Option<Self> {
        let v: serde_json::Value = serde_json::from_str(line.strip_prefix("SCALING_POINT ")?).ok()?;
        Some(Self {
            scene: v["scene"].as_str()?.to_owned(),
            model: v["model"].as_str()?.to_owned(),
            fluid_particles: v["fluid_particles"].as_u64()? as usize,
            boundary_particles: v["boundary_particles"].as_u64()? as usize,
            build_s: v["build_s"].as_f64()?,
            steps: v["steps"].as_u64()?,
            ms_per_step: v["ms_per_step"].as_f64()?,
            mean_dt_s: v["mean_dt_s"].as_f64()?,
            mean_density_iterations: v["mean_density_iterations"].as_f64()?,
            mean_divergence_iterations: v["mean_divergence_iterations"].as_f64()?,
            peak_rss_bytes: v["peak_rss_bytes"].as_u64()?,
            start_rss_bytes: v["start_rss_bytes"].as_u64()?,
            phase_ms: v["phase_ms"]
                .as_array()?
                .iter()
                .map(|x| x.as_f64())
                .collect::<Option<Vec<f64>>>()?,
        })
    }
}

/// The peak resident size of this process (bytes), from `VmHWM` (Linux); 0 elsewhere.
fn peak_rss_bytes() -> u64 {
    process_status_bytes("VmHWM:")
}

/// A size (bytes) of `/proc/self/status` (Linux), such as `VmHWM:` or `VmRSS:`; 0 elsewhere.
fn process_status_bytes(key: &str) -> u64 {
    std::fs::read_to_string("/proc/self/status")
        .ok()
        .and_then(|s| {
            s.lines()
                .find(|l| l.starts_with(key))
                .and_then(|l| l.split_whitespace().nth(1))
                .and_then(|kb| kb.parse::<u64>().ok())
        })
        .map_or(0, |kb| kb * 1024)
}

/// Runs the table, or one point when `--scaling-point` is given.
pub fn run(args: &ScalingArgs, threads: usize, report: &Path) -> Result<(), SceneError> {
    if let Some(spec) = &args.scaling_point {
        let pool = rayon::ThreadPoolBuilder::new()
            .num_threads(threads)
            .build()
            .map_err(|e| SceneError::invalid("--threads", threads, e.to_string()))?;
        let point = pool.install(|| run_point(spec, args.scaling_warmup))?;
        println!("{}", point.to_line());
        return Ok(());
    }
    let mut plan: Vec<(String, usize, String, u64)> = Vec::new();
    for model in &args.scaling_models {
        for &n in &args.scaling_sizes {
            plan.push(("dam-break-cube".into(), n, model.clone(), args.scaling_steps));
        }
    }
    if !args.scaling_no_propeller {
        let paper = builtin("propeller").and_then(|s| s.paper_fluid_particles).unwrap_or(0);
        for model in &args.scaling_models {
            plan.push(("propeller".into(), 0, model.clone(), args.scaling_steps));
            plan.push(("propeller".into(), paper, model.clone(), args.scaling_paper_steps));
        }
    }
    let exe = std::env::current_exe().map_err(|e| SceneError::invalid("current_exe", "?", e.to_string()))?;
    let mut points = Vec::new();
    for (scene, n, model, steps) in &plan {
        let spec = format!("{scene}:{n}:{model}:{steps}");
        eprintln!("xtask bench --scaling: {spec} ...");
        let out = Command::new(&exe)
            .args(["bench", "--threads", &threads.to_string(), "--scaling-warmup"])
            .arg(args.scaling_warmup.to_string())
            .args(["--scaling-point", &spec])
            .output()
            .map_err(|e| SceneError::invalid("--scaling-point", &spec, e.to_string()))?;
        let stdout = String::from_utf8_lossy(&out.stdout);
        match stdout.lines().find_map(Point::from_line) {
            Some(p) => {
                eprintln!(
                    "  {} fluid particles, {:.1} ms/step, {:.1} ns per particle-step, {:.0} bytes per fluid particle",
                    p.fluid_particles,
                    p.ms_per_step,
                    p.ns_per_particle_step(),
                    p.bytes_per_fluid_particle()
                );
                points.push(p);
            }
            None => {
                return Err(SceneError::invalid(
                    "--scaling-point",
                    &spec,
                    format!(
                        "the point's process failed ({}): {}",
                        out.status,
                        String::from_utf8_lossy(&out.stderr).trim()
                    ),
                ));
            }
        }
    }
    let text = format_table(args, threads, &points);
    println!("{text}");
    let path = report.with_file_name("scaling.md");
    super::write_report(&path, &text)
}

/// Builds and runs one point in this process.
fn run_point(spec: &str, warmup: u64) -> Result<Point, SceneError> {
    let bad = |why: &str| SceneError::invalid("--scaling-point", spec, why.to_owned());
    let parts: Vec<&str> = spec.split(':').collect();
    let [scene_name, n, model, steps] = parts[..] else {
        return Err(bad("SCENE:FLUID_PARTICLES:MODEL:STEPS"));
    };
    let n: usize = n.parse().map_err(|_| bad("FLUID_PARTICLES must be a whole number"))?;
    let steps: u64 = steps.parse().map_err(|_| bad("STEPS must be a whole number"))?;
    let entry = builtin(scene_name).ok_or_else(|| bad("not a built-in scene"))?;
    let mut scene = if n == 0 {
        entry.scene()
    } else {
        entry.scene_with_fluid_particles(n, "--scaling-point")?
    };
    scene.pressure = MethodSpec::named("dfsph");
    scene.turbulence = MethodSpec::named(model);
    let registry = MethodRegistry::with_builtins();
    // Inside the thread pool's `install`: its threads already count as the process's own.
    let start_rss_bytes = process_status_bytes("VmRSS:");
    let started = Instant::now();
    let mut built = build_scene(&scene, &registry)?;
    let build_s = started.elapsed().as_secs_f64();
    let sim = &mut built.simulation;
    for _ in 0..warmup {
        sim.step()?;
    }
    let (mut wall_ms, mut dt_sum, mut density_its, mut divergence_its) = (0.0, 0.0, 0.0, 0.0);
    let mut phase_ms = vec![0.0; PHASE_NAMES.len()];
    for _ in 0..steps {
        let m = sim.step()?;
        for (sum, t) in phase_ms.iter_mut().zip(phases(&sim.last_timings())) {
            *sum += t;
        }
        wall_ms += m.step_ms;
        dt_sum += m.dt;
        density_its += m.pressure_iterations as f64;
        divergence_its += m.divergence_iterations as f64;
    }
    let k = steps.max(1) as f64;
    Ok(Point {
        scene: scene_name.to_owned(),
        model: model.to_owned(),
        fluid_particles: sim.fluid.len(),
        boundary_particles: sim.boundary.len(),
        build_s,
        steps,
        ms_per_step: wall_ms / k,
        mean_dt_s: dt_sum / k,
        mean_density_iterations: density_its / k,
        mean_divergence_iterations: divergence_its / k,
        peak_rss_bytes: peak_rss_bytes(),
        start_rss_bytes,
        phase_ms: phase_ms.iter().map(|t| t / k).collect(),
    })
}

fn format_table(args: &ScalingArgs, threads: usize, points: &[Point]) -> String {
    let mut s = String::new();
    let _ = writeln!(
        s,
        "# cargo xtask bench --scaling ({threads} threads; {} warm-up steps, then {} timed steps, {} at the paper size)\n",
        args.scaling_warmup, args.scaling_steps, args.scaling_paper_steps
    );
    let _ = writeln!(s, "CPU: {}; {}.\n", cpu_model(), simd_in_use());
    let _ = writeln!(
        s,
        "Peak memory is the process's peak resident size (binary, particles, boundary, pair lists and \
         buffers) over its fluid particles; the column after it leaves out what the process held before \
         the scene was built (the binary, its libraries and the thread pool: the `start MB`). The wall time per simulated second is extrapolated from the \
         timed steps' mean time step: the first steps of a dam break take longer steps than its average, \
         so it is a lower bound for a whole run.\n"
    );
    let _ = writeln!(
        s,
        "| scene | model | fluid particles | boundary particles | build s | density it. | divergence it. | ms / step | ns / particle-step | peak MB | bytes / fluid particle | start MB | scene bytes / fluid particle | mean dt ms | wall s / simulated s (extrapolated) |"
    );
    let _ = writeln!(s, "|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|");
    for p in points {
        let _ = writeln!(
            s,
            "| {} | {} | {} | {} | {:.1} | {:.1} | {:.1} | {:.1} | {:.1} | {:.0} | {:.0} | {:.1} | {:.0} | {:.3} | {:.1} |",
            p.scene,
            p.model,
            p.fluid_particles,
            p.boundary_particles,
            p.build_s,
            p.mean_density_iterations,
            p.mean_divergence_iterations,
            p.ms_per_step,
            p.ns_per_particle_step(),
            p.peak_rss_bytes as f64 / 1e6,
            p.bytes_per_fluid_particle(),
            p.start_rss_bytes as f64 / 1e6,
            p.scene_bytes_per_fluid_particle(),
            p.mean_dt_s * 1e3,
            p.wall_s_per_simulated_s()
        );
    }
    let _ = writeln!(
        s,
        "\n## Where the time goes (ns per particle-step, mean over the timed steps)\n\n| scene | model | fluid particles | {} |",
        PHASE_NAMES.join(" | ")
    );
    let _ = writeln!(s, "|---|---|---|{}", "---|".repeat(PHASE_NAMES.len()));
    for p in points {
        let per_particle = 1e6 / p.fluid_particles.max(1) as f64;
        let cells: Vec<String> = p.phase_ms.iter().map(|t| format!("{:.0}", t * per_particle)).collect();
        let _ = writeln!(
            s,
            "| {} | {} | {} | {} |",
            p.scene,
            p.model,
            p.fluid_particles,
            cells.join(" | ")
        );
    }
    let _ = writeln!(s, "\n## Targets\n");
    for model in &args.scaling_models {
        let rows: Vec<&Point> = points
            .iter()
            .filter(|p| p.scene == "dam-break-cube" && &p.model == model && p.fluid_particles >= 25_000)
            .collect();
        if rows.is_empty() {
            continue;
        }
        let times: Vec<f64> = rows.iter().map(|p| p.ns_per_particle_step()).collect();
        let (lo, hi) = times
            .iter()
            .fold((f64::INFINITY, 0.0_f64), |(l, h), &t| (l.min(t), h.max(t)));
        let worst_mem = rows.iter().map(|p| p.bytes_per_fluid_particle()).fold(0.0, f64::max);
        let worst_scene_mem = rows
            .iter()
            .map(|p| p.scene_bytes_per_fluid_particle())
            .fold(0.0, f64::max);
        let _ = writeln!(
            s,
            "- DFSPH / {model}, dam-break-cube from 30 k up: time per particle-step from {lo:.1} to {hi:.1} ns \
             (spread {:.0} %, bound 20 %: {}); peak memory at most {worst_mem:.0} bytes per fluid particle \
             (bound 1024: {}; {worst_scene_mem:.0} without the process's start)",
            (hi / lo - 1.0) * 100.0,
            if hi <= 1.2 * lo { "holds" } else { "**missed**" },
            if worst_mem <= 1024.0 { "holds" } else { "**missed**" },
        );
    }
    s
}
