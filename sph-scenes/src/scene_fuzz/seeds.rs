//! The seed scenes the mutations start from, and the methods they swap in.

use crate::builder::wall_offset;
use crate::builtin::{BUILTIN_SCENES, builtin, hydrostatic_tank};
use crate::registry::MethodRegistry;
use crate::scene::{
    BlockSampling, BoxFace, BoxSpec, EmitterSpec, FluidBlock, MethodSpec, Motion, Placement, Rotation, Scene, Shape,
    Solid,
};
use crate::solid_geometry::shape_mesh;
use serde_json::Value;
use sph_core::Real;

/// The particles (fluid and boundary, estimated) a coarse seed aims at: few enough that five
/// steps take well under the harness's time limit, enough to leave room for mutations that
/// shrink the radius a little.
const COARSE_PARTICLES: f64 = 3000.0;

/// The particle radius of the hand-made seeds (m): the hydrostatic tank at about 1 400
/// fluid particles.
const HAND_MADE_RADIUS_M: Real = 0.015;

/// One seed scene.
#[derive(Clone, Debug)]
pub struct Seed {
    /// A short name (`dam-break@coarse`, `hand:shapes`).
    pub name: String,
    /// The scene as a JSON document.
    pub value: Value,
}

/// The seeds of the mutations and the methods they may swap in.
#[derive(Clone, Debug)]
pub struct SeedCorpus {
    seeds: Vec<Seed>,
    /// `(slot, spec)`: `pressure` or `turbulence` and a registered method's spec with every
    /// parameter at its default.
    methods: Vec<(&'static str, Value)>,
}

impl SeedCorpus {
    /// Every built-in scene at a coarse radius (about `COARSE_PARTICLES` particles) and at
    /// its default radius, the hand-made scenes, and every method of `registry` with its
    /// parameters filled in.
    pub fn new(registry: &MethodRegistry) -> Self {
        let mut seeds = Vec::new();
        for name in BUILTIN_SCENES {
            let Some(entry) = builtin(name) else { continue };
            let scene = entry.scene();
            let coarse = coarse_radius(&scene, |r| entry.scene_with_radius(r));
            seeds.push(seed(format!("{name}@coarse"), &entry.scene_with_radius(coarse)));
            seeds.push(seed(format!("{name}@default"), &scene));
        }
        for (name, scene) in hand_made() {
            seeds.push(seed(format!("hand:{name}"), &scene));
        }
        let mut methods = Vec::new();
        for name in registry.pressure_names() {
            if let Ok((_, spec)) = registry.build_pressure(&MethodSpec::named(&name), "pressure") {
                methods.push(("pressure", to_value(&spec)));
            }
        }
        for name in registry.turbulence_names() {
            if let Ok((_, spec)) = registry.build_turbulence(&MethodSpec::named(&name), "turbulence") {
                methods.push(("turbulence", to_value(&spec)));
            }
        }
        Self { seeds, methods }
    }

    /// The seed scenes.
    pub fn seeds(&self) -> &[Seed] {
        &self.seeds
    }

