//! The scene file: a JSON document, SI units, every key carrying its unit in its name.
//!
//! Parsed with `deny_unknown_fields` and string-tagged enums; every error names the key path.
//! A scene written by `sph scenes --dump NAME` (or the `scene.json` of a run) is a complete
//! scene with every default filled in, and runs again as it is.

mod budget;
mod lattice;
mod representable;
mod tagged;

pub use budget::{BudgetPart, DEFAULT_MAX_PARTICLES, ParticleEstimate, shape_boundary_particles};
pub use lattice::{VOLUME_MATCHED_DENSITY_FRACTION, block_particle_count, block_positions, volume_matched_spacing};
pub use representable::radius_range_m;
pub(crate) use tagged::{UniqueValue, split_inner_key};

use crate::error::{SceneError, parse_error};
use serde::{Deserialize, Serialize};
use sph_core::{Aabb, Real, Vec3};

/// The current scene format version.
pub const SCENE_FORMAT_VERSION: u32 = 1;

/// The most fluid particles a scene may create (a guard against a typo in the radius).
pub const MAX_FLUID_PARTICLES: usize = 50_000_000;

/// The most boundary particles a scene may create, estimated from the solids' surface areas
/// before any is sampled (the same guard as [`MAX_FLUID_PARTICLES`], for walls and obstacles).
pub const MAX_BOUNDARY_PARTICLES: usize = 50_000_000;

/// A whole scene.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Scene {
    /// The format version; must be [`SCENE_FORMAT_VERSION`].
    pub version: u32,
    /// A display name.
    #[serde(default)]
    pub name: String,
    /// Particle radius r (m); spacing d = 2r, support radius h = 4r.
    pub particle_radius_m: Real,
    /// Rest density rho0 (kg/m^3).
    #[serde(default = "default_rest_density")]
    pub rest_density_kg_m3: Real,
    /// Gravity (m/s^2).
    #[serde(default = "default_gravity")]
    pub gravity_m_s2: [Real; 3],
    /// Simulated duration (s).
    pub duration_s: Real,
    /// Particles leaving this box are removed and counted.
    pub domain: BoxSpec,
    /// The height of the floor (m), the zero of the potential energy.
    #[serde(default)]
    pub floor_height_m: Real,
    /// Blocks of fluid.
    pub fluid_blocks: Vec<FluidBlock>,
    /// Solids: containers, obstacles, moving bodies.
    #[serde(default)]
    pub solids: Vec<Solid>,
    /// The pressure solver: `{"type": "dfsph", ...its parameters}`.
    #[serde(default = "MethodSpec::default_pressure")]
    pub pressure: MethodSpec,
    /// The turbulence model: `{"type": "none"}`, `{"type": "mcvsph", ...}`.
    #[serde(default = "MethodSpec::default_turbulence")]
    pub turbulence: MethodSpec,
    /// Viscosity of Eq. (8).
    #[serde(default)]
    pub viscosity: Viscosity,
    /// The adaptive time step.
    #[serde(default)]
    pub time_step: TimeStep,
    /// The seed of every random choice of the run.
    #[serde(default)]
    pub seed: u64,
    /// Outflow boxes (open channel ends inside the domain): fluid entering one is removed and
    /// counted, as fluid leaving the domain is. Default none.
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub outflow: Vec<BoxSpec>,
    /// Inflow faces that emit fluid particles ([`EmitterSpec`]). Default none.
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub emitters: Vec<EmitterSpec>,
    /// Turbulence parameters by model name: `sph run SCENE --turbulence NAME` (and `sph compare`)
    /// use `turbulence_presets[NAME]` instead of the model's defaults when the scene names
    /// one, so that a built-in scene of the paper runs each model with the parameters of the
    /// paper's figure (`{"mcvsph": {"type": "mcvsph", "correction": {"volume_coefficient":
    /// 0.05}}}`). Each preset's `type` must be its key. Default none.
    #[serde(default, skip_serializing_if = "std::collections::BTreeMap::is_empty")]
    pub turbulence_presets: std::collections::BTreeMap<String, MethodSpec>,
    /// The folder relative mesh paths resolve against: the scene file's folder when the scene
    /// was read from a file (set by the loader, not part of the file); `None` resolves them
    /// against the working directory.
    #[serde(skip)]
    pub base_dir: Option<std::path::PathBuf>,
}

