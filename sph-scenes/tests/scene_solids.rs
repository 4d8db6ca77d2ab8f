//! The scene file's mesh-based solids, motions and open boundaries, through `build_scene`:
//! a shipped mesh carves the fluid it overlaps, a procedural propeller spins up with true
//! rigid-body velocities and rides on a translating boat, an unknown carrier is refused by
//! key, and emitters and outflow boxes add and remove fluid in a run.

use sph_boundary::{InsideTest, TriangleMesh};
use sph_core::{Real, Vec3};
use sph_scenes::runner::{RunOptions, run_scene};
use sph_scenes::scene::{EmitterSpec, Motion, Placement, Rotation, Scene, Shape, Solid};
use sph_scenes::solid_geometry::shape_mesh;
use sph_scenes::{MethodRegistry, build_scene, builtin_scene};

/// The hydrostatic tank's scene with its solids replaced by `tank + extra`.
fn tank_scene(extra: Vec<Solid>) -> Scene {
    let mut scene = builtin_scene("hydrostatic").unwrap();
    scene.solids.extend(extra);
    scene
}

fn solid(name: &str, shape: Shape, motion: Motion) -> Solid {
    Solid {
        name: name.into(),
        shape,
        motion,
        layers: 1,
        ramp_s: 0.0,
        parent: None,
    }
}

fn bunny_shape() -> Shape {
    Shape::Mesh {
        path: "builtin:bunny.obj".into(),
        placement: Placement {
            translation_m: [0.16, 0.0, 0.16],
            rotation: Rotation {
                axis: [0.0, 1.0, 0.0],
                angle_deg: 30.0,
            },
            scale: 0.2,
        },
    }
}

#[test]
fn a_mesh_carves_the_fluid_it_overlaps_and_keeps_a_spacing_from_it() {
    let registry = MethodRegistry::with_builtins();
    let plain = build_scene(&tank_scene(vec![]), &registry).unwrap();
    let scene = tank_scene(vec![solid("bunny", bunny_shape(), Motion::Static)]);
    let built = build_scene(&scene, &registry).unwrap();
    let sim = &built.simulation;
    let mesh: TriangleMesh = shape_mesh(&bunny_shape(), None, "bunny").unwrap().unwrap();
    let inside = InsideTest::new(&mesh);
    let removed = plain.simulation.fluid.len() - sim.fluid.len();
    // The bunny, 0.2 m tall, displaces about 2.7e-3 m^3 of the tank's water (at 0.928 d
    // spacing, about 400 particles), more with the one-spacing clearance.
    assert!(removed > 200, "{removed} particles carved");
    assert!(
        sim.fluid.positions.iter().all(|p| !inside.contains(p)),
        "fluid inside the bunny"
    );
    let body = &sim.boundary.bodies[1];
    let d = sim.fluid.particle_spacing();
    let bunny_points = &sim.boundary.positions[body.start..body.start + body.rest_positions.len()];
    let closest = sim
        .fluid
        .positions
        .iter()
        .flat_map(|p| bunny_points.iter().map(move |b| (p - b).norm()))
        .fold(Real::MAX, Real::min);
    assert!(
        closest >= d * 0.999,
        "closest fluid particle {closest} m from the bunny's particles (d = {d})"
    );
}

