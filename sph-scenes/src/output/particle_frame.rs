//! One frame of particles as the exporters see it: positions and named attributes, each
//! one or three 32-bit values per particle, picked by `--fields` and independent of the
//! file format that encodes them.

// Frames store 32-bit values whatever `Real` is: the casts are no-ops for f32 only.
#![allow(clippy::unnecessary_cast)]

use crate::error::SceneError;
use sph_core::{Boundary, FieldView, Fluid};

/// The values of one attribute, `components` per particle, particle-major.
#[derive(Clone, Debug, PartialEq)]
pub enum AttributeValues {
    /// 32-bit floats.
    Float(Vec<f32>),
    /// 32-bit signed integers (particle ids, body indices).
    Int(Vec<i32>),
}

/// A named per-particle attribute of a frame.
#[derive(Clone, Debug, PartialEq)]
pub struct FrameAttribute {
    /// The name every format writes (PLY splits vectors into `NAME_x`, `NAME_y`, `NAME_z`,
    /// except `velocity`, which PLY writes as `vx vy vz`).
    pub name: String,
    /// Values per particle: 1 (scalar) or 3 (vector).
    pub components: usize,
    /// The values, `components` per particle.
    pub values: AttributeValues,
}

impl FrameAttribute {
    fn float(name: &str, components: usize, values: Vec<f32>) -> Self {
        Self {
            name: name.to_owned(),
            components,
            values: AttributeValues::Float(values),
        }
    }

    fn int(name: &str, values: Vec<i32>) -> Self {
        Self {
            name: name.to_owned(),
            components: 1,
            values: AttributeValues::Int(values),
        }
    }
}

/// One frame of particles: positions (m) and attributes, every array of the same length.
#[derive(Clone, Debug, PartialEq)]
pub struct ParticleFrame {
    /// The simulated time of the frame (s).
    pub time_s: f64,
    /// Particle positions (m).
    pub positions: Vec<[f32; 3]>,
    /// Per-particle attributes, in the order the formats write them.
    pub attributes: Vec<FrameAttribute>,
}

/// The fluid's attributes that every run has, in the order they are written. Registered
/// fields (a model's `micro_rotation`, ...) follow under their own names.
pub const FLUID_BASE_FIELDS: [&str; 5] = ["velocity", "density", "vorticity", "vorticity_vector", "id"];

/// The attributes of boundary frames (`--export-boundary`).
pub const BOUNDARY_FIELDS: [&str; 3] = ["velocity", "volume", "body"];

/// Which attributes a frame carries: every one (the default) or those named by `--fields`.
#[derive(Clone, Debug, Default, PartialEq, Eq)]
pub enum FieldSelection {
    /// Every attribute the fluid (or boundary) has.
    #[default]
    All,
    /// Only these, by name (positions are always written).
    Only(Vec<String>),
}

impl FieldSelection {
    /// Parses `--fields a,b,c` (`all` for every field). The names are checked against a
    /// fluid by [`FieldSelection::check`], since registered fields depend on the model.
    pub fn parse(key: &str, value: &str) -> Result<Self, SceneError> {
        if value.trim().eq_ignore_ascii_case("all") {
            return Ok(Self::All);
        }
        let mut names: Vec<String> = Vec::new();
        for name in value.split(',').map(str::trim) {
            if name.is_empty() {
                return Err(SceneError::invalid(
                    key,
                    format!("`{value}`"),
                    "`all` or a comma-separated list of field names without empty entries",
                ));
            }
            if !names.iter().any(|n| n == name) {
                names.push(name.to_owned());
            }
        }
        Ok(Self::Only(names))
    }

    /// Every name the selection lists must be a fluid attribute of `fluid` (one of
    /// [`FLUID_BASE_FIELDS`] or a registered field); otherwise an error naming `key`, the
    /// unknown name and the known ones.
    pub fn check(&self, key: &str, fluid: &Fluid) -> Result<(), SceneError> {
        let Self::Only(names) = self else {
            return Ok(());
        };
        let known = fluid_field_names(fluid);
        for name in names {
            if !known.iter().any(|k| k == name) {
                return Err(SceneError::invalid(
                    key,
                    format!("`{name}`"),
                    format!("`all` or fields of this run: {}", known.join(", ")),
                ));
            }
        }
        Ok(())
    }

    fn wants(&self, name: &str) -> bool {
        match self {
            Self::All => true,
            Self::Only(names) => names.iter().any(|n| n == name),
        }
    }
}

/// Every fluid attribute name of `fluid`: [`FLUID_BASE_FIELDS`], then its registered fields.
pub fn fluid_field_names(fluid: &Fluid) -> Vec<String> {
    let mut names: Vec<String> = FLUID_BASE_FIELDS.iter().map(|s| (*s).to_owned()).collect();
    names.extend(fluid.fields.named().iter().map(|f| f.name.to_owned()));
    names
}

fn flatten(v: impl Iterator<Item = [f32; 3]>) -> Vec<f32> {
    v.flat_map(|a| a.into_iter()).collect()
}

