//! Test 3: the MCVSPH correction restores vorticity that was damped (it pins the sign), and
//! the authors'-code sign removes it instead. Test 4: VRSPH's correction of the same loss
//! points the same way as the full Biot-Savart velocity of that loss.

mod common;

use common::{Block, SETTLED, gaussian_swirl, rms};
use sph_core::{Real, TurbulenceModel, Vec3};
use sph_turbulence::{
    CARRIED_VORTICITY_FIELD, CorrectionSign, FullBiotSavartModel, FullBiotSavartParams, LossMeasurement, LossReading,
    McvsphModel, McvsphParams, VortexCorrectionParams, VortexSamplingParams, VorticityLoss, VorticityRefinementModel,
    VorticityRefinementParams,
};

const DT: Real = 1e-3;

/// A block holding a compact swirl, and the same swirl damped by Shepard smoothing passes.
struct Damped {
    block: Block,
    original: Vec<Vec3>,
    damped: Vec<Vec3>,
}

fn damped_swirl() -> Damped {
    let mut block = Block::new(18, SETTLED);
    let c = block.centre();
    let axis = Vec3::new(0.2, 0.3, 1.0).normalize();
    let sigma = 3.0 * block.spacing;
    let original: Vec<Vec3> = block
        .fluid
        .positions
        .iter()
        .map(|x| gaussian_swirl(x, &c, &axis, sigma, 0.05))
        .collect();
    // Damp the vorticity: four passes of normalised kernel smoothing, a crude stand-in for
    // the numerical diffusion the projection causes.
    let mut damped = original.clone();
    let f = &block.fluid;
    let nb = &block.neighbors;
    let w0 = block.kernel.w_zero();
    for _ in 0..4 {
        damped = (0..f.len())
            .map(|i| {
                let mut sum = damped[i] * (f.volume(i) * w0);
                let mut weight = f.volume(i) * w0;
                for &j in nb.fluid.neighbors(i) {
                    let j = j as usize;
                    let w = block.kernel.w(&(f.positions[i] - f.positions[j]));
                    sum += damped[j] * (f.volume(j) * w);
                    weight += f.volume(j) * w;
                }
                sum / weight
            })
            .collect();
    }
    block.fluid.velocities.clone_from(&original);
    Damped {
        block,
        original,
        damped,
    }
}

/// The loss as the step sees it: `u(n)` the original field, the "accelerations" the
/// damping over one step, no viscosity. Returns `(loss, omega_next)`.
fn loss_of(d: &Damped) -> (Vec<Vec3>, Vec<Vec3>) {
    let accelerations: Vec<Vec3> = d.damped.iter().zip(&d.original).map(|(a, b)| (a - b) / DT).collect();
    let b = &d.block;
    let mut vl = VorticityLoss::new();
    vl.compute_from(
        &b.fluid,
        &b.boundary,
        &b.neighbors,
        &b.kernel,
        &d.original,
        &accelerations,
        DT,
        0.0,
    );
    (vl.loss().to_vec(), vl.predicted_vorticity().to_vec())
}

/// Runs MCVSPH's observe and correction (c = 1, every particle a sample) on the damped swirl
/// and returns the RMS loss in the interior before and after.
fn restore(sign: CorrectionSign, core_radius_m: Option<Real>) -> (f64, f64) {
    let mut d = damped_swirl();
    let interior = d.block.interior(3);
    let (loss_before, omega_next) = loss_of(&d);
    let mut model = McvsphModel::new(McvsphParams {
        sampling: VortexSamplingParams {
            fraction: 1.0,
            ..Default::default()
        },
        correction: VortexCorrectionParams {
            volume_coefficient: 1.0,
            sign,
            core_radius_m,
            ..Default::default()
        },
        ..Default::default()
    })
    .unwrap();
    model.init(&mut d.block.init_context(0)).unwrap();
    assert_eq!(model.sample_indices().len(), d.block.fluid.len());
    // The step: u(n) and a are seen, u_bar = u + dt a is projected (here: nothing), corrected.
    d.block.fluid.velocities.clone_from(&d.original);
    d.block.fluid.accelerations = d.damped.iter().zip(&d.original).map(|(a, b)| (a - b) / DT).collect();
    model.observe(&d.block.step_context(DT, 0, 0.0)).unwrap();
    d.block.fluid.velocities.clone_from(&d.damped);
    model.correct_velocities(&mut d.block.step_context(DT, 0, 0.0)).unwrap();
    let corrected = d.block.fluid.velocities.clone();
    let curl_after = d.block.curl(&corrected);
    let loss_after: Vec<Vec3> = omega_next.iter().zip(&curl_after).map(|(w, c)| w - c).collect();
    // The exported field holds the loss the model used.
    let field = d.block.fluid.fields.find("vorticity_loss").unwrap();
    let exported = d.block.fluid.fields.vector(field);
    let same = exported
        .iter()
        .zip(&loss_before)
        .all(|(a, b)| (a - b).norm() <= 1e-5 * b.norm().max(1e-3));
    assert!(same, "exported vorticity_loss differs from the loss of the step");
    (rms(&loss_before, &interior), rms(&loss_after, &interior))
}

