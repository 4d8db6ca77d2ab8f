//! Runs a built scene: steps it to its duration (or a step count), writes `scene.json`,
//! `metrics.csv` and particle frames, and shows progress.

use crate::builder::BuiltScene;
use crate::checkpoint::{OutputSettings, RunProgress, checkpoint_bytes, checkpoint_file_name};
use crate::error::SceneError;
use crate::output::metrics_csv::MetricsCsvWriter;
use crate::output::particle_frame::{FieldSelection, ParticleFrame};
use crate::output::vtk::PvdCollection;
use crate::output::{FrameFormat, write_atomic};
use sph_core::{Simulation, StepMetrics};
use std::io::IsTerminal;
use std::path::PathBuf;
use std::sync::Arc;
use std::sync::atomic::{AtomicBool, Ordering};
use std::time::Instant;

/// How progress is shown.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum ProgressMode {
    /// A progress bar on a terminal, occasional log lines otherwise.
    Auto,
    /// Nothing.
    Quiet,
}

/// What a run writes and when it stops.
#[derive(Clone, Debug)]
pub struct RunOptions {
    /// Where to write; `None` writes nothing (benchmarks, tests).
    pub out_dir: Option<PathBuf>,
    /// Particle frames per simulated second; 0 writes no frames.
    pub frames_per_second: f64,
    /// The formats of every frame (`frame_NNNNN.EXT`, one file per format; VTK's also list
    /// the frames with their times in `fluid.pvd`).
    pub formats: Vec<FrameFormat>,
    /// The fluid attributes the frames carry (`--fields`).
    pub fields: FieldSelection,
    /// Also write the boundary particles per frame (`boundary_NNNNN.EXT`, and
    /// `boundary.pvd` for VTK), so that moving bodies show in a viewer.
    pub export_boundary: bool,
    /// Stop after this many steps, if given.
    pub max_steps: Option<u64>,
    /// Stop at this simulated time (s).
    pub duration_s: f64,
    /// Progress display.
    pub progress: ProgressMode,
    /// Keep every step's metrics in the summary.
    pub keep_metrics: bool,
    /// Write a checkpoint (`checkpoint_SSSSSSSS.bin`) every this many simulated seconds
    /// (`--checkpoint-every`); `None`: only on an interrupt.
    pub checkpoint_every_s: Option<f64>,
    /// Continue a run from a checkpoint ([`crate::checkpoint::resume_from_file`]): frames
    /// and collections go on from where it stood, `metrics.csv` keeps its rows up to the
    /// checkpoint's step and the new rows follow.
    pub resume: Option<RunProgress>,
    /// Set (by a Ctrl-C handler) to stop after the current step: the run writes the frames
    /// due and a checkpoint, then returns [`SceneError::Interrupted`].
    pub interrupt: Option<Arc<AtomicBool>>,
}

impl RunOptions {
    /// A run that writes nothing and keeps the metrics in memory.
    pub fn in_memory(duration_s: f64, max_steps: Option<u64>) -> Self {
        Self {
            out_dir: None,
            frames_per_second: 0.0,
            formats: vec![FrameFormat::Ply],
            fields: FieldSelection::All,
            export_boundary: false,
            max_steps,
            duration_s,
            progress: ProgressMode::Quiet,
            keep_metrics: true,
            checkpoint_every_s: None,
            resume: None,
            interrupt: None,
        }
    }
}

impl RunOptions {
    /// The settings a checkpoint keeps, so that `sph resume` writes what this run writes.
    pub fn settings(&self, strict: bool) -> OutputSettings {
        let formats: Vec<&str> = self.formats.iter().map(|f| f.name()).collect();
        OutputSettings {
            formats: formats.join(","),
            fields: match &self.fields {
                FieldSelection::All => "all".into(),
                FieldSelection::Only(names) => names.join(","),
            },
            frames_per_second: self.frames_per_second,
            export_boundary: self.export_boundary,
            checkpoint_every_s: self.checkpoint_every_s,
            end_s: self.duration_s.is_finite().then_some(self.duration_s),
            max_steps: self.max_steps,
            strict,
        }
    }

