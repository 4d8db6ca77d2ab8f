//! The Markdown report of `cargo xtask bench`: the issue-14 targets with what was measured,
//! the per-configuration table (medians over the rounds, ratios to DFSPH taken within each
//! round), the phase profile, each turbulence model's overhead, and the pair lists' memory
//! traffic in the DFSPH solves.

use super::measure::{BOUNDARY_PAIR_BYTES, FLUID_PAIR_BYTES, Measured, PHASE_NAMES, phases};
use super::{BenchArgs, Rounds, median};
use std::fmt::Write as _;

/// The per-round ratio `f(config) / f(baseline)`, median over the rounds both ran.
fn median_ratio(runs: &[Measured], base: &[Measured], f: fn(&Measured) -> f64) -> f64 {
    median(runs.iter().zip(base).map(|(r, b)| f(r) / f(b).max(1e-12)).collect())
}

fn med(runs: &[Measured], f: impl Fn(&Measured) -> f64) -> f64 {
    median(runs.iter().map(f).collect())
}

fn ms_per_step(m: &Measured) -> f64 {
    m.mean_ms_per_step
}

/// The CPU's model name (Linux), or `unknown`.
pub fn cpu_model() -> String {
    std::fs::read_to_string("/proc/cpuinfo")
        .ok()
        .and_then(|s| {
            s.lines()
                .find(|l| l.starts_with("model name"))
                .and_then(|l| l.split(':').nth(1))
                .map(|m| m.trim().to_owned())
        })
        .unwrap_or_else(|| "unknown".to_owned())
}

/// What the SIMD dispatch found on this CPU.
pub fn simd_in_use() -> String {
    let avx2 = sph_core::Avx2::detect().is_some();
    let avx512 = sph_core::Avx512::detect().is_some();
    let tree = sph_turbulence::BarnesHutSummation::default();
    let direct = sph_turbulence::DirectSummation::new().build();
    format!(
        "AVX2 builds {}; AVX-512 (F and VL) {}; the tree code's traversal runs its {} build, \
         the direct Biot-Savart sum its {} build",
        if avx2 { "in use" } else { "off (portable code)" },
        if avx512 { "in use" } else { "not available or off" },
        tree.build_name(),
        direct.name()
    )
}

/// One issue-14 target: what, the measured value, the bound and whether it holds.
struct Target {
    what: &'static str,
    measured: Option<f64>,
    bound: f64,
    at_most: bool,
}

impl Target {
    fn holds(&self) -> Option<bool> {
        self.measured
            .map(|m| if self.at_most { m <= self.bound } else { m >= self.bound })
    }
}