#[test]
fn mcvsph_correction_restores_damped_vorticity_and_the_authors_sign_removes_it() {
    let vorticity = {
        let d = damped_swirl();
        let omega = d.block.curl(&d.original);
        rms(&omega, &d.block.interior(3))
    };
    let (before, after) = restore(CorrectionSign::Physical, None);
    let (before_flipped, after_flipped) = restore(CorrectionSign::AuthorsCode, None);
    let small_core = 0.1 * 2.0 * common::RADIUS;
    let (_, after_small_core) = restore(CorrectionSign::Physical, Some(small_core));
    println!(
        "RMS |omega| of the swirl {vorticity:.4} 1/s; RMS loss in the interior: before {before:.4}, after the \
         correction {after:.4} ({:.1} %), with the authors' code's sign {after_flipped:.4} ({:.1} %); with core \
         radius d / 10 instead of d: {after_small_core:.4} ({:.1} %)",
        100.0 * after / before,
        100.0 * after_flipped / before_flipped,
        100.0 * after_small_core / before
    );
    assert_eq!(before, before_flipped);
    assert!(
        before > 0.2 * vorticity,
        "the damping must remove a good part of the vorticity"
    );
    // The smoothing of Eq. (28) and the core radius filter the restored vorticity at the
    // kernel scale, where the damping acted; what remains is restored.
    assert!(
        after < 0.75 * before,
        "the correction must restore the damped vorticity"
    );
    assert!(after_small_core < after, "a smaller core radius restores more");
    assert!(
        after_flipped > 1.25 * before,
        "the authors' sign must remove more vorticity"
    );
}

#[test]
fn vrsph_correction_agrees_in_direction_with_the_full_biot_savart_velocity() {
    let d = damped_swirl();
    let (loss, _) = loss_of(&d);
    let b = &d.block;
    let mut full = FullBiotSavartModel::new(FullBiotSavartParams {
        correction: VortexCorrectionParams {
            volume_coefficient: 1.0,
            ..Default::default()
        },
        ..Default::default()
    })
    .unwrap();
    let u_bs = full
        .correction_for_loss(&b.fluid, &b.neighbors, &b.kernel, &loss)
        .unwrap()
        .to_vec();
    let mut vrsph = VorticityRefinementModel::new(VorticityRefinementParams::default()).unwrap();
    let dv = vrsph
        .correction_for_loss(&b.fluid, &b.neighbors, &b.kernel, &loss)
        .unwrap();
    let n = dv.len() as f64;
    let mean_dot: f64 = dv.iter().zip(&u_bs).map(|(a, b)| a.dot(b) as f64).sum::<f64>() / n;
    let (na, nb) = (
        dv.iter().map(|a| a.norm_squared() as f64).sum::<f64>(),
        u_bs.iter().map(|a| a.norm_squared() as f64).sum::<f64>(),
    );
    let cosine = mean_dot * n / (na * nb).sqrt();
    println!(
        "VRSPH vs full Biot-Savart: mean dot product {mean_dot:.3e} m^2/s^2, cosine {cosine:.3}, \
         RMS magnitudes {:.3e} vs {:.3e} m/s",
        (na / n).sqrt(),
        (nb / n).sqrt()
    );
    assert!(mean_dot > 0.0 && cosine > 0.2, "cosine {cosine}");
}

