//! `cargo xtask stability`: every pressure solver under every turbulence model for 2
//! simulated seconds of `dam-break` (through the impact on the far wall and the run-up) and
//! of `propeller` at about 10 000 fluid particles. Per run: whether it finished without a
//! `SimError` (a non-finite or runaway state, a particle beyond every extent), the most
//! fluid particles found through a wall (beyond a container's closed face by more than a
//! particle radius, within the face's extent and not having left over an open face, checked
//! every step; or inside a solid, checked every 10 steps), and the largest total energy
//! over its initial value where nothing drives the flow (`dam-break`). Writes
//! `target/stability/report.md` and `report.csv`; exits non-zero when a run fails a check.
//! Resumable: a run whose row is in `report.csv` is not run again.

use sph_core::{Real, Simulation};
use sph_scenes::builtin::builtin;
use sph_scenes::output::write_atomic;
use sph_scenes::runner::{RunOptions, run_scene};
use sph_scenes::scene::{BoxFace, MethodSpec, Scene, Shape};
use sph_scenes::solid_interiors::SolidInteriors;
use sph_scenes::{MethodRegistry, SceneError, build_scene};
use std::collections::HashSet;
use std::path::PathBuf;
use std::time::Instant;

/// Options of `cargo xtask stability`.
#[derive(Debug, clap::Args)]
pub struct StabilityArgs {
    /// Simulated seconds per run.
    #[arg(long, default_value_t = 2.0)]
    duration: f64,
    /// Simulated seconds of the runs with `full_biot_savart` (at most `--duration`). Its
    /// default summation is the local expansions from 200 particles and the tree code
    /// from 16 000 on; with
    /// `{"method": "direct"}`, quadratic in the particle count, 2 s of WCSPH on `dam-break`
    /// (about 30 000 steps per simulated second) would take about ten hours on two cores.
    #[arg(long, default_value_t = 2.0)]
    full_biot_savart_duration: f64,
    /// Fluid particles of the reduced `propeller`.
    #[arg(long, default_value_t = 10_000)]
    propeller_particles: usize,
    /// Fluid particles of `dam-break` (0: its default 12 800). WCSPH's acoustic limit makes
    /// its 2 s the table's longest runs (about 60 000 steps at the default size).
    #[arg(long, default_value_t = 0)]
    dam_break_particles: usize,
    /// Scenes (comma-separated, from `dam-break` and `propeller`).
    #[arg(long, default_value = "dam-break,propeller", value_delimiter = ',')]
    scenes: Vec<String>,
    /// Pressure solvers (comma-separated).
    #[arg(long, default_value = "dfsph,iisph,wcsph", value_delimiter = ',')]
    pressure: Vec<String>,
    /// Turbulence models (comma-separated; default every registered one).
    #[arg(long, value_delimiter = ',')]
    turbulence: Vec<String>,
    /// Worker threads.
    #[arg(long, default_value_t = 2)]
    threads: usize,
    /// Output folder.
    #[arg(long, default_value = "target/stability")]
    out: PathBuf,
}

/// How often fluid is looked for inside solids (steps); container walls are checked every
/// step.
const SOLID_CHECK_EVERY: u64 = 10;

const CSV_HEADER: &str = "scene,pressure,turbulence,fluid_particles,steps,simulated_s,wall_s,error,through_walls_max,max_energy_over_initial,energy_checked,result";

/// One run's measurements.
struct Row {
    scene: String,
    pressure: String,
    turbulence: String,
    fluid: usize,
    steps: u64,
    simulated_s: f64,
    wall_s: f64,
    error: String,
    through_walls: usize,
    energy_ratio: f64,
    energy_checked: bool,
}

impl Row {
    fn passed(&self) -> bool {
        self.error.is_empty() && self.through_walls == 0 && (!self.energy_checked || self.energy_ratio <= 1.0)
    }

    fn csv(&self) -> String {
        format!(
            "{},{},{},{},{},{:.4},{:.1},{},{},{:.6},{},{}",
            self.scene,
            self.pressure,
            self.turbulence,
            self.fluid,
            self.steps,
            self.simulated_s,
            self.wall_s,
            self.error.replace([',', '\n'], ";"),
            self.through_walls,
            self.energy_ratio,
            self.energy_checked,
            if self.passed() { "pass" } else { "FAIL" }
        )
    }
}

