//! `cargo xtask`: workspace automation.
//!
//! - `cargo xtask bench`: whole-step throughput of every pressure solver and turbulence model
//!   on `dam-break-cube` in alternated rounds (medians; ratios to DFSPH taken within a round),
//!   issue 14's targets, a profile of where the step's time goes and the pair lists' memory
//!   traffic; `--scaling`: the scaling table to a million particles with peak memory.
//! - `cargo xtask validate [--fine]`: the validation suite (hydrostatic tank, Martin and Moyce
//!   dam break, mass, energy, convergence) with every pressure solver; writes
//!   `target/validation/report.md` with a CSV and a PNG plot per case. With `--turbulence`,
//!   issue #11's turbulence cases instead (still water, rigid rotation, Lamb-Oseen decay) with
//!   every model configuration, then the paper's ordering on `propeller` and `falling-column`
//!   (3 s each at default size; about 2 hours on 2 cores); writes
//!   `target/validation/turbulence.md` and `turbulence.csv`.
//! - `cargo xtask scenes [--duration S] [--only NAME,...] [--pressure P]`: the first simulated
//!   second of each of the paper's scenes at default size: build and run timings and where
//!   the fluid is at the end; writes `target/scenes/report.md` and `report.csv`.
//! - `cargo xtask fuzz [--inputs 100000] [--seed S] [--threads N]`: the scene loader and
//!   builder's fuzzer (issue #13); writes `target/fuzz/report.md` and every defect's input to
//!   `target/fuzz/defects/`, and fails on any defect.
//! - `cargo xtask interop`: splashsurf reconstructs a surface from one `propeller` frame in
//!   every export format; the meshes' counts must agree (`target/interop/report.md`).
//! - `cargo xtask stability`: every pressure solver under every turbulence model, 2 s of
//!   `dam-break` and of a reduced `propeller` (`target/stability/report.md`).

mod bench;
mod fuzz;
mod interop;
mod paper_ordering;
mod scenes;
mod stability;
mod validate;

use clap::{Parser, Subcommand};
use std::process::ExitCode;

#[derive(Debug, Parser)]
#[command(name = "cargo xtask", about = "Workspace automation for sph")]
struct Cli {
    #[command(subcommand)]
    command: Command,
}

#[derive(Debug, Subcommand)]
enum Command {
    /// Benchmark whole steps on dam-break-cube.
    Bench(bench::BenchArgs),
    /// Run the validation suite against experiment and analytic references.
    Validate(validate::ValidateArgs),
    /// Run the first simulated second of each of the paper's scenes and report where the fluid is.
    Scenes(scenes::ScenesArgs),
    /// Fuzz the scene loader and builder: generated inputs, no panic, hang or bad error allowed.
    Fuzz(fuzz::FuzzArgs),
    /// Reconstruct surfaces from our BGEO, VTK and PLY frames with splashsurf and compare them.
    Interop(interop::InteropArgs),
    /// Every pressure solver under every turbulence model for 2 s of dam-break and a reduced propeller.
    Stability(stability::StabilityArgs),
}

fn main() -> ExitCode {
    let cli = Cli::parse();
    // `Ok(Some(why))`: the command ran to the end but something in it failed.
    let result = match cli.command {
        Command::Bench(args) => bench::run(&args).map(|_| None),
        Command::Validate(args) => validate::run(&args).map(|ok| (!ok).then_some("a validation bound was missed")),
        Command::Scenes(args) => scenes::run(&args).map(|ok| (!ok).then_some("a scene failed (see the report)")),
        Command::Fuzz(args) => fuzz::run(&args).map(|ok| (!ok).then_some("the fuzzer found defects (see the report)")),
        Command::Interop(args) => interop::run(&args).map(|ok| (!ok).then_some("a format failed (see the report)")),
        Command::Stability(args) => {
            stability::run(&args).map(|ok| (!ok).then_some("a run failed a stability check (see the report)"))
        }
    };
    match result {
        Ok(None) => ExitCode::SUCCESS,
        Ok(Some(why)) => {
            eprintln!("xtask: {why}");
            ExitCode::FAILURE
        }
        Err(e) => {
            eprintln!("xtask: error: {e}");
            ExitCode::FAILURE
        }
    }
}