/// The report for the rounds of `args`.
pub fn format(args: &BenchArgs, rounds: &[Rounds]) -> String {
    let mut s = String::new();
    let find = |p: &str, t: &str, threads: usize| {
        rounds
            .iter()
            .find(|r| r.config.pressure == p && r.config.turbulence == t && r.config.threads == threads)
            .map(|r| r.runs.as_slice())
    };
    let base = find("dfsph", "none", args.threads).unwrap_or(&[]);
    let _ = writeln!(
        s,
        "# cargo xtask bench: {} ({} threads, {} s simulated per configuration, {} alternated rounds of {} blocks)\n",
        args.scene, args.threads, args.duration, args.repeats, args.blocks
    );
    let _ = writeln!(s, "CPU: {}; {}.\n", cpu_model(), simd_in_use());
    let _ = writeln!(
        s,
        "Absolute figures are medians over the rounds; every ratio is taken within a round (each \
         configuration against the DFSPH run of the same round) and the median of those is shown. \
         Within a round the configurations take turns, each advancing by a block of simulated time \
         at its turn; the first step of each block (caches holding another configuration's data) \
         is not timed, and the wall time is the timed steps' mean times the steps.\n"
    );

    // The targets of issue 14.
    let ratio_to_base = |p: &str, t: &str| find(p, t, args.threads).map(|r| median_ratio(r, base, ms_per_step));
    let rate = |p: &str| find(p, "none", args.threads).map(|r| med(r, |m| m.particle_steps_per_s() * 1e-6));
    let scaling = find("dfsph", "none", 1).map(|one| median_ratio(one, base, ms_per_step));
    let targets = [
        Target {
            what: "MCVSPH (1 % samples) / DFSPH, time per step",
            measured: ratio_to_base("dfsph", "mcvsph"),
            bound: 1.15,
            at_most: true,
        },
        Target {
            what: "full Biot-Savart / DFSPH, time per step",
            measured: ratio_to_base("dfsph", "full_biot_savart"),
            bound: 3.0,
            at_most: true,
        },
        Target {
            what: "DFSPH speed-up of the configured threads over one thread",
            measured: scaling,
            bound: 1.7,
            at_most: false,
        },
        Target {
            what: "DFSPH, M fluid particle-steps / s",
            measured: rate("dfsph"),
            bound: 1.5,
            at_most: false,
        },
        Target {
            what: "IISPH, M fluid particle-steps / s",
            measured: rate("iisph"),
            bound: 1.0,
            at_most: false,
        },
    ];
    let _ = writeln!(s, "## Issue-14 targets\n");
    let _ = writeln!(s, "| target | measured | bound | holds |");
    let _ = writeln!(s, "|---|---|---|---|");
    for t in &targets {
        let measured = t.measured.map_or("not measured".to_owned(), |m| format!("{m:.3}"));
        let holds = match t.holds() {
            Some(true) => "yes",
            Some(false) => "**no**",
            None => "-",
        };
        let sign = if t.at_most { "<=" } else { ">=" };
        let _ = writeln!(s, "| {} | {measured} | {sign} {} | {holds} |", t.what, t.bound);
    }
    if args.threads != 2 || args.scene != "dam-break-cube" {
        let _ = writeln!(
            s,
            "\nThe bounds are issue 14's for `dam-break-cube` on 2 threads; this run differs."
        );
    }

    // Every configuration.
    let _ = writeln!(s, "\n## Configurations\n");
    let _ = writeln!(
        s,
        "| pressure | turbulence | threads | fluid particles | steps | mean density it. | mean divergence it. | ms / step (median) | ms / step (min - max) | M particle-steps / s | wall s / simulated s | ms / step vs DFSPH |"
    );
    let _ = writeln!(s, "|---|---|---|---|---|---|---|---|---|---|---|---|");
    for r in rounds {
        let runs = &r.runs;
        let Some(first) = runs.first() else { continue };
        let lo = runs.iter().map(ms_per_step).fold(f64::INFINITY, f64::min);
        let hi = runs.iter().map(ms_per_step).fold(0.0, f64::max);
        let _ = writeln!(
            s,
            "| {} | {} | {} | {} | {:.0} | {:.2} | {:.2} | {:.1} | {lo:.1} - {hi:.1} | {:.3} | {:.1} | {:.2} |",
            r.config.pressure,
            r.config.turbulence,
            r.config.threads,
            first.particles,
            med(runs, |m| m.steps as f64),
            med(runs, |m| m.mean_density_iterations),
            med(runs, |m| m.mean_divergence_iterations),
            med(runs, ms_per_step),
            med(runs, |m| m.particle_steps_per_s() * 1e-6),
            med(runs, |m| m.wall_s / m.simulated_s.max(1e-12)),
            median_ratio(runs, base, ms_per_step),
        );
    }

    // Where the time goes.
    let _ = writeln!(
        s,
        "\n## Where a step's time goes (ms per step, median over the rounds)\n"
    );
    let _ = writeln!(s, "| pressure | turbulence | threads | {} |", PHASE_NAMES.join(" | "));
    let _ = writeln!(s, "|---|---|---|{}", "---|".repeat(PHASE_NAMES.len()));
    for r in rounds {
        let cells: Vec<String> = (0..PHASE_NAMES.len())
            .map(|k| format!("{:.2}", med(&r.runs, |m| phases(&m.profile)[k])))
            .collect();
        let _ = writeln!(
            s,
            "| {} | {} | {} | {} |",
            r.config.pressure,
            r.config.turbulence,
            r.config.threads,
            cells.join(" | ")
        );
    }

    // Each turbulence model's overhead.
    let models: Vec<&Rounds> = rounds
        .iter()
        .filter(|r| r.config.turbulence != "none" && r.config.threads == args.threads)
        .collect();
    if !models.is_empty() {
        let _ = writeln!(s, "\n## Turbulence models' overhead under DFSPH\n");
        let _ = writeln!(
            s,
            "| model | ms / step vs DFSPH | extra ms / step | of which in the model's phase | model counters (mean per step, median round) |"
        );
        let _ = writeln!(s, "|---|---|---|---|---|");
        for r in models {
            let extra = median(
                r.runs
                    .iter()
                    .zip(base)
                    .map(|(m, b)| m.mean_ms_per_step - b.mean_ms_per_step)
                    .collect(),
            );
            let counters = r.runs.get(r.runs.len() / 2).map_or(String::new(), |m| {
                m.model_counters
                    .iter()
                    .map(|(k, v)| format!("{k} {v:.4}"))
                    .collect::<Vec<_>>()
                    .join(", ")
            });
            let _ = writeln!(
                s,
                "| {} | {:.2} | {extra:.1} | {:.1} | {counters} |",
                r.config.turbulence,
                median_ratio(&r.runs, base, ms_per_step),
                med(&r.runs, |m| m.profile.turbulence_ms),
            );
        }
    }

    // Memory traffic of the pair lists.
    if let Some(b) = base.first() {
        let mb = |bytes: f64| bytes / 1e6;
        let sweep = (b.fluid_pairs * FLUID_PAIR_BYTES) as f64;
        let its = med(base, |m| m.mean_divergence_iterations + m.mean_density_iterations);
        // Each evaluation of a DFSPH solve (iterations + 1 per solve) sweeps the fluid pairs'
        // indices and gradients twice: pressure accelerations, then (A kappa).
        let sweeps = 2.0 * (its + 2.0);
        let solve_ms = med(base, |m| m.profile.divergence_ms + m.profile.projection_ms);
        let _ = writeln!(s, "\n## Memory traffic of the pair lists (DFSPH, end of the run)\n");
        let _ = writeln!(
            s,
            "- pair lists: {:.1} MB ({} fluid pairs, {:.1} per particle; {} boundary pairs with {} boundary \
             particles); {} bytes per fluid pair (index, grad W), {} per boundary pair (index, W, grad W)",
            mb(b.pair_bytes() as f64),
            b.fluid_pairs,
            b.fluid_pairs as f64 / b.particles.max(1) as f64,
            b.boundary_pairs,
            b.boundary_particles,
            FLUID_PAIR_BYTES,
            BOUNDARY_PAIR_BYTES
        );
        let _ = writeln!(
            s,
            "- one sweep of the fluid pairs' indices and gradients streams {:.1} MB; the two DFSPH solves \
             ({its:.2} iterations per step, so {sweeps:.1} sweeps) stream about {:.0} MB per step, {:.1} GB/s \
             over their {solve_ms:.1} ms",
            mb(sweep),
            mb(sweep * sweeps),
            sweep * sweeps / (solve_ms * 1e-3).max(1e-12) * 1e-9
        );
    }

    s
}
