//! The harness: one input through the loader, validation, the builder and a few steps, with
//! every stage's panics caught and the whole input timed.

use super::error_check::{misplaced_key_problem, rejection_problem, sim_error_problem};
use crate::builder::{BuildOptions, build_scene_with};
use crate::error::SceneError;
use crate::registry::MethodRegistry;
use crate::scene::Scene;
use sph_core::StepMetrics;
use std::panic::{AssertUnwindSafe, catch_unwind};
use std::sync::OnceLock;
use std::time::{Duration, Instant};

/// How the harness runs an input.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct FuzzConfig {
    /// The builder's particle budget (`BuildOptions::max_particles`). Default 8 000: every
    /// accepted scene then builds and steps well within the time limit on one core, even
    /// under the full Biot-Savart model (quadratic in the fluid particles: 5 steps of 10 000
    /// take about 0.5 s on two cores).
    pub max_particles: usize,
    /// The builder's budget for mesh-based solids (`BuildOptions::max_mesh_particles`).
    /// Default 1 000: sampling a mesh costs about 0.2 ms per particle (0.5 ms on a busy machine).
    pub max_mesh_particles: usize,
    /// Steps run on an accepted scene. Default 5.
    pub steps: u32,
    /// An input taking longer than this, from its bytes to its last step, is a defect.
    /// Default 1 s.
    pub time_limit: Duration,
}

impl Default for FuzzConfig {
    fn default() -> Self {
        Self {
            max_particles: 8_000,
            max_mesh_particles: 1_000,
            steps: 5,
            time_limit: Duration::from_secs(1),
        }
    }
}

/// Where an input got to.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Stage {
    /// Reading the bytes as UTF-8 text.
    Utf8,
    /// [`Scene::from_json`].
    Parse,
    /// [`Scene::validate`].
    Validate,
    /// [`build_scene_with`].
    Build,
    /// Measuring the built state (step 0).
    Initial,
    /// Step `n` (from 1).
    Step(u32),
}

impl std::fmt::Display for Stage {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            Stage::Utf8 => f.write_str("utf-8"),
            Stage::Parse => f.write_str("parse"),
            Stage::Validate => f.write_str("validate"),
            Stage::Build => f.write_str("build"),
            Stage::Initial => f.write_str("initial state"),
            Stage::Step(n) => write!(f, "step {n}"),
        }
    }
}

/// What happened to an input, apart from its time.
#[derive(Clone, Debug, PartialEq)]
pub enum Verdict {
    /// Refused with a good error ([`rejection_problem`] found nothing wrong with it).
    Rejected {
        /// Where.
        stage: Stage,
        /// The error as the user sees it.
        error: String,
    },
    /// Accepted and ran every step with finite metrics.
    Ran {
        /// Fluid particles after the last step.
        fluid_particles: usize,
        /// Boundary particles.
        boundary_particles: usize,
    },
    /// Accepted, and a step stopped with a one-line `SimError`.
    Stopped {
        /// The step (from 1).
        step: u32,
        /// The error.
        error: String,
    },
    /// Defect: a panic.
    Panicked {
        /// Where.
        stage: Stage,
        /// The panic's message.
        message: String,
    },
    /// Defect: a rejection, or a run's error, that is not one line naming a key.
    BadError {
        /// Where.
        stage: Stage,
        /// The error.
        error: String,
        /// What is wrong with it.
        problem: String,
    },
    /// Defect: a step (0 for the built state) returned non-finite metrics without an error.
    NonFinite {
        /// The step.
        step: u32,
        /// The metrics as a CSV row.
        metrics: String,
    },
}

/// The class of an outcome, for counting.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub enum OutcomeKind {
    /// Rejected with a good error.
    Rejected,
    /// Accepted and ran.
    Ran,
    /// Accepted and stopped with a `SimError`.
    Stopped,
    /// Defect: a panic.
    Panic,
    /// Defect: over the time limit (and no other defect).
    Slow,
    /// Defect: an error that is not one line naming a key.
    BadError,
    /// Defect: non-finite metrics without an error.
    NonFinite,
}

impl OutcomeKind {
    /// Every kind, in report order.
    pub const ALL: [OutcomeKind; 7] = [
        OutcomeKind::Rejected,
        OutcomeKind::Ran,
        OutcomeKind::Stopped,
        OutcomeKind::Panic,
        OutcomeKind::Slow,
        OutcomeKind::BadError,
        OutcomeKind::NonFinite,
    ];

