//! Shared fixtures of the integration tests: lattice blocks with current neighbours and
//! densities, and the contexts the models see.
#![allow(dead_code)]

use sph_core::operators::{BoundaryField, compute_densities, curl};
use sph_core::{Boundary, CubicSpline, Fluid, InitContext, Neighborhood, Real, StepContext, Vec3};

/// Particle radius of every fixture (m).
pub const RADIUS: Real = 0.01;
/// The settled lattice: spacing `0.8^(1/3) d`, which reads rho0 in the bulk (`docs/methods.md` section 0).
pub const SETTLED: Real = 0.928_317_8;

/// A block of `n^3` particles at spacing `spacing_in_d x d`, with neighbours and densities.
pub struct Block {
    pub fluid: Fluid,
    pub boundary: Boundary,
    pub neighbors: Neighborhood,
    pub kernel: CubicSpline,
    pub n: usize,
    pub spacing: Real,
}

impl Block {
    pub fn new(n: usize, spacing_in_d: Real) -> Self {
        let d = 2.0 * RADIUS * spacing_in_d;
        let mut fluid = Fluid::new(RADIUS, 1000.0);
        for i in 0..n {
            for j in 0..n {
                for k in 0..n {
                    fluid.push(Vec3::new(i as Real, j as Real, k as Real) * d, Vec3::zeros());
                }
            }
        }
        let kernel = CubicSpline::for_particle_radius(RADIUS);
        let mut neighbors = Neighborhood::new();
        let boundary = Boundary::new();
        neighbors.update(&fluid.positions, &boundary.positions, &kernel);
        compute_densities(&mut fluid, &boundary, &neighbors, kernel.w_zero());
        Self {
            fluid,
            boundary,
            neighbors,
            kernel,
            n,
            spacing: d,
        }
    }

    /// The block's centre (m).
    pub fn centre(&self) -> Vec3 {
        Vec3::repeat((self.n - 1) as Real * self.spacing * 0.5)
    }

    /// Lattice coordinates of particle `i`.
    pub fn coords(&self, i: usize) -> [usize; 3] {
        let p = self.fluid.positions[i] / self.spacing;
        [p.x.round() as usize, p.y.round() as usize, p.z.round() as usize]
    }

    /// The index of the particle at lattice coordinates `c` (the push order).
    pub fn index(&self, c: [usize; 3]) -> usize {
        (c[0] * self.n + c[1]) * self.n + c[2]
    }

    /// Particles at least `margin` layers from every face.
    pub fn interior(&self, margin: usize) -> Vec<usize> {
        (0..self.fluid.len())
            .filter(|&i| self.coords(i).iter().all(|&c| c >= margin && c + margin < self.n))
            .collect()
    }

    pub fn init_context(&mut self, seed: u64) -> InitContext<'_> {
        InitContext {
            fluid: &mut self.fluid,
            boundary: &self.boundary,
            neighbors: &self.neighbors,
            kernel: &self.kernel,
            seed,
            reference_speed_m_s: 0.0,
        }
    }

    pub fn step_context(&mut self, dt: Real, step: u64, viscosity_m2_s: Real) -> StepContext<'_> {
        StepContext {
            fluid: &mut self.fluid,
            boundary: &self.boundary,
            neighbors: &self.neighbors,
            kernel: &self.kernel,
            pair_sums: None,
            dt,
            time_s: 0.0,
            step,
            gravity_m_s2: Vec3::zeros(),
            viscosity_m2_s,
        }
    }

    /// `curl(field)` with sph-core's operator (boundary velocities when there are walls).
    pub fn curl(&self, field: &[Vec3]) -> Vec<Vec3> {
        let mut out = vec![Vec3::zeros(); self.fluid.len()];
        curl(
            &self.fluid,
            &self.neighbors,
            field,
            Some(BoundaryField::velocities(&self.boundary)),
            &mut out,
        );
        out
    }
}

/// A compact swirl about `axis` through `centre`: `u = curl(phi axis)` with
/// `phi = amplitude exp(-|x - centre|^2 / sigma^2)`, so `u = grad(phi) x axis` is
/// divergence-free, decays like a Gaussian and is the Biot-Savart velocity of its own
/// vorticity. It turns counter-clockwise about `axis`.
pub fn gaussian_swirl(x: &Vec3, centre: &Vec3, axis: &Vec3, sigma: Real, amplitude: Real) -> Vec3 {
    let r = x - centre;
    let phi = amplitude * (-r.norm_squared() / (sigma * sigma)).exp();
    let grad_phi = r * (-2.0 / (sigma * sigma)) * phi;
    grad_phi.cross(axis)
}

/// The root mean square of `|v[i]|` over `indices`.
pub fn rms(v: &[Vec3], indices: &[usize]) -> f64 {
    let s: f64 = indices.iter().map(|&i| v[i].norm_squared() as f64).sum();
    (s / indices.len() as f64).sqrt()
}
