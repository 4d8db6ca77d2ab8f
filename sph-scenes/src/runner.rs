//! Runs a built scene: steps it to its duration (or a step count), writes `scene.json`,
//! `metrics.csv` and particle frames, and shows progress.

use crate::builder::BuiltScene;
use crate::error::SceneError;
use crate::output::FrameFormat;
use crate::output::metrics_csv::MetricsCsvWriter;
use crate::output::write_atomic;
use sph_core::{Simulation, StepMetrics};
use std::io::IsTerminal;
use std::path::PathBuf;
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
    /// The formats of every frame (`frame_NNNNN.EXT`, one file per format).
    pub formats: Vec<FrameFormat>,
    /// Stop after this many steps, if given.
    pub max_steps: Option<u64>,
    /// Stop at this simulated time (s).
    pub duration_s: f64,
    /// Progress display.
    pub progress: ProgressMode,
    /// Keep every step's metrics in the summary.
    pub keep_metrics: bool,
}

impl RunOptions {
    /// A run that writes nothing and keeps the metrics in memory.
    pub fn in_memory(duration_s: f64, max_steps: Option<u64>) -> Self {
        Self {
            out_dir: None,
            frames_per_second: 0.0,
            formats: vec![FrameFormat::Ply],
            max_steps,
            duration_s,
            progress: ProgressMode::Quiet,
            keep_metrics: true,
        }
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
    let sim = &mut built.simulation;
    let io = |path: &std::path::Path| {
        let path = path.to_path_buf();
        move |source| SceneError::Write { path, source }
    };
    let mut csv = None;
    if let Some(dir) = &opts.out_dir {
        std::fs::create_dir_all(dir).map_err(io(dir))?;
        write_atomic(&dir.join("scene.json"), built.resolved.to_json().as_bytes())?;
        csv = Some(MetricsCsvWriter::create(&dir.join("metrics.csv"))?);
    }
    let initial = sim.measure(0.0, 0.0);
    let mut summary = RunSummary {
        initial,
        last: initial,
        ..RunSummary::default()
    };
    if opts.keep_metrics {
        summary.metrics.push(initial);
    }
    if let Some(w) = csv.as_mut() {
        w.push(&initial)?;
    }
    let frame_dt = if opts.frames_per_second > 0.0 {
        1.0 / opts.frames_per_second
    } else {
        f64::INFINITY
    };
    let mut next_frame = 0.0;
    let write_frame = |sim: &Simulation, index: usize| -> Result<(), SceneError> {
        if let Some(dir) = &opts.out_dir {
            for format in &opts.formats {
                let name = format!("frame_{index:05}.{}", format.extension());
                write_atomic(&dir.join(name), &format.encode(&sim.fluid))?;
            }
        }
        Ok(())
    };
    if opts.out_dir.is_some() && frame_dt.is_finite() {
        write_frame(sim, 0)?;
        summary.frames_written = 1;
        next_frame = frame_dt;
    }

    let progress = Progress::new(opts);
    let started = Instant::now();
    let outcome = (|| -> Result<(), SceneError> {
        loop {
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
            if sim.time() + 1e-12 >= next_frame {
                write_frame(sim, summary.frames_written)?;
                summary.frames_written += 1;
                next_frame += frame_dt;
            }
            progress.update(sim, opts, started);
        }
        Ok(())
    })();
    progress.finish();
    summary.steps = sim.steps_done();
    summary.simulated_s = sim.time();
    summary.wall_s = started.elapsed().as_secs_f64();
    summary.removed_particles = sim.removed_particles();
    // The metrics file is renamed into place whether the run finished or failed.
    if let Some(w) = csv {
        w.finish()?;
    }
    outcome.map(|_| summary)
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