#[test]
fn the_limiter_skips_exactly_the_corrections_larger_than_the_speed_and_counts_them() {
    let mut d = damped_swirl();
    let mut model = McvsphModel::new(McvsphParams {
        sampling: VortexSamplingParams {
            fraction: 0.2,
            seed: Some(1),
            ..Default::default()
        },
        correction: VortexCorrectionParams {
            volume_coefficient: 1.0,
            limiter: true,
            ..Default::default()
        },
        ..Default::default()
    })
    .unwrap();
    // The same model without the limiter gives the raw correction (same seed, same samples).
    let mut unlimited = McvsphModel::new(McvsphParams {
        correction: VortexCorrectionParams {
            limiter: false,
            ..model.params().correction.clone()
        },
        ..model.params().clone()
    })
    .unwrap();
    let mut raw = Vec::new();
    for m in [&mut unlimited, &mut model] {
        let mut d = damped_swirl();
        m.init(&mut d.block.init_context(0)).unwrap();
        d.block.fluid.accelerations = d.damped.iter().zip(&d.original).map(|(a, b)| (a - b) / DT).collect();
        m.observe(&d.block.step_context(DT, 0, 0.0)).unwrap();
        d.block.fluid.velocities.clone_from(&d.damped);
        m.correct_velocities(&mut d.block.step_context(DT, 0, 0.0)).unwrap();
        if raw.is_empty() {
            raw = m.last_correction().to_vec();
        }
    }
    model.init(&mut d.block.init_context(0)).unwrap();
    d.block.fluid.accelerations = d.damped.iter().zip(&d.original).map(|(a, b)| (a - b) / DT).collect();
    model.observe(&d.block.step_context(DT, 0, 0.0)).unwrap();
    d.block.fluid.velocities.clone_from(&d.damped);
    model.correct_velocities(&mut d.block.step_context(DT, 0, 0.0)).unwrap();
    let correction = &raw;
    let added = model.last_correction();
    let mut expected_skips = 0;
    for i in 0..correction.len() {
        let skip = correction[i].norm_squared() > d.damped[i].norm_squared();
        expected_skips += skip as usize;
        let expected = if skip { d.damped[i] } else { d.damped[i] + correction[i] };
        assert_eq!(d.block.fluid.velocities[i], expected, "particle {i}");
        let was_added = if skip { Vec3::zeros() } else { correction[i] };
        assert_eq!(added[i], was_added, "particle {i}: last_correction is what was added");
    }
    let counted = model
        .counters()
        .iter()
        .find(|c| c.0 == "limited_corrections")
        .unwrap()
        .1;
    println!("limiter: {expected_skips} of {} corrections skipped", correction.len());
    assert!(expected_skips > 0 && expected_skips < correction.len());
    assert_eq!(counted, expected_skips as f64);
}

/// The exported `vorticity_loss` after one observe (`u(n)` the swirl, the damping as the
/// accelerations) and one correction with the velocities set to `now` in between.
fn exported_loss(d: &mut Damped, model: &mut dyn TurbulenceModel, now: &[Vec3]) -> Vec<Vec3> {
    model.init(&mut d.block.init_context(0)).unwrap();
    d.block.fluid.velocities.clone_from(&d.original);
    d.block.fluid.accelerations = d.damped.iter().zip(&d.original).map(|(a, b)| (a - b) / DT).collect();
    model.observe(&d.block.step_context(DT, 0, 0.0)).unwrap();
    d.block.fluid.velocities.copy_from_slice(now);
    model.correct_velocities(&mut d.block.step_context(DT, 0, 0.0)).unwrap();
    let field = d.block.fluid.fields.find("vorticity_loss").unwrap();
    d.block.fluid.fields.vector(field).to_vec()
}

