//! Test 5: in a rigidly rotating fluid the micropolar micro-rotation relaxes toward the
//! fluid's angular velocity at the rate of Bender et al.'s equations; vorticity confinement
//! adds kinetic energy to an isolated vortex (the sign that accelerates the swirl). The
//! micropolar coupling in Bender et al.'s published form feeds a swirl whose micro-rotation
//! is half its vorticity, and with Eringen's vortex viscosity kept it only dissipates.

mod common;

use common::{Block, SETTLED, gaussian_swirl};
use sph_core::{Real, TurbulenceModel, Vec3};
use sph_turbulence::{
    MICRO_ROTATION_FIELD, MicropolarModel, MicropolarParams, VorticityConfinementModel, VorticityConfinementParams,
};

#[test]
fn micro_rotation_relaxes_to_the_angular_velocity_of_a_rigid_rotation() {
    let mut block = Block::new(12, SETTLED);
    let c = block.centre();
    let omega = Vec3::new(0.3, -0.4, 2.0);
    let rigid: Vec<Vec3> = block.fluid.positions.iter().map(|x| omega.cross(&(x - c))).collect();
    block.fluid.velocities.clone_from(&rigid);
    let params = MicropolarParams {
        transfer_coefficient: 0.5,
        inverse_microinertia: 2.0,
        angular_viscosity: 0.1,
        // The coefficients as given: the rate below is theirs.
        reference_particle_radius_m: None,
        ..Default::default()
    };
    // dw/dt = Theta^-1 nu_t (curl v - 2 w): w -> curl v / 2 = Omega at the rate 2 Theta^-1 nu_t.
    let rate = 2.0 * params.inverse_microinertia * params.transfer_coefficient;
    let mut model = MicropolarModel::new(params).unwrap();
    model.init(&mut block.init_context(0)).unwrap();
    let field = block.fluid.fields.find(MICRO_ROTATION_FIELD).unwrap();
    let interior = block.interior(3);
    let half_curl: Vec<Vec3> = block.curl(&rigid).iter().map(|w| w * 0.5).collect();
    let dt: Real = 0.01;
    let mut previous = Real::INFINITY;
    for step in 0..300u64 {
        block.fluid.accelerations.iter_mut().for_each(|a| *a = Vec3::zeros());
        let mut ctx = block.step_context(dt, step, 0.0);
        model.add_accelerations(&mut ctx).unwrap();
        model.correct_velocities(&mut ctx).unwrap();
        // The fluid is held in rigid rotation; the model only adds accelerations.
        let w = block.fluid.fields.vector(field);
        let worst = interior
            .iter()
            .map(|&i| (w[i] - omega).norm() / omega.norm())
            .fold(0.0, Real::max);
        assert!(
            worst <= previous * 1.0001,
            "step {step}: the gap grew from {previous} to {worst}"
        );
        previous = worst;
        if step == 49 {
            // Explicit Euler of the relaxation: w / (curl v / 2) = 1 - (1 - rate dt)^steps.
            let expected = 1.0 - (1.0 - rate * dt).powi(50);
            for &i in &interior {
                let got = w[i].dot(&half_curl[i]) / half_curl[i].norm_squared();
                assert!((got - expected).abs() < 0.02, "particle {i}: {got} vs {expected}");
            }
            // Interior accelerations nearly vanish: nu_t curl w of an almost uniform w.
            let scale = 0.5 * omega.norm() / block.spacing; // nu_t |Omega| / d
            let a_max = interior
                .iter()
                .map(|&i| block.fluid.accelerations[i].norm())
                .fold(0.0, Real::max);
            println!("largest interior acceleration {a_max:.3e} m/s^2 against nu_t |Omega| / d = {scale:.3e}");
            assert!(a_max < 0.02 * scale);
        }
    }
    println!("micro-rotation after 3 s (6 relaxation times): largest interior |w - Omega| / |Omega| = {previous:.4}");
    assert!(previous < 0.03, "{previous}");
}

