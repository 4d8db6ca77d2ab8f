//! `cargo xtask scenes`: runs the first simulated second (or `--duration`) of each of the
//! paper's built-in scenes at its default size with one pressure solver, and reports how long
//! the build and the run took, where the fluid is at the end (extent, front, height; the final
//! fluid as `SCENE-final.ply`) and whether any entered a solid (counted every
//! [`INTERIOR_CHECK_EVERY`] steps with `sph_scenes::solid_interiors`, the counting's time taken
//! out of the run's); prints a Markdown table and writes `target/scenes/report.md` and
//! `report.csv`. A scene
//! that fails is reported with its error, the rest still run, and the command exits non-zero.

use sph_core::Simulation;
use sph_scenes::builtin::{BuiltinScene, CATALOGUE, builtin, paper_scene_names};
use sph_scenes::output::write_atomic;
use sph_scenes::runner::{RunOptions, run_scene};
use sph_scenes::scene::MethodSpec;
use sph_scenes::solid_interiors::SolidInteriors;
use sph_scenes::{MethodRegistry, SceneError, build_scene};
use std::fmt::Write as _;
use std::path::PathBuf;
use std::time::Instant;

/// Options of `cargo xtask scenes`.
#[derive(Debug, clap::Args)]
pub struct ScenesArgs {
    /// Simulated seconds per scene.
    #[arg(long, default_value_t = 1.0)]
    duration: f64,
    /// Run only these of the paper's scenes (comma-separated; default all of them).
    #[arg(long, value_delimiter = ',')]
    only: Vec<String>,
    /// The pressure solver every scene runs with.
    #[arg(long, default_value = "dfsph")]
    pressure: String,
    /// Worker threads.
    #[arg(long, default_value_t = 2)]
    threads: usize,
    /// Output folder.
    #[arg(long, default_value = "target/scenes")]
    out: PathBuf,
}

/// What the build gave.
#[derive(Debug, Clone)]
struct Built {
    fluid_start: usize,
    boundary: usize,
    build_s: f64,
}

/// What the run gave, measured on the final state.
#[derive(Debug, Clone)]
struct Ran {
    fluid_end: usize,
    emitted: usize,
    removed: usize,
    steps: u64,
    simulated_s: f64,
    wall_s: f64,
    where_fluid: FluidExtent,
    density_error_avg_percent: f64,
    /// The most fluid particles found inside solids at one check (every
    /// [`INTERIOR_CHECK_EVERY`] steps), and the number of checks.
    inside_solids_max: usize,
    interior_checks: usize,
}

/// Steps between two counts of the fluid inside solids (a count costs about a step's
/// neighbour search; its time is taken out of the run's).
const INTERIOR_CHECK_EVERY: u64 = 5;

/// One scene's row of the report.
#[derive(Debug, Clone)]
struct Row {
    name: &'static str,
    paper_fluid_particles: Option<usize>,
    built: Option<Built>,
    ran: Option<Ran>,
    error: Option<String>,
}

/// Where the fluid is (m); `None` throughout when there is no fluid left.
#[derive(Debug, Clone, Copy, Default, PartialEq)]
struct FluidExtent {
    min_x: Option<f64>,
    max_x: Option<f64>,
    /// The 99th percentile of x: the front, robust to a few splashes ahead of it.
    front_x: Option<f64>,
    max_y: Option<f64>,
    /// The 99th percentile of y: the height of the fluid.
    height_y: Option<f64>,
    mean_y: Option<f64>,
}

/// The `p`-th percentile (0 to 100) of `values`, interpolating linearly between the two
/// nearest ranks (rank `p / 100 (n - 1)` of the sorted values, as NumPy's default); `None`
/// for no values or `p` outside 0 to 100. NaNs sort above every number.
fn percentile(values: &[f64], p: f64) -> Option<f64> {
    if values.is_empty() || !(0.0..=100.0).contains(&p) {
        return None;
    }
    let mut sorted = values.to_vec();
    sorted.sort_unstable_by(f64::total_cmp);
    let rank = p / 100.0 * (sorted.len() - 1) as f64;
    let below = rank.floor() as usize;
    let above = (below + 1).min(sorted.len() - 1);
    let t = rank - below as f64;
    Some(sorted[below] + t * (sorted[above] - sorted[below]))
}

