//! Outflow boxes and emitters (`SimulationConfig::outflow`, `SimulationConfig::emitters`):
//! exactly the particles that entered an outflow box are removed and every field stays with
//! its particle; an emitter emits the expected number of layers, never overlapping, with
//! unique ids continuing after the largest one, entering the neighbour lists the step they
//! appear; the result does not depend on the thread count; bad values are refused naming the
//! key.

use sph_core::{
    Aabb, Boundary, Emitter, Fluid, NoPressure, NoTurbulence, Real, SimError, Simulation, SimulationConfig, Vec3,
};
use std::collections::{BTreeMap, BTreeSet};

const R: Real = 0.01;
const D: Real = 2.0 * R;

/// An `n^3` lattice at spacing `d` from the origin, with velocities spread around +x, and a
/// scalar field `tag` holding each particle's id.
fn block(n: usize) -> Fluid {
    let mut f = Fluid::new(R, 1000.0);
    f.register_scalar_field("tag").unwrap();
    for i in 0..n {
        for j in 0..n {
            for k in 0..n {
                let x = Vec3::new(i as Real, j as Real, k as Real) * D;
                let v = Vec3::new(1.0 + 0.3 * j as Real / n as Real, 0.05 * (k as Real - 2.0), 0.0);
                f.push(x, v);
            }
        }
    }
    tag_ids(&mut f);
    f
}

fn tag_ids(f: &mut Fluid) {
    let tag = f.fields.find("tag").unwrap();
    let ids: Vec<Real> = f.ids.iter().map(|&id| id as Real).collect();
    f.fields.scalar_mut(tag).copy_from_slice(&ids);
}

fn still(config: SimulationConfig) -> SimulationConfig {
    SimulationConfig {
        gravity_m_s2: Vec3::zeros(),
        viscosity_m2_s: 0.0,
        reorder_interval_steps: 1,
        ..config
    }
}

fn simulation(fluid: Fluid, config: SimulationConfig) -> Result<Simulation, SimError> {
    Simulation::new(
        fluid,
        Boundary::new(),
        config,
        Box::new(NoPressure),
        Box::new(NoTurbulence),
    )
}

fn assert_fields_aligned(sim: &Simulation) {
    let tag = sim.fluid.fields.find("tag").unwrap();
    let tags = sim.fluid.fields.scalar(tag);
    assert_eq!(tags.len(), sim.fluid.len());
    for (i, (&t, &id)) in tags.iter().zip(&sim.fluid.ids).enumerate() {
        // Emitted particles carry 0 in `tag` (fields are extended with zeros).
        assert!(t == id as Real || t == 0.0, "particle {i}: tag {t} vs id {id}");
    }
    let n = sim.fluid.len();
    for len in [
        sim.fluid.velocities.len(),
        sim.fluid.accelerations.len(),
        sim.fluid.densities.len(),
        sim.fluid.volumes.len(),
        sim.fluid.ids.len(),
        sim.fluid.vorticity.len(),
    ] {
        assert_eq!(len, n);
    }
}

#[test]
fn exactly_the_particles_entering_an_outflow_box_are_removed_and_fields_stay_aligned() {
    // Two outflow boxes inside the domain: one the particles stream into (+x), one cutting
    // a slab out of the block's middle at the start.
    let outflow = vec![
        Aabb::new(Vec3::new(0.2, -1.0, -1.0), Vec3::new(0.5, 1.0, 1.0)),
        Aabb::new(Vec3::new(-1.0, 0.079, -1.0), Vec3::new(1.0, 0.081, 1.0)),
    ];
    let config = still(SimulationConfig {
        domain: Some(Aabb::new(Vec3::repeat(-1.0), Vec3::repeat(1.0))),
        outflow: outflow.clone(),
        ..SimulationConfig::default()
    });
    let fluid = block(8);
    let inside_at_start = fluid
        .positions
        .iter()
        .filter(|p| outflow.iter().any(|b| b.contains(p)))
        .count();
    let mut sim = simulation(fluid, config).unwrap();
    assert_eq!(inside_at_start, 64, "the y = 0.08 slab starts in the second box");
    assert_eq!(sim.fluid.len(), 512 - 64);
    assert_eq!(sim.removed_particles(), 0, "dropped at construction, not counted");
    assert_fields_aligned(&sim);
    let mut removed_total = 0;
    let mut steps_with_removals = 0;
    for _ in 0..60 {
        // Where every particle will be: x + v dt with v unchanged (no forces).
        let before: BTreeMap<u32, (Vec3, Vec3)> = sim
            .fluid
            .ids
            .iter()
            .zip(sim.fluid.positions.iter().zip(&sim.fluid.velocities))
            .map(|(&id, (&x, &v))| (id, (x, v)))
            .collect();
        let removed_before = sim.removed_particles();
        let m = sim.step().unwrap();
        let dt = m.dt as Real;
        let expected: BTreeSet<u32> = before
            .iter()
            .filter(|(_, (x, v))| {
                let p = x + v * dt;
                outflow.iter().any(|b| b.contains(&p))
            })
            .map(|(&id, _)| id)
            .collect();
        let now: BTreeSet<u32> = sim.fluid.ids.iter().copied().collect();
        let gone: BTreeSet<u32> = before.keys().filter(|id| !now.contains(id)).copied().collect();
        assert_eq!(gone, expected, "step {}", m.step);
        assert_eq!(sim.removed_particles() - removed_before, gone.len());
        for (i, &id) in sim.fluid.ids.iter().enumerate() {
            let (x, v) = before[&id];
            assert_eq!(sim.fluid.positions[i], x + v * dt, "id {id}");
            assert_eq!(sim.fluid.velocities[i], v, "id {id}");
        }
        assert_fields_aligned(&sim);
        removed_total += gone.len();
        steps_with_removals += usize::from(!gone.is_empty());
    }
    assert_eq!(sim.removed_particles(), removed_total);
    eprintln!(
        "outflow: {removed_total} particles removed over 60 steps ({steps_with_removals} steps with removals), t = {:.4} s, {} left",
        sim.time(),
        sim.fluid.len()
    );
    assert!(removed_total > 100 && steps_with_removals > 5, "{removed_total}");
}