/// An inflow face (`sph_core::Emitter`): a rectangle centred at `center_m` emitting layers of
/// particles along `normal` at `speed_m_s`, on a square lattice of the particle spacing (or
/// `spacing_m`), between `start_s` and `end_s`.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct EmitterSpec {
    /// Centre of the face (m).
    pub center_m: [Real; 3],
    /// Emission direction (any length, non-zero).
    pub normal: [Real; 3],
    /// Extents of the face along its two in-plane axes (m; see `sph_core::Emitter::axes`).
    pub extent_m: [Real; 2],
    /// Speed of the emitted fluid along the normal (m/s, >= 0).
    pub speed_m_s: Real,
    /// When emission starts (s). Default 0.
    #[serde(default)]
    pub start_s: Real,
    /// When emission ends (s). Default: never (`null`).
    #[serde(default)]
    pub end_s: Option<Real>,
    /// The lattice spacing (m). Default: the particle spacing `2 r`.
    #[serde(default)]
    pub spacing_m: Option<Real>,
}

impl EmitterSpec {
    /// In sph-core's form.
    pub fn emitter(&self) -> sph_core::Emitter {
        sph_core::Emitter {
            center_m: Vec3::from(self.center_m),
            normal: Vec3::from(self.normal),
            extent_m: self.extent_m,
            speed_m_s: self.speed_m_s,
            start_s: self.start_s,
            end_s: self.end_s.unwrap_or(Real::INFINITY),
            spacing_m: self.spacing_m,
        }
    }
}

fn default_rest_density() -> Real {
    1000.0
}

fn default_gravity() -> [Real; 3] {
    [0.0, -9.81, 0.0]
}

/// An axis-aligned box.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct BoxSpec {
    /// Lower corner (m).
    pub min: [Real; 3],
    /// Upper corner (m).
    pub max: [Real; 3],
}

impl BoxSpec {
    /// As an [`Aabb`].
    pub fn aabb(&self) -> Aabb {
        Aabb::new(Vec3::from(self.min), Vec3::from(self.max))
    }
}

/// How a fluid block is filled with particles.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum BlockSampling {
    /// A cubic lattice at spacing d, `round(L / d) - 1` particles per axis, centred (a fluid
    /// margin of one spacing from the block's faces, as SPlisHSPlasH samples). Particles of
    /// rest volume 0.8 d^3 read 0.8 rho0: the block holds about 80 % of its box's volume of
    /// water and settles slightly (docs/methods.md section 0).
    #[default]
    DiameterLattice,
    /// A cubic lattice at spacing `0.8^(1/3) d`, `round(L / s)` particles per axis, centred:
    /// particles times rest volume equal the box's volume, and the block reads rho0. For
    /// scenes compared with an experiment (dam break, hydrostatic tank).
    VolumeMatched,
}

/// A block of fluid.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct FluidBlock {
    /// Lower corner (m).
    pub min: [Real; 3],
    /// Upper corner (m).
    pub max: [Real; 3],
    /// Initial velocity (m/s).
    #[serde(default)]
    pub velocity_m_s: [Real; 3],
    /// How the block is filled.
    #[serde(default)]
    pub sampling: BlockSampling,
}

/// A solid: a sampled shape and its motion.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Solid {
    /// A display name.
    #[serde(default)]
    pub name: String,
    /// The shape.
    pub shape: Shape,
    /// The motion.
    #[serde(default)]
    pub motion: Motion,
    /// Layers of boundary particles (1 to 5).
    #[serde(default = "default_layers")]
    pub layers: usize,
    /// Spin-up time (s, >= 0): the motion reaches its speed smoothly over this time
    /// (`sph_boundary::RampedMotion`). Default 0: full speed from the start.
    #[serde(default, skip_serializing_if = "is_zero")]
    pub ramp_s: Real,
    /// The `name` of an earlier solid that carries this one (a propeller on a boat): this
    /// solid's motion is then relative to the carrier's frame (`sph_boundary::ComposedMotion`),
    /// with its centre and axis given where they are at t = 0. The carrier must not itself
    /// be carried. Default none.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub parent: Option<String>,
}

fn is_zero(v: &Real) -> bool {
    *v == 0.0
}

fn default_layers() -> usize {
    1
}

/// A face of an axis-aligned box, named by its axis and side.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum BoxFace {
    /// The face at the lower x.
    XMin,
    /// The face at the upper x.
    XMax,
    /// The face at the lower y (the floor, with gravity along -y).
    YMin,
    /// The face at the upper y.
    YMax,
    /// The face at the lower z.
    ZMin,
    /// The face at the upper z.
    ZMax,
}

