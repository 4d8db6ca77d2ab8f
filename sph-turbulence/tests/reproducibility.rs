//! Test 7: the MCVSPH correction with a given seed is bit-identical with 1 and 2 threads,
//! two seeds give different ones; and every model runs inside sph-core's step, with
//! reordering and outflow, keeping its state (the samples) attached to its particles.

mod common;

use common::{Block, SETTLED, gaussian_swirl};
use sph_core::{
    Aabb, Boundary, FieldKind, Fluid, PressureSolver, Real, SimError, Simulation, SimulationConfig, SolveReport,
    StepContext, TurbulenceModel, Vec3,
};
use sph_turbulence::{
    FullBiotSavartModel, McvsphModel, McvsphParams, MicropolarModel, VORTEX_SAMPLE_FIELD, VortexCorrectionParams,
    VortexSamplingParams, VorticityConfinementModel, VorticityRefinementModel,
};

/// The velocities after one MCVSPH observe and correction on a damped swirl, in a pool of
/// `threads` threads.
fn corrected_velocities(threads: usize, seed: u64) -> Vec<Vec3> {
    let pool = rayon::ThreadPoolBuilder::new().num_threads(threads).build().unwrap();
    pool.install(|| {
        let mut block = Block::new(14, SETTLED);
        let c = block.centre();
        let sigma = 3.0 * block.spacing;
        let axis = Vec3::new(1.0, 0.5, -0.3).normalize();
        for i in 0..block.fluid.len() {
            let v = gaussian_swirl(&block.fluid.positions[i], &c, &axis, sigma, 0.05);
            block.fluid.velocities[i] = v;
            block.fluid.accelerations[i] = -v * 100.0; // damps u_bar by 10 % at dt = 1e-3
        }
        let mut model = McvsphModel::new(McvsphParams {
            sampling: VortexSamplingParams {
                fraction: 0.05,
                seed: Some(seed),
                ..Default::default()
            },
            ..Default::default()
        })
        .unwrap();
        model.init(&mut block.init_context(99)).unwrap();
        let dt = 1e-3;
        model.observe(&block.step_context(dt, 0, 0.01)).unwrap();
        for i in 0..block.fluid.len() {
            let a = block.fluid.accelerations[i];
            block.fluid.velocities[i] += a * dt;
        }
        model.correct_velocities(&mut block.step_context(dt, 0, 0.01)).unwrap();
        block.fluid.velocities
    })
}

fn bits(v: &[Vec3]) -> Vec<[u64; 3]> {
    v.iter().map(|v| [0, 1, 2].map(|c| (v[c] as f64).to_bits())).collect()
}

#[test]
fn mcvsph_correction_is_bit_identical_for_any_thread_count_and_depends_on_the_seed() {
    let one = corrected_velocities(1, 5);
    let two = corrected_velocities(2, 5);
    assert_eq!(bits(&one), bits(&two));
    let other_seed = corrected_velocities(2, 6);
    let differing = one.iter().zip(&other_seed).filter(|(a, b)| a != b).count();
    println!("seed 5 vs 6: {differing} of {} velocities differ", one.len());
    assert!(differing > one.len() / 2);
}

/// A projection that does nothing, so that the turbulence models run alone in the step.
#[derive(Debug)]
struct NoProjection;

impl PressureSolver for NoProjection {
    fn name(&self) -> &'static str {
        "no_projection"
    }
    fn project(&mut self, _ctx: &mut StepContext<'_>) -> Result<SolveReport, SimError> {
        Ok(SolveReport::none())
    }
}