    /// Whether the kind is a defect.
    pub fn is_defect(self) -> bool {
        !matches!(self, OutcomeKind::Rejected | OutcomeKind::Ran | OutcomeKind::Stopped)
    }

    /// A short label (also the file-name tag of a defect).
    pub fn label(self) -> &'static str {
        match self {
            OutcomeKind::Rejected => "rejected",
            OutcomeKind::Ran => "ran",
            OutcomeKind::Stopped => "stopped",
            OutcomeKind::Panic => "panic",
            OutcomeKind::Slow => "slow",
            OutcomeKind::BadError => "bad-error",
            OutcomeKind::NonFinite => "non-finite",
        }
    }
}

/// What happened to an input and how long it took.
#[derive(Clone, Debug, PartialEq)]
pub struct FuzzOutcome {
    /// What happened.
    pub verdict: Verdict,
    /// Wall time from the bytes to the last stage reached.
    pub elapsed: Duration,
    /// Whether `elapsed` is over the harness's time limit.
    pub over_time: bool,
    /// Wall time from the bytes to the built simulation, for an accepted scene.
    pub built_after: Option<Duration>,
}

impl FuzzOutcome {
    /// The outcome's class: the verdict's, or [`OutcomeKind::Slow`] for a non-defect verdict
    /// over the time limit.
    pub fn kind(&self) -> OutcomeKind {
        let kind = match self.verdict {
            Verdict::Rejected { .. } => OutcomeKind::Rejected,
            Verdict::Ran { .. } => OutcomeKind::Ran,
            Verdict::Stopped { .. } => OutcomeKind::Stopped,
            Verdict::Panicked { .. } => OutcomeKind::Panic,
            Verdict::BadError { .. } => OutcomeKind::BadError,
            Verdict::NonFinite { .. } => OutcomeKind::NonFinite,
        };
        if self.over_time && !kind.is_defect() {
            OutcomeKind::Slow
        } else {
            kind
        }
    }

    /// Whether the outcome is a defect.
    pub fn is_defect(&self) -> bool {
        self.kind().is_defect()
    }

    /// One line: the kind, the time and what happened.
    pub fn summary(&self) -> String {
        let what = match &self.verdict {
            Verdict::Rejected { stage, error } => format!("at {stage}: {error}"),
            Verdict::Ran {
                fluid_particles,
                boundary_particles,
            } => format!("{fluid_particles} fluid, {boundary_particles} boundary particles"),
            Verdict::Stopped { step, error } => format!("at step {step}: {error}"),
            Verdict::Panicked { stage, message } => format!("at {stage}: {message}"),
            Verdict::BadError { stage, error, problem } => format!("at {stage}: {problem}: {error:?}"),
            Verdict::NonFinite { step, metrics } => format!("at step {step}: {metrics}"),
        };
        let built = match self.built_after {
            Some(t) => format!(" (built after {:.3} s)", t.as_secs_f64()),
            None => String::new(),
        };
        format!(
            "{} in {:.3} s{built}, {what}",
            self.kind().label(),
            self.elapsed.as_secs_f64()
        )
    }
}

/// The harness: a registry and a configuration.
#[derive(Debug)]
pub struct FuzzHarness {
    registry: MethodRegistry,
    config: FuzzConfig,
}

/// The message of a caught panic.
fn panic_message(payload: &(dyn std::any::Any + Send)) -> String {
    if let Some(s) = payload.downcast_ref::<&str>() {
        (*s).to_owned()
    } else if let Some(s) = payload.downcast_ref::<String>() {
        s.clone()
    } else {
        "a panic without a message".to_owned()
    }
}

/// Runs `f`, turning a panic into `Err(message)`.
fn guarded<T>(f: impl FnOnce() -> T) -> Result<T, String> {
    catch_unwind(AssertUnwindSafe(f)).map_err(|p| panic_message(p.as_ref()))
}

impl FuzzHarness {
    /// A harness with `registry`'s methods and `config`.
    pub fn new(registry: MethodRegistry, config: FuzzConfig) -> Self {
        Self { registry, config }
    }

    /// The configuration.
    pub fn config(&self) -> &FuzzConfig {
        &self.config
    }

