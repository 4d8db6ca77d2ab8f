//! A fuzzer for the scene loader and builder (issue #13, "Bad input and diverging states").
//!
//! Two halves:
//!
//! - **Inputs** ([`FuzzInputs`], [`FuzzInput`]): a seeded, deterministic generator. Input `i`
//!   of seed `s` depends on `(s, i)` only, never on which thread makes it or in what order,
//!   so a run's results do not depend on the thread count and any input can be made again
//!   from its index. The kinds ([`InputKind`]): random bytes (arbitrary, JSON-like
//!   characters, deep nesting), random valid JSON (with the scene's key names), the seed
//!   scenes as they are, and the seeds mutated one to six times: keys dropped or duplicated
//!   in the raw text, values replaced by extreme numbers (0, -1, 1e300, 1e-300, -1e300, f32's
//!   limits, huge integers, `NaN`, `Infinity`, `1e999`), wrong-typed values (strings, arrays,
//!   objects, booleans, null), solids and fluid blocks moved to overlap, zero and negative
//!   sizes, huge particle counts (tiny radii, huge boxes, dense emitters), other methods with
//!   their parameters, extreme time steps and motions, and truncated or byte-edited text. The
//!   seeds ([`SeedCorpus`]) are every built-in scene at a coarse radius (a few thousand
//!   particles) and at its default radius, plus hand-made scenes that use what the built-in
//!   ones do not (spheres, boxes, cylinders, a shipped mesh, a boat carrying a propeller,
//!   emitters, outflow, open and free-slip faces).
//! - **The harness** ([`FuzzHarness`], [`fuzz_one`]): parses an input as the scene loader
//!   does (UTF-8, then [`Scene::from_json`](crate::scene::Scene::from_json)), validates it,
//!   builds it with [`build_scene_with`](crate::builder::build_scene_with) and, when it is
//!   accepted, runs [`FuzzConfig::steps`] steps, catching panics at every stage and timing the
//!   whole input. The [`FuzzOutcome`] is one of: rejected with an error, ran (every metric
//!   finite), stopped with a `SimError`; or a defect: a panic, over the time limit, a
//!   rejection whose error is not one line naming a key ([`rejection_problem`]), or
//!   non-finite metrics without an error.
//!
//! **Huge particle counts.** A legitimately large scene (a million particles) takes more than
//! a second to build, so the time limit cannot hold for every valid scene. The builder has a
//! particle budget instead (`crate::scene::budget`): it estimates fluid, boundary and one
//! step's emitted particles from the keys (the analytic solids exactly as their samplers
//! count, the meshes from their areas) before allocating any, and refuses a scene above
//! `BuildOptions::max_particles` (default `DEFAULT_MAX_PARTICLES`, ten million, above the
//! paper's scenes at the paper's scale) with a one-line error naming the largest part's key
//! and the estimate; `BuildOptions::max_mesh_particles` limits the mesh-based solids apart
//! (a mesh particle costs about a hundred lattice particles' time to sample). The harness
//! builds with small limits ([`FuzzConfig::max_particles`], 8 000, and
//! [`FuzzConfig::max_mesh_particles`], 1 000), so that every accepted input is quick and the
//! time limit is a real check: an input over it is a hang, not a big scene.
//!
//! **Time.** The time limit is the only part of an outcome that depends on the machine (and
//! its load); everything else is deterministic. A caller running inputs in parallel re-runs an
//! input over the limit alone ([`FuzzHarness::retime`]) before calling it slow.
//! `cargo test -p sph-scenes --test scene_fuzz` runs a few thousand inputs, `cargo xtask
//! fuzz` a hundred thousand or more.
//!
//! **Good errors.** A rejection must be an input error whose message is one line and names a
//! key path in backticks that starts with a scene key ([`rejection_problem`]); a parse error's
//! path must lead to the value its message is about ([`misplaced_key_problem`]: this is what
//! found that serde's tagged enums reported errors at the enclosing shape or motion).

mod error_check;
mod generate;
mod harness;
mod json_text;
mod mutate;
mod seeds;

pub use error_check::{SCENE_KEYS, misplaced_key_problem, rejection_problem, sim_error_problem};
pub use generate::{FuzzInput, FuzzInputs, InputKind};
pub use harness::{FuzzConfig, FuzzHarness, FuzzOutcome, OutcomeKind, Stage, Verdict, fuzz_one};
pub use seeds::{Seed, SeedCorpus};