/// A 0.1 m x 0.06 m face (5 x 3 particles a layer) at x = -0.2 emitting along +x at 1 m/s
/// until 0.2 s, next to a small block that keeps the fluid non-empty.
fn emitter() -> Emitter {
    Emitter {
        center_m: Vec3::new(-0.2, 0.5, 0.5),
        normal: Vec3::new(2.0, 0.0, 0.0),
        extent_m: [0.1, 0.06],
        speed_m_s: 1.0,
        start_s: 0.0,
        end_s: 0.2,
        spacing_m: None,
    }
}

fn emitting_simulation(outflow: Vec<Aabb>) -> Simulation {
    let config = still(SimulationConfig {
        emitters: vec![emitter()],
        outflow,
        ..SimulationConfig::default()
    });
    simulation(block(3), config).unwrap()
}

fn min_distance(points: &[Vec3]) -> Real {
    let mut best = Real::INFINITY;
    for (i, a) in points.iter().enumerate() {
        for b in &points[i + 1..] {
            best = best.min((a - b).norm());
        }
    }
    best
}

#[test]
fn an_emitter_emits_whole_layers_that_never_overlap_with_fresh_ids() {
    let mut sim = emitting_simulation(Vec::new());
    let initial = sim.fluid.len();
    let first_new_id = sim.fluid.next_id();
    assert_eq!(first_new_id, 27);
    let mut closest = Real::INFINITY;
    let mut steps = 0;
    while sim.time() < 0.25 {
        let before = sim.fluid.len();
        sim.step().unwrap();
        steps += 1;
        let new = sim.fluid.len() - before;
        assert_eq!(new % 15, 0, "whole layers of 5 x 3");
        assert_eq!(sim.emitted_particles(), sim.fluid.len() - initial);
        // The new particles are in this step's neighbour lists (each has neighbours in its own
        // layer), and their densities are the rebuild's summation densities, not the rest
        // density they were created with.
        assert_eq!(sim.neighbors.fluid.num_particles(), sim.fluid.len());
        for (i, &id) in sim.fluid.ids.iter().enumerate() {
            if id >= first_new_id {
                assert!(sim.neighbors.fluid.count(i) > 0, "id {id} has no neighbours");
                assert_ne!(sim.fluid.densities[i], sim.fluid.rest_density());
            }
        }
        let emitted: Vec<Vec3> = sim
            .fluid
            .ids
            .iter()
            .zip(&sim.fluid.positions)
            .filter(|(id, _)| **id >= first_new_id)
            .map(|(_, x)| *x)
            .collect();
        closest = closest.min(min_distance(&emitted));
        assert!(closest >= 0.99 * D, "step {steps}: particles {closest} m apart");
        assert_fields_aligned(&sim);
    }
    // Layers 0..=10 are due by 0.2 s (k d <= 1 m/s x 0.2 s): floor(0.2 / 0.02) = 10 within one.
    let layers = sim.emitted_particles() / 15;
    let expected = (1.0 * 0.2 / D as f64).floor() as usize;
    eprintln!(
        "emitter: {} particles = {layers} layers of 15 (expected {expected} within one) in {steps} steps to t = {:.4} s; closest pair {closest:.6} m (d = {D})",
        sim.emitted_particles(),
        sim.time()
    );
    assert!(layers.abs_diff(expected) <= 1, "{layers} layers");
    assert_eq!(sim.emitted_particles(), 11 * 15);
    // Unique ids, continuing after the block's.
    let ids: BTreeSet<u32> = sim.fluid.ids.iter().copied().collect();
    assert_eq!(ids.len(), sim.fluid.len());
    let new_ids: BTreeSet<u32> = sim.fluid.ids.iter().copied().filter(|&id| id >= first_new_id).collect();
    assert_eq!(new_ids, (first_new_id..first_new_id + 165).collect());
    // Every emitted particle moves at the emission speed; the layers are one spacing apart
    // (no forces act, so they stay where the lattice put them).
    let mut xs: Vec<Real> = Vec::new();
    for (i, &id) in sim.fluid.ids.iter().enumerate() {
        if id >= first_new_id {
            assert_eq!(sim.fluid.velocities[i], Vec3::new(1.0, 0.0, 0.0));
            xs.push(sim.fluid.positions[i].x);
        }
    }
    xs.sort_by(|a, b| b.total_cmp(a));
    xs.dedup_by(|a, b| (*a - *b).abs() < 1e-4);
    assert_eq!(xs.len(), 11);
    for w in xs.windows(2) {
        assert!((w[0] - w[1] - D).abs() < 1e-4, "layer gap {}", w[0] - w[1]);
    }
    // The first layer left the face at t = 0.
    assert!((xs[0] - (-0.2 + sim.time() as Real)).abs() < 1e-4, "{xs:?}");
}

