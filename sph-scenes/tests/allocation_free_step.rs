//! The step allocates nothing after the first steps: neighbour lists and scratch buffers
//! are reused (`docs/architecture.md` section 11). A counting global allocator checks it.

use sph_scenes::{MethodRegistry, build_scene};
use std::alloc::{GlobalAlloc, Layout, System};
use std::sync::atomic::{AtomicUsize, Ordering};

struct CountingAllocator;

static ALLOCATIONS: AtomicUsize = AtomicUsize::new(0);

thread_local! {
    /// Whether this thread's allocations count: set on the measuring pool's worker thread
    /// only, so that the test harness's own threads (its "has been running for over 60
    /// seconds" notice allocates) do not count. A `const` thread local needs no allocation.
    static COUNTED_THREAD: std::cell::Cell<bool> = const { std::cell::Cell::new(false) };
}

fn count() {
    if COUNTED_THREAD.with(|c| c.get()) {
        ALLOCATIONS.fetch_add(1, Ordering::Relaxed);
    }
}

// SAFETY: forwards to the system allocator, only counting calls.
unsafe impl GlobalAlloc for CountingAllocator {
    unsafe fn alloc(&self, layout: Layout) -> *mut u8 {
        count();
        // SAFETY: same contract as the caller's.
        unsafe { System.alloc(layout) }
    }
    unsafe fn dealloc(&self, ptr: *mut u8, layout: Layout) {
        // SAFETY: same contract as the caller's.
        unsafe { System.dealloc(ptr, layout) }
    }
    unsafe fn realloc(&self, ptr: *mut u8, layout: Layout, new_size: usize) -> *mut u8 {
        count();
        // SAFETY: same contract as the caller's.
        unsafe { System.realloc(ptr, layout, new_size) }
    }
}

#[global_allocator]
static GLOBAL: CountingAllocator = CountingAllocator;

/// The counter is global: the tests of this file take turns, so that none counts another's
/// allocations.
static ONE_AT_A_TIME: std::sync::Mutex<()> = std::sync::Mutex::new(());

/// Steps `turbulence` under `solver` on the dam break: `warm` steps, then counts the
/// allocations of `counted` more (a reorder every 4 steps among them).
///
/// Only the pool's worker thread counts (the closure of `install` runs there).
///
/// On one worker thread: with two, rayon's work-stealing deques grow and shrink their
/// buffers when a busy machine makes stealing heavy (seen once in CI: 3 allocations in 5 slow
/// steps of the full Biot-Savart sum, and none when the same test ran again), which measures
/// the scheduler rather than this code. No code of the workspace keeps per-thread state
/// (no thread locals, no buffers sized by the thread count in the step), so one thread runs
/// every allocation the step's own code makes.
fn allocations_after_warm_up(solver: &str, turbulence: &str, warm: usize, counted: usize) -> usize {
    allocations_with_params(solver, turbulence, serde_json::Map::new(), warm, counted)
}

/// [`allocations_after_warm_up`] with the model's parameter block `params`.
fn allocations_with_params(
    solver: &str,
    turbulence: &str,
    params: serde_json::Map<String, serde_json::Value>,
    warm: usize,
    counted: usize,
) -> usize {
    let _turn = ONE_AT_A_TIME.lock().unwrap_or_else(|e| e.into_inner());
    let registry = MethodRegistry::with_builtins();
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(1)
        .start_handler(|_| COUNTED_THREAD.with(|c| c.set(true)))
        .build()
        .unwrap();
    // The Martin and Moyce column at about 4 000 particles: the same code paths as the
    // default 12 800, at a third of the time on one thread.
    let mut scene = sph_scenes::builtin::builtin("dam-break")
        .unwrap()
        .scene_with_fluid_particles(4_000, "particles")
        .unwrap();
    scene.pressure = sph_scenes::scene::MethodSpec::named(solver);
    scene.turbulence = sph_scenes::scene::MethodSpec::named(turbulence);
    scene.turbulence.params = params;
    let mut built = build_scene(&scene, &registry).unwrap();
    let sim = &mut built.simulation;
    pool.install(|| {
        for _ in 0..warm {
            sim.step().unwrap();
        }
        let before = ALLOCATIONS.load(Ordering::SeqCst);
        for _ in 0..counted {
            sim.step().unwrap();
        }
        ALLOCATIONS.load(Ordering::SeqCst) - before
    })
}

#[test]
fn steps_allocate_nothing_after_warm_up() {
    for solver in ["dfsph", "iisph", "wcsph"] {
        let counted = allocations_after_warm_up(solver, "none", 20, 40);
        assert_eq!(counted, 0, "{solver}: {counted} allocations in 40 steps after warm-up");
    }
}

/// The same for every turbulence model under every pressure solver (the full Biot-Savart
/// sum over its O(N^2) pairs for fewer steps).
#[test]
fn every_solver_under_every_turbulence_model_allocates_nothing_after_warm_up() {
    for solver in ["dfsph", "iisph", "wcsph"] {
        for (model, warm, counted) in [
            ("mcvsph", 20, 24),
            ("micropolar", 20, 24),
            ("vrsph", 20, 24),
            ("confinement", 20, 24),
            ("full_biot_savart", 6, 5),
        ] {
            let n = allocations_after_warm_up(solver, model, warm, counted);
            assert_eq!(
                n, 0,
                "{solver} + {model}: {n} allocations in {counted} steps after warm-up"
            );
        }
    }
}

/// The Barnes-Hut tree code (the default summation from 16 000 vortex particles on) and the
/// local expansions (from 200), in one level and in two (forced on this small scene), reuse their tree, box,
/// unit and target buffers: the full sum and MCVSPH with every particle a sample, summed by
/// each.
#[test]
fn the_tree_and_local_summations_allocate_nothing_after_warm_up() {
    for (method, two_level_from_targets) in [("tree", usize::MAX), ("local", usize::MAX), ("local", 1)] {
        let summation = || {
            let mut p = serde_json::Map::new();
            p.insert(
                "summation".into(),
                serde_json::json!({ "method": method, "two_level_from_targets": two_level_from_targets }),
            );
            p
        };
        let mut mcvsph = summation();
        mcvsph.insert("sampling".into(), serde_json::json!({"fraction": 1.0}));
        for (model, params) in [("full_biot_savart", summation()), ("mcvsph", mcvsph)] {
            let n = allocations_with_params("dfsph", model, params, 6, 6);
            assert_eq!(
                n, 0,
                "dfsph + {model} ({method}, two levels from {two_level_from_targets}): {n} allocations in 6 steps after warm-up"
            );
        }
    }
}

/// MCVSPH's cluster strengths reuse their sample grid and cell buffers.
#[test]
fn the_cluster_strengths_allocate_nothing_after_warm_up() {
    let mut params = serde_json::Map::new();
    params.insert("sampling".into(), serde_json::json!({"strength": "cluster"}));
    let n = allocations_with_params("dfsph", "mcvsph", params, 20, 24);
    assert_eq!(
        n, 0,
        "dfsph + mcvsph (cluster strengths): {n} allocations in 24 steps after warm-up"
    );
}
