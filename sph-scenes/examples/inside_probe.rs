use sph_scenes::runner::{RunOptions, run_scene};
use sph_scenes::scene::MethodSpec;
use sph_scenes::solid_interiors::SolidInteriors;
use sph_scenes::{MethodRegistry, build_scene};

fn main() {
    let args: Vec<String> = std::env::args().collect();
    let (pressure, model) = (args[1].clone(), args[2].clone());
    let registry = MethodRegistry::with_builtins();
    let entry = sph_scenes::builtin::builtin("propeller").unwrap();
    let mut scene = entry.scene_with_fluid_particles(10_000, "x").unwrap();
    scene.pressure = MethodSpec::named(&pressure);
    scene.turbulence = scene.turbulence_for(&model);
    scene.duration_s = 2.0;
    let interiors = SolidInteriors::new(&scene).unwrap();
    let boxes: Vec<_> = scene.solids.iter().filter_map(|s| match &s.shape {
        sph_scenes::scene::Shape::BoxContainer { min, max, open_top, open_faces, .. } => Some((*min, *max, sph_scenes::scene::BoxFace::open_mask(*open_top, open_faces))),
        _ => None,
    }).collect();
    let t = scene.particle_radius_m;
    let mut built = build_scene(&scene, &registry).unwrap();
    println!("r {} ref speed {}", scene.particle_radius_m, built.simulation.reference_speed_m_s());
    let opts = RunOptions { keep_metrics: false, ..RunOptions::in_memory(2.0, None) };
    run_scene(&mut built, &opts, |sim, m| {
        for (i, p) in sim.fluid.positions.iter().enumerate() {
            for (min, max, open) in &boxes {
                for k in 0..3 {
                    if (!open[k][0] && p[k] < min[k] - t) || (!open[k][1] && p[k] > max[k] + t) {
                        println!("step {} t {:.4} particle {i} at {:?} v {:?} beyond axis {k} of [{:?}, {:?}]", m.step, sim.time(), p, sim.fluid.velocities[i], min, max);
                    }
                }
            }
        }
        let inside = interiors.fluid_inside(sim);
        if inside.iter().any(|(_, n)| *n > 0) {
            println!("step {} t {:.4} dt {:.2e} inside {:?}", m.step, sim.time(), m.dt, inside.iter().filter(|(_, n)| *n > 0).collect::<Vec<_>>());
        }
    })
    .unwrap();
}
