//! Deserialising the scene's string-tagged objects (`{"type": "sphere", ...}`: a solid's
//! shape and motion, a method) so that an error inside one names its key.
//!
//! serde's internally tagged enums (and flattened structs) buffer the object and deserialise
//! its fields from the buffer, where the path tracking of `serde_path_to_error` cannot follow:
//! a wrong `radius_m` was reported at `solids[0].shape`. Here the object is read into a JSON
//! value (refusing duplicate keys at any depth, as the derived structs do), its `type` picks
//! the variant, and the other keys are deserialised with their own path. An error inside
//! carries that inner path in its message, marked by [`INNER_KEY_MARK`]; the scene loader's
//! `parse_error` moves it into the key path (`solids[0].shape.radius_m`).

use super::{BoxFace, MethodSpec, Motion, Placement, Shape};
use serde::Deserialize;
use serde::de::{self, DeserializeOwned, Deserializer, MapAccess, SeqAccess, Visitor};
use serde_json::{Map, Value};
use sph_core::Real;
use std::fmt;

/// Marks an error message that carries a key path inside the object being deserialised:
/// `"\u{1}PATH\u{1}MESSAGE"`.
pub(crate) const INNER_KEY_MARK: char = '\u{1}';

/// Splits a message made with [`INNER_KEY_MARK`] into the inner key path and the message.
pub(crate) fn split_inner_key(message: &str) -> Option<(&str, &str)> {
    let rest = message.strip_prefix(INNER_KEY_MARK)?;
    rest.split_once(INNER_KEY_MARK)
}

fn inner_error<E: de::Error>(path: &str, message: impl fmt::Display) -> E {
    E::custom(format_args!("{INNER_KEY_MARK}{path}{INNER_KEY_MARK}{message}"))
}

/// A JSON value read with the first duplicate key found at any depth, as the path of the
/// object holding it (`""` for the top object) and the key.
#[derive(Debug)]
pub(crate) struct UniqueValue {
    pub(crate) value: Value,
    pub(crate) duplicate: Option<(String, String)>,
}

/// `key` (a map key, or an index `[i]`) followed by the inner path `inner` (`""`: none).
fn join(key: &str, inner: &str) -> String {
    let key = if key.starts_with('[') {
        key.into()
    } else {
        crate::error::key_segment(key)
    };
    match inner {
        "" => key.into_owned(),
        i if i.starts_with('[') => format!("{key}{i}"),
        i => format!("{key}.{i}"),
    }
}

impl<'de> Deserialize<'de> for UniqueValue {
    fn deserialize<D: Deserializer<'de>>(d: D) -> Result<Self, D::Error> {
        d.deserialize_any(UniqueVisitor)
    }
}

struct UniqueVisitor;

impl UniqueVisitor {
    fn plain(value: Value) -> UniqueValue {
        UniqueValue { value, duplicate: None }
    }
}

impl<'de> Visitor<'de> for UniqueVisitor {
    type Value = UniqueValue;

    fn expecting(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str("any JSON value")
    }

    fn visit_bool<E>(self, v: bool) -> Result<UniqueValue, E> {
        Ok(Self::plain(Value::Bool(v)))
    }

    fn visit_i64<E>(self, v: i64) -> Result<UniqueValue, E> {
        Ok(Self::plain(Value::from(v)))
    }

    fn visit_u64<E>(self, v: u64) -> Result<UniqueValue, E> {
        Ok(Self::plain(Value::from(v)))
    }

    fn visit_f64<E>(self, v: f64) -> Result<UniqueValue, E> {
        Ok(Self::plain(Value::from(v)))
    }

    fn visit_str<E>(self, v: &str) -> Result<UniqueValue, E> {
        Ok(Self::plain(Value::String(v.to_owned())))
    }

    fn visit_string<E>(self, v: String) -> Result<UniqueValue, E> {
        Ok(Self::plain(Value::String(v)))
    }

    fn visit_unit<E>(self) -> Result<UniqueValue, E> {
        Ok(Self::plain(Value::Null))
    }

    fn visit_none<E>(self) -> Result<UniqueValue, E> {
        Ok(Self::plain(Value::Null))
    }

