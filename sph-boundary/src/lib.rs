//! # sph-boundary
//!
//! Boundary handling after Akinci et al. 2012 ("Versatile rigid-fluid coupling for
//! incompressible SPH"): solids are represented by one or more layers of particles on their
//! surfaces, spaced about one particle diameter apart, each carrying the volume
//! `V_b = 1 / sum_k W(x_b - x_k)` over the particles of its own body (docs/methods.md section 3).
//!
//! This crate samples the shapes ([`sample_box_container`], [`sample_box`], [`sample_sphere`],
//! [`sample_cylinder`]), computes the volumes ([`akinci_volumes`]) and moves kinematic bodies
//! ([`RigidMotion`]). The particles live in `sph_core::Boundary`.

pub mod motion;
pub mod sampling;
pub mod volumes;

pub use motion::RigidMotion;
pub use sampling::{sample_box, sample_box_container, sample_cylinder, sample_sphere};
pub use volumes::{add_rigid_body, akinci_volumes};
