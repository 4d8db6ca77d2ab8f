//! `cargo xtask bench`: whole steps of `dam-break-cube` (or another built-in scene) with each
//! requested pressure solver under no turbulence model and each turbulence model under DFSPH,
//! in alternated rounds, so that every ratio to DFSPH is taken within one round and every
//! absolute figure is the median over the rounds (this machine's speed drifts by 20 % and more
//! between runs). Within a round the configurations take turns in blocks of simulated time
//! (`--blocks`), so that each one's steps are spread over the whole round. DFSPH also runs on one thread in every round, for the thread scaling. The
//! report lists the issue-14 targets with what was measured (`report.rs`).
//!
//! `cargo xtask bench --scaling`: the scaling table (`scaling.rs`), every point in a process of
//! its own so that its peak resident size is its own.

mod measure;
mod report;
mod scaling;

use measure::{Measured, Run};
use sph_scenes::{MethodRegistry, SceneError};
use std::path::PathBuf;

/// Options of `cargo xtask bench`.
#[derive(Debug, clap::Args)]
pub struct BenchArgs {
    /// Simulated seconds per configuration (the same stretch of the flow for every one).
    #[arg(long, default_value_t = 0.25)]
    duration: f64,
    /// Alternated rounds over all configurations; absolute figures are medians over them.
    #[arg(long, default_value_t = 5)]
    repeats: usize,
    /// Blocks of simulated time per round: the round's configurations take turns, each
    /// advancing by `duration / blocks` (the first step of each block is not timed).
    #[arg(long, default_value_t = 10)]
    blocks: usize,
    /// Pressure solvers to measure under no turbulence model (comma-separated).
    #[arg(long, default_value = "dfsph,iisph,wcsph", value_delimiter = ',')]
    pressure: Vec<String>,
    /// Turbulence models to measure under DFSPH (comma-separated; `none` is always measured).
    #[arg(
        long,
        default_value = "mcvsph,micropolar,vrsph,confinement,full_biot_savart",
        value_delimiter = ','
    )]
    turbulence: Vec<String>,
    /// Worker threads.
    #[arg(long, default_value_t = 2)]
    threads: usize,
    /// The scene.
    #[arg(long, default_value = "dam-break-cube")]
    scene: String,
    /// Where the Markdown report goes.
    #[arg(long, default_value = "target/bench/report.md")]
    report: PathBuf,
    /// Run the scaling table instead (`cargo xtask bench --scaling`).
    #[arg(long)]
    scaling: bool,
    #[command(flatten)]
    scaling_args: scaling::ScalingArgs,
}

/// A configuration of the rounds: solver, model and threads.
#[derive(Debug, Clone, PartialEq)]
struct Config {
    pressure: String,
    turbulence: String,
    threads: usize,
}

/// Every round's measurement of one configuration.
#[derive(Debug, Clone)]
struct Rounds {
    config: Config,
    runs: Vec<Measured>,
}