/// A box container's inner corners (m) and `open[axis][side]`.
type ContainerBox = ([Real; 3], [Real; 3], [[bool; 2]; 3]);

/// The closed faces of the scene's box containers, and which fluid particles went through
/// one: beyond a closed face by more than a particle radius while within the face's extent
/// along the other two axes (below the rim of an open-topped tank), and not having passed an
/// open face's plane (above the rim) since they were last inside. A splash that flies over
/// the rim, or grazes it, and lands outside is not a particle through a wall.
struct Walls {
    boxes: Vec<ContainerBox>,
    tolerance: Real,
    /// Ids of the fluid particles that are, or were since they were last inside every
    /// container, beyond an open face.
    over_open_face: HashSet<u32>,
}

impl Walls {
    fn new(scene: &Scene) -> Self {
        let boxes = scene
            .solids
            .iter()
            .filter_map(|s| match &s.shape {
                Shape::BoxContainer {
                    min,
                    max,
                    open_top,
                    open_faces,
                    ..
                } => Some((*min, *max, BoxFace::open_mask(*open_top, open_faces))),
                _ => None,
            })
            .collect();
        Self {
            boxes,
            tolerance: scene.particle_radius_m,
            over_open_face: HashSet::new(),
        }
    }

    /// Updates which particles left over an open face and returns how many are through a
    /// closed one now. Called every step, so that a particle is seen above a rim before it
    /// falls past it.
    fn through(&mut self, sim: &Simulation) -> usize {
        let t = self.tolerance;
        let mut through = 0;
        for (p, id) in sim.fluid.positions.iter().zip(&sim.fluid.ids) {
            let mut inside_all = true;
            let mut over_open = false;
            let mut beyond_closed = false;
            for (min, max, open) in &self.boxes {
                // Beyond side `side` of axis `k`: past the plane of an open face, or farther
                // than a particle radius past a closed one (whose particles lie on it).
                let beyond = |k: usize, side: usize| {
                    let slack = if open[k][side] { 0.0 } else { t };
                    if side == 0 {
                        p[k] < min[k] - slack
                    } else {
                        p[k] > max[k] + slack
                    }
                };
                for k in 0..3 {
                    for side in 0..2 {
                        if !beyond(k, side) {
                            continue;
                        }
                        inside_all = false;
                        if open[k][side] {
                            over_open = true;
                        } else if (0..3).filter(|&j| j != k).all(|j| !beyond(j, 0) && !beyond(j, 1)) {
                            beyond_closed = true;
                        }
                    }
                }
            }
            if inside_all {
                self.over_open_face.remove(id);
            } else if over_open {
                self.over_open_face.insert(*id);
            }
            if beyond_closed && !self.over_open_face.contains(id) {
                through += 1;
            }
        }
        through
    }
}

/// The simulated duration of a run with `model`.
fn duration_for(args: &StabilityArgs, model: &str) -> f64 {
    if model == "full_biot_savart" {
        args.full_biot_savart_duration.min(args.duration)
    } else {
        args.duration
    }
}

fn scene_for(name: &str, args: &StabilityArgs, pressure: &str, model: &str) -> Result<Scene, SceneError> {
    let entry = builtin(name).ok_or_else(|| SceneError::invalid("--scenes", name, "dam-break or propeller"))?;
    let mut scene = match name {
        "propeller" => entry.scene_with_fluid_particles(args.propeller_particles, "--propeller-particles")?,
        "dam-break" if args.dam_break_particles > 0 => {
            entry.scene_with_fluid_particles(args.dam_break_particles, "--dam-break-particles")?
        }
        "dam-break" => entry.scene(),
        _ => return Err(SceneError::invalid("--scenes", name, "dam-break or propeller")),
    };
    scene.pressure = MethodSpec::named(pressure);
    // The figure's parameters where the scene has presets for the model.
    scene.turbulence = scene.turbulence_for(model);
    scene.duration_s = duration_for(args, model) as Real;
    Ok(scene)
}

