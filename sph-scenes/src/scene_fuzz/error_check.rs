//! What a good error is: the checks the harness applies to every rejection and every
//! `SimError` a run stops with.

use crate::error::SceneError;
use serde_json::Value;
use sph_core::SimError;

/// The top-level keys of a scene file, which every key path an error names starts with
/// (checked against the serialised [`Scene`](crate::scene::Scene) by a test).
pub const SCENE_KEYS: &[&str] = &[
    "version",
    "name",
    "particle_radius_m",
    "rest_density_kg_m3",
    "gravity_m_s2",
    "duration_s",
    "domain",
    "floor_height_m",
    "fluid_blocks",
    "solids",
    "pressure",
    "turbulence",
    "viscosity",
    "time_step",
    "seed",
    "outflow",
    "emitters",
    "turbulence_presets",
];

/// Why a rejection's error is not good enough, or `None` when it is. A good rejection is an
/// input error ([`SceneError::is_input_error`]) whose message is one non-empty line and
/// names a key path in backticks:
///
/// - a parse error ([`SceneError::Parse`]) names the path where serde stopped, `.` for the
///   document itself (then with the line and column, or the missing or unknown field in
///   backticks); the path holds no `?` (a segment serde lost);
/// - an out-of-range value ([`SceneError::Invalid`]), an unknown method
///   ([`SceneError::UnknownMethod`]) and a configuration the simulation refused
///   ([`SimError::InvalidConfig`]) name a path whose first segment is a scene key
///   ([`SCENE_KEYS`]): a path of the code's own (`fluid.positions[3]`, `spacing_m`) would tell
///   the user nothing.
///
/// Errors without a key (files, output, overrides, a failed run) are never good rejections of
/// a scene's text.
pub fn rejection_problem(err: &SceneError) -> Option<String> {
    let text = err.to_string();
    if let Some(problem) = line_problem(&text) {
        return Some(problem);
    }
    if !err.is_input_error() {
        return Some("not an input error".into());
    }
    let (key, synthesized) = match err {
        SceneError::Parse { key, message, .. } => {
            if key == "." && !(message.contains(" at line ") || message.contains('`')) {
                return Some("a document-level parse error with neither a position nor a field name".into());
            }
            (key.as_str(), false)
        }
        SceneError::Invalid { field, .. } | SceneError::UnknownMethod { field, .. } => (field.as_str(), true),
        SceneError::Simulation(SimError::InvalidConfig { field, .. }) => (field.as_str(), true),
        other => return Some(format!("an error without a key ({})", variant_name(other))),
    };
    if key.is_empty() {
        return Some("an empty key path".into());
    }
    // As the message shows it (control characters escaped).
    let shown = crate::error::one_line(key);
    if !text.contains(&format!("`{shown}`")) {
        return Some(format!("the message does not show the key `{key}`"));
    }
    if key.split('.').any(|segment| segment == "?") {
        return Some(format!("the key path `{key}` has a segment serde lost (`?`)"));
    }
    if synthesized && key != "." {
        let root = key.split(['.', '[']).next().unwrap_or_default();
        if !SCENE_KEYS.contains(&root) {
            return Some(format!("the key path `{key}` is not a scene key"));
        }
    }
    None
}