#[test]
fn emission_and_outflow_do_not_depend_on_the_thread_count() {
    let run = |threads: usize| {
        let pool = rayon::ThreadPoolBuilder::new().num_threads(threads).build().unwrap();
        pool.install(|| {
            // An outflow box the emitted stream runs into.
            let mut sim = emitting_simulation(vec![Aabb::new(Vec3::new(-0.1, 0.0, 0.0), Vec3::new(0.0, 1.0, 1.0))]);
            for _ in 0..80 {
                sim.step().unwrap();
            }
            let state: Vec<(u32, [_; 3])> = sim
                .fluid
                .ids
                .iter()
                .zip(&sim.fluid.positions)
                .map(|(&id, x)| (id, [x.x, x.y, x.z].map(|c| c.to_bits())))
                .collect();
            (state, sim.emitted_particles(), sim.removed_particles())
        })
    };
    let one = run(1);
    let two = run(2);
    assert!(one.1 > 0 && one.2 > 0, "emitted {}, removed {}", one.1, one.2);
    eprintln!(
        "threads: {} emitted, {} removed, {} left; identical with 1 and 2 threads",
        one.1,
        one.2,
        one.0.len()
    );
    assert_eq!(one, two);
}

fn invalid(config: SimulationConfig) -> (String, String) {
    match simulation(block(2), config).unwrap_err() {
        e @ SimError::InvalidConfig { .. } => {
            let text = e.to_string();
            let SimError::InvalidConfig { field, .. } = e else {
                unreachable!()
            };
            (field, text)
        }
        other => panic!("expected InvalidConfig, got {other}"),
    }
}

#[test]
fn bad_emitters_and_outflow_boxes_are_refused_naming_the_key() {
    let cases: Vec<(Emitter, &str, &str)> = vec![
        (
            Emitter {
                normal: Vec3::zeros(),
                ..emitter()
            },
            "emitters[1].normal",
            "non-zero",
        ),
        (
            Emitter {
                normal: Vec3::new(Real::NAN, 1.0, 0.0),
                ..emitter()
            },
            "emitters[1].normal",
            "finite",
        ),
        (
            Emitter {
                extent_m: [0.1, 0.0],
                ..emitter()
            },
            "emitters[1].extent_m[1]",
            "positive",
        ),
        (
            Emitter {
                spacing_m: Some(-0.01),
                ..emitter()
            },
            "emitters[1].spacing_m",
            "positive",
        ),
        (
            Emitter {
                speed_m_s: -1.0,
                ..emitter()
            },
            "emitters[1].speed_m_s",
            "non-negative",
        ),
        (
            Emitter {
                speed_m_s: Real::INFINITY,
                ..emitter()
            },
            "emitters[1].speed_m_s",
            "finite",
        ),
        (
            Emitter {
                start_s: 1.0,
                end_s: 0.5,
                ..emitter()
            },
            "emitters[1].end_s",
            "at or after start_s",
        ),
    ];
    for (bad, key, allowed) in cases {
        let (field, text) = invalid(SimulationConfig {
            emitters: vec![emitter(), bad],
            ..SimulationConfig::default()
        });
        assert_eq!(field, key, "{text}");
        assert!(text.contains(allowed), "{text}");
    }
    for (b, key) in [
        (Aabb::new(Vec3::zeros(), Vec3::new(1.0, 0.0, 1.0)), "outflow[0]"),
        (Aabb::new(Vec3::repeat(1.0), Vec3::zeros()), "outflow[0]"),
        (Aabb::new(Vec3::zeros(), Vec3::new(1.0, Real::NAN, 1.0)), "outflow[0]"),
    ] {
        let (field, text) = invalid(SimulationConfig {
            outflow: vec![b],
            ..SimulationConfig::default()
        });
        assert_eq!(field, key, "{text}");
        assert!(text.contains("min < max"), "{text}");
    }
    // An emitter without an end, at speed 0 (emitting nothing), is valid.
    let ok = SimulationConfig {
        emitters: vec![Emitter {
            speed_m_s: 0.0,
            end_s: Real::INFINITY,
            ..emitter()
        }],
        ..SimulationConfig::default()
    };
    let mut sim = simulation(block(2), ok).unwrap();
    sim.step().unwrap();
    assert_eq!(sim.emitted_particles(), 0);
}