fn run_one(registry: &MethodRegistry, args: &StabilityArgs, name: &str, pressure: &str, model: &str) -> Row {
    let mut row = Row {
        scene: name.into(),
        pressure: pressure.into(),
        turbulence: model.into(),
        fluid: 0,
        steps: 0,
        simulated_s: 0.0,
        wall_s: 0.0,
        error: String::new(),
        through_walls: 0,
        energy_ratio: 0.0,
        energy_checked: name == "dam-break",
    };
    let built = scene_for(name, args, pressure, model).and_then(|s| {
        let walls = Walls::new(&s);
        let interiors = SolidInteriors::new(&s)?;
        Ok((build_scene(&s, registry)?, walls, interiors))
    });
    let (mut built, walls, interiors) = match built {
        Ok(b) => b,
        Err(e) => {
            row.error = format!("build: {e}");
            return row;
        }
    };
    row.fluid = built.simulation.fluid.len();
    let e0 = built.simulation.measure(0.0, 0.0).total_energy;
    let mut e_max = e0;
    let mut through = 0usize;
    let opts = RunOptions {
        keep_metrics: false,
        ..RunOptions::in_memory(duration_for(args, model), None)
    };
    let started = Instant::now();
    let mut walls = walls;
    let result = run_scene(&mut built, &opts, |sim, m| {
        e_max = e_max.max(m.total_energy);
        let beyond = walls.through(sim);
        if sim.steps_done() % SOLID_CHECK_EVERY == 0 {
            through = through.max(beyond + interiors.total_fluid_inside(sim));
        } else {
            through = through.max(beyond);
        }
    });
    row.wall_s = started.elapsed().as_secs_f64();
    row.steps = built.simulation.steps_done();
    row.simulated_s = built.simulation.time();
    row.through_walls = through.max(walls.through(&built.simulation));
    row.energy_ratio = e_max / e0;
    if let Err(e) = result {
        row.error = e.to_string();
    }
    row
}

/// Runs the table; `Ok(false)` when a run failed a check.
pub fn run(args: &StabilityArgs) -> Result<bool, SceneError> {
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(args.threads)
        .build()
        .map_err(|e| SceneError::invalid("--threads", args.threads, e.to_string()))?;
    pool.install(|| run_table(args))
}

fn run_table(args: &StabilityArgs) -> Result<bool, SceneError> {
    let registry = MethodRegistry::with_builtins();
    let models = if args.turbulence.is_empty() {
        registry.turbulence_names()
    } else {
        args.turbulence.clone()
    };
    std::fs::create_dir_all(&args.out).map_err(|source| SceneError::Write {
        path: args.out.clone(),
        source,
    })?;
    let csv_path = args.out.join("report.csv");
    // Rows of an earlier, interrupted run of the table are kept.
    let mut lines: Vec<String> = std::fs::read_to_string(&csv_path)
        .ok()
        .filter(|t| t.lines().next() == Some(CSV_HEADER))
        .map(|t| t.lines().skip(1).map(str::to_owned).collect())
        .unwrap_or_default();
    let total = args.scenes.len() * args.pressure.len() * models.len();
    let started = Instant::now();
    let mut done = 0usize;
    for name in &args.scenes {
        for pressure in &args.pressure {
            for model in &models {
                done += 1;
                let key = format!("{name},{pressure},{model},");
                if lines.iter().any(|l| l.starts_with(&key)) {
                    eprintln!("xtask stability: [{done}/{total}] {name} {pressure} {model}: in the report already");
                    continue;
                }
                eprintln!("xtask stability: [{done}/{total}] {name} {pressure} {model} ...");
                let row = run_one(&registry, args, name, pressure, model);
                eprintln!(
                    "xtask stability: [{done}/{total}] {name} {pressure} {model}: {} ({} steps, {:.0} s wall, through walls {}, E_max/E0 {:.6}{}); {:.0} s so far",
                    if row.passed() { "pass" } else { "FAIL" },
                    row.steps,
                    row.wall_s,
                    row.through_walls,
                    row.energy_ratio,
                    if row.error.is_empty() {
                        String::new()
                    } else {
                        format!(", error: {}", row.error)
                    },
                    started.elapsed().as_secs_f64()
                );
                lines.push(row.csv());
                let text = format!("{CSV_HEADER}\n{}\n", lines.join("\n"));
                write_atomic(&csv_path, text.as_bytes())?;
            }
        }
    }
    let mut md = String::from(
        "# Stability: every pressure solver under every turbulence model\n\n\
         2 simulated seconds of `dam-break` and of `propeller` at reduced size; `through walls` is the most \
         fluid particles found beyond a container's closed face (by more than a particle radius, within the \
         face's extent, not having left over an open face such as an open top's rim; checked every step) or \
         inside a solid (checked every 10 steps); `E_max / E_0` the largest total energy over the initial one (checked \
         on `dam-break`, where nothing drives the flow).\n\n\
         | scene | pressure | turbulence | fluid particles | simulated (s) | steps | wall (s) | through walls | E_max / E_0 | result |\n\
         |---|---|---|---|---|---|---|---|---|---|\n",
    );
    let mut all_passed = true;
    for l in &lines {
        let f: Vec<&str> = l.split(',').collect();
        if f.len() != 12 {
            continue;
        }
        all_passed &= f[11] == "pass";
        let result = if f[7].is_empty() {
            f[11].to_owned()
        } else {
            format!("{} ({})", f[11], f[7])
        };
        md.push_str(&format!(
            "| {} | {} | {} | {} | {} | {} | {} | {} | {} | {result} |\n",
            f[0], f[1], f[2], f[3], f[5], f[4], f[6], f[8], f[9]
        ));
    }
    write_atomic(&args.out.join("report.md"), md.as_bytes())?;
    eprintln!(
        "xtask stability: report written to {}",
        args.out.join("report.md").display()
    );
    Ok(all_passed)
}