    fn visit_some<D: Deserializer<'de>>(self, d: D) -> Result<UniqueValue, D::Error> {
        UniqueValue::deserialize(d)
    }

    fn visit_seq<A: SeqAccess<'de>>(self, mut seq: A) -> Result<UniqueValue, A::Error> {
        let mut items = Vec::new();
        let mut duplicate = None;
        while let Some(item) = seq.next_element::<UniqueValue>()? {
            if duplicate.is_none() {
                duplicate = item
                    .duplicate
                    .map(|(path, key)| (join(&format!("[{}]", items.len()), &path), key));
            }
            items.push(item.value);
        }
        Ok(UniqueValue {
            value: Value::Array(items),
            duplicate,
        })
    }

    fn visit_map<A: MapAccess<'de>>(self, mut access: A) -> Result<UniqueValue, A::Error> {
        let mut map = Map::new();
        let mut duplicate = None;
        while let Some(key) = access.next_key::<String>()? {
            let item = access.next_value::<UniqueValue>()?;
            if duplicate.is_none() {
                if map.contains_key(&key) {
                    duplicate = Some((String::new(), key.clone()));
                } else if let Some((path, k)) = item.duplicate {
                    duplicate = Some((join(&key, &path), k));
                }
            }
            map.insert(key, item.value);
        }
        Ok(UniqueValue {
            value: Value::Object(map),
            duplicate,
        })
    }
}

/// The keys of a tagged object: `type` (the variant) and the rest. `what` names the object in
/// errors. A duplicate key at any depth is an error at the object holding it, as for the
/// derived structs.
fn tagged_object<'de, D: Deserializer<'de>>(
    d: D,
    what: &'static str,
    variants: &'static [&'static str],
) -> Result<(String, Map<String, Value>), D::Error> {
    let read = UniqueValue::deserialize(d)?;
    if let Some((path, key)) = read.duplicate {
        let message = format_args!("duplicate field `{key}`");
        return Err(if path.is_empty() {
            de::Error::custom(message)
        } else {
            inner_error(&path, message)
        });
    }
    let mut map = match read.value {
        Value::Object(map) => map,
        other => {
            let e: serde_json::Error = de::Error::invalid_type(unexpected(&other), &what);
            return Err(de::Error::custom(e));
        }
    };
    let tag = match map.remove("type") {
        None => return Err(de::Error::missing_field("type")),
        Some(tag) => serde_json::from_value::<String>(tag).map_err(|e| inner_error::<D::Error>("type", e))?,
    };
    if !variants.is_empty() && !variants.contains(&tag.as_str()) {
        let e: serde_json::Error = de::Error::unknown_variant(&tag, variants);
        return Err(inner_error("type", e));
    }
    Ok((tag, map))
}

fn unexpected(v: &Value) -> de::Unexpected<'_> {
    match v {
        Value::Null => de::Unexpected::Unit,
        Value::Bool(b) => de::Unexpected::Bool(*b),
        Value::Number(n) => match (n.as_u64(), n.as_i64()) {
            (Some(u), _) => de::Unexpected::Unsigned(u),
            (None, Some(i)) => de::Unexpected::Signed(i),
            _ => de::Unexpected::Float(n.as_f64().unwrap_or(f64::NAN)),
        },
        Value::String(s) => de::Unexpected::Str(s),
        Value::Array(_) => de::Unexpected::Seq,
        Value::Object(_) => de::Unexpected::Map,
    }
}

/// A variant's fields from the object's other keys, errors naming the key inside (or the
/// object itself for a missing field).
fn fields<T: DeserializeOwned, E: de::Error>(map: Map<String, Value>) -> Result<T, E> {
    serde_path_to_error::deserialize(Value::Object(map)).map_err(|e| {
        let path = crate::error::key_path(e.path());
        let message = e.into_inner();
        if path == "." {
            E::custom(message)
        } else {
            inner_error(&path, message)
        }
    })
}

fn default_true() -> bool {
    true
}

/// The fields of [`Shape::BoxContainer`].
#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct BoxContainerFields {
    min: [Real; 3],
    max: [Real; 3],
    #[serde(default)]
    open_top: bool,
    #[serde(default)]
    open_faces: Vec<BoxFace>,
    #[serde(default)]
    free_slip_faces: Vec<BoxFace>,
}

/// The fields of [`Shape::Box`].
#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct BoxFields {
    min: [Real; 3],
    max: [Real; 3],
}

/// The fields of [`Shape::Sphere`].
#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct SphereFields {
    center_m: [Real; 3],
    radius_m: Real,
}

/// The fields of [`Shape::Cylinder`].
#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct CylinderFields {
    base_center_m: [Real; 3],
    axis: [Real; 3],
    radius_m: Real,
    length_m: Real,
    #[serde(default = "default_true")]
    caps: bool,
}

