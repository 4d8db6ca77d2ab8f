//! What `Simulation::new` refuses and what stops a step: non-finite input, negative
//! viscosities, a diverging particle (which must stop the run rather than vanish through the
//! domain test), and a particle flown beyond any extent the grid can resolve (which used to
//! make the grid's sizing loop count for ever).

use sph_core::{Aabb, Boundary, Fluid, NoPressure, NoTurbulence, Real, SimError, Simulation, SimulationConfig, Vec3};

const R: Real = 0.01;

fn block(n: usize) -> Fluid {
    let mut f = Fluid::new(R, 1000.0);
    for i in 0..n {
        for j in 0..n {
            for k in 0..n {
                f.push(Vec3::new(i as Real, j as Real, k as Real) * 2.0 * R, Vec3::zeros());
            }
        }
    }
    f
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

fn invalid_field(e: SimError) -> String {
    match e {
        SimError::InvalidConfig { field, .. } => field,
        other => panic!("expected InvalidConfig, got {other}"),
    }
}

#[test]
fn non_finite_input_is_refused_naming_the_particle() {
    let mut f = block(4);
    f.positions[17].y = Real::NAN;
    let e = simulation(f, SimulationConfig::default()).unwrap_err();
    assert_eq!(invalid_field(e), "fluid.positions[17]");
    let mut f = block(4);
    f.velocities[3].x = Real::INFINITY;
    let e = simulation(f, SimulationConfig::default()).unwrap_err();
    assert_eq!(invalid_field(e), "fluid.velocities[3]");
}

#[test]
fn negative_or_non_finite_viscosities_are_refused() {
    for (nu, nu_b, field) in [
        (-1e-3, 0.0, "viscosity_m2_s"),
        (Real::NAN, 0.0, "viscosity_m2_s"),
        (0.0, -1e-6, "boundary_viscosity_m2_s"),
        (0.0, Real::INFINITY, "boundary_viscosity_m2_s"),
    ] {
        let config = SimulationConfig {
            viscosity_m2_s: nu,
            boundary_viscosity_m2_s: nu_b,
            ..SimulationConfig::default()
        };
        let e = simulation(block(3), config).unwrap_err();
        let text = e.to_string();
        assert_eq!(invalid_field(e), field, "{text}");
        assert!(text.contains("non-negative"), "{text}");
    }
}

#[test]
fn a_diverging_particle_stops_the_run_instead_of_leaving_the_domain() {
    let config = SimulationConfig {
        domain: Some(Aabb::new(Vec3::repeat(-1.0), Vec3::repeat(1.0))),
        ..SimulationConfig::default()
    };
    let mut sim = simulation(block(4), config).unwrap();
    sim.step().unwrap();
    sim.fluid.velocities[5] = Vec3::new(Real::NAN, 0.0, 0.0);
    // (The NaN speed makes the time step NaN, so every particle goes non-finite; the first is
    // reported, and its velocity went bad before its position.)
    let e = sim.step().unwrap_err();
    let text = e.to_string();
    match e {
        SimError::NonFinite { quantity, step, .. } => {
            assert_eq!((quantity, step), ("velocity", 2));
            assert!(text.contains(" m) at step 2") && text.contains("diverged"), "{text}");
        }
        other => panic!("expected NonFinite, got {other}"),
    }
    assert_eq!(sim.removed_particles(), 0, "the particle was not silently removed");
}

#[test]
fn a_particle_beyond_the_resolvable_extent_is_an_error_naming_it() {
    // No domain and no speed bound: a particle shot away at 1e9 m/s is 1e5 support radii out
    // after one step.
    let config = SimulationConfig {
        speed_bound_factor: 0.0,
        ..SimulationConfig::default()
    };
    let mut sim = simulation(block(4), config).unwrap();
    sim.step().unwrap();
    let id = sim.fluid.ids[9];
    sim.fluid.velocities[9] = Vec3::new(0.0, 1.0e9, 0.0);
    let e = sim.step().unwrap_err();
    let text = e.to_string();
    match e {
        SimError::Escaped {
            id: got,
            step,
            margin_m,
            ..
        } => {
            assert_eq!((got, step), (id, 2));
            assert!((margin_m - 1.0e5 * 4.0 * R).abs() < 1.0, "{margin_m}");
        }
        other => panic!("expected Escaped, got {other}"),
    }
    assert!(text.contains("resolvable extent") && text.contains("step 2"), "{text}");
}

#[test]
fn a_particle_faster_than_the_scene_can_drive_it_stops_the_run_naming_it() {
    // A block 4 spacings high under gravity: the bound is 100 sqrt(2 g H), a few m/s here.
    let mut sim = simulation(block(4), SimulationConfig::default()).unwrap();
    sim.step().unwrap();
    let id = sim.fluid.ids[9];
    sim.fluid.velocities[9] = Vec3::new(0.0, 1.0e4, 0.0);
    let e = sim.step().unwrap_err();
    let text = e.to_string();
    match e {
        SimError::TooFast {
            id: got,
            step,
            speed_m_s,
            bound_m_s,
            position_m,
            ..
        } => {
            assert_eq!((got, step), (id, 2));
            assert!(
                speed_m_s > bound_m_s && bound_m_s > 10.0 && bound_m_s < 1000.0,
                "{text}"
            );
            assert!(position_m.iter().all(|c| c.is_finite()));
        }
        other => panic!("expected TooFast, got {other}"),
    }
    assert!(
        text.contains("m/s") && text.contains("step 2") && !text.contains('\n'),
        "{text}"
    );
    // A bad factor is refused, naming the key.
    let config = SimulationConfig {
        speed_bound_factor: -1.0,
        ..SimulationConfig::default()
    };
    let e = simulation(block(3), config).unwrap_err();
    assert!(e.to_string().contains("speed_bound_factor"), "{e}");
}