impl BoxFace {
    /// `open[axis][side]` (side 0 the lower face, 1 the upper) for a container's open faces:
    /// `open_top` and every face of `faces`.
    pub fn open_mask(open_top: bool, faces: &[BoxFace]) -> [[bool; 2]; 3] {
        let mut open = [[false; 2]; 3];
        open[1][1] = open_top;
        for f in faces {
            let (axis, upper) = f.axis_and_side();
            open[axis][usize::from(upper)] = true;
        }
        open
    }

    /// The axis (0, 1, 2) and whether the face is the upper one.
    pub fn axis_and_side(self) -> (usize, bool) {
        match self {
            BoxFace::XMin => (0, false),
            BoxFace::XMax => (0, true),
            BoxFace::YMin => (1, false),
            BoxFace::YMax => (1, true),
            BoxFace::ZMin => (2, false),
            BoxFace::ZMax => (2, true),
        }
    }
}

/// A solid's shape, sampled with Akinci boundary particles at spacing d. Read as
/// `{"type": "sphere", ...its keys}` (unknown keys refused; errors name the key inside, see
/// the `tagged` module).
#[derive(Clone, Debug, PartialEq, Serialize)]
#[serde(tag = "type", rename_all = "snake_case")]
pub enum Shape {
    /// The walls of a container whose inner faces are the box (fluid inside).
    BoxContainer {
        /// Inner lower corner (m).
        min: [Real; 3],
        /// Inner upper corner (m).
        max: [Real; 3],
        /// Leave out the top face (five walls); the same as naming `y_max` in `open_faces`.
        /// Default false.
        open_top: bool,
        /// Faces left out, for example `["x_min", "x_max"]` for a channel open at both ends
        /// (fluid leaves through them into an outflow box or out of the domain); the other
        /// walls end at their planes. Default none.
        #[serde(skip_serializing_if = "Vec::is_empty")]
        open_faces: Vec<BoxFace>,
        /// Faces whose walls are free-slip: they push (pressure) but exert no friction (no
        /// boundary viscosity). Default none. For example `["z_min", "z_max"]` makes a thin
        /// tank's side walls stand in for the planes of symmetry of a 2D experiment. Particles
        /// on an edge with a wall that has friction keep it.
        #[serde(skip_serializing_if = "Vec::is_empty")]
        free_slip_faces: Vec<BoxFace>,
    },
    /// A solid box (fluid outside).
    Box {
        /// Lower corner (m).
        min: [Real; 3],
        /// Upper corner (m).
        max: [Real; 3],
    },
    /// A solid sphere.
    Sphere {
        /// Centre (m).
        center_m: [Real; 3],
        /// Radius (m).
        radius_m: Real,
    },
    /// A solid cylinder.
    Cylinder {
        /// Centre of the base disc (m).
        base_center_m: [Real; 3],
        /// Axis direction (any length).
        axis: [Real; 3],
        /// Radius (m).
        radius_m: Real,
        /// Length along the axis (m).
        length_m: Real,
        /// Whether the end discs are sampled. Default true.
        caps: bool,
    },
    /// A triangle mesh from a Wavefront OBJ file (triangles only), its surface sampled into
    /// boundary particles (`sph_boundary::sample_mesh_surface`). `path` is relative to the
    /// scene file's folder, or `builtin:NAME` for a mesh shipped with this crate
    /// (`builtin:bunny.obj`, `builtin:dragon.obj`: the Stanford models, 1 m tall, standing on
    /// y = 0, centred in x and z).
    Mesh {
        /// The OBJ file.
        path: String,
        /// Where the mesh stands. Default [`Placement::default`].
        placement: Placement,
    },
    /// A procedural propeller (`sph_boundary::propeller_mesh`) about its local +y axis
    /// through the origin, placed by `placement`.
    Propeller {
        /// Hub, blades and pitch. Default `PropellerParams::default()`.
        geometry: sph_boundary::PropellerParams,
        /// Where it stands. Default [`Placement::default`].
        placement: Placement,
    },
    /// A procedural boat hull (`sph_boundary::hull_mesh`) along its local +x axis (bow
    /// forward), keel at y = 0, placed by `placement`.
    Boat {
        /// Length, beam, depth and bow. Default `HullParams::default()`.
        geometry: sph_boundary::HullParams,
        /// Where it stands. Default [`Placement::default`].
        placement: Placement,
    },
}