impl ParticleFrame {
    /// The fluid's frame at `time_s`: positions, then the selected attributes in the order
    /// of [`FLUID_BASE_FIELDS`] and then the registered fields (velocity m/s, density
    /// kg/m^3, vorticity `|curl v|` and `curl v` in 1/s, the particle id).
    pub fn of_fluid(fluid: &Fluid, time_s: f64, selection: &FieldSelection) -> Self {
        let n = fluid.len();
        let vec3 = |v: &sph_core::Vec3| [v.x as f32, v.y as f32, v.z as f32];
        let mut attributes = Vec::new();
        if selection.wants("velocity") {
            attributes.push(FrameAttribute::float(
                "velocity",
                3,
                flatten(fluid.velocities.iter().map(vec3)),
            ));
        }
        if selection.wants("density") {
            let d = fluid.densities.iter().map(|d| *d as f32).collect();
            attributes.push(FrameAttribute::float("density", 1, d));
        }
        if selection.wants("vorticity") {
            let w = fluid.vorticity.iter().map(|w| w.norm() as f32).collect();
            attributes.push(FrameAttribute::float("vorticity", 1, w));
        }
        if selection.wants("vorticity_vector") {
            attributes.push(FrameAttribute::float(
                "vorticity_vector",
                3,
                flatten(fluid.vorticity.iter().map(vec3)),
            ));
        }
        if selection.wants("id") {
            // Ids count particles from 0 and stay far below 2^31.
            let ids = fluid.ids.iter().map(|&i| i as i32).collect();
            attributes.push(FrameAttribute::int("id", ids));
        }
        for f in fluid.fields.named() {
            if !selection.wants(f.name) {
                continue;
            }
            attributes.push(match f.data {
                FieldView::Scalar(s) => FrameAttribute::float(f.name, 1, s.iter().map(|v| *v as f32).collect()),
                FieldView::Vector(s) => FrameAttribute::float(f.name, 3, flatten(s.iter().map(vec3))),
            });
        }
        debug_assert!(attributes.iter().all(|a| match &a.values {
            AttributeValues::Float(v) => v.len() == n * a.components,
            AttributeValues::Int(v) => v.len() == n * a.components,
        }));
        Self {
            time_s,
            positions: fluid.positions.iter().map(vec3).collect(),
            attributes,
        }
    }

    /// The boundary particles' frame at `time_s`: positions, velocity (m/s), the Akinci
    /// volume (m^3) and the index of the body each belongs to (in the scene's order), so that
    /// a moving propeller or boat can be shown apart from the tank.
    pub fn of_boundary(boundary: &Boundary, time_s: f64) -> Self {
        let vec3 = |v: &sph_core::Vec3| [v.x as f32, v.y as f32, v.z as f32];
        let mut body = vec![0i32; boundary.len()];
        for (b, next) in boundary.bodies.iter().enumerate() {
            let end = (next.start + next.rest_positions.len()).min(body.len());
            for slot in &mut body[next.start.min(end)..end] {
                *slot = b as i32;
            }
        }
        Self {
            time_s,
            positions: boundary.positions.iter().map(vec3).collect(),
            attributes: vec![
                FrameAttribute::float("velocity", 3, flatten(boundary.velocities.iter().map(vec3))),
                FrameAttribute::float("volume", 1, boundary.volumes.iter().map(|v| *v as f32).collect()),
                FrameAttribute::int("body", body),
            ],
        }
    }

    /// The number of particles.
    pub fn len(&self) -> usize {
        self.positions.len()
    }

    /// Whether the frame holds no particle.
    pub fn is_empty(&self) -> bool {
        self.positions.is_empty()
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use sph_core::Vec3;

    fn fluid() -> Fluid {
        let mut f = Fluid::new(0.01, 1000.0);
        let w = f.register_vector_field("micro_rotation").unwrap();
        f.push(Vec3::new(1.0, 2.0, 3.0), Vec3::new(-1.0, 0.0, 0.5));
        f.push(Vec3::zeros(), Vec3::zeros());
        f.vorticity[0] = Vec3::new(0.0, 3.0, 4.0);
        f.fields.vector_mut(w)[1] = Vec3::new(7.0, 8.0, 9.0);
        f
    }

    #[test]
    fn every_field_by_default_in_order_with_values() {
        let frame = ParticleFrame::of_fluid(&fluid(), 0.5, &FieldSelection::All);
        let names: Vec<&str> = frame.attributes.iter().map(|a| a.name.as_str()).collect();
        assert_eq!(
            names,
            [
                "velocity",
                "density",
                "vorticity",
                "vorticity_vector",
                "id",
                "micro_rotation"
            ]
        );
        assert_eq!(frame.positions[0], [1.0, 2.0, 3.0]);
        assert_eq!(frame.attributes[2].values, AttributeValues::Float(vec![5.0, 0.0]));
        assert_eq!(frame.attributes[4].values, AttributeValues::Int(vec![0, 1]));
        assert_eq!(
            frame.attributes[5].values,
            AttributeValues::Float(vec![0.0, 0.0, 0.0, 7.0, 8.0, 9.0])
        );
    }

    #[test]
    fn a_selection_keeps_only_its_fields_and_unknown_names_are_refused() {
        let f = fluid();
        let sel = FieldSelection::parse("--fields", "micro_rotation, density").unwrap();
        sel.check("--fields", &f).unwrap();
        let frame = ParticleFrame::of_fluid(&f, 0.0, &sel);
        let names: Vec<&str> = frame.attributes.iter().map(|a| a.name.as_str()).collect();
        assert_eq!(names, ["density", "micro_rotation"]);
        let e = FieldSelection::parse("--fields", "pressure")
            .unwrap()
            .check("--fields", &f)
            .unwrap_err()
            .to_string();
        assert!(
            e.contains("--fields") && e.contains("pressure") && e.contains("micro_rotation"),
            "{e}"
        );
        assert!(FieldSelection::parse("--fields", "density,,id").is_err());
        assert_eq!(FieldSelection::parse("--fields", "ALL").unwrap(), FieldSelection::All);
    }
}
