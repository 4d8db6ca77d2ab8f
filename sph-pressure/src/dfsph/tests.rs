use super::*;
use crate::IisphSolver;
use crate::advection::DensityRate;
use crate::test_support::{
    Case, compressed_block, context, lattice, predicted_compression, run_project, settled_spacing,
};
use sph_core::operators::compute_densities;

#[test]
fn defaults_validate_and_every_bad_value_names_its_key() {
    assert!(DfsphParams::default().validate("pressure").is_ok());
    let d = DfsphParams::default();
    let cases = [
        (
            DfsphParams {
                max_density_error_percent: -0.01,
                ..d.clone()
            },
            "scene.pressure.max_density_error_percent",
        ),
        (
            DfsphParams {
                max_density_error_percent: Real::NAN,
                ..d.clone()
            },
            "scene.pressure.max_density_error_percent",
        ),
        (
            DfsphParams {
                max_divergence_error_percent: 0.0,
                ..d.clone()
            },
            "scene.pressure.max_divergence_error_percent",
        ),
        (
            DfsphParams {
                min_iterations: 10,
                max_iterations: 5,
                ..d.clone()
            },
            "scene.pressure.min_iterations",
        ),
        (
            DfsphParams {
                max_iterations: 0,
                min_iterations: 0,
                ..d.clone()
            },
            "scene.pressure.max_iterations",
        ),
        (
            DfsphParams {
                min_divergence_iterations: 101,
                ..d.clone()
            },
            "scene.pressure.min_divergence_iterations",
        ),
        (
            DfsphParams {
                relaxation_fraction: 1.5,
                ..d.clone()
            },
            "scene.pressure.relaxation_fraction",
        ),
        (
            DfsphParams {
                warm_start_fraction: -0.5,
                ..d.clone()
            },
            "scene.pressure.warm_start_fraction",
        ),
    ];
    for (bad, key) in cases {
        let msg = bad.validate("scene.pressure").unwrap_err().to_string();
        assert!(msg.contains(key), "expected {key} in: {msg}");
        assert!(DfsphSolver::new(bad).is_err());
    }
}