/// Why a parse error of `text` names the wrong key, or `None` when it names the right one
/// (or the text is not JSON, or the key path does not resolve in it). The key path must lead
/// to the value the message is about:
///
/// - `invalid type: T` or `invalid value: T`: a value of JSON type T;
/// - `unknown field \`f\``: the field itself (the path ends in `f`);
/// - `missing field \`f\``: an object without `f`; `duplicate field \`f\``: one with it;
/// - `unknown variant \`v\``: the string `v`, or an object whose one key is `v` (serde reads an
///   object as an externally tagged enum).
///
/// serde's internally tagged enums and flattened structs lose the path inside them; their
/// errors would name the enclosing object, and this check tells. A text with a key written
/// twice is not checked (its document holds only one of the two values).
pub fn misplaced_key_problem(err: &SceneError, text: &str) -> Option<String> {
    let SceneError::Parse { key, message, .. } = err else {
        return None;
    };
    // With a key written twice the document holds only one of its values: nothing to check.
    let read: crate::scene::UniqueValue = serde_json::from_str(text).ok()?;
    if read.duplicate.is_some() {
        return None;
    }
    let doc = read.value;
    let node = resolve(&doc, key)?;
    let kind = json_kind(node);
    // The name a message quotes after `prefix`: the text up to one of its backticks (a name
    // may hold backticks itself, so every cut is a candidate).
    let quoted = |prefix: &str| -> Option<Vec<String>> {
        let rest = message.strip_prefix(prefix)?;
        Some(rest.match_indices('`').map(|(i, _)| rest[..i].to_owned()).collect())
    };
    let wrong = |what: String| Some(format!("`{key}` is {kind}, but {what}"));
    let first = |names: &[String]| names.first().cloned().unwrap_or_default();
    if let Some(found) = message
        .strip_prefix("invalid type: ")
        .or_else(|| message.strip_prefix("invalid value: "))
    {
        let about = [
            ("boolean", "a boolean"),
            ("integer", "a number"),
            ("floating point", "a number"),
            ("string", "a string"),
            ("unit value", "null"),
            ("null", "null"),
            ("sequence", "an array"),
            ("map", "an object"),
        ]
        .iter()
        .find(|(prefix, _)| found.starts_with(prefix))
        .map(|(_, k)| *k)?;
        if about != kind {
            return wrong(format!("the message is about {about}"));
        }
    } else if let Some(names) = quoted("unknown field `") {
        if !names.iter().any(|f| key.ends_with(f.as_str())) {
            return wrong(format!("the unknown field is `{}`", first(&names)));
        }
    } else if let Some(names) = quoted("missing field `") {
        if !node.is_object() || names.iter().all(|f| node.get(f).is_some()) {
            return wrong(format!("the missing field is `{}`", first(&names)));
        }
    } else if let Some(names) = quoted("duplicate field `") {
        if names.iter().all(|f| node.get(f).is_none()) {
            return wrong(format!("the duplicate field is `{}`", first(&names)));
        }
    } else if let Some(names) = quoted("unknown variant `") {
        // A plain enum takes a string, or an object `{VARIANT: ...}` (serde's external tag).
        let named = |v: &String| {
            node.as_str() == Some(v.as_str()) || node.as_object().is_some_and(|m| m.len() == 1 && m.contains_key(v))
        };
        if !names.iter().any(named) {
            return wrong(format!("the unknown variant is `{}`", first(&names)));
        }
    }
    None
}

/// The node at a key path (`a.b[0].c`, `.` the document), if the path is unambiguous.
fn resolve<'a>(doc: &'a Value, key: &str) -> Option<&'a Value> {
    if key == "." {
        return Some(doc);
    }
    let mut node = doc;
    for part in key.split('.') {
        let (name, indices) = match part.find('[') {
            Some(i) => (&part[..i], &part[i..]),
            None => (part, ""),
        };
        if !name.is_empty() {
            node = node.as_object()?.get(name)?;
        }
        for index in indices.split('[').filter(|s| !s.is_empty()) {
            let i: usize = index.strip_suffix(']')?.parse().ok()?;
            node = node.as_array()?.get(i)?;
        }
    }
    Some(node)
}

fn json_kind(v: &Value) -> &'static str {
    match v {
        Value::Null => "null",
        Value::Bool(_) => "a boolean",
        Value::Number(_) => "a number",
        Value::String(_) => "a string",
        Value::Array(_) => "an array",
        Value::Object(_) => "an object",
    }
}

/// Why the error a run stopped with is not good enough (not one non-empty line), or `None`.
pub fn sim_error_problem(err: &SimError) -> Option<String> {
    line_problem(&err.to_string())
}

fn line_problem(text: &str) -> Option<String> {
    if text.trim().is_empty() {
        Some("an empty message".into())
    } else if text.contains(['\n', '\r']) {
        Some(format!("{} lines", text.lines().count()))
    } else {
        None
    }
}

