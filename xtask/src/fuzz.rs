//! `cargo xtask fuzz [--inputs 100000] [--seed S] [--threads N]`: the scene fuzzer of issue
//! #13 (`sph_scenes::scene_fuzz`) at scale. Runs the generated inputs in parallel, in chunks
//! whose results are gathered in input order (so counts, defects and files do not depend on
//! the thread count; only times do), prints progress, re-runs every input over the time limit
//! alone before calling it slow, writes every defect's input to `target/fuzz/defects/` and a
//! summary to `target/fuzz/report.md`, and exits non-zero on any defect.
//!
//! A watchdog catches what the time limit cannot: an input still running after `--hang-s`
//! seconds is written to the defects folder (`hang-INDEX.json`) and the run ends at once.
//! `--replay FILE` runs one input (a defect file) with panics printed where they happen;
//! `--only I` makes input I of the seed, writes it out and runs it alone.

use rayon::prelude::*;
use sph_scenes::MethodRegistry;
use sph_scenes::SceneError;
use sph_scenes::output::write_atomic;
use sph_scenes::scene_fuzz::{
    FuzzConfig, FuzzHarness, FuzzInput, FuzzInputs, FuzzOutcome, InputKind, OutcomeKind, SeedCorpus, Verdict,
};
use std::collections::{BTreeMap, HashMap};
use std::fmt::Write as _;
use std::path::{Path, PathBuf};
use std::sync::{Arc, Mutex};
use std::time::{Duration, Instant};

/// Options of `cargo xtask fuzz`.
#[derive(Debug, clap::Args)]
pub struct FuzzArgs {
    /// Inputs to run.
    #[arg(long, default_value_t = 100_000)]
    inputs: u64,
    /// The run's seed: input `i` depends on (seed, i) only.
    #[arg(long, default_value_t = 0)]
    seed: u64,
    /// Worker threads.
    #[arg(long, default_value_t = 2)]
    threads: usize,
    /// The builder's particle budget for every input.
    #[arg(long, default_value_t = FuzzConfig::default().max_particles)]
    max_particles: usize,
    /// The builder's budget for mesh-based solids.
    #[arg(long, default_value_t = FuzzConfig::default().max_mesh_particles)]
    max_mesh_particles: usize,
    /// An input over this many seconds (re-run alone) is a defect.
    #[arg(long, default_value_t = 1.0)]
    time_limit_s: f64,
    /// An input still running after this many seconds ends the run as a hang.
    #[arg(long, default_value_t = 120.0)]
    hang_s: f64,
    /// Output folder: `report.md` and `defects/`.
    #[arg(long, default_value = "target/fuzz")]
    out: PathBuf,
    /// Run only this input file (a defect) and print its outcome.
    #[arg(long)]
    replay: Option<PathBuf>,
    /// Run only input number I of the seed, print how it was made and its outcome, and write
    /// it to `OUT/input-I.json`.
    #[arg(long, value_name = "I", conflicts_with = "replay")]
    only: Option<u64>,
}

/// Inputs per chunk: the unit of progress and of gathering results in order.
const CHUNK: u64 = 2000;
/// How many of the slowest inputs the report lists.
const SLOWEST: usize = 12;

/// A defect found: its input and outcome.
#[derive(Debug)]
struct Defect {
    input: FuzzInput,
    outcome: FuzzOutcome,
    file: PathBuf,
}

/// What the run gathered.
#[derive(Debug, Default)]
struct Tally {
    by_kind: BTreeMap<OutcomeKind, u64>,
    by_input: BTreeMap<(InputKind, OutcomeKind), u64>,
    /// Rejections by stage, then by the key path's first segment, with one example (and its
    /// input's index).
    rejections: BTreeMap<(String, String), (u64, String, u64)>,
    /// Stops by the error's first words, with one example (and its input's index).
    stops: BTreeMap<String, (u64, String, u64)>,
    /// Inputs over the limit in the parallel run that were within it alone.
    slow_only_under_load: u64,
    slowest: Vec<(Duration, u64, String, String)>,
    defects: Vec<Defect>,
}

fn config(args: &FuzzArgs) -> FuzzConfig {
    FuzzConfig {
        max_particles: args.max_particles,
        max_mesh_particles: args.max_mesh_particles,
        time_limit: Duration::from_secs_f64(args.time_limit_s),
        ..FuzzConfig::default()
    }
}