/// Extent, front and height of the fluid at `positions`.
fn fluid_extent(positions: &[sph_core::Vec3]) -> FluidExtent {
    if positions.is_empty() {
        return FluidExtent::default();
    }
    let xs: Vec<f64> = positions.iter().map(|p| p.x as f64).collect();
    let ys: Vec<f64> = positions.iter().map(|p| p.y as f64).collect();
    FluidExtent {
        min_x: xs.iter().copied().reduce(f64::min),
        max_x: xs.iter().copied().reduce(f64::max),
        front_x: percentile(&xs, 99.0),
        max_y: ys.iter().copied().reduce(f64::max),
        height_y: percentile(&ys, 99.0),
        mean_y: Some(ys.iter().sum::<f64>() / ys.len() as f64),
    }
}

/// The paper's scenes that `--only` names (all of them, in catalogue order, when it names
/// none), each once, in the order given; an error naming `--only` and listing the paper's
/// scenes for a name that is not one of them.
fn select_scenes(only: &[String]) -> Result<Vec<&'static BuiltinScene>, SceneError> {
    if only.is_empty() {
        return Ok(CATALOGUE.iter().filter(|s| s.paper_fluid_particles.is_some()).collect());
    }
    let mut chosen: Vec<&'static BuiltinScene> = Vec::new();
    for name in only {
        let name = name.trim();
        let scene = builtin(name)
            .filter(|s| s.paper_fluid_particles.is_some())
            .ok_or_else(|| {
                SceneError::invalid(
                    "--only",
                    format!("`{name}`"),
                    format!(
                        "one or more of the paper's scenes, comma-separated: {}",
                        paper_scene_names().join(", ")
                    ),
                )
            })?;
        if !chosen.iter().any(|c| c.name == scene.name) {
            chosen.push(scene);
        }
    }
    Ok(chosen)
}

/// Runs the scenes and prints (and writes) the report; `Ok(false)` when a scene failed.
pub fn run(args: &ScenesArgs) -> Result<bool, SceneError> {
    if !(args.duration.is_finite() && args.duration > 0.0) {
        return Err(SceneError::invalid(
            "--duration",
            args.duration,
            "a positive number of simulated seconds",
        ));
    }
    let scenes = select_scenes(&args.only)?;
    let registry = MethodRegistry::with_builtins();
    let known = registry.pressure_names();
    if !known.contains(&args.pressure) {
        return Err(SceneError::UnknownMethod {
            kind: "pressure solver",
            name: args.pressure.clone(),
            field: "--pressure".into(),
            known,
        });
    }
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(args.threads)
        .build()
        .map_err(|e| SceneError::invalid("--threads", args.threads, e.to_string()))?;
    pool.install(|| run_in_pool(args, &registry, &scenes))
}