fn variant_name(err: &SceneError) -> String {
    // The variant's name from its Debug form (`Io { .. }`, `Simulation(..)`).
    let debug = format!("{err:?}");
    debug
        .split(|c: char| !c.is_alphanumeric())
        .next()
        .unwrap_or_default()
        .to_owned()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_scene_keys_are_the_serialised_scenes_keys() {
        let mut scene = crate::builtin::streaming_ball(0.05);
        scene.emitters.push(crate::scene::EmitterSpec {
            center_m: [0.0; 3],
            normal: [1.0, 0.0, 0.0],
            extent_m: [0.1, 0.1],
            speed_m_s: 1.0,
            start_s: 0.0,
            end_s: None,
            spacing_m: None,
        });
        let value = serde_json::to_value(&scene).unwrap();
        let mut keys: Vec<&str> = value.as_object().unwrap().keys().map(String::as_str).collect();
        let mut expected = SCENE_KEYS.to_vec();
        keys.sort_unstable();
        expected.sort_unstable();
        assert_eq!(keys, expected);
    }

    #[test]
    fn good_and_bad_errors_are_told_apart() {
        let good = SceneError::invalid("solids[0].shape.radius_m", -1, "a positive radius");
        assert_eq!(rejection_problem(&good), None);
        let parse = crate::scene::Scene::from_json("{\"version\": 1,", "x").unwrap_err();
        assert_eq!(rejection_problem(&parse), None, "{parse}");
        // The scene errors escape newlines; a simulation error passed through might not.
        let escaped = SceneError::invalid("particle_radius_m", -1, "positive\nreally");
        assert_eq!(rejection_problem(&escaped), None, "{escaped}");
        let multi = SceneError::Simulation(SimError::invalid("time_step.cfl", 2, "at most 1\nreally"));
        assert!(rejection_problem(&multi).unwrap().contains("lines"));
        let code_key = SceneError::Simulation(SimError::invalid("fluid.positions[3]", "[NaN]", "finite"));
        assert!(rejection_problem(&code_key).unwrap().contains("not a scene key"));
        let empty = SceneError::invalid("", 1, "x");
        assert!(rejection_problem(&empty).is_some());
        let lost = SceneError::Parse {
            origin: "x".into(),
            key: "pressure.?".into(),
            message: "invalid type".into(),
        };
        assert!(rejection_problem(&lost).unwrap().contains("lost"));
        let run = SceneError::Simulation(SimError::SolverLimit {
            solver: "dfsph",
            stage: "density",
            iterations: 1,
            error_percent: 1.0,
            tolerance_percent: 0.1,
            step: 1,
        });
        assert!(rejection_problem(&run).is_some());
    }

    #[test]
    fn a_parse_error_must_name_the_key_of_the_wrong_value() {
        let text = r#"{"a": {"b": [1, "x"]}, "c": 2}"#;
        let err = |key: &str, message: &str| SceneError::Parse {
            origin: "t".into(),
            key: key.into(),
            message: message.into(),
        };
        let right = err("a.b[1]", "invalid type: string \"x\", expected f32 at line 1 column 9");
        assert_eq!(misplaced_key_problem(&right, text), None);
        let enclosing = err("a", "invalid type: string \"x\", expected f32");
        assert!(
            misplaced_key_problem(&enclosing, text)
                .unwrap()
                .contains("about a string")
        );
        assert_eq!(
            misplaced_key_problem(&err("c", "unknown field `c`, expected `a`"), text),
            None
        );
        assert!(misplaced_key_problem(&err("a", "unknown field `c`, expected `b`"), text).is_some());
        assert_eq!(misplaced_key_problem(&err("a", "missing field `z`"), text), None);
        assert!(misplaced_key_problem(&err("a", "missing field `b`"), text).is_some());
        assert!(misplaced_key_problem(&err("a", "unknown variant `x`"), text).is_some());
        assert_eq!(misplaced_key_problem(&err("a", "unknown variant `b`"), text), None);
        assert_eq!(
            misplaced_key_problem(&err("a.b[1]", "unknown variant `x`, expected `y`"), text),
            None
        );
        // Text that is not JSON, or a path that does not resolve: nothing to say.
        assert_eq!(misplaced_key_problem(&enclosing, "{"), None);
        assert_eq!(misplaced_key_problem(&err("q.r", "invalid type: map"), text), None);
    }
}
