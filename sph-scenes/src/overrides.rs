//! `--set PATH=JSON`: override one scene key by its dotted path; array elements by index
//! (`fluid_blocks.0.velocity_m_s=[1,0,0]`). A value that is not JSON is taken as a string
//! (`pressure.type=iisph`).

use crate::error::SceneError;
use serde_json::Value;

/// Applies one `PATH=JSON` override to a scene document.
pub fn apply_override(doc: &mut Value, spec: &str) -> Result<(), SceneError> {
    let err = |message: String| SceneError::Override {
        spec: spec.to_owned(),
        message,
    };
    let (path, raw) = spec.split_once('=').ok_or_else(|| err("expected PATH=JSON".into()))?;
    if path.is_empty() {
        return Err(err("the path is empty".into()));
    }
    let value: Value = serde_json::from_str(raw).unwrap_or_else(|_| Value::String(raw.to_owned()));
    let keys: Vec<&str> = path.split('.').collect();
    let mut node = doc;
    for (depth, key) in keys.iter().enumerate() {
        let last = depth + 1 == keys.len();
        let here = keys[..=depth].join(".");
        node = match node {
            Value::Object(map) => {
                if last {
                    map.insert((*key).to_owned(), value);
                    return Ok(());
                }
                map.entry((*key).to_owned())
                    .or_insert_with(|| Value::Object(Default::default()))
            }
            Value::Array(items) => {
                let index: usize = key
                    .parse()
                    .map_err(|_| err(format!("`{here}`: `{key}` is not an index into an array")))?;
                let len = items.len();
                let slot = items.get_mut(index).ok_or_else(|| {
                    err(format!(
                        "`{here}`: index {index} is out of range (the array has {len} elements)"
                    ))
                })?;
                if last {
                    *slot = value;
                    return Ok(());
                }
                slot
            }
            _ => {
                return Err(err(format!(
                    "`{}` is not an object or an array",
                    keys[..depth].join(".")
                )));
            }
        };
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn sets_nested_keys_and_array_elements() {
        let mut doc = serde_json::json!({"a": {"b": 1}, "list": [{"v": [0, 0, 0]}]});
        apply_override(&mut doc, "a.b=2.5").unwrap();
        apply_override(&mut doc, "list.0.v=[1,0,0]").unwrap();
        apply_override(&mut doc, "a.name=iisph").unwrap();
        assert_eq!(
            doc,
            serde_json::json!({"a": {"b": 2.5, "name": "iisph"}, "list": [{"v": [1, 0, 0]}]})
        );
    }

    #[test]
    fn refuses_bad_paths_with_the_reason() {
        let mut doc = serde_json::json!({"list": [1], "x": 3});
        let e = apply_override(&mut doc, "list.4=1").unwrap_err().to_string();
        assert!(e.contains("out of range"), "{e}");
        assert!(
            apply_override(&mut doc, "x.y=1")
                .unwrap_err()
                .to_string()
                .contains("`x` is not an object")
        );
        assert!(apply_override(&mut doc, "novalue").is_err());
    }
}