#[test]
fn every_model_reading_the_loss_against_the_projected_velocity_uses_omega_next_minus_its_curl() {
    use sph_turbulence::LossReading::{Projected, WithinStep};
    let models = |against: LossReading| -> Vec<Box<dyn TurbulenceModel>> {
        vec![
            Box::new(
                McvsphModel::new(McvsphParams {
                    loss: against,
                    // The exported field everywhere (by default only near the samples).
                    loss_region: LossMeasurement::Everywhere,
                    ..Default::default()
                })
                .unwrap(),
            ),
            Box::new(
                FullBiotSavartModel::new(FullBiotSavartParams {
                    loss: against,
                    ..Default::default()
                })
                .unwrap(),
            ),
            Box::new(
                VorticityRefinementModel::new(VorticityRefinementParams {
                    loss: against,
                    ..Default::default()
                })
                .unwrap(),
            ),
        ]
    };
    let d = damped_swirl();
    let (loss_u_bar, omega_next) = loss_of(&d);
    // A stand-in for the projection: it halves the predicted velocity u_bar (= the damped field).
    let projected: Vec<Vec3> = d.damped.iter().map(|v| v * 0.5).collect();
    let curl_projected = d.block.curl(&projected);
    let loss_projected: Vec<Vec3> = omega_next.iter().zip(&curl_projected).map(|(w, c)| w - c).collect();
    let close = |a: &[Vec3], b: &[Vec3]| {
        a.len() == b.len()
            && a.iter()
                .zip(b)
                .all(|(a, b)| (a - b).norm() <= 1e-5 * b.norm().max(1e-3))
    };
    assert!(
        !close(&loss_u_bar, &loss_projected),
        "the two readings must differ here"
    );
    for (against, expected) in [(WithinStep, &loss_u_bar), (Projected, &loss_projected)] {
        for mut model in models(against) {
            let mut d = damped_swirl();
            let exported = exported_loss(&mut d, model.as_mut(), &projected);
            assert!(
                close(&exported, expected),
                "{} with loss {against:?}: the exported loss is not the expected reading",
                model.name()
            );
        }
    }
}

/// MCVSPH measuring the loss only near its samples (the default) adds the same correction,
/// bit for bit, as measuring it everywhere, for each reading; its exported loss is the full
/// one near the samples and zero elsewhere, except for the Lagrangian reading, which is
/// measured everywhere.
#[test]
fn mcvsph_measuring_the_loss_near_its_samples_adds_the_same_correction() {
    use sph_turbulence::LossReading::{Lagrangian, Projected, WithinStep};
    let projected: Vec<Vec3> = damped_swirl().damped.iter().map(|v| v * 0.5).collect();
    for reading in [WithinStep, Projected, Lagrangian] {
        let run = |region: LossMeasurement| {
            let mut model = McvsphModel::new(McvsphParams {
                loss: reading,
                loss_region: region,
                correction: VortexCorrectionParams {
                    volume_coefficient: 1.0,
                    ..Default::default()
                },
                ..Default::default()
            })
            .unwrap();
            let mut d = damped_swirl();
            let exported = exported_loss(&mut d, &mut model, &projected);
            let samples = model.sample_indices().to_vec();
            (exported, model.last_correction().to_vec(), samples, d)
        };
        let (full, correction_full, samples, d) = run(LossMeasurement::Everywhere);
        let (near, correction_near, _, _) = run(LossMeasurement::NearSamples);
        assert!(samples.len() > 20, "{} samples", samples.len());
        // (The Lagrangian reading has no loss on a particle's first step, so no correction.)
        assert!(
            reading == Lagrangian || correction_full.iter().any(|c| c.norm() > 0.0),
            "{reading:?}: a correction"
        );
        assert_eq!(correction_near, correction_full, "{reading:?}: the correction");
        let nb = &d.block.neighbors;
        let read =
            |i: usize| samples.contains(&(i as u32)) || nb.fluid.neighbors(i).iter().any(|j| samples.contains(j));
        let mut outside = 0;
        for i in 0..full.len() {
            if reading == Lagrangian || read(i) {
                assert_eq!(near[i], full[i], "{reading:?}: exported loss at {i}");
            } else {
                assert_eq!(near[i], Vec3::zeros(), "{reading:?}: exported loss at {i}");
                outside += usize::from(full[i] != Vec3::zeros());
            }
        }
        if reading != Lagrangian {
            assert!(
                outside > full.len() / 4,
                "{reading:?}: {outside} particles outside the region"
            );
        }
    }
}