/// The fields of [`Shape::Mesh`].
#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct MeshFields {
    path: String,
    #[serde(default)]
    placement: Placement,
}

/// The fields of [`Shape::Propeller`] and [`Shape::Boat`].
#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct ProceduralFields<G: Default> {
    #[serde(default)]
    geometry: G,
    #[serde(default)]
    placement: Placement,
}

const SHAPES: &[&str] = &[
    "box_container",
    "box",
    "sphere",
    "cylinder",
    "mesh",
    "propeller",
    "boat",
];

impl<'de> Deserialize<'de> for Shape {
    fn deserialize<D: Deserializer<'de>>(d: D) -> Result<Self, D::Error> {
        let (tag, map) = tagged_object(d, "a shape: an object with a `type`", SHAPES)?;
        Ok(match tag.as_str() {
            "box_container" => {
                let f: BoxContainerFields = fields(map)?;
                Shape::BoxContainer {
                    min: f.min,
                    max: f.max,
                    open_top: f.open_top,
                    open_faces: f.open_faces,
                    free_slip_faces: f.free_slip_faces,
                }
            }
            "box" => {
                let f: BoxFields = fields(map)?;
                Shape::Box { min: f.min, max: f.max }
            }
            "sphere" => {
                let f: SphereFields = fields(map)?;
                Shape::Sphere {
                    center_m: f.center_m,
                    radius_m: f.radius_m,
                }
            }
            "cylinder" => {
                let f: CylinderFields = fields(map)?;
                Shape::Cylinder {
                    base_center_m: f.base_center_m,
                    axis: f.axis,
                    radius_m: f.radius_m,
                    length_m: f.length_m,
                    caps: f.caps,
                }
            }
            "mesh" => {
                let f: MeshFields = fields(map)?;
                Shape::Mesh {
                    path: f.path,
                    placement: f.placement,
                }
            }
            "propeller" => {
                let f: ProceduralFields<sph_boundary::PropellerParams> = fields(map)?;
                Shape::Propeller {
                    geometry: f.geometry,
                    placement: f.placement,
                }
            }
            _ => {
                let f: ProceduralFields<sph_boundary::HullParams> = fields(map)?;
                Shape::Boat {
                    geometry: f.geometry,
                    placement: f.placement,
                }
            }
        })
    }
}

/// No fields (the `static` motion).
#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct NoFields {}

/// The fields of [`Motion::Rotating`].
#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct RotatingFields {
    center_m: [Real; 3],
    axis: [Real; 3],
    angular_speed_rad_s: Real,
}

/// The fields of [`Motion::Translating`].
#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct TranslatingFields {
    velocity_m_s: [Real; 3],
}

/// The fields of [`Motion::RotatingTranslating`].
#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct RotatingTranslatingFields {
    center_m: [Real; 3],
    axis: [Real; 3],
    angular_speed_rad_s: Real,
    velocity_m_s: [Real; 3],
}

const MOTIONS: &[&str] = &["static", "rotating", "translating", "rotating_translating"];

impl<'de> Deserialize<'de> for Motion {
    fn deserialize<D: Deserializer<'de>>(d: D) -> Result<Self, D::Error> {
        let (tag, map) = tagged_object(d, "a motion: an object with a `type`", MOTIONS)?;
        Ok(match tag.as_str() {
            "static" => {
                let NoFields {} = fields(map)?;
                Motion::Static
            }
            "rotating" => {
                let f: RotatingFields = fields(map)?;
                Motion::Rotating {
                    center_m: f.center_m,
                    axis: f.axis,
                    angular_speed_rad_s: f.angular_speed_rad_s,
                }
            }
            "translating" => {
                let f: TranslatingFields = fields(map)?;
                Motion::Translating {
                    velocity_m_s: f.velocity_m_s,
                }
            }
            _ => {
                let f: RotatingTranslatingFields = fields(map)?;
                Motion::RotatingTranslating {
                    center_m: f.center_m,
                    axis: f.axis,
                    angular_speed_rad_s: f.angular_speed_rad_s,
                    velocity_m_s: f.velocity_m_s,
                }
            }
        })
    }
}

impl<'de> Deserialize<'de> for MethodSpec {
    /// `{"type": NAME, ...parameters}`: any name (the registry checks it), the parameters as
    /// they are (the method's parameter type checks them).
    fn deserialize<D: Deserializer<'de>>(d: D) -> Result<Self, D::Error> {
        let (kind, params) = tagged_object(d, "a method: an object with a `type`", &[])?;
        Ok(MethodSpec { kind, params })
    }
}