    /// The registered methods with their default parameters: `(slot, spec)`.
    pub(crate) fn methods(&self) -> &[(&'static str, Value)] {
        &self.methods
    }
}

fn to_value<T: serde::Serialize>(v: &T) -> Value {
    serde_json::to_value(v).unwrap_or(Value::Null)
}

fn seed(name: String, scene: &Scene) -> Seed {
    Seed {
        name,
        value: to_value(scene),
    }
}

/// The radius at which `at(r)` estimates about [`COARSE_PARTICLES`] particles (a bisection on
/// `log r` above the default radius), or the default radius when it is already below that
/// or no larger radius gives a valid scene.
fn coarse_radius(scene: &Scene, at: impl Fn(Real) -> Scene) -> Real {
    let areas: Vec<Option<f64>> = scene
        .solids
        .iter()
        .map(|s| {
            shape_mesh(&s.shape, None, "solid")
                .ok()
                .flatten()
                .map(|m| m.area_m2() as f64)
        })
        .collect();
    let total = |r: Real| at(r).particle_estimate(&areas, wall_offset(r)).total();
    let r0 = scene.particle_radius_m;
    if total(r0) <= COARSE_PARTICLES {
        return r0;
    }
    let (mut small, mut large) = ((r0 as f64).ln(), (r0 as f64 * 1000.0).ln());
    for _ in 0..40 {
        let mid = 0.5 * (small + large);
        if total(mid.exp() as Real) > COARSE_PARTICLES {
            small = mid;
        } else {
            large = mid;
        }
    }
    // Back toward the default until the scene is valid (a block needs two spacings).
    let mut r = large.exp() as Real;
    for _ in 0..20 {
        if at(r).validate().is_ok() {
            return r;
        }
        r = (r * r0).sqrt();
    }
    r0
}

fn solid(name: &str, shape: Shape, motion: Motion, layers: usize) -> Solid {
    Solid {
        name: name.into(),
        shape,
        motion,
        layers,
        ramp_s: 0.0,
        parent: None,
    }
}

/// Scenes that use what the built-in ones do not: spheres, boxes and cylinders of every kind,
/// a shipped mesh, a boat carrying a propeller, an open channel with free-slip walls, outflow
/// and an emitter, and a turbulence model with presets for every other.
fn hand_made() -> Vec<(&'static str, Scene)> {
    let tank = || {
        let mut s = hydrostatic_tank();
        s.particle_radius_m = HAND_MADE_RADIUS_M;
        s.duration_s = 0.5;
        s
    };
    let mut out = Vec::new();

    let mut shapes = tank();
    shapes.solids.extend([
        solid(
            "ball",
            Shape::Sphere {
                center_m: [0.16, 0.2, 0.16],
                radius_m: 0.05,
            },
            Motion::Static,
            1,
        ),
        solid(
            "brick",
            Shape::Box {
                min: [0.02, 0.02, 0.02],
                max: [0.08, 0.08, 0.08],
            },
            Motion::Static,
            2,
        ),
        solid(
            "post",
            Shape::Cylinder {
                base_center_m: [0.25, 0.0, 0.25],
                axis: [0.0, 1.0, 0.0],
                radius_m: 0.03,
                length_m: 0.2,
                caps: true,
            },
            Motion::Static,
            1,
        ),
        solid(
            "stirrer",
            Shape::Cylinder {
                base_center_m: [0.08, 0.05, 0.24],
                axis: [1.0, 1.0, 0.0],
                radius_m: 0.02,
                length_m: 0.1,
                caps: false,
            },
            Motion::Rotating {
                center_m: [0.1, 0.1, 0.24],
                axis: [0.0, 0.0, 1.0],
                angular_speed_rad_s: 3.0,
            },
            1,
        ),
    ]);
    out.push(("shapes", shapes));

    let mut mesh = tank();
    mesh.solids.push(solid(
        "bunny",
        Shape::Mesh {
            path: "builtin:bunny.obj".into(),
            placement: Placement {
                translation_m: [0.16, 0.0, 0.16],
                rotation: Rotation {
                    axis: [0.0, 1.0, 0.0],
                    angle_deg: 30.0,
                },
                scale: 0.15,
            },
        },
        Motion::Static,
        1,
    ));
    out.push(("mesh", mesh));

    let mut boat = tank();
    let mut hull = solid(
        "boat",
        Shape::Boat {
            geometry: Default::default(),
            placement: Placement {
                translation_m: [0.16, 0.25, 0.16],
                rotation: Rotation::default(),
                scale: 0.15,
            },
        },
        Motion::Translating {
            velocity_m_s: [0.3, 0.0, 0.0],
        },
        1,
    );
    hull.ramp_s = 0.2;
    let mut rotor = solid(
        "rotor",
        Shape::Propeller {
            geometry: Default::default(),
            placement: Placement {
                translation_m: [0.08, 0.2, 0.16],
                rotation: Rotation {
                    axis: [0.0, 0.0, 1.0],
                    angle_deg: 90.0,
                },
                scale: 0.15,
            },
        },
        Motion::Rotating {
            center_m: [0.08, 0.2, 0.16],
            axis: [1.0, 0.0, 0.0],
            angular_speed_rad_s: 6.0,
        },
        1,
    );
    rotor.ramp_s = 0.5;
    rotor.parent = Some("boat".into());
    boat.solids.extend([hull, rotor]);
    out.push(("boat", boat));

    let mut channel = tank();
    channel.domain = BoxSpec {
        min: [-0.2, -0.1, -0.1],
        max: [0.8, 0.4, 0.3],
    };
    channel.fluid_blocks = vec![FluidBlock {
        min: [0.0, 0.0, 0.0],
        max: [0.3, 0.1, 0.2],
        velocity_m_s: [0.5, 0.0, 0.0],
        sampling: BlockSampling::DiameterLattice,
    }];
    channel.solids = vec![
        solid(
            "channel",
            Shape::BoxContainer {
                min: [0.0, 0.0, 0.0],
                max: [0.6, 0.2, 0.2],
                open_top: true,
                open_faces: vec![BoxFace::XMin, BoxFace::XMax],
                free_slip_faces: vec![BoxFace::ZMin, BoxFace::ZMax],
            },
            Motion::Static,
            2,
        ),
        solid(
            "drifter",
            Shape::Sphere {
                center_m: [0.45, 0.06, 0.1],
                radius_m: 0.03,
            },
            Motion::RotatingTranslating {
                center_m: [0.45, 0.06, 0.1],
                axis: [0.0, 0.0, 1.0],
                angular_speed_rad_s: -4.0,
                velocity_m_s: [0.1, 0.0, 0.0],
            },
            1,
        ),
    ];
    channel.outflow = vec![BoxSpec {
        min: [0.6, -0.1, -0.1],
        max: [0.8, 0.4, 0.3],
    }];
    channel.emitters = vec![EmitterSpec {
        center_m: [0.02, 0.05, 0.1],
        normal: [1.0, 0.0, 0.0],
        extent_m: [0.1, 0.2],
        speed_m_s: 0.5,
        start_s: 0.0,
        end_s: Some(0.3),
        spacing_m: None,
    }];
    out.push(("channel", channel));

    let mut presets = tank();
    presets.turbulence = MethodSpec::named("mcvsph");
    for name in ["micropolar", "confinement", "vrsph", "full_biot_savart"] {
        presets.turbulence_presets.insert(name.into(), MethodSpec::named(name));
    }
    out.push(("presets", presets));
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Every seed parses and validates, the coarse ones estimate about the aimed-at count,
    /// and every method is offered.
    #[test]
    fn seeds_are_valid_scenes_and_coarse_ones_are_small() {
        let registry = MethodRegistry::with_builtins();
        let corpus = SeedCorpus::new(&registry);
        assert_eq!(corpus.seeds().len(), 2 * BUILTIN_SCENES.len() + 5);
        for s in corpus.seeds() {
            let scene = Scene::from_value(s.value.clone(), &s.name).unwrap_or_else(|e| panic!("{}: {e}", s.name));
            scene.validate().unwrap_or_else(|e| panic!("{}: {e}", s.name));
            if s.name.ends_with("@coarse") {
                let total = scene
                    .particle_estimate(&[], wall_offset(scene.particle_radius_m))
                    .total();
                assert!(total < 2.0 * COARSE_PARTICLES, "{}: {total}", s.name);
            }
        }
        let n = registry.pressure_names().len() + registry.turbulence_names().len();
        assert_eq!(corpus.methods().len(), n);
    }
}