#[test]
fn confinement_adds_kinetic_energy_to_an_isolated_vortex() {
    let mut block = Block::new(16, SETTLED);
    let c = block.centre();
    let sigma = 3.0 * block.spacing;
    let swirl: Vec<Vec3> = block
        .fluid
        .positions
        .iter()
        .map(|x| gaussian_swirl(x, &c, &Vec3::z(), sigma, 0.05))
        .collect();
    block.fluid.velocities.clone_from(&swirl);
    block.fluid.accelerations.iter_mut().for_each(|a| *a = Vec3::zeros());
    let mut model = VorticityConfinementModel::new(VorticityConfinementParams::default()).unwrap();
    model.init(&mut block.init_context(0)).unwrap();
    let dt: Real = 1e-3;
    model.add_accelerations(&mut block.step_context(dt, 0, 0.0)).unwrap();
    let a = &block.fluid.accelerations;
    let power: f64 = swirl.iter().zip(a).map(|(v, a)| v.dot(a) as f64).sum();
    let ke = |v: &mut dyn Iterator<Item = Vec3>| v.map(|v| 0.5 * v.norm_squared() as f64).sum::<f64>();
    let before = ke(&mut swirl.iter().copied());
    let after = ke(&mut swirl.iter().zip(a).map(|(v, a)| v + a * dt));
    println!(
        "confinement: power per unit mass {:.3e} W/kg, kinetic energy {before:.6e} -> {after:.6e} J/kg (x N)",
        power / swirl.len() as f64
    );
    assert!(power > 0.0);
    assert!(after > before);
}

/// Kinetic plus micro-rotational energy `sum m (|v|^2 + Theta |w|^2) / 2` (J) of the block.
fn micropolar_energy(block: &Block, w: &[Vec3], inverse_microinertia: Real) -> f64 {
    let m = block.fluid.particle_mass() as f64;
    let theta = 1.0 / inverse_microinertia as f64;
    block
        .fluid
        .velocities
        .iter()
        .zip(w)
        .map(|(v, w)| 0.5 * m * (v.norm_squared() as f64 + theta * w.norm_squared() as f64))
        .sum()
}

/// A swirl whose micro-rotation starts at half its vorticity, where Bender et al.'s coupling
/// acts as a negative viscosity of `nu_t / 2`: with the published form the total energy
/// (flow plus micro-rotation) grows; with the vortex viscosity kept it falls every step
/// (Eringen's power of the `nu_t` terms, `-nu_t int ((curl v - w)^2 + w^2)`).
#[test]
fn the_published_coupling_feeds_a_swirl_and_the_vortex_viscosity_makes_it_dissipative() {
    let mut changes = Vec::new();
    for vortex_viscosity in [false, true] {
        let mut block = Block::new(14, SETTLED);
        let c = block.centre();
        let sigma = 3.0 * block.spacing;
        let swirl: Vec<Vec3> = block
            .fluid
            .positions
            .iter()
            .map(|x| gaussian_swirl(x, &c, &Vec3::z(), sigma, 0.02))
            .collect();
        block.fluid.velocities.clone_from(&swirl);
        let params = MicropolarParams {
            transfer_coefficient: 0.002,
            inverse_microinertia: 0.5,
            angular_viscosity: 0.0,
            vortex_viscosity,
            reference_particle_radius_m: None,
        };
        let inverse_microinertia = params.inverse_microinertia;
        let mut model = MicropolarModel::new(params).unwrap();
        model.init(&mut block.init_context(0)).unwrap();
        let field = block.fluid.fields.find(MICRO_ROTATION_FIELD).unwrap();
        let half_curl: Vec<Vec3> = block.curl(&swirl).iter().map(|w| w * 0.5).collect();
        block.fluid.fields.vector_mut(field).copy_from_slice(&half_curl);
        let e0 = micropolar_energy(&block, &half_curl, inverse_microinertia);
        let dt: Real = 2e-4;
        let mut previous = e0;
        for step in 0..40u64 {
            block.fluid.accelerations.iter_mut().for_each(|a| *a = Vec3::zeros());
            let mut ctx = block.step_context(dt, step, 0.0);
            model.add_accelerations(&mut ctx).unwrap();
            for (v, a) in ctx.fluid.velocities.iter_mut().zip(&ctx.fluid.accelerations) {
                *v += a * dt;
            }
            model.correct_velocities(&mut ctx).unwrap();
            let w = block.fluid.fields.vector(field).to_vec();
            let e = micropolar_energy(&block, &w, inverse_microinertia);
            if vortex_viscosity {
                assert!(
                    e < previous,
                    "step {step}: the dissipative form raised the energy {previous} -> {e}"
                );
            }
            previous = e;
        }
        changes.push((previous - e0) / e0);
    }
    println!(
        "micropolar swirl, 40 steps: energy change {:+.3e} (published form), {:+.3e} (vortex viscosity)",
        changes[0], changes[1]
    );
    assert!(
        changes[0] > 0.0,
        "the published form feeds this swirl: {:+e}",
        changes[0]
    );
    assert!(changes[1] < 0.0);
}
