//! `cargo xtask validate`: every validation case with every pressure solver, compared with
//! its reference; writes `target/validation/report.md`, a CSV and a PNG plot per case, and
//! exits non-zero when a case misses its bound.

use sph_scenes::builtin::hydrostatic_tank;
use sph_scenes::plot::line_plot;
use sph_scenes::validation::dam_break::run_dam_break;
use sph_scenes::validation::hydrostatic::run_hydrostatic;
use sph_scenes::validation::{BoundKind, CaseResult, Check, Level};
use sph_scenes::{MethodRegistry, SceneError};
use std::fmt::Write as _;
use std::path::{Path, PathBuf};
use std::time::Instant;

/// Options of `cargo xtask validate`.
#[derive(Debug, clap::Args)]
pub struct ValidateArgs {
    /// Pressure solvers (comma-separated).
    #[arg(long, default_value = "dfsph,iisph,wcsph", value_delimiter = ',')]
    pressure: Vec<String>,
    /// Also run the dam break at 80 particles across, where the error must not grow.
    #[arg(long)]
    fine: bool,
    /// Run only the cases whose name contains this.
    #[arg(long)]
    only: Option<String>,
    /// Skip case 5 (the hydrostatic tank at half the radius, the suite's longest case).
    #[arg(long)]
    no_convergence: bool,
    /// Worker threads.
    #[arg(long, default_value_t = 2)]
    threads: usize,
    /// Output folder.
    #[arg(long, default_value = "target/validation")]
    out: PathBuf,
}

/// Runs the suite; `Ok(false)` when a bound was missed.
pub fn run(args: &ValidateArgs) -> Result<bool, SceneError> {
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(args.threads)
        .build()
        .map_err(|e| SceneError::invalid("--threads", args.threads, e.to_string()))?;
    pool.install(|| run_in_pool(args))
}

fn wanted(args: &ValidateArgs, case: &str) -> bool {
    args.only.as_deref().is_none_or(|o| case.contains(o))
}

fn write(path: &Path, text: &str) -> Result<(), SceneError> {
    std::fs::write(path, text).map_err(|source| SceneError::Write {
        path: path.to_path_buf(),
        source,
    })
}

fn save(out: &Path, result: &CaseResult) -> Result<(), SceneError> {
    let stem = format!("{}_{}", result.case, result.solver).replace([' ', '/'], "_");
    write(&out.join(format!("{stem}.csv")), &result.csv)?;
    if let Some(p) = &result.plot {
        line_plot(
            &out.join(format!("{stem}.png")),
            &p.title,
            &p.x_label,
            &p.y_label,
            &p.series,
        )?;
    }
    Ok(())
}

/// The pressure error of the default-resolution tank of `solver`, recorded just before.
fn run_hydrostatic_error(results: &[CaseResult], solver: &str) -> f64 {
    results
        .iter()
        .rev()
        .find(|r| r.case == "hydrostatic" && r.solver == solver)
        .and_then(|r| r.checks.first())
        .map_or(f64::NAN, |c| c.value)
}

fn run_in_pool(args: &ValidateArgs) -> Result<bool, SceneError> {
    std::fs::create_dir_all(&args.out).map_err(|source| SceneError::Write {
        path: args.out.clone(),
        source,
    })?;
    let registry = MethodRegistry::with_builtins();
    let started = Instant::now();
    let mut results: Vec<CaseResult> = Vec::new();
    let record = |r: CaseResult, results: &mut Vec<CaseResult>| -> Result<(), SceneError> {
        eprintln!(
            "xtask validate: {} / {}: {} ({:.0} s so far)",
            r.case,
            r.solver,
            if r.passed() { "pass" } else { "FAIL" },
            started.elapsed().as_secs_f64()
        );
        for c in &r.checks {
            let verdict = if c.passed() { "" } else { "  <- FAIL" };
            eprintln!("  {} = {:.6} (bound {:.6}){verdict}", c.name, c.value, c.bound);
        }
        save(&args.out, &r)?;
        results.push(r);
        Ok(())
    };
    for solver in &args.pressure {
        if wanted(args, "hydrostatic") {
            let coarse = run_hydrostatic(&registry, solver, Level::Full, 1.0)?;
            record(coarse.result, &mut results)?;
        }
        if wanted(args, "hydrostatic") && !args.no_convergence {
            // Case 5: convergence under halving the radius.
            let coarse_error = run_hydrostatic_error(&results, solver);
            let fine = run_hydrostatic(&registry, solver, Level::Full, 0.5)?;
            let mut conv = CaseResult {
                case: "convergence".into(),
                solver: solver.clone(),
                ..CaseResult::default()
            };
            conv.checks.push(Check::report("pressure error at r", coarse_error));
            conv.checks
                .push(Check::report("pressure error at r / 2", fine.pressure_error));
            let coarse_radius = hydrostatic_tank().particle_radius_m as f64;
            conv.csv = format!(
                "particle_radius_m,pressure_relative_rms_error\n{coarse_radius:.6},{coarse_error:.6}\n{:.6},{:.6}\n",
                0.5 * coarse_radius,
                fine.pressure_error
            );
            let ok = fine.pressure_error < coarse_error || fine.pressure_error < 0.01;
            conv.checks.push(Check::at_most(
                "error grew under refinement and is above 1 %",
                (!ok) as u8 as f64,
                0.0,
            ));
            record(fine.result, &mut results)?;
            record(conv, &mut results)?;
        }
        if wanted(args, "dam-break") {
            let default = run_dam_break(&registry, solver, Level::Full)?;
            let default_error = default.shifted_front_error;
            record(default.result, &mut results)?;
            if args.fine {
                let fine = run_dam_break(&registry, solver, Level::Fine)?;
                let mut r = fine.result;
                r.checks.push(Check::at_most(
                    "shifted front error at 80 across minus at 40 across",
                    fine.shifted_front_error - default_error,
                    0.0,
                ));
                record(r, &mut results)?;
            }
        }
    }
    let passed = results.iter().all(CaseResult::passed);
    let report = format_report(&results, started.elapsed().as_secs_f64());
    write(&args.out.join("report.md"), &report)?;
    println!("{report}");
    eprintln!(
        "xtask validate: report written to {}",
        args.out.join("report.md").display()
    );
    Ok(passed)
}

fn format_report(results: &[CaseResult], wall_s: f64) -> String {
    let mut s = String::new();
    let passed = results.iter().filter(|r| r.passed()).count();
    let _ = writeln!(s, "# Validation report\n");
    let _ = writeln!(s, "{passed} of {} case runs passed, in {wall_s:.0} s.\n", results.len());
    let _ = writeln!(s, "| case | solver | check | value | bound | result |");
    let _ = writeln!(s, "|---|---|---|---|---|---|");
    for r in results {
        for c in &r.checks {
            let (bound, verdict) = match c.kind {
                BoundKind::AtMost => (format!("<= {:.6}", c.bound), if c.passed() { "pass" } else { "FAIL" }),
                BoundKind::AtLeast => (format!(">= {:.4}", c.bound), if c.passed() { "pass" } else { "FAIL" }),
                BoundKind::Report => ("".into(), ""),
            };
            let _ = writeln!(
                s,
                "| {} | {} | {} | {:.5} | {} | {} |",
                r.case, r.solver, c.name, c.value, bound, verdict
            );
        }
    }
    s
}