/// Runs the benchmark (or the scaling table) and prints and writes its report.
pub fn run(args: &BenchArgs) -> Result<(), SceneError> {
    if args.scaling || args.scaling_args.is_point() {
        return scaling::run(&args.scaling_args, args.threads, &args.report);
    }
    if args.repeats == 0 {
        return Err(SceneError::invalid("--repeats", 0, "at least 1 round"));
    }
    if args.blocks == 0 {
        return Err(SceneError::invalid("--blocks", 0, "at least 1 block per round"));
    }
    if !(args.duration.is_finite() && args.duration > 0.0) {
        return Err(SceneError::invalid(
            "--duration",
            args.duration,
            "a positive number of seconds",
        ));
    }
    let pool = |threads: usize| {
        rayon::ThreadPoolBuilder::new()
            .num_threads(threads)
            .build()
            .map_err(|e| SceneError::invalid("--threads", threads, e.to_string()))
    };
    let pools = [pool(args.threads)?, pool(1)?];
    let scene = sph_scenes::builtin_scene(&args.scene).ok_or_else(|| SceneError::UnknownScene {
        name: args.scene.clone(),
        known: sph_scenes::BUILTIN_SCENES.iter().map(|s| s.to_string()).collect(),
    })?;
    let registry = MethodRegistry::with_builtins();
    let configs = configurations(args);
    let mut rounds: Vec<Rounds> = configs
        .iter()
        .map(|c| Rounds {
            config: c.clone(),
            runs: Vec::new(),
        })
        .collect();
    let pool_of = |c: &Config| {
        if c.threads == args.threads {
            &pools[0]
        } else {
            &pools[1]
        }
    };
    for round in 0..args.repeats {
        eprintln!(
            "xtask bench: round {}/{}: {} configurations of {} taking turns in {} blocks of {:.4} s ...",
            round + 1,
            args.repeats,
            rounds.len(),
            args.scene,
            args.blocks,
            args.duration / args.blocks as f64
        );
        let mut runs = rounds
            .iter()
            .map(|r| {
                let c = &r.config;
                pool_of(c).install(|| Run::new(&registry, &scene, &c.pressure, &c.turbulence))
            })
            .collect::<Result<Vec<_>, _>>()?;
        for block in 1..=args.blocks {
            let until_s = args.duration * block as f64 / args.blocks as f64;
            for (run, r) in runs.iter_mut().zip(&rounds) {
                pool_of(&r.config).install(|| run.advance_to(until_s))?;
            }
        }
        for (run, r) in runs.into_iter().zip(&mut rounds) {
            let m = run.finish();
            let c = &r.config;
            eprintln!(
                "  {} / {} on {} thread(s): {} steps, {:.1} ms/step, {:.3} M particle-steps/s",
                c.pressure,
                c.turbulence,
                c.threads,
                m.steps,
                m.mean_ms_per_step,
                m.particle_steps_per_s() * 1e-6
            );
            r.runs.push(m);
        }
    }
    let text = report::format(args, &rounds);
    println!("{text}");
    write_report(&args.report, &text)
}

/// DFSPH on `threads` first (the baseline of every ratio), DFSPH on one thread (when
/// `threads` > 1), the other solvers under no model, then every model under DFSPH.
fn configurations(args: &BenchArgs) -> Vec<Config> {
    let config = |p: &str, t: &str, threads| Config {
        pressure: p.to_owned(),
        turbulence: t.to_owned(),
        threads,
    };
    let mut configs = vec![config("dfsph", "none", args.threads)];
    if args.threads > 1 {
        configs.push(config("dfsph", "none", 1));
    }
    for p in args.pressure.iter().filter(|p| !p.is_empty() && *p != "dfsph") {
        configs.push(config(p, "none", args.threads));
    }
    for t in args.turbulence.iter().filter(|t| !t.is_empty() && *t != "none") {
        configs.push(config("dfsph", t, args.threads));
    }
    configs
}

/// Writes `text` to `path`, creating its folder.
fn write_report(path: &std::path::Path, text: &str) -> Result<(), SceneError> {
    if let Some(dir) = path.parent() {
        std::fs::create_dir_all(dir).map_err(|source| SceneError::Write {
            path: dir.to_path_buf(),
            source,
        })?;
    }
    std::fs::write(path, text).map_err(|source| SceneError::Write {
        path: path.to_path_buf(),
        source,
    })?;
    eprintln!("xtask bench: report written to {}", path.display());
    Ok(())
}

/// The median of `values` (the mean of the middle two for an even count; 0 for none).
fn median(mut values: Vec<f64>) -> f64 {
    if values.is_empty() {
        return 0.0;
    }
    values.sort_by(f64::total_cmp);
    let n = values.len();
    if n % 2 == 1 {
        values[n / 2]
    } else {
        0.5 * (values[n / 2 - 1] + values[n / 2])
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn median_of_odd_and_even_counts() {
        assert_eq!(median(vec![3.0, 1.0, 2.0]), 2.0);
        assert_eq!(median(vec![4.0, 1.0, 3.0, 2.0]), 2.5);
        assert_eq!(median(vec![]), 0.0);
    }
}
