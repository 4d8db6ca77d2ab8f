//! JSON text with what `serde_json::Value` cannot hold: raw tokens that are not JSON values
//! (`NaN`, `Infinity`, `1e999`, `01`) and keys that occur twice in one object. The mutations
//! mark them in the value tree ([`raw`], [`duplicate_key`]) and [`write`] turns the marks
//! into text.

use serde_json::Value;

/// The prefix of a string value written as raw text.
const RAW: &str = "\u{1}raw:";
/// The prefix of an object key written without it (`\u{1}dup:N:key` is written `key`).
const DUP: &str = "\u{1}dup:";

/// A value written as the raw text `token`.
pub(crate) fn raw(token: &str) -> Value {
    Value::String(format!("{RAW}{token}"))
}

/// A key that is written as `key`, next to `key` itself (`n` keeps several apart).
pub(crate) fn duplicate_key(key: &str, n: usize) -> String {
    format!("{DUP}{n}:{key}")
}

/// Whether `key` is a duplicate's mark.
pub(crate) fn is_duplicate_mark(key: &str) -> bool {
    key.starts_with(DUP)
}

/// The text of `value`, pretty (two-space indents) or compact.
pub(crate) fn write(value: &Value, pretty: bool) -> String {
    let mut out = String::new();
    write_value(value, pretty, 0, &mut out);
    out
}

fn write_value(value: &Value, pretty: bool, depth: usize, out: &mut String) {
    match value {
        Value::String(s) => match s.strip_prefix(RAW) {
            Some(token) => out.push_str(token),
            None => out.push_str(&quoted(s)),
        },
        Value::Array(items) => {
            out.push('[');
            for (i, item) in items.iter().enumerate() {
                if i > 0 {
                    out.push(',');
                }
                newline(pretty, depth + 1, out);
                write_value(item, pretty, depth + 1, out);
            }
            if !items.is_empty() {
                newline(pretty, depth, out);
            }
            out.push(']');
        }
        Value::Object(map) => {
            out.push('{');
            for (i, (key, item)) in map.iter().enumerate() {
                if i > 0 {
                    out.push(',');
                }
                newline(pretty, depth + 1, out);
                let shown = match key.strip_prefix(DUP) {
                    Some(rest) => rest.split_once(':').map_or(rest, |(_, k)| k),
                    None => key,
                };
                out.push_str(&quoted(shown));
                out.push_str(if pretty { ": " } else { ":" });
                write_value(item, pretty, depth + 1, out);
            }
            if !map.is_empty() {
                newline(pretty, depth, out);
            }
            out.push('}');
        }
        other => out.push_str(&other.to_string()),
    }
}

fn quoted(s: &str) -> String {
    Value::String(s.to_owned()).to_string()
}

fn newline(pretty: bool, depth: usize, out: &mut String) {
    if pretty {
        out.push('\n');
        for _ in 0..depth {
            out.push_str("  ");
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn raw_tokens_and_duplicate_keys_are_written_as_text() {
        let mut map = serde_json::Map::new();
        map.insert("a".into(), raw("NaN"));
        map.insert(duplicate_key("a", 0), Value::from(2));
        map.insert("s".into(), Value::from("q\"uote"));
        let text = write(&Value::Object(map.clone()), false);
        assert!(text.contains("\"a\":NaN") && text.contains("\"a\":2"), "{text}");
        assert!(text.contains(r#""s":"q\"uote""#), "{text}");
        let plain = serde_json::json!({"x": [1, 2.5, {"y": null}], "z": true});
        for pretty in [false, true] {
            let back: Value = serde_json::from_str(&write(&plain, pretty)).unwrap();
            assert_eq!(back, plain);
        }
    }
}