#[cfg(test)]
mod tests {
    use crate::scene::Scene;

    fn error_of(patch: impl Fn(&mut serde_json::Value)) -> String {
        let mut v = serde_json::to_value(crate::builtin::builtin_scene("hydrostatic").unwrap()).unwrap();
        patch(&mut v);
        Scene::from_json(&v.to_string(), "t.json").unwrap_err().to_string()
    }

    /// Every built-in scene's shapes, motions and methods read back as they were written.
    #[test]
    fn tagged_objects_round_trip() {
        for name in crate::builtin::BUILTIN_SCENES {
            let scene = crate::builtin::builtin_scene(name).unwrap();
            let back = Scene::from_json(&scene.to_json(), name).unwrap();
            assert_eq!(back, scene, "{name}");
        }
    }

    /// Errors inside a shape, a motion or a method name the key inside it.
    #[test]
    fn errors_inside_tagged_objects_name_the_key() {
        let e = error_of(|v| v["solids"][0]["shape"]["min"] = "x".into());
        assert!(e.contains("`solids[0].shape.min`") && e.contains("line"), "{e}");
        let e = error_of(|v| v["solids"][0]["shape"]["free_slip_faces"] = serde_json::json!(["z_min", "sideways"]));
        assert!(
            e.contains("`solids[0].shape.free_slip_faces[1]`") && e.contains("z_max"),
            "{e}"
        );
        let e = error_of(|v| v["solids"][0]["shape"]["colour"] = 1.into());
        assert!(e.contains("`solids[0].shape.colour`: unknown field `colour`"), "{e}");
        let e = error_of(|v| v["solids"][0]["motion"] = serde_json::json!({"type": "wobbling"}));
        assert!(e.contains("`solids[0].motion.type`: unknown variant `wobbling`"), "{e}");
        let e = error_of(|v| v["solids"][0]["motion"] = serde_json::json!({"type": "rotating", "axis": [0, 1, 0]}));
        assert!(e.contains("`solids[0].motion`: missing field `center_m`"), "{e}");
        let e = error_of(|v| v["solids"][0]["shape"] = serde_json::json!({"min": [0, 0, 0]}));
        assert!(e.contains("`solids[0].shape`: missing field `type`"), "{e}");
        let e = error_of(|v| v["pressure"] = serde_json::json!({"type": 3}));
        assert!(
            e.contains("`pressure.type`: invalid type: integer `3`, expected a string"),
            "{e}"
        );
        let e = error_of(|v| v["solids"][0]["shape"] = serde_json::json!([1]));
        assert!(e.contains("`solids[0].shape`: invalid type: sequence"), "{e}");
    }

    /// A document read for overrides refuses a key written twice, naming the object.
    #[test]
    fn a_document_with_a_key_written_twice_is_refused() {
        let e = Scene::document_from_json(r#"{"a": {"b": [{"c": 1, "c": 2}]}}"#, "t").unwrap_err();
        assert_eq!(e.to_string(), "t: at `a.b[0]`: duplicate field `c`");
        let e = Scene::document_from_json(r#"{"a": 1, "a": 2}"#, "t").unwrap_err();
        assert!(e.to_string().contains("at `.`: duplicate field `a`"), "{e}");
        let v = Scene::document_from_json(r#"{"a": [1, {"b": null}]}"#, "t").unwrap();
        assert_eq!(v, serde_json::json!({"a": [1, {"b": null}]}));
    }

    /// A key written twice is refused inside tagged objects too, at the object holding it.
    #[test]
    fn duplicate_keys_are_refused_at_any_depth() {
        let scene = crate::builtin::builtin_scene("hydrostatic").unwrap().to_json();
        let twice = scene.replacen("\"open_top\": true", "\"open_top\": true, \"open_top\": false", 1);
        let e = Scene::from_json(&twice, "t").unwrap_err().to_string();
        assert!(e.contains("`solids[0].shape`: duplicate field `open_top`"), "{e}");
        let twice = scene.replacen("\"type\": \"dfsph\"", "\"type\": \"dfsph\", \"type\": \"iisph\"", 1);
        let e = Scene::from_json(&twice, "t").unwrap_err().to_string();
        assert!(e.contains("`pressure`: duplicate field `type`"), "{e}");
    }
}