impl Shape {
    /// The area of the surface that is sampled with boundary particles (m^2), an upper bound
    /// for a container with an open top: what [`Scene::validate`] budgets particles from (0
    /// for the mesh-based shapes, whose area the builder measures once the mesh exists).
    pub fn surface_area_m2(&self) -> f64 {
        let box_area = |min: &[Real; 3], max: &[Real; 3]| {
            let e: Vec<f64> = (0..3).map(|k| (max[k] - min[k]).abs() as f64).collect();
            2.0 * (e[0] * e[1] + e[1] * e[2] + e[0] * e[2])
        };
        let pi = std::f64::consts::PI;
        match self {
            Shape::BoxContainer { min, max, .. } | Shape::Box { min, max } => box_area(min, max),
            Shape::Sphere { radius_m, .. } => 4.0 * pi * (*radius_m as f64).powi(2),
            Shape::Cylinder {
                radius_m,
                length_m,
                caps,
                ..
            } => {
                let (r, l) = (*radius_m as f64, *length_m as f64);
                2.0 * pi * r * l + if *caps { 2.0 * pi * r * r } else { 0.0 }
            }
            // Known once the mesh is read or generated: the builder budgets these.
            Shape::Mesh { .. } | Shape::Propeller { .. } | Shape::Boat { .. } => 0.0,
        }
    }
}

/// Where a mesh-based shape stands: `x' = R (scale x) + translation_m`, with `R` the rotation by
/// `rotation.angle_deg` about `rotation.axis`.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct Placement {
    /// Translation (m). Default 0.
    pub translation_m: [Real; 3],
    /// Rotation about an axis through the origin. Default none.
    pub rotation: Rotation,
    /// Uniform scale (> 0). Default 1.
    pub scale: Real,
}

impl Default for Placement {
    fn default() -> Self {
        Self {
            translation_m: [0.0; 3],
            rotation: Rotation::default(),
            scale: 1.0,
        }
    }
}

/// A rotation by `angle_deg` degrees (right-handed) about `axis`.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct Rotation {
    /// The axis (any length; non-zero unless the angle is 0). Default +y.
    pub axis: [Real; 3],
    /// The angle (degrees). Default 0.
    pub angle_deg: Real,
}

impl Default for Rotation {
    fn default() -> Self {
        Self {
            axis: [0.0, 1.0, 0.0],
            angle_deg: 0.0,
        }
    }
}

/// A solid's motion: kinematic, prescribed for all time. Read as `{"type": "rotating",
/// ...its keys}` (unknown keys refused; errors name the key inside).
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize)]
#[serde(tag = "type", rename_all = "snake_case")]
pub enum Motion {
    /// Does not move.
    #[default]
    Static,
    /// Rotates about an axis through a point.
    Rotating {
        /// A point on the axis (m).
        center_m: [Real; 3],
        /// The axis direction (any length; right-handed).
        axis: [Real; 3],
        /// Angular speed (rad/s).
        angular_speed_rad_s: Real,
    },
    /// Translates at a constant velocity.
    Translating {
        /// Velocity (m/s).
        velocity_m_s: [Real; 3],
    },
    /// Both: rotation about a centre that itself translates.
    RotatingTranslating {
        /// The centre at t = 0 (m).
        center_m: [Real; 3],
        /// The axis direction (any length).
        axis: [Real; 3],
        /// Angular speed (rad/s).
        angular_speed_rad_s: Real,
        /// Velocity of the centre (m/s).
        velocity_m_s: [Real; 3],
    },
}

/// A method and its parameters: `{"type": NAME, ...parameters}`. The parameters are checked
/// by the method's own parameter type when the registry builds it.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct MethodSpec {
    /// The registry name.
    #[serde(rename = "type")]
    pub kind: String,
    /// The parameters (the other keys of the object).
    #[serde(flatten)]
    pub params: serde_json::Map<String, serde_json::Value>,
}

impl MethodSpec {
    /// A method by name with default parameters.
    pub fn named(kind: &str) -> Self {
        Self {
            kind: kind.to_owned(),
            params: serde_json::Map::new(),
        }
    }

    fn default_pressure() -> Self {
        Self::named("dfsph")
    }

    fn default_turbulence() -> Self {
        Self::named("none")
    }
}

/// Viscosity of Eq. (8).
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct Viscosity {
    /// Between fluid particles (m^2/s).
    pub kinematic_m2_s: Real,
    /// Against boundaries (m^2/s); 0 lets the fluid slip along walls.
    pub boundary_m2_s: Real,
}