#[test]
fn a_ramped_propeller_on_a_translating_boat_has_rigid_body_velocities() {
    let registry = MethodRegistry::with_builtins();
    let omega = 2.0 * std::f64::consts::PI as Real; // 60 r/min
    let boat_v = Vec3::new(0.3, 0.0, 0.0);
    let centre = Vec3::new(0.16, 0.35, 0.16);
    let mut boat = solid(
        "boat",
        Shape::Boat {
            geometry: Default::default(),
            placement: Placement {
                translation_m: [0.16, 0.45, 0.16],
                rotation: Rotation::default(),
                scale: 0.1,
            },
        },
        Motion::Translating {
            velocity_m_s: boat_v.into(),
        },
    );
    boat.ramp_s = 0.2;
    let mut rotor = solid(
        "rotor",
        Shape::Propeller {
            geometry: Default::default(),
            placement: Placement {
                translation_m: centre.into(),
                rotation: Rotation {
                    axis: [0.0, 0.0, 1.0],
                    angle_deg: 90.0,
                },
                scale: 0.3,
            },
        },
        Motion::Rotating {
            center_m: centre.into(),
            axis: [1.0, 0.0, 0.0],
            angular_speed_rad_s: omega,
        },
    );
    rotor.ramp_s = 0.5;
    rotor.parent = Some("boat".into());
    let mut built = build_scene(&tank_scene(vec![boat, rotor]), &registry).unwrap();
    let b = &mut built.simulation.boundary;
    let t: Real = 1.0;
    b.update(t);
    // After both ramps the boat is 0.1 s of motion behind (half its ramp) and the rotor's
    // centre rides with it; every rotor particle moves with v_boat + omega x (x - c(t)).
    let c_t = centre + boat_v * (t - 0.1);
    let rotor_body = &b.bodies[2];
    let n = rotor_body.rest_positions.len();
    assert!(n > 50, "{n} rotor particles");
    let mut worst: Real = 0.0;
    for k in rotor_body.start..rotor_body.start + n {
        let expected = boat_v + Vec3::new(omega, 0.0, 0.0).cross(&(b.positions[k] - c_t));
        worst = worst.max((b.velocities[k] - expected).norm());
    }
    assert!(worst < 1e-4, "rotor velocity error {worst} m/s");
    let boat_body = &b.bodies[1];
    for k in boat_body.start..boat_body.start + boat_body.rest_positions.len() {
        assert!((b.velocities[k] - boat_v).norm() < 1e-6);
    }
}

#[test]
fn an_unknown_carrier_and_a_bad_placement_are_refused_by_key() {
    let registry = MethodRegistry::with_builtins();
    let mut rotor = solid("rotor", bunny_shape(), Motion::Static);
    rotor.parent = Some("ship".into());
    let e = build_scene(&tank_scene(vec![rotor]), &registry)
        .unwrap_err()
        .to_string();
    assert!(
        e.contains("solids[1].parent") && e.contains("ship") && e.contains("tank"),
        "{e}"
    );
    let mut shape = bunny_shape();
    if let Shape::Mesh { placement, .. } = &mut shape {
        placement.scale = -1.0;
    }
    let e = build_scene(&tank_scene(vec![solid("b", shape, Motion::Static)]), &registry)
        .unwrap_err()
        .to_string();
    assert!(e.contains("solids[1].shape.placement.scale"), "{e}");
    let mut ramped = solid("b", bunny_shape(), Motion::Static);
    ramped.ramp_s = -0.5;
    let e = build_scene(&tank_scene(vec![ramped]), &registry)
        .unwrap_err()
        .to_string();
    assert!(e.contains("solids[1].ramp_s"), "{e}");
}

#[test]
fn emitters_and_outflow_boxes_add_and_remove_fluid_in_a_run() {
    let registry = MethodRegistry::with_builtins();
    let mut scene = builtin_scene("hydrostatic").unwrap();
    // A jet into the tank above the water, and an outflow box in one corner of the pool.
    scene.emitters.push(EmitterSpec {
        center_m: [0.16, 0.45, 0.16],
        normal: [0.0, -1.0, 0.0],
        extent_m: [0.06, 0.06],
        speed_m_s: 1.0,
        start_s: 0.0,
        end_s: Some(0.05),
        spacing_m: None,
    });
    scene.outflow.push(sph_scenes::scene::BoxSpec {
        min: [0.25, 0.2, 0.25],
        max: [0.32, 0.3, 0.32],
    });
    let json = scene.to_json();
    assert!(
        json.contains("emitters") && json.contains("outflow"),
        "the keys are written"
    );
    assert_eq!(Scene::from_json(&json, "round trip").unwrap(), scene);
    let mut built = build_scene(&scene, &registry).unwrap();
    let n0 = built.simulation.fluid.len();
    let summary = run_scene(&mut built, &RunOptions::in_memory(0.08, None), |_, _| {}).unwrap();
    let sim = &built.simulation;
    // 0.05 s at 1 m/s is 2.5 spacings of 0.02 m: 2 or 3 layers of 3 x 3.
    let emitted = sim.emitted_particles();
    assert!((18..=27).contains(&emitted), "{emitted} emitted");
    assert!(sim.removed_particles() > 0, "the outflow box removed the fluid it held");
    assert_eq!(sim.fluid.len(), n0 + emitted - sim.removed_particles());
    assert!(summary.last.total_energy.is_finite());
}