fn run_in_pool(
    args: &ScenesArgs,
    registry: &MethodRegistry,
    scenes: &[&'static BuiltinScene],
) -> Result<bool, SceneError> {
    std::fs::create_dir_all(&args.out).map_err(|source| SceneError::Write {
        path: args.out.clone(),
        source,
    })?;
    let started = Instant::now();
    let mut rows = Vec::with_capacity(scenes.len());
    for entry in scenes {
        let mut row = Row {
            name: entry.name,
            paper_fluid_particles: entry.paper_fluid_particles,
            built: None,
            ran: None,
            error: None,
        };
        if let Err(e) = run_one(args, registry, entry, &mut row) {
            eprintln!("xtask scenes: {}: FAILED: {e}", entry.name);
            row.error = Some(e);
        }
        rows.push(row);
    }
    let failed = rows.iter().filter(|r| r.error.is_some()).count();
    let wall_s = started.elapsed().as_secs_f64();
    let report = format_markdown(args, &rows, wall_s);
    println!("{report}");
    let md = args.out.join("report.md");
    let csv = args.out.join("report.csv");
    write_atomic(&csv, format_csv(&rows).as_bytes())?;
    write_atomic(&md, report.as_bytes())?;
    eprintln!(
        "xtask scenes: {} of {} scenes ran in {wall_s:.0} s; report written to {} and {}",
        rows.len() - failed,
        rows.len(),
        md.display(),
        csv.display()
    );
    if failed > 0 {
        eprintln!("xtask scenes: {failed} scene(s) failed");
    }
    Ok(failed == 0)
}

/// Builds and runs one scene, filling `row` as it goes; the error says which stage failed.
fn run_one(args: &ScenesArgs, registry: &MethodRegistry, entry: &BuiltinScene, row: &mut Row) -> Result<(), String> {
    let name = entry.name;
    let mut scene = entry.scene();
    if scene.pressure.kind != args.pressure {
        scene.pressure = MethodSpec::named(&args.pressure);
    }
    eprintln!("xtask scenes: {name} (r = {} m) building ...", scene.particle_radius_m);
    let build_started = Instant::now();
    let mut built = build_scene(&scene, registry).map_err(|e| format!("build: {e}"))?;
    let build_s = build_started.elapsed().as_secs_f64();
    let fluid_start = built.simulation.fluid.len();
    let boundary = built.simulation.boundary.len();
    row.built = Some(Built {
        fluid_start,
        boundary,
        build_s,
    });
    eprintln!(
        "xtask scenes: {name}: built in {build_s:.1} s ({fluid_start} fluid, {boundary} boundary particles); running {} s with {} ...",
        args.duration, args.pressure
    );
    let opts = RunOptions {
        keep_metrics: false,
        ..RunOptions::in_memory(args.duration, None)
    };
    let interiors = SolidInteriors::new(&built.resolved).map_err(|e| format!("build: {e}"))?;
    let (mut inside_max, mut checks, mut check_s) = (0usize, 0usize, 0.0f64);
    let run_started = Instant::now();
    // A progress line at every tenth of the duration (not at the end: the summary follows).
    let tenth = args.duration / 10.0;
    let mut next_report = tenth;
    let on_step = |sim: &Simulation, _: &sph_core::StepMetrics| {
        if sim.steps_done().is_multiple_of(INTERIOR_CHECK_EVERY) && !interiors.is_empty() {
            let started = Instant::now();
            inside_max = inside_max.max(interiors.total_fluid_inside(sim));
            checks += 1;
            check_s += started.elapsed().as_secs_f64();
        }
        let t = sim.time();
        if t < next_report * (1.0 - 1e-9) {
            return;
        }
        while next_report <= t * (1.0 + 1e-9) {
            next_report += tenth;
        }
        if t < args.duration * (1.0 - 1e-9) {
            eprintln!(
                "xtask scenes: {name}: t = {t:.3} s, step {}, {} fluid particles, {:.0} s wall",
                sim.steps_done(),
                sim.fluid.len(),
                run_started.elapsed().as_secs_f64()
            );
        }
    };
    let summary = run_scene(&mut built, &opts, on_step).map_err(|e| {
        format!(
            "run: {e} (at t = {:.4} s, step {})",
            built.simulation.time(),
            built.simulation.steps_done()
        )
    })?;
    let sim = &built.simulation;
    // The fluid at the end, for a viewer (ParaView, Houdini, Blender): where it is.
    let frame = args.out.join(format!("{name}-final.ply"));
    let particles = sph_scenes::output::particle_frame::ParticleFrame::of_fluid(
        &sim.fluid,
        sim.time(),
        &sph_scenes::output::particle_frame::FieldSelection::All,
    );
    write_atomic(&frame, &sph_scenes::output::FrameFormat::Ply.encode(&particles))
        .map_err(|e| format!("write: {e}"))?;
    let ran = Ran {
        fluid_end: sim.fluid.len(),
        emitted: sim.emitted_particles(),
        removed: summary.removed_particles,
        steps: summary.steps,
        simulated_s: summary.simulated_s,
        wall_s: summary.wall_s - check_s,
        where_fluid: fluid_extent(&sim.fluid.positions),
        density_error_avg_percent: summary.last.density_error_avg_percent,
        inside_solids_max: inside_max,
        interior_checks: checks,
    };
    eprintln!(
        "xtask scenes: {name}: {} steps in {:.1} s ({:.1} wall s / simulated s); front x = {}, height y = {} m",
        ran.steps,
        ran.wall_s,
        ran.wall_s / ran.simulated_s.max(1e-12),
        opt(ran.where_fluid.front_x, 3).unwrap_or_else(|| "-".into()),
        opt(ran.where_fluid.height_y, 3).unwrap_or_else(|| "-".into()),
    );
    row.ran = Some(ran);
    Ok(())
}

fn opt(v: Option<f64>, decimals: usize) -> Option<String> {
    v.map(|v| format!("{v:.decimals$}"))
}

/// The report's columns: the Markdown header and the CSV header of each.
const COLUMNS: &[(&str, &str)] = &[
    ("scene", "scene"),
    ("paper fluid particles", "paper_fluid_particles"),
    ("fluid at start", "fluid_start"),
    ("fluid at end", "fluid_end"),
    ("boundary", "boundary"),
    ("emitted", "emitted"),
    ("removed", "removed"),
    ("build s", "build_s"),
    ("steps", "steps"),
    ("simulated s", "simulated_s"),
    ("run wall s", "run_wall_s"),
    ("wall s / simulated s", "wall_s_per_simulated_s"),
    ("ms / step", "ms_per_step"),
    ("min x m", "min_x_m"),
    ("max x m", "max_x_m"),
    ("front x m (p99)", "front_x_p99_m"),
    ("max y m", "max_y_m"),
    ("height y m (p99)", "height_y_p99_m"),
    ("mean y m", "mean_y_m"),
    ("density error avg % (last step)", "density_error_avg_percent"),
    ("fluid inside solids (most at a check)", "fluid_inside_solids_max"),
    ("checks", "interior_checks"),
    ("error", "error"),
];

/// One row's cells, in the order of [`COLUMNS`]; `None` for what was not measured.
fn cells(r: &Row) -> Vec<Option<String>> {
    let b = r.built.as_ref();
    let ran = r.ran.as_ref();
    let w = ran.map(|x| x.where_fluid).unwrap_or_default();
    vec![
        Some(r.name.to_owned()),
        r.paper_fluid_particles.map(|n| n.to_string()),
        b.map(|b| b.fluid_start.to_string()),
        ran.map(|x| x.fluid_end.to_string()),
        b.map(|b| b.boundary.to_string()),
        ran.map(|x| x.emitted.to_string()),
        ran.map(|x| x.removed.to_string()),
        b.map(|b| format!("{:.2}", b.build_s)),
        ran.map(|x| x.steps.to_string()),
        ran.map(|x| format!("{:.4}", x.simulated_s)),
        ran.map(|x| format!("{:.2}", x.wall_s)),
        ran.map(|x| format!("{:.1}", x.wall_s / x.simulated_s.max(1e-12))),
        ran.map(|x| format!("{:.1}", 1e3 * x.wall_s / x.steps.max(1) as f64)),
        opt(w.min_x, 3),
        opt(w.max_x, 3),
        opt(w.front_x, 3),
        opt(w.max_y, 3),
        opt(w.height_y, 3),
        opt(w.mean_y, 3),
        ran.map(|x| format!("{:.3}", x.density_error_avg_percent)),
        ran.map(|x| x.inside_solids_max.to_string()),
        ran.map(|x| x.interior_checks.to_string()),
        r.error.clone(),
    ]
}

fn format_markdown(args: &ScenesArgs, rows: &[Row], wall_s: f64) -> String {
    let mut s = String::new();
    let _ = writeln!(
        s,
        "# cargo xtask scenes: the paper's scenes at default size, {} s simulated with {} ({} threads)\n",
        args.duration, args.pressure, args.threads
    );
    let failed = rows.iter().filter(|r| r.error.is_some()).count();
    let _ = writeln!(
        s,
        "{} of {} scenes ran, in {wall_s:.0} s. Front and height are the 99th percentiles of the final fluid \
         positions' x and y; ms / step is the run's wall time over its steps.\n",
        rows.len() - failed,
        rows.len()
    );
    let header: Vec<&str> = COLUMNS.iter().map(|c| c.0).collect();
    let _ = writeln!(s, "| {} |", header.join(" | "));
    let _ = writeln!(s, "|{}", "---|".repeat(COLUMNS.len()));
    for r in rows {
        let line: Vec<String> = cells(r)
            .into_iter()
            .map(|c| c.map_or_else(|| "-".to_owned(), |c| markdown_cell(&c)))
            .collect();
        let _ = writeln!(s, "| {} |", line.join(" | "));
    }
    s
}

fn format_csv(rows: &[Row]) -> String {
    let mut s = String::new();
    let header: Vec<&str> = COLUMNS.iter().map(|c| c.1).collect();
    let _ = writeln!(s, "{}", header.join(","));
    for r in rows {
        let line: Vec<String> = cells(r)
            .into_iter()
            .map(|c| c.map_or_else(String::new, |c| csv_field(&c)))
            .collect();
        let _ = writeln!(s, "{}", line.join(","));
    }
    s
}

/// A Markdown table cell: one line, with `|` escaped.
fn markdown_cell(text: &str) -> String {
    text.replace(['\n', '\r'], " ").replace('|', "\\|")
}

/// A CSV field (RFC 4180): quoted, with quotes doubled, when it holds a comma, quote or line
/// break.
fn csv_field(text: &str) -> String {
    if text.contains([',', '"', '\n', '\r']) {
        format!("\"{}\"", text.replace('"', "\"\""))
    } else {
        text.to_owned()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn percentile_interpolates_between_ranks() {
        let v: Vec<f64> = (0..100).map(f64::from).collect();
        let p99 = percentile(&v, 99.0).unwrap();
        assert!((p99 - 98.01).abs() < 1e-9, "{p99}");
        let v: Vec<f64> = (0..=100).rev().map(f64::from).collect();
        assert_eq!(percentile(&v, 99.0), Some(99.0));
        assert_eq!(percentile(&v, 0.0), Some(0.0));
        assert_eq!(percentile(&v, 100.0), Some(100.0));
        assert_eq!(percentile(&v, 50.0), Some(50.0));
        assert_eq!(percentile(&[3.5], 99.0), Some(3.5));
        assert_eq!(percentile(&[], 99.0), None);
        assert_eq!(percentile(&v, 101.0), None);
        assert_eq!(percentile(&v, f64::NAN), None);
    }

    #[test]
    fn the_extent_ignores_a_few_splashes_in_the_front() {
        let mut points: Vec<sph_core::Vec3> = (0..1000)
            .map(|i| {
                sph_core::Vec3::new(
                    (i % 100) as sph_core::Real * 0.01,
                    (i / 100) as sph_core::Real * 0.1,
                    0.0,
                )
            })
            .collect();
        points.push(sph_core::Vec3::new(5.0, 0.0, 0.0));
        let e = fluid_extent(&points);
        assert_eq!(e.min_x, Some(0.0));
        assert_eq!(e.max_x, Some(5.0));
        let front = e.front_x.unwrap();
        assert!((0.97..1.0).contains(&front), "{front}");
        assert!((e.max_y.unwrap() - 0.9).abs() < 1e-6);
        assert!(e.mean_y.unwrap() > 0.4 && e.mean_y.unwrap() < 0.45);
        assert_eq!(fluid_extent(&[]), FluidExtent::default());
    }

    #[test]
    fn only_picks_paper_scenes_and_refuses_others() {
        let all: Vec<&str> = select_scenes(&[]).unwrap().iter().map(|s| s.name).collect();
        assert_eq!(all, paper_scene_names());
        assert_eq!(all.len(), 5);
        let names = |v: &[&str]| -> Result<Vec<&str>, String> {
            let owned: Vec<String> = v.iter().map(|s| s.to_string()).collect();
            select_scenes(&owned)
                .map(|s| s.iter().map(|s| s.name).collect())
                .map_err(|e| e.to_string())
        };
        assert_eq!(names(&["boat", " propeller", "boat"]).unwrap(), ["boat", "propeller"]);
        for bad in ["nope", "hydrostatic", ""] {
            let e = names(&["boat", bad]).unwrap_err();
            assert!(
                e.contains("--only") && e.contains("falling-column") && e.contains("obstacles"),
                "{e}"
            );
        }
    }

    #[test]
    fn every_row_has_a_cell_per_column_and_errors_are_escaped() {
        let row = Row {
            name: "boat",
            paper_fluid_particles: Some(2_500_000),
            built: None,
            ran: None,
            error: Some("build: a | b, \"c\"\nd".into()),
        };
        assert_eq!(cells(&row).len(), COLUMNS.len());
        let csv = format_csv(std::slice::from_ref(&row));
        // The empty cells between the paper count and the error.
        let empty = COLUMNS.len() - 3;
        let expected = format!("boat,2500000{}\"build: a | b, \"\"c\"\"\nd\"\n", ",".repeat(empty + 1));
        let header = COLUMNS.iter().map(|c| c.1).collect::<Vec<_>>().join(",");
        assert_eq!(csv.lines().next(), Some(header.as_str()));
        assert!(csv.ends_with(&expected), "{csv}");
        assert_eq!(markdown_cell("a | b\nc"), "a \\| b c");
    }
}