impl Default for Viscosity {
    fn default() -> Self {
        Self {
            kinematic_m2_s: 0.01,
            boundary_m2_s: 0.0,
        }
    }
}

/// The adaptive time step (docs/methods.md section 2).
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct TimeStep {
    /// CFL factor (fraction in (0, 1]).
    pub cfl: Real,
    /// Smallest step (s).
    pub min_s: Real,
    /// Largest step (s).
    pub max_s: Real,
}

impl Default for TimeStep {
    fn default() -> Self {
        let d = sph_core::TimeStepConfig::default();
        Self {
            cfl: d.cfl,
            min_s: d.min_s,
            max_s: d.max_s,
        }
    }
}

impl Scene {
    /// Parses a scene from JSON text; `origin` names the source in errors.
    pub fn from_json(text: &str, origin: &str) -> Result<Self, SceneError> {
        let de = &mut serde_json::Deserializer::from_str(text);
        let scene: Scene = serde_path_to_error::deserialize(de).map_err(|e| parse_error(origin, e))?;
        Ok(scene)
    }

    /// Reads a scene file's text as a JSON document (to apply `--set` overrides before
    /// [`Scene::from_value`]), refusing a key written twice in one object as
    /// [`Scene::from_json`] does: a `serde_json::Value` keeps only the last of the two, so the
    /// first would be dropped without a word. The error names the object holding the key.
    pub fn document_from_json(text: &str, origin: &str) -> Result<serde_json::Value, SceneError> {
        let de = &mut serde_json::Deserializer::from_str(text);
        let read: UniqueValue = serde_path_to_error::deserialize(de).map_err(|e| parse_error(origin, e))?;
        match read.duplicate {
            None => Ok(read.value),
            Some((path, key)) => Err(SceneError::Parse {
                origin: origin.to_owned(),
                key: if path.is_empty() { ".".to_owned() } else { path },
                message: format!("duplicate field `{key}`"),
            }),
        }
    }

    /// Parses a scene from a JSON value.
    pub fn from_value(value: serde_json::Value, origin: &str) -> Result<Self, SceneError> {
        serde_path_to_error::deserialize(value).map_err(|e| parse_error(origin, e))
    }

    /// The scene as pretty JSON.
    pub fn to_json(&self) -> String {
        serde_json::to_string_pretty(self).unwrap_or_else(|e| format!("{{\"error\": \"{e}\"}}"))
    }