/// Runs the fuzzer; `Ok(false)` when it found a defect.
pub fn run(args: &FuzzArgs) -> Result<bool, SceneError> {
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(args.threads)
        .build()
        .map_err(|e| SceneError::invalid("--threads", args.threads, e.to_string()))?;
    if let Some(file) = &args.replay {
        return pool.install(|| replay(args, file));
    }
    if let Some(index) = args.only {
        return pool.install(|| only(args, index));
    }
    pool.install(|| run_in_pool(args))
}

fn replay(args: &FuzzArgs, file: &Path) -> Result<bool, SceneError> {
    let bytes = std::fs::read(file).map_err(|source| SceneError::Io {
        path: file.to_path_buf(),
        source,
    })?;
    let harness = FuzzHarness::new(MethodRegistry::with_builtins(), config(args));
    let outcome = harness.run(&bytes);
    println!("{}", outcome.summary());
    Ok(!outcome.is_defect())
}

fn only(args: &FuzzArgs, index: u64) -> Result<bool, SceneError> {
    let registry = MethodRegistry::with_builtins();
    let input = FuzzInputs::new(SeedCorpus::new(&registry), args.seed).input(index);
    let file = args.out.join(format!("input-{index}.json"));
    write_atomic(&file, &input.bytes)?;
    println!(
        "input {index} ({}), {}: {}",
        input.kind.label(),
        file.display(),
        input.description
    );
    let outcome = FuzzHarness::new(registry, config(args)).run(&input.bytes);
    println!("{}", outcome.summary());
    Ok(!outcome.is_defect())
}

/// The key path's first segment named in a message (``at `solids[0].shape` ``), or `-`.
fn key_root(message: &str) -> String {
    let Some(start) = message.find('`') else {
        return "-".into();
    };
    let rest = &message[start + 1..];
    let key = rest.split('`').next().unwrap_or_default();
    key.split(['.', '[']).next().unwrap_or_default().to_owned()
}

fn clip(s: &str, n: usize) -> String {
    if s.chars().count() <= n {
        s.to_owned()
    } else {
        format!("{}...", s.chars().take(n).collect::<String>())
    }
}

fn run_in_pool(args: &FuzzArgs) -> Result<bool, SceneError> {
    let started = Instant::now();
    let registry = MethodRegistry::with_builtins();
    let corpus = SeedCorpus::new(&registry);
    println!(
        "fuzz: {} inputs, seed {}, {} threads, {} seed scenes (made in {:.1} s)",
        args.inputs,
        args.seed,
        args.threads,
        corpus.seeds().len(),
        started.elapsed().as_secs_f64()
    );
    let inputs = FuzzInputs::new(corpus, args.seed);
    let harness = FuzzHarness::new(registry, config(args));
    let defects_dir = args.out.join("defects");
    if defects_dir.exists() {
        std::fs::remove_dir_all(&defects_dir).map_err(|source| SceneError::Write {
            path: defects_dir.clone(),
            source,
        })?;
    }
    std::fs::create_dir_all(&defects_dir).map_err(|source| SceneError::Write {
        path: defects_dir.clone(),
        source,
    })?;
    let in_flight: Arc<Mutex<HashMap<u64, Instant>>> = Arc::default();
    spawn_watchdog(
        Arc::clone(&in_flight),
        inputs.clone(),
        defects_dir.clone(),
        Duration::from_secs_f64(args.hang_s),
    );
    // Panics are caught and reported as defects; the default hook would print each one.
    let default_hook = std::panic::take_hook();
    std::panic::set_hook(Box::new(|_| {}));
    let mut tally = Tally::default();
    let mut done = 0;
    while done < args.inputs {
        let end = (done + CHUNK).min(args.inputs);
        let results: Vec<(FuzzInput, FuzzOutcome)> = (done..end)
            .into_par_iter()
            .map(|i| {
                let input = inputs.input(i);
                lock(&in_flight).insert(i, Instant::now());
                let outcome = harness.run(&input.bytes);
                lock(&in_flight).remove(&i);
                (input, outcome)
            })
            .collect();
        for (input, first) in results {
            // Alone, outside the parallel section.
            let was_slow = first.kind() == OutcomeKind::Slow;
            let outcome = harness.retime(&input.bytes, first);
            if was_slow && !outcome.is_defect() {
                tally.slow_only_under_load += 1;
            }
            record(&mut tally, input, outcome, &defects_dir)?;
        }
        done = end;
        let elapsed = started.elapsed().as_secs_f64();
        println!(
            "[{done:>7}/{}] {elapsed:7.1} s, {:6.0} inputs/s, {} defects, slowest {:.3} s",
            args.inputs,
            done as f64 / elapsed.max(1e-9),
            tally.defects.len(),
            tally.slowest.first().map_or(0.0, |s| s.0.as_secs_f64())
        );
    }
    std::panic::set_hook(default_hook);
    let elapsed = started.elapsed();
    let report = report(args, &tally, elapsed);
    print!("{}", summary_table(&tally));
    let path = args.out.join("report.md");
    write_atomic(&path, report.as_bytes())?;
    println!(
        "fuzz: {} inputs in {:.1} s, {} defects; report {}",
        args.inputs,
        elapsed.as_secs_f64(),
        tally.defects.len(),
        path.display()
    );
    Ok(tally.defects.is_empty())
}