#[cfg(test)]
mod tests {
    use super::*;
    use sph_core::Vec3;

    /// A particle pushed through the far wall below the rim counts; one that flies over the
    /// open top's rim and lands outside does not; one back inside is forgiven its flight.
    #[test]
    fn walls_count_particles_through_a_closed_face_not_over_the_rim() {
        let scene = builtin("dam-break").unwrap().scene();
        let (min, max) = match &scene.solids[0].shape {
            Shape::BoxContainer { min, max, .. } => (*min, *max),
            other => panic!("dam-break's first solid is {other:?}"),
        };
        let r = scene.particle_radius_m;
        let mut built = build_scene(&scene, &MethodRegistry::with_builtins()).unwrap();
        let mut walls = Walls::new(&scene);
        let sim = &mut built.simulation;
        assert_eq!(walls.through(sim), 0, "the initial column is inside the tank");
        let mid_z = 0.5 * (min[2] + max[2]);
        // Through the far wall (x max), below the rim.
        sim.fluid.positions[0] = Vec3::new(max[0] + 3.0 * r, 0.5 * max[1], mid_z);
        assert_eq!(walls.through(sim), 1);
        // Particle 1 goes over the rim, then falls outside the far wall.
        sim.fluid.positions[1] = Vec3::new(max[0] - r, max[1] + 3.0 * r, mid_z);
        assert_eq!(walls.through(sim), 1);
        sim.fluid.positions[1] = Vec3::new(max[0] + 3.0 * r, max[1] + 3.0 * r, mid_z);
        assert_eq!(walls.through(sim), 1, "above the rim, beyond the wall's plane");
        sim.fluid.positions[1] = Vec3::new(max[0] + 3.0 * r, 0.5 * max[1], mid_z);
        assert_eq!(walls.through(sim), 1, "landed outside after flying over the rim");
        // Back inside, then through the floor: counted.
        sim.fluid.positions[1] = Vec3::new(0.5 * max[0], 0.5 * max[1], mid_z);
        assert_eq!(walls.through(sim), 1);
        sim.fluid.positions[1] = Vec3::new(0.5 * max[0], min[1] - 3.0 * r, mid_z);
        assert_eq!(walls.through(sim), 2);
        // Particle 2 grazes the rim (centre above the wall's top, within a radius of it)
        // on its way out, and falls outside: not through the wall.
        sim.fluid.positions[2] = Vec3::new(max[0] + 2.0 * r, max[1] + 0.5 * r, mid_z);
        assert_eq!(walls.through(sim), 2);
        sim.fluid.positions[2] = Vec3::new(max[0] + 3.0 * r, 0.5 * max[1], mid_z);
        assert_eq!(walls.through(sim), 2, "grazed the rim, then fell outside");
    }
}