    /// Checks every range that serde cannot; the errors name the key path.
    pub fn validate(&self) -> Result<(), SceneError> {
        if self.version != SCENE_FORMAT_VERSION {
            return Err(SceneError::invalid(
                "version",
                self.version,
                format!("{SCENE_FORMAT_VERSION}"),
            ));
        }
        positive(
            "particle_radius_m",
            self.particle_radius_m,
            "a positive radius in metres",
        )?;
        positive(
            "rest_density_kg_m3",
            self.rest_density_kg_m3,
            "a positive density in kg/m^3",
        )?;
        representable::check_radius(self.particle_radius_m)?;
        representable::check_rest_density(self.rest_density_kg_m3, self.particle_radius_m)?;
        positive("duration_s", self.duration_s, "a positive duration in seconds")?;
        finite3("gravity_m_s2", &self.gravity_m_s2)?;
        representable::check_squared_norm("gravity_m_s2", &self.gravity_m_s2, "an acceleration in m/s^2")?;
        valid_box("domain", &self.domain.min, &self.domain.max)?;
        if !self.floor_height_m.is_finite() {
            return Err(SceneError::invalid(
                "floor_height_m",
                self.floor_height_m,
                "a finite height in metres",
            ));
        }
        if self.fluid_blocks.is_empty() {
            return Err(SceneError::invalid("fluid_blocks", "[]", "at least one fluid block"));
        }
        let domain = self.domain.aabb();
        let mut total = 0usize;
        for (i, b) in self.fluid_blocks.iter().enumerate() {
            let path = format!("fluid_blocks[{i}]");
            valid_box(&path, &b.min, &b.max)?;
            finite3(&format!("{path}.velocity_m_s"), &b.velocity_m_s)?;
            let block = Aabb::new(Vec3::from(b.min), Vec3::from(b.max));
            if !domain.contains_box(&block) {
                return Err(SceneError::invalid(
                    &path,
                    format!("{{min: {:?}, max: {:?}}}", b.min, b.max),
                    format!(
                        "a box inside the domain {{min: {:?}, max: {:?}}}",
                        self.domain.min, self.domain.max
                    ),
                ));
            }
            let count = block_particle_count(b, self.particle_radius_m);
            if count == 0 {
                return Err(SceneError::invalid(
                    &path,
                    format!("{{min: {:?}, max: {:?}}}", b.min, b.max),
                    format!(
                        "a box at least two particle spacings ({} m) wide on every axis",
                        4.0 * self.particle_radius_m
                    ),
                ));
            }
            total = total.saturating_add(count);
        }
        if total > MAX_FLUID_PARTICLES {
            return Err(SceneError::invalid(
                "particle_radius_m",
                self.particle_radius_m,
                format!("a radius giving at most {MAX_FLUID_PARTICLES} fluid particles (this one gives {total})"),
            ));
        }
        let mut boundary_estimate = 0.0f64;
        let mut largest_solid: Option<(usize, f64)> = None;
        let spacing = 2.0 * self.particle_radius_m as f64;
        for (i, s) in self.solids.iter().enumerate() {
            let path = format!("solids[{i}]");
            if !(1..=5).contains(&s.layers) {
                return Err(SceneError::invalid(format!("{path}.layers"), s.layers, "1 to 5"));
            }
            validate_shape(&format!("{path}.shape"), &s.shape)?;
            validate_motion(&format!("{path}.motion"), &s.motion)?;
            if !(s.ramp_s >= 0.0 && s.ramp_s.is_finite()) {
                return Err(SceneError::invalid(
                    format!("{path}.ramp_s"),
                    s.ramp_s,
                    "a finite, non-negative number of seconds",
                ));
            }
            if let Some(parent) = &s.parent {
                let carrier = self.solids[..i].iter().find(|c| &c.name == parent);
                match carrier {
                    None => {
                        let earlier: Vec<&str> = self.solids[..i].iter().map(|c| c.name.as_str()).collect();
                        return Err(SceneError::invalid(
                            format!("{path}.parent"),
                            format!("`{parent}`"),
                            format!("the name of an earlier solid (earlier: {})", earlier.join(", ")),
                        ));
                    }
                    Some(c) if c.parent.is_some() => {
                        return Err(SceneError::invalid(
                            format!("{path}.parent"),
                            format!("`{parent}`"),
                            "a solid that is not itself carried by another",
                        ));
                    }
                    Some(_) => {}
                }
            }
            let n = s.shape.surface_area_m2() * s.layers as f64 / (spacing * spacing);
            boundary_estimate += n;
            if largest_solid.is_none_or(|(_, m)| n > m) {
                largest_solid = Some((i, n));
            }
        }
        if boundary_estimate > MAX_BOUNDARY_PARTICLES as f64 {
            let (i, n) = largest_solid.unwrap_or((0, boundary_estimate));
            return Err(SceneError::invalid(
                "particle_radius_m",
                self.particle_radius_m,
                format!(
                    "a radius giving at most {MAX_BOUNDARY_PARTICLES} boundary particles (the solids' surfaces \
                     would take about {boundary_estimate:.3e}, `solids[{i}].shape` about {n:.3e})"
                ),
            ));
        }
        if !(self.viscosity.kinematic_m2_s >= 0.0 && self.viscosity.kinematic_m2_s.is_finite()) {
            return Err(SceneError::invalid(
                "viscosity.kinematic_m2_s",
                self.viscosity.kinematic_m2_s,
                "a non-negative viscosity in m^2/s",
            ));
        }
        if !(self.viscosity.boundary_m2_s >= 0.0 && self.viscosity.boundary_m2_s.is_finite()) {
            return Err(SceneError::invalid(
                "viscosity.boundary_m2_s",
                self.viscosity.boundary_m2_s,
                "a non-negative viscosity in m^2/s",
            ));
        }
        let r = self.particle_radius_m;
        representable::check_viscosity("viscosity.kinematic_m2_s", self.viscosity.kinematic_m2_s, r)?;
        representable::check_viscosity("viscosity.boundary_m2_s", self.viscosity.boundary_m2_s, r)?;
        for (i, b) in self.outflow.iter().enumerate() {
            valid_box(&format!("outflow[{i}]"), &b.min, &b.max)?;
        }
        for (i, e) in self.emitters.iter().enumerate() {
            finite3(&format!("emitters[{i}].center_m"), &e.center_m)?;
            e.emitter().validate(&format!("emitters[{i}]"))?;
        }
        for (name, preset) in &self.turbulence_presets {
            if preset.kind != *name {
                return Err(SceneError::invalid(
                    format!("turbulence_presets.{name}.type"),
                    format!("`{}`", preset.kind),
                    format!("`{name}`, the preset's key"),
                ));
            }
        }
        self.time_step_config().validate("time_step")?;
        representable::check_min_time_step(self.time_step.min_s)?;
        self.validate_speeds()
    }