/// The Lagrangian reading: no loss on a particle's first step; the vorticity carried into the
/// next step is `omega_next` plus the curl of the correction that was added; one step later
/// the loss is that carried vorticity minus the curl of the velocity then.
#[test]
fn the_lagrangian_reading_carries_the_prediction_and_the_restored_vorticity_into_the_next_step() {
    let n = damped_swirl().block.fluid.len();
    let models: Vec<Box<dyn TurbulenceModel>> = vec![
        Box::new(
            McvsphModel::new(McvsphParams {
                sampling: VortexSamplingParams {
                    samples: Some(n),
                    ..Default::default()
                },
                correction: VortexCorrectionParams {
                    volume_coefficient: 1.0,
                    ..Default::default()
                },
                loss: LossReading::Lagrangian,
                ..Default::default()
            })
            .unwrap(),
        ),
        Box::new(
            VorticityRefinementModel::new(VorticityRefinementParams {
                gain: 1.0,
                loss: LossReading::Lagrangian,
            })
            .unwrap(),
        ),
    ];
    let d0 = damped_swirl();
    // omega_next of step 0 (u(n) the swirl, the damping as the accelerations) and of step 1
    // (u(n) the damped swirl, no accelerations).
    let (_, omega_next_0) = loss_of(&d0);
    let b = &d0.block;
    let mut vl = VorticityLoss::new();
    let zero = vec![Vec3::zeros(); n];
    vl.compute_from(
        &b.fluid,
        &b.boundary,
        &b.neighbors,
        &b.kernel,
        &d0.damped,
        &zero,
        DT,
        0.0,
    );
    let omega_next_1 = vl.predicted_vorticity().to_vec();
    let curl_damped = b.curl(&d0.damped);
    let scale = omega_next_0.iter().fold(0.0 as Real, |m, w| m.max(w.norm()));
    let carried_of = |d: &Damped| {
        let field = d.block.fluid.fields.find(CARRIED_VORTICITY_FIELD).unwrap();
        d.block.fluid.fields.vector(field).to_vec()
    };
    for mut model in models {
        let name = model.name();
        let mut d = damped_swirl();
        // Step 0, with the damped field as the projected velocity: no loss yet, so no
        // correction, and the particles carry omega_next.
        let exported = exported_loss(&mut d, model.as_mut(), &d0.damped);
        assert!(
            exported.iter().all(|l| *l == Vec3::zeros()),
            "{name}: a first step has no loss"
        );
        assert_eq!(
            d.block.fluid.velocities, d0.damped,
            "{name}: nothing to restore on step 0"
        );
        let carried = carried_of(&d);
        for i in 0..n {
            assert!(
                (carried[i] - omega_next_0[i]).norm() <= 1e-5 * scale,
                "{name}: particle {i}"
            );
        }
        // Step 1 from the damped field: the loss is omega_next of step 0 minus its curl.
        d.block.fluid.accelerations.iter_mut().for_each(|a| *a = Vec3::zeros());
        model.observe(&d.block.step_context(DT, 1, 0.0)).unwrap();
        model.correct_velocities(&mut d.block.step_context(DT, 1, 0.0)).unwrap();
        let field = d.block.fluid.fields.find("vorticity_loss").unwrap();
        let loss = d.block.fluid.fields.vector(field).to_vec();
        for i in 0..n {
            let expected = omega_next_0[i] - curl_damped[i];
            assert!(
                (loss[i] - expected).norm() <= 1e-5 * scale,
                "{name}: particle {i} loses {:?}, expected {expected:?}",
                loss[i]
            );
        }
        // What was added is restored vorticity, and it is carried on with omega_next.
        let applied: Vec<Vec3> = d
            .block
            .fluid
            .velocities
            .iter()
            .zip(&d0.damped)
            .map(|(a, b)| a - b)
            .collect();
        let interior = d.block.interior(3);
        assert!(rms(&applied, &interior) > 0.0, "{name}: nothing was restored");
        let curl_applied = d.block.curl(&applied);
        let carried = carried_of(&d);
        for i in 0..n {
            let expected = omega_next_1[i] + curl_applied[i];
            assert!(
                (carried[i] - expected).norm() <= 1e-4 * scale,
                "{name}: particle {i} carries {:?}, expected {expected:?}",
                carried[i]
            );
        }
        println!(
            "{name}: lagrangian loss RMS {:.3e} 1/s, restored vorticity RMS {:.3e} 1/s",
            rms(&loss, &interior),
            rms(&curl_applied, &interior)
        );
    }
}
