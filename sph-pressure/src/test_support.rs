//! Small scenes for the unit tests: lattices with an optional floor, and an independent
//! (brute-force, O(N^2)) evaluation of the predicted compression.

use sph_core::operators::compute_densities;
use sph_core::{
    Boundary, CubicSpline, Fluid, InitContext, Neighborhood, PressureSolver, Real, SolveReport, StaticMotion,
    StepContext, Vec3,
};

/// The spacing at which a cubic lattice reads rho0 (docs/methods.md section 0): `0.8^(1/3) 2r`.
pub fn settled_spacing(particle_radius_m: Real) -> Real {
    (0.8 as Real).powf(1.0 / 3.0) * 2.0 * particle_radius_m
}

/// One scene: particles, boundary, current neighbours and densities, and a time step.
#[derive(Debug)]
pub struct Case {
    pub fluid: Fluid,
    pub boundary: Boundary,
    pub neighbors: Neighborhood,
    pub kernel: CubicSpline,
    pub dt: Real,
}

/// An `nx * ny * nz` lattice (r = 0.01 m) at `spacing`, its lowest layer at `y = spacing / 2`,
/// optionally on a one-layer floor at `y = -spacing / 2` that reaches three spacings beyond the
/// block, with Akinci volumes `V_b = 1 / sum_k W_bk`.
pub fn lattice(
    nx: usize,
    ny: usize,
    nz: usize,
    spacing: Real,
    with_floor: bool,
) -> (Fluid, Boundary, Neighborhood, CubicSpline) {
    let r: Real = 0.01;
    let kernel = CubicSpline::for_particle_radius(r);
    let mut fluid = Fluid::new(r, 1000.0);
    for i in 0..nx {
        for j in 0..ny {
            for k in 0..nz {
                let p = Vec3::new(i as Real + 0.5, j as Real + 0.5, k as Real + 0.5) * spacing;
                fluid.push(p, Vec3::zeros());
            }
        }
    }
    let mut boundary = Boundary::new();
    if with_floor {
        let mut floor = Vec::new();
        for i in -3..(nx as i64 + 3) {
            for k in -3..(nz as i64 + 3) {
                floor.push(Vec3::new(i as Real + 0.5, -0.5, k as Real + 0.5) * spacing);
            }
        }
        let volumes: Vec<Real> = floor
            .iter()
            .map(|xb| 1.0 / floor.iter().map(|xk| kernel.w(&(xb - xk))).sum::<Real>())
            .collect();
        boundary.add_body("floor", floor, volumes, Box::new(StaticMotion), 0.0);
    }
    let mut nb = Neighborhood::new();
    nb.update(&fluid.positions, &boundary.positions, &kernel);
    compute_densities(&mut fluid, &boundary, &nb, kernel.w_zero());
    (fluid, boundary, nb, kernel)
}

/// An 8^3 block squeezed to 95 % of the settled spacing (about 17 % compressed in its core),
/// at rest, with or without a floor; dt = 2 ms.
pub fn compressed_block(with_floor: bool) -> Case {
    let (fluid, boundary, neighbors, kernel) = lattice(8, 8, 8, 0.95 * settled_spacing(0.01), with_floor);
    Case {
        fluid,
        boundary,
        neighbors,
        kernel,
        dt: 2.0e-3,
    }
}

/// `mean_i max(rho_i / rho0 + tau D_i - 1, 0)` in percent, with the density rate
/// `D_i = sum_j V0 v_ij . ∇W_ij + sum_b V_b (v_i - v_b) . ∇W_ib` evaluated by brute force over
/// all pairs (independent of the pair lists and of the solvers' code).
pub fn predicted_compression(case: &Case, tau: Real) -> f64 {
    let f = &case.fluid;
    let v0 = f.rest_volume();
    let rho0 = f.rest_density();
    let h = case.kernel.support_radius();
    let mut sum = 0.0f64;
    for i in 0..f.len() {
        let mut rate: Real = 0.0;
        for j in 0..f.len() {
            let x = f.positions[i] - f.positions[j];
            if i != j && x.norm() < h {
                rate += v0 * (f.velocities[i] - f.velocities[j]).dot(&case.kernel.grad(&x));
            }
        }
        for b in 0..case.boundary.len() {
            let x = f.positions[i] - case.boundary.positions[b];
            if x.norm() < h {
                rate += case.boundary.volumes[b]
                    * (f.velocities[i] - case.boundary.velocities[b]).dot(&case.kernel.grad(&x));
            }
        }
        sum += ((f.densities[i] / rho0 + tau * rate - 1.0) as f64).max(0.0);
    }
    100.0 * sum / f.len() as f64
}

/// A step context over `case` at its dt, without gravity.
pub fn context(case: &mut Case) -> StepContext<'_> {
    StepContext {
        fluid: &mut case.fluid,
        boundary: &case.boundary,
        neighbors: &case.neighbors,
        kernel: &case.kernel,
        pair_sums: None,
        dt: case.dt,
        time_s: 0.0,
        step: 0,
        gravity_m_s2: Vec3::zeros(),
        viscosity_m2_s: 0.0,
    }
}

/// Initialises `solver` on `case`, then runs `prepare` and `project` once.
pub fn run_project(case: &mut Case, solver: &mut dyn PressureSolver) -> SolveReport {
    let mut init = InitContext {
        fluid: &mut case.fluid,
        boundary: &case.boundary,
        neighbors: &case.neighbors,
        kernel: &case.kernel,
        seed: 0,
        reference_speed_m_s: 0.0,
    };
    solver.init(&mut init).unwrap();
    let mut ctx = context(case);
    solver.prepare(&mut ctx).unwrap();
    solver.project(&mut ctx).unwrap()
}