#[test]
fn serde_fills_defaults_and_refuses_unknown_keys() {
    let p: DfsphParams = serde_json::from_str(r#"{"max_density_error_percent": 0.05}"#).unwrap();
    assert_eq!(p.max_density_error_percent, 0.05);
    assert_eq!(p.max_iterations, 100);
    assert!(serde_json::from_str::<DfsphParams>(r#"{"max_density_error": 0.05}"#).is_err());
    let back: DfsphParams = serde_json::from_str(&serde_json::to_string(&p).unwrap()).unwrap();
    assert_eq!(back, p);
}

/// The factor of `prepare` against a direct evaluation over all pairs with the kernel.
#[test]
fn factor_matches_a_direct_evaluation() {
    let (fluid, boundary, neighbors, kernel) = lattice(6, 5, 6, settled_spacing(0.01), true);
    let mut case = Case {
        fluid,
        boundary,
        neighbors,
        kernel,
        dt: 1e-3,
    };
    let mut solver = DfsphSolver::default();
    solver.prepare(&mut context(&mut case)).unwrap();
    let f = &case.fluid;
    let v0 = f.rest_volume();
    let h = case.kernel.support_radius();
    for i in 0..f.len() {
        let mut sum = Vec3::zeros();
        let mut sum_sq = 0.0;
        for j in 0..f.len() {
            let x = f.positions[i] - f.positions[j];
            if i != j && x.norm() < h {
                let g = case.kernel.grad(&x) * v0;
                sum += g;
                sum_sq += g.norm_squared();
            }
        }
        for b in 0..case.boundary.len() {
            let x = f.positions[i] - case.boundary.positions[b];
            if x.norm() < h {
                sum += case.kernel.grad(&x) * case.boundary.volumes[b];
            }
        }
        let direct = 1.0 / (sum.norm_squared() + sum_sq);
        let got = solver.factors()[i];
        assert!((got - direct).abs() < 1e-4 * direct, "particle {i}: {got} vs {direct}");
    }
}

/// A compressed block, with and without a floor, no gravity: one density solve removes the
/// predicted compression to the tolerance, and the solver's own error is the one an
/// independent evaluation of the new velocities measures.
#[test]
fn density_solve_removes_the_predicted_compression() {
    for with_floor in [false, true] {
        let mut case = compressed_block(with_floor);
        let before = predicted_compression(&case, 0.0);
        let mut solver = DfsphSolver::default();
        let report = run_project(&mut case, &mut solver);
        let after = predicted_compression(&case, case.dt);
        assert!(before > 1.0, "the block starts compressed: {before} %");
        assert!(report.converged && report.iterations >= 2, "{report:?}");
        assert!(
            after <= report.tolerance_percent as f64 * 1.0001 + 1e-6,
            "floor {with_floor}: {after} % left, {report:?}"
        );
        assert!(
            (after - report.error_percent as f64).abs() < 1e-3 * report.tolerance_percent as f64 + 1e-6,
            "floor {with_floor}: measured {after} %, reported {} %",
            report.error_percent
        );
        // kappa is stored for the warm start, and the pressure field is kappa rho^2 / rho0.
        let fl = &case.fluid;
        let kappa = fl.fields.scalar(fl.fields.find(KAPPA_FIELD).unwrap());
        let pressure = fl.fields.scalar(fl.fields.find(PRESSURE_FIELD).unwrap());
        assert!(kappa.iter().any(|&k| k > 0.0) && kappa.iter().all(|&k| k >= 0.0));
        for i in 0..fl.len() {
            let expected = kappa[i] * fl.densities[i] * fl.densities[i] / 1000.0;
            assert!((pressure[i] - expected).abs() <= 1e-5 * expected.abs() + 1e-9);
        }
    }
}

/// IISPH with the exact diagonal and the DFSPH density solve are the same relaxed Jacobi
/// iteration in the variables `p_hat = rho_hat^2 kappa`: from a zero start they take the same
/// number of sweeps and give the same velocities and pressures.
#[test]
fn dfsph_density_solve_and_iisph_agree() {
    for with_floor in [false, true] {
        let mut a = compressed_block(with_floor);
        let mut b = compressed_block(with_floor);
        let ra = run_project(&mut a, &mut DfsphSolver::default());
        let rb = run_project(&mut b, &mut IisphSolver::default());
        assert!(ra.iterations.abs_diff(rb.iterations) <= 1, "{ra:?} vs {rb:?}");
        let scale: Real = a.fluid.velocities.iter().map(|v| v.norm()).fold(0.0, Real::max);
        let pa = a.fluid.fields.scalar(a.fluid.fields.find(PRESSURE_FIELD).unwrap());
        let pb = b.fluid.fields.scalar(b.fluid.fields.find(PRESSURE_FIELD).unwrap());
        let pmax = pa.iter().cloned().fold(0.0, Real::max);
        for i in 0..a.fluid.len() {
            let dv = (a.fluid.velocities[i] - b.fluid.velocities[i]).norm();
            assert!(dv < 2e-3 * scale, "floor {with_floor}, particle {i}: {dv} of {scale}");
            assert!(
                (pa[i] - pb[i]).abs() < 2e-3 * pmax,
                "particle {i}: {} vs {}",
                pa[i],
                pb[i]
            );
        }
    }
}

#[test]
fn pressure_accelerations_conserve_momentum_without_boundaries() {
    let mut case = compressed_block(false);
    run_project(&mut case, &mut DfsphSolver::default());
    let total: Vec3 = case.fluid.velocities.iter().sum();
    let scale: Real = case.fluid.velocities.iter().map(|v| v.norm()).sum();
    assert!(total.norm() < 1e-4 * scale, "{total:?} of {scale}");
}

/// A block at the settled spacing whose velocities converge on its centre: the divergence
/// solve removes the compression rate to its tolerance; an expanding field is left alone.
#[test]
fn divergence_solve_removes_compression_rate_only() {
    let (mut fluid, boundary, neighbors, kernel) = lattice(9, 9, 9, settled_spacing(0.01), false);
    let centre = fluid.positions.iter().sum::<Vec3>() / fluid.len() as Real;
    for (v, x) in fluid.velocities.iter_mut().zip(&fluid.positions) {
        *v = -(x - centre) * 5.0;
    }
    let mut case = Case {
        fluid,
        boundary,
        neighbors,
        kernel,
        dt: 2e-3,
    };
    // Reference: the compression rate of the particles that see at least 20 neighbours.
    let eligible: Vec<bool> = (0..case.fluid.len())
        .map(|i| case.neighbors.fluid.count(i) + case.neighbors.boundary.count(i) >= 20)
        .collect();
    let rate_of = |case: &Case| -> f64 {
        let rate = crate::advection::DensityRate::new(
            &case.neighbors,
            &case.fluid.velocities,
            &case.boundary,
            case.fluid.rest_volume(),
        );
        let n = case.fluid.len();
        (0..n)
            .filter(|&i| eligible[i])
            .map(|i| (rate.at(i) as f64).max(0.0))
            .sum::<f64>()
            / n as f64
    };
    let before = rate_of(&case) * case.dt as f64 * 100.0;
    let mut solver = DfsphSolver::default();
    let mut ctx = context(&mut case);
    solver.prepare(&mut ctx).unwrap();
    let report = solver.correct_divergence(&mut ctx).unwrap();
    assert!(before > 10.0 * report.tolerance_percent as f64, "{before}");
    assert!(report.converged && report.iterations >= 1, "{report:?}");
    let after = rate_of(&case) * case.dt as f64 * 100.0;
    assert!(
        after <= report.tolerance_percent as f64 * 1.001,
        "{after} % left, {report:?}"
    );

    // Expansion is not corrected.
    let (mut fluid, boundary, neighbors, kernel) = lattice(9, 9, 9, settled_spacing(0.01), false);
    for (v, x) in fluid.velocities.iter_mut().zip(&fluid.positions) {
        *v = (x - centre) * 2.0;
    }
    let before = fluid.velocities.clone();
    let mut case = Case {
        fluid,
        boundary,
        neighbors,
        kernel,
        dt: 2e-3,
    };
    let mut solver = DfsphSolver::default();
    let mut ctx = context(&mut case);
    solver.prepare(&mut ctx).unwrap();
    let report = solver.correct_divergence(&mut ctx).unwrap();
    assert!(report.converged && report.error_percent == 0.0, "{report:?}");
    assert_eq!(case.fluid.velocities, before);
}

/// Same solve on 1 and 3 threads: bit-identical velocities, pressures and reports.
#[test]
fn results_do_not_depend_on_the_thread_count() {
    let run = |threads: usize| {
        let pool = rayon::ThreadPoolBuilder::new().num_threads(threads).build().unwrap();
        pool.install(|| {
            let mut case = compressed_block(true);
            let mut solver = DfsphSolver::default();
            let report = run_project(&mut case, &mut solver);
            let p = case
                .fluid
                .fields
                .scalar(case.fluid.fields.find(PRESSURE_FIELD).unwrap())
                .to_vec();
            (report, case.fluid.velocities, p)
        })
    };
    let (ra, va, pa) = run(1);
    let (rb, vb, pb) = run(3);
    assert_eq!(ra, rb);
    assert_eq!(va, vb);
    assert_eq!(pa, pb);
}

/// The warm start: a second identical solve starts from half the first one's unknowns and
/// needs fewer sweeps.
#[test]
fn warm_start_reuses_half_the_previous_pressure() {
    let mut case = compressed_block(true);
    let mut solver = DfsphSolver::default();
    let first = run_project(&mut case, &mut solver);
    let kappa_first = case
        .fluid
        .fields
        .scalar(case.fluid.fields.find(KAPPA_FIELD).unwrap())
        .to_vec();
    // Undo the velocity change and solve the same problem again.
    case.fluid.velocities.iter_mut().for_each(|v| *v = Vec3::zeros());
    let mut ctx = context(&mut case);
    solver.prepare(&mut ctx).unwrap();
    let second = solver.project(&mut ctx).unwrap();
    assert!(
        second.converged && second.iterations < first.iterations,
        "{first:?} then {second:?}"
    );
    let kappa_second = case.fluid.fields.scalar(case.fluid.fields.find(KAPPA_FIELD).unwrap());
    let max = kappa_first.iter().cloned().fold(0.0, Real::max);
    for (a, b) in kappa_first.iter().zip(kappa_second) {
        assert!((a - b).abs() < 0.05 * max, "{a} vs {b}");
    }
}

/// `prepare`'s divergence source is the density rate of the velocities (the per-pair
/// `DensityRate::at`), and sums handed in by the simulation give exactly what `prepare`
/// measures on its own.
#[test]
fn prepare_measures_the_density_rate_with_or_without_the_simulations_sums() {
    let mut case = compressed_block(true);
    for (i, v) in case.fluid.velocities.iter_mut().enumerate() {
        let t = i as Real;
        *v = Vec3::new((0.37 * t).sin(), (0.11 * t).cos(), 0.5 * (0.23 * t).sin());
    }
    let mut own = DfsphSolver::default();
    own.prepare(&mut context(&mut case)).unwrap();
    let (mut sums, mut vorticity) = (PairSums::default(), Vec::new());
    measure_vorticity_and_pair_sums(&case.fluid, &case.boundary, &case.neighbors, &mut vorticity, &mut sums);
    let mut from_sums = DfsphSolver::default();
    let mut ctx = context(&mut case);
    ctx.pair_sums = Some(&sums);
    from_sums.prepare(&mut ctx).unwrap();
    let (a, b) = (&own.scratch, &from_sums.scratch);
    assert_eq!(a.factors, b.factors);
    assert_eq!(a.gradient_sums, b.gradient_sums);
    assert_eq!(a.rates, b.rates);
    let rate = DensityRate::new(
        &case.neighbors,
        &case.fluid.velocities,
        &case.boundary,
        case.fluid.rest_volume(),
    );
    let rate_scale = a.rates.iter().fold(0.0 as Real, |m, r| m.max(r.abs()));
    assert!(rate_scale > 0.0);
    for (i, &r) in a.rates.iter().enumerate() {
        let direct = rate.at(i);
        assert!(
            (r - direct).abs() <= 1e-5 * rate_scale,
            "rate of particle {i}: {r} vs {direct}"
        );
    }
}

/// A caller that moves the particles, rebuilds the lists (same count) and calls `project`
/// without `prepare` gets the factors and gradient sums of the new lists, not of the old:
/// the solve equals one on a fresh solver prepared on the new lists.
#[test]
fn project_after_rebuilt_lists_measures_them_again() {
    let mut case = compressed_block(true);
    let mut stale = DfsphSolver::default();
    run_project(&mut case, &mut stale);
    // Squeeze the block a further 3 % towards its centre and rebuild the lists.
    let n = case.fluid.len();
    let centre = case.fluid.positions.iter().sum::<Vec3>() / n as Real;
    for (x, v) in case.fluid.positions.iter_mut().zip(case.fluid.velocities.iter_mut()) {
        *x = centre + (*x - centre) * 0.97;
        *v = Vec3::zeros();
    }
    let generation = case.neighbors.generation();
    case.neighbors
        .update(&case.fluid.positions, &case.boundary.positions, &case.kernel);
    assert_eq!(case.neighbors.generation(), generation + 1);
    compute_densities(&mut case.fluid, &case.boundary, &case.neighbors, case.kernel.w_zero());
    let before = case.fluid.velocities.clone();

    let report = stale.project(&mut context(&mut case)).unwrap();
    let after_stale = std::mem::replace(&mut case.fluid.velocities, before);
    let mut fresh = DfsphSolver::default();
    let reference = run_project(&mut case, &mut fresh);
    assert_eq!(stale.scratch.factors, fresh.scratch.factors);
    assert_eq!(stale.scratch.gradient_sums, fresh.scratch.gradient_sums);
    assert!(report.converged && reference.converged, "{report:?} / {reference:?}");
    let scale = case.fluid.velocities.iter().fold(0.0 as Real, |m, v| m.max(v.norm()));
    assert!(scale > 0.0, "the squeezed block must be pushed apart");
    for (a, b) in after_stale.iter().zip(&case.fluid.velocities) {
        assert!((a - b).norm() <= 0.02 * scale, "{a:?} vs {b:?}");
    }
}