    /// The options of a run resumed with `settings` (from its checkpoint) into `out_dir`.
    pub fn resumed(out_dir: PathBuf, progress: RunProgress, quiet: bool) -> Result<Self, SceneError> {
        let settings = &progress.settings;
        Ok(Self {
            out_dir: Some(out_dir),
            frames_per_second: settings.frames_per_second,
            formats: FrameFormat::parse_list("--format", &settings.formats)?,
            fields: FieldSelection::parse("--fields", &settings.fields)?,
            export_boundary: settings.export_boundary,
            max_steps: settings.max_steps,
            duration_s: settings.end_s.unwrap_or(f64::INFINITY),
            progress: if quiet { ProgressMode::Quiet } else { ProgressMode::Auto },
            keep_metrics: false,
            checkpoint_every_s: settings.checkpoint_every_s,
            resume: Some(progress),
            interrupt: None,
        })
    }
}

/// What a run did.
#[derive(Clone, Debug, Default)]
pub struct RunSummary {
    /// Steps taken.
    pub steps: u64,
    /// Simulated time reached (s).
    pub simulated_s: f64,
    /// Wall time of the stepping (s).
    pub wall_s: f64,
    /// Frames written.
    pub frames_written: usize,
    /// The metrics of the initial state (step 0).
    pub initial: StepMetrics,
    /// The last step's metrics.
    pub last: StepMetrics,
    /// Every step's metrics, step 0 first, when `keep_metrics`.
    pub metrics: Vec<StepMetrics>,
    /// Sums over the run of the turbulence model's counters.
    pub model_counters: Vec<(&'static str, f64)>,
    /// Fluid particles removed because they left the domain.
    pub removed_particles: usize,
}

impl RunSummary {
    /// The largest rise of the total energy over its initial value, as a fraction of the
    /// initial potential energy (negative when it only fell).
    pub fn max_energy_rise_fraction(&self) -> f64 {
        let e0 = self.initial.total_energy;
        let pe0 = self.initial.potential_energy.abs().max(1e-30);
        self.metrics
            .iter()
            .map(|m| m.total_energy - e0)
            .fold(f64::MIN, f64::max)
            / pe0
    }
}

/// Steps `built` until its duration or step limit, writing what `opts` asks for. `on_step`
/// sees the simulation after every step (measurements, custom probes).
pub fn run_scene(
    built: &mut BuiltScene,
    opts: &RunOptions,
    mut on_step: impl FnMut(&Simulation, &StepMetrics),
) -> Result<RunSummary, SceneError> {
    let io = |path: &std::path::Path| {
        let path = path.to_path_buf();
        move |source| SceneError::Write { path, source }
    };
    if let Some(every) = opts.checkpoint_every_s
        && !(every > 0.0 && every.is_finite())
    {
        return Err(SceneError::invalid(
            "--checkpoint-every",
            every,
            "a positive number of simulated seconds",
        ));
    }
    // Refused before anything is written.
    opts.fields.check("--fields", &built.simulation.fluid)?;
    let resumed = opts.resume.clone();
    let mut csv = None;
    if let Some(dir) = &opts.out_dir {
        std::fs::create_dir_all(dir).map_err(io(dir))?;
        if resumed.is_none() {
            write_atomic(&dir.join("scene.json"), built.resolved.to_json().as_bytes())?;
            csv = Some(MetricsCsvWriter::create(&dir.join("metrics.csv"))?);
        } else {
            csv = Some(MetricsCsvWriter::resume(
                &dir.join("metrics.csv"),
                built.simulation.steps_done(),
            )?);
        }
    }
    let initial = built.simulation.measure(0.0, 0.0);
    let mut summary = RunSummary {
        initial,
        last: initial,
        ..RunSummary::default()
    };
    if opts.keep_metrics {
        summary.metrics.push(initial);
    }
    let frame_dt = if opts.frames_per_second > 0.0 {
        1.0 / opts.frames_per_second
    } else {
        f64::INFINITY
    };
    let checkpoint_dt = opts.checkpoint_every_s.unwrap_or(f64::INFINITY);
    let mut frames = FrameWriter::new(opts);
    let mut next_frame = 0.0;
    let mut next_checkpoint = checkpoint_dt;
    match &resumed {
        Some(p) => {
            summary.frames_written = p.frames_written;
            next_frame = p.next_frame_s;
            next_checkpoint = p.next_checkpoint_s.min(built.simulation.time() + checkpoint_dt);
            frames.fluid_pvd = PvdCollection::from_entries(p.fluid_pvd.clone());
            frames.boundary_pvd = PvdCollection::from_entries(p.boundary_pvd.clone());
        }
        None => {
            if let Some(w) = csv.as_mut() {
                w.push(&initial)?;
            }
            if let Some(dir) = &opts.out_dir
                && frame_dt.is_finite()
            {
                frames.write(dir, &built.simulation, 0)?;
                summary.frames_written = 1;
                next_frame = frame_dt;
            }
        }
    }

    let progress = Progress::new(opts);
    let started = Instant::now();
    let outcome = (|| -> Result<(), SceneError> {
        loop {
            let sim = &mut built.simulation;
            if sim.time() >= opts.duration_s * (1.0 - 1e-9) {
                break;
            }
            if opts.max_steps.is_some_and(|n| sim.steps_done() >= n) {
                break;
            }
            let m = sim.step()?;
            if let Some(w) = csv.as_mut() {
                w.push(&m)?;
            }
            for (name, value) in sim.turbulence_model().counters() {
                match summary.model_counters.iter_mut().find(|(n, _)| *n == name) {
                    Some((_, v)) => *v += value,
                    None => summary.model_counters.push((name, value)),
                }
            }
            if opts.keep_metrics {
                summary.metrics.push(m);
            }
            summary.last = m;
            on_step(sim, &m);
            if sim.time() + 1e-12 >= next_frame
                && let Some(dir) = &opts.out_dir
            {
                frames.write(dir, sim, summary.frames_written)?;
                summary.frames_written += 1;
                next_frame += frame_dt;
                // A frame on disk has its rows in the metrics too.
                if let Some(w) = csv.as_mut() {
                    w.flush()?;
                }
            }
            progress.update(sim, opts, started);
            let interrupted = opts.interrupt.as_ref().is_some_and(|f| f.load(Ordering::SeqCst));
            let due = sim.time() + 1e-12 >= next_checkpoint;
            if (due || interrupted)
                && let Some(dir) = &opts.out_dir
            {
                if due {
                    next_checkpoint += checkpoint_dt;
                }
                // Rows up to this step are on disk before the checkpoint that resumes after it.
                if let Some(w) = csv.as_mut() {
                    w.flush()?;
                }
                let run = RunProgress {
                    settings: opts.settings(sim.config().strict_solver_limits),
                    frames_written: summary.frames_written,
                    next_frame_s: next_frame,
                    next_checkpoint_s: next_checkpoint,
                    fluid_pvd: frames.fluid_pvd.entries().to_vec(),
                    boundary_pvd: frames.boundary_pvd.entries().to_vec(),
                };
                let path = dir.join(checkpoint_file_name(built.simulation.steps_done()));
                write_atomic(&path, &checkpoint_bytes(built, &run)?)?;
                if interrupted {
                    return Err(SceneError::Interrupted {
                        checkpoint: path,
                        step: built.simulation.steps_done(),
                        time_s: built.simulation.time(),
                    });
                }
            }
        }
        Ok(())
    })();
    progress.finish();
    let sim = &built.simulation;
    summary.steps = sim.steps_done();
    summary.simulated_s = sim.time();
    summary.wall_s = started.elapsed().as_secs_f64();
    summary.removed_particles = sim.removed_particles();
    // The metrics written so far stay, whether the run finished or failed.
    if let Some(w) = csv {
        w.finish()?;
    }
    outcome.map(|_| summary)
}

/// Writes each frame in every format, and the `.pvd` collections of the VTK frames.
struct FrameWriter<'a> {
    opts: &'a RunOptions,
    fluid_pvd: PvdCollection,
    boundary_pvd: PvdCollection,
}