    /// The fastest speed the scene can resolve (m/s): one kernel support (`h = 4 r`) per
    /// smallest time step `time_step.min_s`. The CFL step never goes below `min_s`, so
    /// anything faster moves farther than a whole support in one step: the fluid cannot see a
    /// solid that fast (it passes through), and a particle that fast skips its neighbours.
    pub fn resolvable_speed_m_s(&self) -> f64 {
        4.0 * self.particle_radius_m as f64 / self.time_step.min_s as f64
    }

    /// Checks that the initial fluid, the emitters and the solids' linear velocities are at
    /// most [`Scene::resolvable_speed_m_s`] (the builder checks the solids' rotations, which
    /// need the sampled particles).
    fn validate_speeds(&self) -> Result<(), SceneError> {
        let limit = self.resolvable_speed_m_s();
        let check = |key: String, shown: String, speed: f64| {
            if speed <= limit {
                Ok(())
            } else {
                Err(SceneError::invalid(
                    key,
                    format!("{shown} ({speed:.3e} m/s)"),
                    self.speed_allowed(),
                ))
            }
        };
        let norm = |v: &[Real; 3]| v.iter().map(|&c| (c as f64) * (c as f64)).sum::<f64>().sqrt();
        for (i, b) in self.fluid_blocks.iter().enumerate() {
            let v = &b.velocity_m_s;
            check(format!("fluid_blocks[{i}].velocity_m_s"), format!("{v:?}"), norm(v))?;
        }
        for (i, e) in self.emitters.iter().enumerate() {
            check(
                format!("emitters[{i}].speed_m_s"),
                e.speed_m_s.to_string(),
                e.speed_m_s as f64,
            )?;
        }
        for (i, s) in self.solids.iter().enumerate() {
            if let Motion::Translating { velocity_m_s: v } | Motion::RotatingTranslating { velocity_m_s: v, .. } =
                &s.motion
            {
                check(format!("solids[{i}].motion.velocity_m_s"), format!("{v:?}"), norm(v))?;
            }
        }
        Ok(())
    }

    /// What a speed above [`Scene::resolvable_speed_m_s`] is told is allowed.
    pub fn speed_allowed(&self) -> String {
        format!(
            "a speed of at most {:.3e} m/s, one kernel support (4 particle_radius_m) per smallest time step \
             time_step.min_s ({} s); anything faster passes through the fluid unseen (lower time_step.min_s to allow more)",
            self.resolvable_speed_m_s(),
            self.time_step.min_s
        )
    }

    /// The turbulence method to run for a model chosen by name: the scene's own when it
    /// already uses that model (with its parameters), else the scene's preset for it, else the
    /// model with its defaults.
    pub fn turbulence_for(&self, kind: &str) -> MethodSpec {
        if self.turbulence.kind == kind {
            return self.turbulence.clone();
        }
        self.turbulence_presets
            .get(kind)
            .cloned()
            .unwrap_or_else(|| MethodSpec::named(kind))
    }

    /// The number of fluid particles the blocks sample, before solids carve any out (what
    /// `sph scenes` lists and `--particles N` aims at).
    pub fn block_fluid_particles(&self) -> usize {
        self.fluid_blocks
            .iter()
            .map(|b| block_particle_count(b, self.particle_radius_m))
            .fold(0, usize::saturating_add)
    }

    /// The time-step settings in sph-core's form.
    pub fn time_step_config(&self) -> sph_core::TimeStepConfig {
        sph_core::TimeStepConfig {
            cfl: self.time_step.cfl,
            min_s: self.time_step.min_s,
            max_s: self.time_step.max_s,
            ..Default::default()
        }
    }
}

fn positive(field: &str, v: Real, allowed: &str) -> Result<(), SceneError> {
    if v > 0.0 && v.is_finite() {
        Ok(())
    } else {
        Err(SceneError::invalid(field, v, allowed))
    }
}