fn lock<T>(m: &Mutex<T>) -> std::sync::MutexGuard<'_, T> {
    m.lock().unwrap_or_else(|poisoned| poisoned.into_inner())
}

/// Ends the process when an input has run for longer than `hang`, after writing it out.
fn spawn_watchdog(in_flight: Arc<Mutex<HashMap<u64, Instant>>>, inputs: FuzzInputs, dir: PathBuf, hang: Duration) {
    std::thread::spawn(move || {
        loop {
            std::thread::sleep(Duration::from_secs(1));
            let stuck = lock(&in_flight)
                .iter()
                .find(|(_, t)| t.elapsed() > hang)
                .map(|(i, _)| *i);
            if let Some(i) = stuck {
                let input = inputs.input(i);
                let file = dir.join(format!("hang-{i:07}.json"));
                let _ = std::fs::write(&file, &input.bytes);
                eprintln!(
                    "fuzz: input {i} has run for more than {:.0} s (a hang); written to {}; how it was made: {}",
                    hang.as_secs_f64(),
                    file.display(),
                    input.description
                );
                std::process::exit(1);
            }
        }
    });
}

fn record(tally: &mut Tally, input: FuzzInput, outcome: FuzzOutcome, dir: &Path) -> Result<(), SceneError> {
    let kind = outcome.kind();
    *tally.by_kind.entry(kind).or_default() += 1;
    *tally.by_input.entry((input.kind, kind)).or_default() += 1;
    match &outcome.verdict {
        Verdict::Rejected { stage, error } => {
            let entry =
                tally
                    .rejections
                    .entry((stage.to_string(), key_root(error)))
                    .or_insert((0, error.clone(), input.index));
            entry.0 += 1;
        }
        Verdict::Stopped { error, .. } => {
            let head: String = error.split_whitespace().take(4).collect::<Vec<_>>().join(" ");
            let head = head
                .split(|c: char| c.is_ascii_digit())
                .next()
                .unwrap_or_default()
                .trim()
                .to_owned();
            let entry = tally.stops.entry(head).or_insert((0, error.clone(), input.index));
            entry.0 += 1;
        }
        _ => {}
    }
    tally.slowest.push((
        outcome.elapsed,
        input.index,
        outcome.summary(),
        input.description.clone(),
    ));
    tally.slowest.sort_by_key(|s| std::cmp::Reverse(s.0));
    tally.slowest.truncate(SLOWEST);
    if outcome.is_defect() {
        let file = dir.join(format!("{:07}-{}.json", input.index, kind.label()));
        write_atomic(&file, &input.bytes)?;
        let note = format!(
            "{}\ninput {} ({}): {}\n",
            outcome.summary(),
            input.index,
            input.kind.label(),
            input.description
        );
        write_atomic(&file.with_extension("txt"), note.as_bytes())?;
        eprintln!("fuzz: defect: input {}: {}", input.index, outcome.summary());
        tally.defects.push(Defect { input, outcome, file });
    }
    Ok(())
}

fn summary_table(tally: &Tally) -> String {
    let mut s = String::new();
    let total: u64 = tally.by_kind.values().sum();
    for kind in OutcomeKind::ALL {
        let n = tally.by_kind.get(&kind).copied().unwrap_or(0);
        let _ = writeln!(
            s,
            "  {:<11} {n:>8}  ({:.2} %){}",
            kind.label(),
            100.0 * n as f64 / total.max(1) as f64,
            if kind.is_defect() && n > 0 { "  DEFECT" } else { "" }
        );
    }
    s
}