impl<'a> FrameWriter<'a> {
    fn new(opts: &'a RunOptions) -> Self {
        Self {
            opts,
            fluid_pvd: PvdCollection::new(),
            boundary_pvd: PvdCollection::new(),
        }
    }

    /// Writes frame `index` of `sim` into `dir`: each file whole or not at all, the
    /// collections rewritten after their frames so that they only list files on disk.
    fn write(&mut self, dir: &std::path::Path, sim: &Simulation, index: usize) -> Result<(), SceneError> {
        let t = sim.time();
        let fluid = ParticleFrame::of_fluid(&sim.fluid, t, &self.opts.fields);
        let boundary = self
            .opts
            .export_boundary
            .then(|| ParticleFrame::of_boundary(&sim.boundary, t));
        for format in &self.opts.formats {
            let name = format!("frame_{index:05}.{}", format.extension());
            write_atomic(&dir.join(&name), &format.encode(&fluid))?;
            if *format == FrameFormat::Vtk {
                self.fluid_pvd.push(t, name);
                write_atomic(&dir.join("fluid.pvd"), self.fluid_pvd.to_xml().as_bytes())?;
            }
            if let Some(b) = &boundary {
                let name = format!("boundary_{index:05}.{}", format.extension());
                write_atomic(&dir.join(&name), &format.encode(b))?;
                if *format == FrameFormat::Vtk {
                    self.boundary_pvd.push(t, name);
                    write_atomic(&dir.join("boundary.pvd"), self.boundary_pvd.to_xml().as_bytes())?;
                }
            }
        }
        Ok(())
    }
}

