//! # sph-scenes
//!
//! Everything between a scene and its results: the scene file format ([`scene`]), the
//! built-in scenes ([`builtin`]), the method registry ([`registry`]) that maps names such as
//! `dfsph` or `mcvsph` to plugins (downstream crates register theirs the same way), the
//! builder that turns a scene into a [`sph_core::Simulation`] ([`builder`]), the runner
//! that steps it and writes `metrics.csv`, `scene.json` and particle frames ([`runner`],
//! [`output`]), the validation cases ([`validation`]), and, behind the default feature
//! `cli`, the `sph` command-line program, method comparisons and PNG plots (`cli`,
//! `compare`, `plot`).
//!
//! Module dependencies run one way: [`scene`] (the format, with its lattice sampling) and
//! [`error`] are leaves; [`registry`] knows no method; [`builtin_methods`] fills it;
//! [`builder`] turns a scene and a registry into a simulation; [`runner`] steps it.

pub mod builder;
pub mod builtin;
pub mod builtin_methods;
pub mod checkpoint;
#[cfg(feature = "cli")]
pub mod cli;
#[cfg(feature = "cli")]
pub mod compare;
pub mod error;
pub mod output;
pub mod overrides;
#[cfg(feature = "cli")]
pub mod plot;
pub mod registry;
pub mod runner;
pub mod scene;
pub mod scene_fuzz;
pub mod series;
pub mod solid_geometry;
pub mod solid_interiors;
pub mod validation;

pub use builder::{BuiltScene, build_scene};
pub use builtin::{BUILTIN_SCENES, builtin_scene};
pub use error::SceneError;
pub use registry::MethodRegistry;
pub use runner::{RunOptions, RunSummary, run_scene};
pub use scene::Scene;