fn report(args: &FuzzArgs, tally: &Tally, elapsed: Duration) -> String {
    let mut md = String::new();
    let _ = writeln!(md, "# Scene fuzzer (issue #13)\n");
    let _ = writeln!(
        md,
        "`cargo xtask fuzz --inputs {} --seed {} --threads {}`: {:.1} s ({:.0} inputs/s). Budgets: {} particles, \
         {} on meshes; time limit {} s per input (an input over it in the parallel run is re-run alone); 5 steps \
         per accepted scene.\n",
        args.inputs,
        args.seed,
        args.threads,
        elapsed.as_secs_f64(),
        args.inputs as f64 / elapsed.as_secs_f64().max(1e-9),
        args.max_particles,
        args.max_mesh_particles,
        args.time_limit_s
    );
    let _ = writeln!(md, "## Outcomes\n\n| outcome | inputs | share |\n|---|---:|---:|");
    let total: u64 = tally.by_kind.values().sum();
    for kind in OutcomeKind::ALL {
        let n = tally.by_kind.get(&kind).copied().unwrap_or(0);
        let label = if kind.is_defect() {
            format!("**{}** (defect)", kind.label())
        } else {
            kind.label().to_owned()
        };
        let _ = writeln!(
            md,
            "| {label} | {n} | {:.2} % |",
            100.0 * n as f64 / total.max(1) as f64
        );
    }
    let _ = writeln!(
        md,
        "\n{} inputs were over the time limit in the parallel run and within it alone (not defects).\n",
        tally.slow_only_under_load
    );
    let _ = writeln!(md, "## By input kind\n");
    let _ = write!(md, "| input |");
    for kind in OutcomeKind::ALL {
        let _ = write!(md, " {} |", kind.label());
    }
    let _ = write!(md, "\n|---|");
    for _ in OutcomeKind::ALL {
        let _ = write!(md, "---:|");
    }
    let _ = writeln!(md);
    for input in InputKind::ALL {
        let _ = write!(md, "| {} |", input.label());
        for kind in OutcomeKind::ALL {
            let _ = write!(md, " {} |", tally.by_input.get(&(input, kind)).copied().unwrap_or(0));
        }
        let _ = writeln!(md);
    }
    let _ = writeln!(md, "\n## Defects\n");
    if tally.defects.is_empty() {
        let _ = writeln!(md, "None.");
    }
    for d in &tally.defects {
        let _ = writeln!(
            md,
            "- input {} ({}), `{}`: {}; made by: {}",
            d.input.index,
            d.input.kind.label(),
            d.file.display(),
            clip(&d.outcome.summary(), 400),
            clip(&d.input.description, 400)
        );
    }
    let _ = writeln!(
        md,
        "\n## Slowest inputs\n\n| input | time (s) | outcome | made by |\n|---:|---:|---|---|"
    );
    for (t, i, summary, description) in &tally.slowest {
        let _ = writeln!(
            md,
            "| {i} | {:.3} | {} | {} |",
            t.as_secs_f64(),
            clip(summary, 160).replace('|', "\\|"),
            clip(description, 200).replace('|', "\\|")
        );
    }
    let _ = writeln!(
        md,
        "\n## Rejections by stage and key\n\n| stage | key | inputs | example (input) |\n|---|---|---:|---|"
    );
    let mut rejections: Vec<_> = tally.rejections.iter().collect();
    rejections.sort_by_key(|r| std::cmp::Reverse(r.1.0));
    for ((stage, key), (n, example, index)) in rejections {
        let _ = writeln!(
            md,
            "| {stage} | `{key}` | {n} | {} ({index}) |",
            clip(example, 220).replace('|', "\\|")
        );
    }
    let _ = writeln!(
        md,
        "\n## Accepted scenes that stopped with a SimError\n\n| error | inputs | example (input) |\n|---|---:|---|"
    );
    let mut stops: Vec<_> = tally.stops.iter().collect();
    stops.sort_by_key(|r| std::cmp::Reverse(r.1.0));
    for (head, (n, example, index)) in stops {
        let _ = writeln!(
            md,
            "| {head} | {n} | {} ({index}) |",
            clip(example, 220).replace('|', "\\|")
        );
    }
    md
}