/// A progress bar on a terminal, occasional lines in a log.
struct Progress {
    bar: Option<indicatif::ProgressBar>,
    log: bool,
    last_log: std::cell::Cell<f64>,
}

impl Progress {
    fn new(opts: &RunOptions) -> Self {
        let quiet = opts.progress == ProgressMode::Quiet;
        let terminal = std::io::stderr().is_terminal();
        let bar = (!quiet && terminal).then(|| {
            let bar = indicatif::ProgressBar::new(1000);
            let style = indicatif::ProgressStyle::with_template(
                "{bar:40.cyan/blue} {msg} [{elapsed_precise} elapsed, ETA {eta}]",
            )
            .unwrap_or_else(|_| indicatif::ProgressStyle::default_bar());
            bar.set_style(style);
            bar
        });
        Self {
            bar,
            log: !quiet && !terminal,
            last_log: std::cell::Cell::new(-1.0),
        }
    }

    fn update(&self, sim: &Simulation, opts: &RunOptions, started: Instant) {
        let frac = match opts.max_steps {
            Some(n) => (sim.steps_done() as f64 / n.max(1) as f64).max(sim.time() / opts.duration_s),
            None => sim.time() / opts.duration_s,
        }
        .min(1.0);
        let rate = sim.steps_done() as f64 / started.elapsed().as_secs_f64().max(1e-9);
        if let Some(bar) = &self.bar {
            bar.set_position((frac * 1000.0) as u64);
            bar.set_message(format!(
                "t = {:.4} s, step {}, {:.1} steps/s",
                sim.time(),
                sim.steps_done(),
                rate
            ));
        } else if self.log && frac - self.last_log.get() >= 0.1 {
            self.last_log.set(frac);
            eprintln!(
                "sph: {:3.0} %  t = {:.4} s  step {}  {:.1} steps/s  {} fluid particles",
                frac * 100.0,
                sim.time(),
                sim.steps_done(),
                rate,
                sim.fluid.len()
            );
        }
    }

    fn finish(&self) {
        if let Some(bar) = &self.bar {
            bar.finish_and_clear();
        }
    }
}