    /// Runs one input.
    pub fn run(&self, input: &[u8]) -> FuzzOutcome {
        let start = Instant::now();
        let mut built_after = None;
        let verdict = self.verdict(input, start, &mut built_after);
        let elapsed = start.elapsed();
        FuzzOutcome {
            verdict,
            elapsed,
            over_time: elapsed > self.config.time_limit,
            built_after,
        }
    }

    /// `first` again when it is not [`OutcomeKind::Slow`]; otherwise the outcome of running
    /// `input` once more, which the caller does alone (nothing else running), so that a
    /// machine busy with other inputs or jobs does not pass for a hang: an input still over
    /// the limit alone is slow.
    pub fn retime(&self, input: &[u8], first: FuzzOutcome) -> FuzzOutcome {
        if first.kind() == OutcomeKind::Slow {
            self.run(input)
        } else {
            first
        }
    }

    fn verdict(&self, input: &[u8], start: Instant, built_after: &mut Option<Duration>) -> Verdict {
        let text = match std::str::from_utf8(input) {
            Ok(t) => t,
            // What reading a scene file says (`std::fs::read_to_string`).
            Err(e) => {
                return Verdict::Rejected {
                    stage: Stage::Utf8,
                    error: format!("fuzz.json: stream did not contain valid UTF-8 ({e})"),
                };
            }
        };
        let scene = match guarded(|| Scene::from_json(text, "fuzz.json")) {
            Err(message) => return panicked(Stage::Parse, message),
            Ok(Err(e)) => {
                if let Some(problem) = misplaced_key_problem(&e, text) {
                    return Verdict::BadError {
                        stage: Stage::Parse,
                        error: e.to_string(),
                        problem,
                    };
                }
                return rejected(Stage::Parse, &e);
            }
            Ok(Ok(s)) => s,
        };
        match guarded(|| scene.validate()) {
            Err(message) => return panicked(Stage::Validate, message),
            Ok(Err(e)) => return rejected(Stage::Validate, &e),
            Ok(Ok(())) => {}
        }
        let options = BuildOptions {
            max_particles: self.config.max_particles,
            max_mesh_particles: self.config.max_mesh_particles,
        };
        let mut built = match guarded(|| build_scene_with(&scene, &self.registry, &options)) {
            Err(message) => return panicked(Stage::Build, message),
            Ok(Err(e)) => return rejected(Stage::Build, &e),
            Ok(Ok(b)) => b,
        };
        *built_after = Some(start.elapsed());
        let sim = &mut built.simulation;
        match guarded(|| sim.measure(0.0, 0.0)) {
            Err(message) => return panicked(Stage::Initial, message),
            Ok(m) if !m.is_finite() => return non_finite(0, &m),
            Ok(_) => {}
        }
        for step in 1..=self.config.steps {
            match guarded(|| sim.step()) {
                Err(message) => return panicked(Stage::Step(step), message),
                Ok(Err(e)) => {
                    let error = e.to_string();
                    return match sim_error_problem(&e) {
                        Some(problem) => Verdict::BadError {
                            stage: Stage::Step(step),
                            error,
                            problem,
                        },
                        None => Verdict::Stopped { step, error },
                    };
                }
                Ok(Ok(m)) if !m.is_finite() => return non_finite(step, &m),
                Ok(Ok(_)) => {}
            }
        }
        Verdict::Ran {
            fluid_particles: sim.fluid.len(),
            boundary_particles: sim.boundary.len(),
        }
    }
}

fn panicked(stage: Stage, message: String) -> Verdict {
    Verdict::Panicked { stage, message }
}

fn rejected(stage: Stage, e: &SceneError) -> Verdict {
    let error = e.to_string();
    match rejection_problem(e) {
        Some(problem) => Verdict::BadError { stage, error, problem },
        None => Verdict::Rejected { stage, error },
    }
}

fn non_finite(step: u32, m: &StepMetrics) -> Verdict {
    Verdict::NonFinite {
        step,
        metrics: m.csv_row(),
    }
}

/// Runs one input through a harness with every built-in method and the default
/// [`FuzzConfig`] (made once, shared by every caller).
pub fn fuzz_one(input: &[u8]) -> FuzzOutcome {
    static HARNESS: OnceLock<FuzzHarness> = OnceLock::new();
    HARNESS
        .get_or_init(|| FuzzHarness::new(MethodRegistry::with_builtins(), FuzzConfig::default()))
        .run(input)
}