fn finite3(field: &str, v: &[Real; 3]) -> Result<(), SceneError> {
    if v.iter().all(|c| c.is_finite()) {
        Ok(())
    } else {
        Err(SceneError::invalid(field, format!("{v:?}"), "three finite numbers"))
    }
}

fn valid_box(path: &str, min: &[Real; 3], max: &[Real; 3]) -> Result<(), SceneError> {
    finite3(&format!("{path}.min"), min)?;
    finite3(&format!("{path}.max"), max)?;
    for k in 0..3 {
        if min[k] >= max[k] {
            return Err(SceneError::invalid(
                format!("{path}.max"),
                format!("{max:?}"),
                format!("every component greater than min {min:?}"),
            ));
        }
    }
    Ok(())
}

fn validate_shape(path: &str, shape: &Shape) -> Result<(), SceneError> {
    match shape {
        Shape::BoxContainer { min, max, .. } | Shape::Box { min, max } => valid_box(path, min, max),
        Shape::Sphere { center_m, radius_m } => {
            finite3(&format!("{path}.center_m"), center_m)?;
            positive(&format!("{path}.radius_m"), *radius_m, "a positive radius in metres")
        }
        Shape::Cylinder {
            base_center_m,
            axis,
            radius_m,
            length_m,
            ..
        } => {
            finite3(&format!("{path}.base_center_m"), base_center_m)?;
            nonzero_axis(&format!("{path}.axis"), axis)?;
            positive(&format!("{path}.radius_m"), *radius_m, "a positive radius in metres")?;
            positive(&format!("{path}.length_m"), *length_m, "a positive length in metres")
        }
        Shape::Mesh { path: file, placement } => {
            if file.trim().is_empty() {
                return Err(SceneError::invalid(
                    format!("{path}.path"),
                    "\"\"",
                    "an OBJ file path or builtin:NAME",
                ));
            }
            validate_placement(&format!("{path}.placement"), placement)
        }
        Shape::Propeller { geometry, placement } => {
            geometry.validate(&format!("{path}.geometry"))?;
            validate_placement(&format!("{path}.placement"), placement)
        }
        Shape::Boat { geometry, placement } => {
            geometry.validate(&format!("{path}.geometry"))?;
            validate_placement(&format!("{path}.placement"), placement)
        }
    }
}

fn validate_placement(path: &str, p: &Placement) -> Result<(), SceneError> {
    finite3(&format!("{path}.translation_m"), &p.translation_m)?;
    positive(&format!("{path}.scale"), p.scale, "a positive scale")?;
    let angle = p.rotation.angle_deg;
    if !angle.is_finite() {
        return Err(SceneError::invalid(
            format!("{path}.rotation.angle_deg"),
            angle,
            "a finite angle in degrees",
        ));
    }
    if angle != 0.0 {
        nonzero_axis(&format!("{path}.rotation.axis"), &p.rotation.axis)?;
    }
    Ok(())
}

fn nonzero_axis(path: &str, axis: &[Real; 3]) -> Result<(), SceneError> {
    finite3(path, axis)?;
    if Vec3::from(*axis).norm() > 0.0 {
        Ok(())
    } else {
        Err(SceneError::invalid(path, format!("{axis:?}"), "a non-zero direction"))
    }
}

fn validate_motion(path: &str, motion: &Motion) -> Result<(), SceneError> {
    let finite_speed = |p: &str, v: Real| {
        if v.is_finite() {
            Ok(())
        } else {
            Err(SceneError::invalid(p, v, "a finite angular speed in rad/s"))
        }
    };
    match motion {
        Motion::Static => Ok(()),
        Motion::Rotating {
            center_m,
            axis,
            angular_speed_rad_s,
        } => {
            finite3(&format!("{path}.center_m"), center_m)?;
            nonzero_axis(&format!("{path}.axis"), axis)?;
            finite_speed(&format!("{path}.angular_speed_rad_s"), *angular_speed_rad_s)
        }
        Motion::Translating { velocity_m_s } => finite3(&format!("{path}.velocity_m_s"), velocity_m_s),
        Motion::RotatingTranslating {
            center_m,
            axis,
            angular_speed_rad_s,
            velocity_m_s,
        } => {
            finite3(&format!("{path}.center_m"), center_m)?;
            nonzero_axis(&format!("{path}.axis"), axis)?;
            finite_speed(&format!("{path}.angular_speed_rad_s"), *angular_speed_rad_s)?;
            finite3(&format!("{path}.velocity_m_s"), velocity_m_s)
        }
    }
}