/// A falling swirling block whose bottom layers leave the domain, reordered every step.
fn falling_block() -> (Fluid, SimulationConfig) {
    let block = Block::new(12, SETTLED);
    let mut fluid = block.fluid.clone();
    let c = block.centre();
    for i in 0..fluid.len() {
        fluid.velocities[i] = gaussian_swirl(&fluid.positions[i], &c, &Vec3::z(), 3.0 * block.spacing, 0.05);
    }
    let config = SimulationConfig {
        // The domain ends half a spacing below the block: the falling block's bottom layers leave.
        domain: Some(Aabb::new(Vec3::repeat(-0.5 * block.spacing), Vec3::repeat(1.0))),
        gravity_m_s2: Vec3::new(0.0, -200.0, 0.0),
        reorder_interval_steps: 1,
        ..Default::default()
    };
    (fluid, config)
}

#[test]
fn every_model_runs_in_the_step_and_mcvsph_samples_survive_reordering_and_outflow() {
    let models: Vec<Box<dyn TurbulenceModel>> = vec![
        Box::new(
            McvsphModel::new(McvsphParams {
                sampling: VortexSamplingParams {
                    samples: Some(40),
                    ..Default::default()
                },
                correction: VortexCorrectionParams {
                    limiter: true,
                    ..Default::default()
                },
                ..Default::default()
            })
            .unwrap(),
        ),
        Box::new(FullBiotSavartModel::default()),
        Box::new(MicropolarModel::default()),
        Box::new(VorticityRefinementModel::default()),
        Box::new(VorticityConfinementModel::default()),
    ];
    for model in models {
        let name = model.name();
        let (fluid, config) = falling_block();
        let n0 = fluid.len();
        let mut sim = Simulation::new(fluid, Boundary::new(), config, Box::new(NoProjection), model).unwrap();
        let ids_before: Vec<u32> = sample_ids(&sim);
        for _ in 0..8 {
            sim.step().unwrap_or_else(|e| panic!("{name}: {e}"));
        }
        assert!(sim.removed_particles() > 0, "{name}: the test needs outflow");
        assert!(sim.fluid.len() < n0);
        let counters = sim.turbulence_model().counters();
        println!("{name}: {} particles left, counters {counters:?}", sim.fluid.len());
        if name == McvsphModel::NAME {
            let ids_after = sample_ids(&sim);
            assert_eq!(ids_after.len(), 40, "the sample count is kept");
            let kept = ids_after.iter().filter(|id| ids_before.contains(id)).count();
            let survivors = ids_before.iter().filter(|id| sim.fluid.ids.contains(id)).count();
            assert_eq!(kept, survivors, "surviving samples stay samples");
            assert!(survivors < 40, "some samples left the domain and were replaced");
            let get = |k: &str| counters.iter().find(|c| c.0 == k).unwrap().1;
            assert_eq!(get("vortex_samples"), 40.0);
            assert!(get("biot_savart_s") > 0.0 && get("vorticity_loss_s") > 0.0);
            assert_eq!(get("biot_savart_interactions"), (sim.fluid.len() * 40) as f64);
        }
        for field in [
            "vorticity_loss",
            "micro_rotation",
            "stream_function",
            VORTEX_SAMPLE_FIELD,
        ] {
            if let Some(id) = sim.fluid.fields.find(field) {
                let len = match id.kind() {
                    FieldKind::Scalar => sim.fluid.fields.scalar(id).len(),
                    FieldKind::Vector => sim.fluid.fields.vector(id).len(),
                };
                assert_eq!(len, sim.fluid.len(), "{name}: field {field}");
            }
        }
        let speed = sim
            .fluid
            .velocities
            .iter()
            .map(|v| v.norm())
            .fold(0.0 as Real, Real::max);
        assert!(speed.is_finite() && speed < 100.0, "{name}: speed {speed}");
    }
}

fn sample_ids(sim: &Simulation) -> Vec<u32> {
    let Some(id) = sim.fluid.fields.find(VORTEX_SAMPLE_FIELD) else {
        return Vec::new();
    };
    let flags = sim.fluid.fields.scalar(id);
    (0..sim.fluid.len())
        .filter(|&i| flags[i] > 0.5)
        .map(|i| sim.fluid.ids[i])
        .collect()
}
