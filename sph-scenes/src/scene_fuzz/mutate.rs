//! The mutations of a scene document: generic ones on any key (drop, duplicate, extreme
//! number, raw token, wrong type, rescale) and ones that know the scene (overlapping
//! geometry, zero and negative sizes, huge particle counts, other methods, added solids,
//! emitters and outflow, extreme time steps and motions, broken carriers). Each returns a
//! short description for the report.

use super::json_text::{duplicate_key, is_duplicate_mark, raw};
use super::seeds::SeedCorpus;
use rand::RngExt;
use rand_pcg::Pcg64;
use serde_json::{Map, Value, json};

/// One step of a key path.
#[derive(Clone, Debug, PartialEq)]
enum Seg {
    Key(String),
    Index(usize),
}

/// A key path as errors write it: `solids[0].shape.radius_m`.
fn path_text(path: &[Seg]) -> String {
    let mut out = String::new();
    for seg in path {
        match seg {
            Seg::Key(k) => {
                if !out.is_empty() {
                    out.push('.');
                }
                out.push_str(k);
            }
            Seg::Index(i) => out.push_str(&format!("[{i}]")),
        }
    }
    if out.is_empty() { ".".into() } else { out }
}

/// Every node's path (the root excluded), depth first.
fn all_paths(v: &Value) -> Vec<Vec<Seg>> {
    fn walk(v: &Value, prefix: &mut Vec<Seg>, out: &mut Vec<Vec<Seg>>) {
        match v {
            Value::Object(map) => {
                for (k, child) in map {
                    prefix.push(Seg::Key(k.clone()));
                    out.push(prefix.clone());
                    walk(child, prefix, out);
                    prefix.pop();
                }
            }
            Value::Array(items) => {
                for (i, child) in items.iter().enumerate() {
                    prefix.push(Seg::Index(i));
                    out.push(prefix.clone());
                    walk(child, prefix, out);
                    prefix.pop();
                }
            }
            _ => {}
        }
    }
    let mut out = Vec::new();
    walk(v, &mut Vec::new(), &mut out);
    out
}

fn node_mut<'a>(v: &'a mut Value, path: &[Seg]) -> Option<&'a mut Value> {
    let mut node = v;
    for seg in path {
        node = match (seg, node) {
            (Seg::Key(k), Value::Object(map)) => map.get_mut(k)?,
            (Seg::Index(i), Value::Array(items)) => items.get_mut(*i)?,
            _ => return None,
        };
    }
    Some(node)
}

fn node_ref<'a>(v: &'a Value, path: &[Seg]) -> Option<&'a Value> {
    let mut node = v;
    for seg in path {
        node = match (seg, node) {
            (Seg::Key(k), Value::Object(map)) => map.get(k)?,
            (Seg::Index(i), Value::Array(items)) => items.get(*i)?,
            _ => return None,
        };
    }
    Some(node)
}

fn pick<'a, T>(rng: &mut Pcg64, items: &'a [T]) -> Option<&'a T> {
    if items.is_empty() {
        None
    } else {
        Some(&items[rng.random_range(0..items.len())])
    }
}

/// Numbers at and beyond the edges: zero, signs, f32's limits and subnormals, f64's extremes,
/// integers beyond u32, i64 and f64's exact range.
const EXTREME_NUMBERS: &[&str] = &[
    "0",
    "-0.0",
    "-1",
    "1",
    "0.5",
    "2",
    "1e300",
    "-1e300",
    "1e-300",
    "-1e-300",
    "3.4028235e38",
    "3.5e38",
    "-3.5e38",
    "1e-45",
    "1e-40",
    "1e-12",
    "1e9",
    "-1e9",
    "1e15",
    "65536",
    "4294967295",
    "4294967296",
    "9007199254740993",
    "9223372036854775807",
    "-9223372036854775808",
    "18446744073709551615",
];

/// Tokens that are not JSON numbers, or numbers no `f64` or `u64` holds.
const RAW_TOKENS: &[&str] = &[
    "NaN",
    "-NaN",
    "Infinity",
    "-Infinity",
    "inf",
    "1e999",
    "-1e999",
    "1e-999",
    "18446744073709551616",
    "-9223372036854775809",
    "100000000000000000000000000000000000000000000000000",
    "01",
    ".5",
    "5.",
    "+1",
    "0x10",
    "1e",
    "-",
    "",
    "'x'",
    "undefined",
];

/// Values of the wrong type for most keys, and strings that look like numbers or paths.
fn wrong_typed(rng: &mut Pcg64) -> Value {
    let options = [
        json!("x"),
        json!(""),
        json!("NaN"),
        json!("inf"),
        json!("1e300"),
        json!("0.01"),
        json!("builtin:teapot.obj"),
        json!("/dev/zero"),
        json!("/"),
        json!("none"),
        json!([]),
        json!([1, 2]),
        json!([0.0, 0.0, 0.0, 0.0]),
        json!([[0.0]]),
        json!({}),
        json!({"type": "sphere"}),
        json!({"min": [0, 0, 0]}),
        json!(true),
        json!(false),
        json!(null),
        json!(1),
        json!(-1),
        json!(0.01),
    ];
    options[rng.random_range(0..options.len())].clone()
}

fn extreme_value(rng: &mut Pcg64) -> Value {
    let token = pick(rng, EXTREME_NUMBERS).copied().unwrap_or("0");
    serde_json::from_str(token).unwrap_or_else(|_| raw(token))
}

/// Applies one mutation chosen at random and describes it.
pub(crate) fn mutate(doc: &mut Value, corpus: &SeedCorpus, rng: &mut Pcg64, dup_counter: &mut usize) -> String {
    let roll = rng.random_range(0..100u32);
    match roll {
        0..10 => drop_key(doc, rng),
        10..16 => duplicate(doc, rng, dup_counter),
        16..28 => replace_leaf(doc, rng, "extreme", extreme_value),
        28..33 => replace_leaf(doc, rng, "raw", |rng| {
            raw(pick(rng, RAW_TOKENS).copied().unwrap_or("NaN"))
        }),
        33..43 => replace_any(doc, rng),
        43..51 => scale_number(doc, rng),
        51..59 => overlap(doc, rng),
        59..67 => degenerate_size(doc, rng),
        67..73 => huge_count(doc, rng),
        73..80 => swap_method(doc, corpus, rng),
        80..86 => add_element(doc, rng),
        86..89 => time_step(doc, rng),
        89..92 => motion(doc, rng),
        92..94 => carrier(doc, rng),
        94..97 => array_edit(doc, rng),
        _ => method_parameter(doc, rng),
    }
}

fn drop_key(doc: &mut Value, rng: &mut Pcg64) -> String {
    let keys: Vec<Vec<Seg>> = all_paths(doc)
        .into_iter()
        .filter(|p| matches!(p.last(), Some(Seg::Key(_))))
        .collect();
    let Some(path) = pick(rng, &keys).cloned() else {
        return "drop (nothing)".into();
    };
    let (parent, Some(Seg::Key(k))) = (&path[..path.len() - 1], path.last()) else {
        return "drop (nothing)".into();
    };
    if let Some(Value::Object(map)) = node_mut(doc, parent) {
        map.remove(k);
    }
    format!("drop `{}`", path_text(&path))
}

/// The key written twice: with its value again, or with another.
fn duplicate(doc: &mut Value, rng: &mut Pcg64, dup_counter: &mut usize) -> String {
    let keys: Vec<Vec<Seg>> = all_paths(doc)
        .into_iter()
        .filter(|p| matches!(p.last(), Some(Seg::Key(k)) if !is_duplicate_mark(k)))
        .collect();
    let Some(path) = pick(rng, &keys).cloned() else {
        return "duplicate (nothing)".into();
    };
    let (parent, Some(Seg::Key(k))) = (&path[..path.len() - 1], path.last()) else {
        return "duplicate (nothing)".into();
    };
    let same = rng.random_bool(0.5);
    let other = if rng.random_bool(0.5) {
        extreme_value(rng)
    } else {
        wrong_typed(rng)
    };
    if let Some(Value::Object(map)) = node_mut(doc, parent) {
        let value = if same {
            map.get(k).cloned().unwrap_or(Value::Null)
        } else {
            other
        };
        *dup_counter += 1;
        map.insert(duplicate_key(k, *dup_counter), value);
    }
    format!(
        "duplicate `{}` ({})",
        path_text(&path),
        if same { "same value" } else { "another value" }
    )
}

fn leaves(doc: &Value) -> Vec<Vec<Seg>> {
    all_paths(doc)
        .into_iter()
        .filter(|p| node_ref(doc, p).is_some_and(|v| !v.is_object() && !v.is_array()))
        .collect()
}

fn numbers(doc: &Value) -> Vec<Vec<Seg>> {
    all_paths(doc)
        .into_iter()
        .filter(|p| node_ref(doc, p).is_some_and(Value::is_number))
        .collect()
}

fn replace_leaf(doc: &mut Value, rng: &mut Pcg64, what: &str, make: impl Fn(&mut Pcg64) -> Value) -> String {
    // Numbers most of the time: they are where ranges are checked.
    let targets = if rng.random_bool(0.8) {
        numbers(doc)
    } else {
        leaves(doc)
    };
    let Some(path) = pick(rng, &targets).cloned() else {
        return format!("{what} (nothing)");
    };
    let value = make(rng);
    let shown = super::json_text::write(&value, false);
    if let Some(node) = node_mut(doc, &path) {
        *node = value;
    }
    format!("{what} `{}` = {shown}", path_text(&path))
}

fn replace_any(doc: &mut Value, rng: &mut Pcg64) -> String {
    let paths = all_paths(doc);
    let Some(path) = pick(rng, &paths).cloned() else {
        return "wrong type (nothing)".into();
    };
    let value = wrong_typed(rng);
    let shown = value.to_string();
    if let Some(node) = node_mut(doc, &path) {
        *node = value;
    }
    format!("wrong type `{}` = {shown}", path_text(&path))
}

fn scale_number(doc: &mut Value, rng: &mut Pcg64) -> String {
    let targets = numbers(doc);
    let Some(path) = pick(rng, &targets).cloned() else {
        return "scale (nothing)".into();
    };
    let factor = *pick(rng, &[-1.0, 0.0, 0.5, 2.0, 10.0, 1e-3, 1e3, 1e6, -1e6, 1.0 + 1e-7]).unwrap_or(&2.0);
    if let Some(node) = node_mut(doc, &path) {
        let v = node.as_f64().unwrap_or(0.0) * factor;
        *node = if node.is_u64() && v >= 0.0 && v.fract() == 0.0 && v < u64::MAX as f64 {
            json!(v as u64)
        } else {
            json!(v)
        };
    }
    format!("scale `{}` by {factor}", path_text(&path))
}

/// Objects with a `min` and a `max` (the domain, blocks, outflow boxes, box shapes).
fn boxes(doc: &Value) -> Vec<Vec<Seg>> {
    all_paths(doc)
        .into_iter()
        .filter(|p| {
            node_ref(doc, p)
                .and_then(Value::as_object)
                .is_some_and(|m| m.contains_key("min") && m.contains_key("max"))
        })
        .collect()
}

fn vec3(v: Option<&Value>) -> Option<[f64; 3]> {
    let a = v?.as_array()?;
    if a.len() != 3 {
        return None;
    }
    Some([a[0].as_f64()?, a[1].as_f64()?, a[2].as_f64()?])
}

/// The first fluid block's corners, if it has readable ones.
fn first_block(doc: &Value) -> Option<([f64; 3], [f64; 3])> {
    let b = doc.get("fluid_blocks")?.get(0)?;
    Some((vec3(b.get("min"))?, vec3(b.get("max"))?))
}

fn array_mut<'a>(doc: &'a mut Value, key: &str) -> Option<&'a mut Vec<Value>> {
    let map = doc.as_object_mut()?;
    let entry = map.entry(key.to_owned()).or_insert_with(|| json!([]));
    entry.as_array_mut()
}

fn overlap(doc: &mut Value, rng: &mut Pcg64) -> String {
    let Some((lo, hi)) = first_block(doc) else {
        return "overlap (no block)".into();
    };
    let centre = [0.5 * (lo[0] + hi[0]), 0.5 * (lo[1] + hi[1]), 0.5 * (lo[2] + hi[2])];
    let size = [hi[0] - lo[0], hi[1] - lo[1], hi[2] - lo[2]];
    match rng.random_range(0..6u32) {
        0 => {
            let Some(blocks) = array_mut(doc, "fluid_blocks") else {
                return "overlap (blocks not an array)".into();
            };
            let copy = blocks.first().cloned().unwrap_or(Value::Null);
            blocks.push(copy);
            "overlap: the first fluid block twice".into()
        }
        1 => {
            let f = *pick(rng, &[0.5, 0.25, 1e-6, 0.01]).unwrap_or(&0.5);
            let shift: Vec<f64> = size.iter().map(|s| s * f).collect();
            let Some(blocks) = array_mut(doc, "fluid_blocks") else {
                return "overlap (blocks not an array)".into();
            };
            let mut copy = blocks.first().cloned().unwrap_or(Value::Null);
            if let Some(m) = copy.as_object_mut() {
                m.insert(
                    "min".into(),
                    json!([lo[0] + shift[0], lo[1] + shift[1], lo[2] + shift[2]]),
                );
                m.insert(
                    "max".into(),
                    json!([hi[0] + shift[0], hi[1] + shift[1], hi[2] + shift[2]]),
                );
            }
            blocks.push(copy);
            format!("overlap: a fluid block shifted by {f} of its size")
        }
        2 => {
            let shape = match rng.random_range(0..3u32) {
                0 => json!({"type": "box", "min": lo, "max": hi}),
                1 => json!({"type": "sphere", "center_m": centre, "radius_m": 0.3 * size[0].max(size[1])}),
                _ => json!({"type": "box_container", "min": lo, "max": hi, "open_top": rng.random_bool(0.5)}),
            };
            let Some(solids) = array_mut(doc, "solids") else {
                return "overlap (solids not an array)".into();
            };
            solids.push(json!({"name": "overlap", "shape": shape}));
            "overlap: a solid over the first fluid block".into()
        }
        3 => {
            let Some(solids) = doc.get_mut("solids").and_then(Value::as_array_mut) else {
                return "overlap (no solids)".into();
            };
            if solids.is_empty() {
                return "overlap (no solids)".into();
            }
            let i = rng.random_range(0..solids.len());
            if let Some(shape) = solids[i].get_mut("shape").and_then(Value::as_object_mut) {
                for key in ["center_m", "base_center_m"] {
                    if shape.contains_key(key) {
                        shape.insert(key.into(), json!(centre));
                    }
                }
                if let Some(p) = shape.get_mut("placement").and_then(Value::as_object_mut) {
                    p.insert("translation_m".into(), json!(centre));
                }
                if shape.contains_key("min") {
                    shape.insert("min".into(), json!(lo));
                    shape.insert("max".into(), json!(hi));
                }
            }
            format!("overlap: solids[{i}] moved onto the first fluid block")
        }
        4 => {
            let axis = rng.random_range(0..3usize);
            let f = *pick(rng, &[0.5, -0.5, 0.95, -0.95]).unwrap_or(&0.5);
            if let Some(b) = doc
                .get_mut("fluid_blocks")
                .and_then(|b| b.get_mut(0))
                .and_then(Value::as_object_mut)
            {
                let (mut l, mut h) = (lo, hi);
                l[axis] += f * size[axis];
                h[axis] += f * size[axis];
                b.insert("min".into(), json!(l));
                b.insert("max".into(), json!(h));
            }
            format!("overlap: fluid_blocks[0] moved by {f} of its size along axis {axis}")
        }
        _ => {
            let Some(solids) = doc.get_mut("solids").and_then(Value::as_array_mut) else {
                return "overlap (no solids)".into();
            };
            if solids.is_empty() {
                return "overlap (no solids)".into();
            }
            let i = rng.random_range(0..solids.len());
            let copy = solids[i].clone();
            solids.push(copy);
            format!("overlap: solids[{i}] twice")
        }
    }
}

/// Keys holding one size (or a count) of something.
const SIZE_KEYS: &[&str] = &[
    "particle_radius_m",
    "radius_m",
    "length_m",
    "scale",
    "layers",
    "spacing_m",
    "duration_s",
    "rest_density_kg_m3",
    "hub_radius_m",
    "hub_length_m",
    "blade_radius_m",
    "blade_chord_m",
    "blade_thickness_m",
    "blade_count",
    "length_m",
    "beam_m",
    "depth_m",
    "speed_m_s",
];

fn keyed(doc: &Value, names: &[&str]) -> Vec<Vec<Seg>> {
    all_paths(doc)
        .into_iter()
        .filter(|p| matches!(p.last(), Some(Seg::Key(k)) if names.contains(&k.as_str())))
        .collect()
}

fn degenerate_size(doc: &mut Value, rng: &mut Pcg64) -> String {
    if rng.random_bool(0.5) {
        let targets = boxes(doc);
        let Some(path) = pick(rng, &targets).cloned() else {
            return "degenerate (no box)".into();
        };
        let Some(b) = node_mut(doc, &path).and_then(Value::as_object_mut) else {
            return "degenerate (no box)".into();
        };
        let (Some(lo), Some(hi)) = (vec3(b.get("min")), vec3(b.get("max"))) else {
            return "degenerate (unreadable box)".into();
        };
        let k = rng.random_range(0..3usize);
        let what = match rng.random_range(0..4u32) {
            0 => {
                b.insert("max".into(), json!(lo));
                "max = min"
            }
            1 => {
                b.insert("min".into(), json!(hi));
                b.insert("max".into(), json!(lo));
                "min and max swapped"
            }
            2 => {
                let mut h = hi;
                h[k] = lo[k];
                b.insert("max".into(), json!(h));
                "zero width on one axis"
            }
            _ => {
                let mut h = hi;
                h[k] = lo[k] + 1e-9;
                b.insert("max".into(), json!(h));
                "a nanometre wide on one axis"
            }
        };
        return format!("degenerate `{}`: {what}", path_text(&path));
    }
    let mut targets = keyed(doc, SIZE_KEYS);
    targets.extend(keyed(doc, &["extent_m"]));
    let Some(path) = pick(rng, &targets).cloned() else {
        return "degenerate (no size)".into();
    };
    let value = pick(rng, &["0", "-0.0", "-1", "-0.01", "1e-30", "1e-9"])
        .and_then(|t| serde_json::from_str::<Value>(t).ok())
        .unwrap_or(json!(0));
    let shown = value.to_string();
    if let Some(node) = node_mut(doc, &path) {
        *node = match node {
            Value::Array(items) => Value::Array(items.iter().map(|_| value.clone()).collect()),
            _ => value,
        };
    }
    format!("degenerate `{}` = {shown}", path_text(&path))
}

fn huge_count(doc: &mut Value, rng: &mut Pcg64) -> String {
    match rng.random_range(0..5u32) {
        0 => {
            let f = *pick(rng, &[2.0, 3.0, 10.0, 100.0, 1e3, 1e6]).unwrap_or(&10.0);
            if let Some(r) = doc.get_mut("particle_radius_m") {
                *r = json!(r.as_f64().unwrap_or(0.01) / f);
            }
            format!("huge count: particle_radius_m / {f}")
        }
        1 => {
            let targets = boxes(doc);
            let Some(path) = pick(rng, &targets).cloned() else {
                return "huge count (no box)".into();
            };
            let f = *pick(rng, &[3.0, 10.0, 100.0, 1e4, 1e8]).unwrap_or(&10.0);
            let mut grown = None;
            if let Some(b) = node_mut(doc, &path).and_then(Value::as_object_mut)
                && let (Some(lo), Some(hi)) = (vec3(b.get("min")), vec3(b.get("max")))
            {
                let h: Vec<f64> = (0..3).map(|k| lo[k] + (hi[k] - lo[k]) * f).collect();
                b.insert("max".into(), json!(h));
                grown = Some((lo, h));
            }
            // A grown block or solid needs a domain around it to get past validation.
            if let (Some((lo, h)), Some(domain)) = (grown, doc.get_mut("domain").and_then(Value::as_object_mut))
                && rng.random_bool(0.7)
            {
                let dl: Vec<f64> = lo.iter().map(|c| c - 1.0).collect();
                let dh: Vec<f64> = h.iter().map(|c| c + 1.0).collect();
                domain.insert("min".into(), json!(dl));
                domain.insert("max".into(), json!(dh));
            }
            format!("huge count: `{}` grown {f} times", path_text(&path))
        }
        2 => {
            let targets = keyed(doc, &["layers"]);
            let Some(path) = pick(rng, &targets).cloned() else {
                return "huge count (no layers)".into();
            };
            if let Some(node) = node_mut(doc, &path) {
                *node = json!(5);
            }
            format!("huge count: `{}` = 5", path_text(&path))
        }
        3 => {
            let emitter = json!({
                "center_m": first_block(doc).map_or([0.0; 3], |(lo, _)| lo),
                "normal": [1.0, 0.0, 0.0],
                "extent_m": [*pick(rng, &[0.1, 10.0, 1e4]).unwrap_or(&0.1), 0.1],
                "speed_m_s": *pick(rng, &[1.0, 1e3, 1e8, 3e38]).unwrap_or(&1.0),
                "spacing_m": *pick(rng, &[1e-3, 1e-6, 1e-30, 1e-45]).unwrap_or(&1e-3),
            });
            if let Some(e) = array_mut(doc, "emitters") {
                e.push(emitter.clone());
            }
            format!("huge count: emitter {emitter}")
        }
        _ => {
            let targets = keyed(doc, &["scale"]);
            let Some(path) = pick(rng, &targets).cloned() else {
                return "huge count (no scale)".into();
            };
            let f = *pick(rng, &[10.0, 1e3, 1e6]).unwrap_or(&10.0);
            if let Some(node) = node_mut(doc, &path) {
                *node = json!(node.as_f64().unwrap_or(1.0) * f);
            }
            format!("huge count: `{}` times {f}", path_text(&path))
        }
    }
}

fn swap_method(doc: &mut Value, corpus: &SeedCorpus, rng: &mut Pcg64) -> String {
    let methods = corpus.methods();
    let Some((slot, spec)) = pick(rng, methods).cloned() else {
        return "swap method (none)".into();
    };
    // Sometimes into the other slot (a turbulence model as the pressure solver) or as an
    // unknown name.
    let target = if rng.random_bool(0.1) {
        if slot == "pressure" { "turbulence" } else { "pressure" }
    } else {
        slot
    };
    let mut spec = spec;
    if rng.random_bool(0.05) {
        spec = json!({"type": pick(rng, &["", "DFSPH", "sorcery", "none "]).copied().unwrap_or("")});
    }
    let shown = spec.get("type").cloned().unwrap_or(Value::Null);
    if let Some(map) = doc.as_object_mut() {
        map.insert(target.into(), spec);
    }
    format!("method `{target}` = {shown}")
}

fn random_shape(rng: &mut Pcg64, near: [f64; 3]) -> Value {
    let r = *pick(rng, &[0.02, 0.1, 0.5, 1e-6, 100.0]).unwrap_or(&0.1);
    let c = near;
    match rng.random_range(0..7u32) {
        0 => json!({"type": "box", "min": c, "max": [c[0] + r, c[1] + r, c[2] + r]}),
        1 => json!({"type": "box_container", "min": c, "max": [c[0] + r, c[1] + r, c[2] + r],
                    "open_faces": ["x_min"], "free_slip_faces": ["y_min", "z_max"]}),
        2 => json!({"type": "sphere", "center_m": c, "radius_m": r}),
        3 => json!({"type": "cylinder", "base_center_m": c, "axis": [0.0, 0.0, 1.0], "radius_m": r,
                    "length_m": 2.0 * r, "caps": rng.random_bool(0.5)}),
        4 => {
            json!({"type": "mesh", "path": pick(rng, &["builtin:bunny.obj", "builtin:dragon.obj", "missing.obj", "/dev/zero", "/"]).copied().unwrap_or(""),
                    "placement": {"translation_m": c, "scale": r}})
        }
        5 => json!({"type": "propeller", "placement": {"translation_m": c, "scale": r}}),
        _ => json!({"type": "boat", "geometry": {}, "placement": {"translation_m": c, "scale": r}}),
    }
}

fn add_element(doc: &mut Value, rng: &mut Pcg64) -> String {
    let near = first_block(doc).map_or([0.0; 3], |(lo, hi)| {
        let t: f64 = rng.random();
        [
            lo[0] + t * (hi[0] - lo[0]),
            lo[1] + t * (hi[1] - lo[1]),
            lo[2] + t * (hi[2] - lo[2]),
        ]
    });
    match rng.random_range(0..4u32) {
        0 => {
            let shape = random_shape(rng, near);
            let solid = json!({"name": format!("extra{}", rng.random_range(0..3u32)), "shape": shape,
                               "layers": rng.random_range(0..4u32)});
            if let Some(s) = array_mut(doc, "solids") {
                s.push(solid.clone());
            }
            format!("add solid {solid}")
        }
        1 => {
            let emitter = json!({
                "center_m": near,
                "normal": pick(rng, &[[1.0, 0.0, 0.0], [0.0, -1.0, 0.0], [0.0, 0.0, 0.0], [1e-30, 0.0, 0.0]]).copied().unwrap_or([1.0, 0.0, 0.0]),
                "extent_m": [*pick(rng, &[0.05, 0.2, 0.0, -1.0]).unwrap_or(&0.1), 0.1],
                "speed_m_s": *pick(rng, &[0.5, 2.0, 0.0, -1.0, 50.0]).unwrap_or(&1.0),
                "start_s": *pick(rng, &[0.0, 0.001, -1.0, 1e9]).unwrap_or(&0.0),
                "end_s": pick(rng, &[json!(null), json!(0.01), json!(-1.0)]).cloned().unwrap_or(Value::Null),
            });
            if let Some(e) = array_mut(doc, "emitters") {
                e.push(emitter.clone());
            }
            format!("add emitter {emitter}")
        }
        2 => {
            let b = match first_block(doc) {
                Some((lo, hi)) if rng.random_bool(0.5) => json!({"min": lo, "max": hi}),
                _ => json!({"min": near, "max": [near[0] + 0.1, near[1] + 0.1, near[2] + 0.1]}),
            };
            if let Some(o) = array_mut(doc, "outflow") {
                o.push(b.clone());
            }
            format!("add outflow {b}")
        }
        _ => {
            let name = *pick(rng, &["mcvsph", "micropolar", "vrsph", "sorcery"]).unwrap_or(&"mcvsph");
            let kind = if rng.random_bool(0.7) { name } else { "confinement" };
            if let Some(map) = doc.as_object_mut() {
                let presets = map.entry("turbulence_presets").or_insert_with(|| json!({}));
                if let Some(p) = presets.as_object_mut() {
                    p.insert(name.into(), json!({"type": kind}));
                }
            }
            format!("add turbulence preset `{name}` of type `{kind}`")
        }
    }
}

fn time_step(doc: &mut Value, rng: &mut Pcg64) -> String {
    let key = *pick(rng, &["cfl", "min_s", "max_s"]).unwrap_or(&"cfl");
    let value = *pick(rng, &[0.0, -1.0, 1e-30, 1e-9, 1.0, 2.0, 10.0, 1e3, 1e30]).unwrap_or(&1.0);
    if let Some(map) = doc.as_object_mut() {
        let ts = map.entry("time_step").or_insert_with(|| json!({}));
        if let Some(t) = ts.as_object_mut() {
            t.insert(key.into(), json!(value));
        }
    }
    format!("time_step.{key} = {value}")
}

fn motion(doc: &mut Value, rng: &mut Pcg64) -> String {
    let Some(solids) = doc.get_mut("solids").and_then(Value::as_array_mut) else {
        return "motion (no solids)".into();
    };
    if solids.is_empty() {
        return "motion (no solids)".into();
    }
    let i = rng.random_range(0..solids.len());
    let speed = *pick(rng, &[10.0, 1e3, 1e6, 1e30, -1e9, 0.0]).unwrap_or(&10.0);
    let axis = *pick(
        rng,
        &[[0.0, 1.0, 0.0], [0.0, 0.0, 0.0], [1e-30, 0.0, 0.0], [1.0, 1.0, 1.0]],
    )
    .unwrap_or(&[0.0, 1.0, 0.0]);
    let m = match rng.random_range(0..3u32) {
        0 => json!({"type": "rotating", "center_m": [0.1, 0.1, 0.1], "axis": axis, "angular_speed_rad_s": speed}),
        1 => json!({"type": "translating", "velocity_m_s": [speed, 0.0, 0.0]}),
        _ => json!({"type": "rotating_translating", "center_m": [0.0, 0.0, 0.0], "axis": axis,
                    "angular_speed_rad_s": speed, "velocity_m_s": [0.0, speed, 0.0]}),
    };
    if let Some(s) = solids[i].as_object_mut() {
        s.insert("motion".into(), m.clone());
        if rng.random_bool(0.3) {
            s.insert(
                "ramp_s".into(),
                json!(*pick(rng, &[0.0, 1e-30, 1e-9, 10.0, 1e30]).unwrap_or(&0.0)),
            );
        }
    }
    format!("solids[{i}].motion = {m}")
}

fn carrier(doc: &mut Value, rng: &mut Pcg64) -> String {
    let Some(solids) = doc.get_mut("solids").and_then(Value::as_array_mut) else {
        return "carrier (no solids)".into();
    };
    if solids.is_empty() {
        return "carrier (no solids)".into();
    }
    let i = rng.random_range(0..solids.len());
    let j = rng.random_range(0..solids.len());
    let other = solids[j].get("name").and_then(Value::as_str).unwrap_or("").to_owned();
    let own = solids[i].get("name").and_then(Value::as_str).unwrap_or("").to_owned();
    let parent = match rng.random_range(0..4u32) {
        0 => own,
        1 => other,
        2 => "nobody".into(),
        _ => String::new(),
    };
    if let Some(s) = solids[i].as_object_mut() {
        s.insert("parent".into(), json!(parent));
    }
    format!("solids[{i}].parent = `{parent}`")
}

fn array_edit(doc: &mut Value, rng: &mut Pcg64) -> String {
    let key = *pick(rng, &["fluid_blocks", "solids", "outflow", "emitters"]).unwrap_or(&"solids");
    let Some(items) = doc.get_mut(key).and_then(Value::as_array_mut) else {
        return format!("array edit (no `{key}`)");
    };
    match rng.random_range(0..3u32) {
        0 => {
            items.clear();
            format!("`{key}` emptied")
        }
        1 if !items.is_empty() => {
            let i = rng.random_range(0..items.len());
            items.remove(i);
            format!("`{key}[{i}]` removed")
        }
        _ => {
            items.reverse();
            format!("`{key}` reversed")
        }
    }
}

/// A parameter of the pressure solver or the turbulence model (or one of the presets) set to
/// an extreme value, or an unknown parameter added.
fn method_parameter(doc: &mut Value, rng: &mut Pcg64) -> String {
    let mut targets: Vec<Vec<Seg>> = all_paths(doc)
        .into_iter()
        .filter(|p| {
            matches!(p.first(), Some(Seg::Key(k)) if k == "pressure" || k == "turbulence" || k == "turbulence_presets")
                && !matches!(p.last(), Some(Seg::Key(k)) if k == "type")
        })
        .collect();
    targets.retain(|p| p.len() >= 2);
    if targets.is_empty() || rng.random_bool(0.1) {
        let slot = *pick(rng, &["pressure", "turbulence"]).unwrap_or(&"pressure");
        if let Some(Value::Object(m)) = doc.get_mut(slot) {
            m.insert("colour".into(), json!("blue"));
        }
        return format!("unknown parameter `{slot}.colour`");
    }
    let Some(path) = pick(rng, &targets).cloned() else {
        return "method parameter (none)".into();
    };
    let value = if rng.random_bool(0.7) {
        extreme_value(rng)
    } else {
        wrong_typed(rng)
    };
    let shown = super::json_text::write(&value, false);
    if let Some(node) = node_mut(doc, &path) {
        *node = value;
    }
    format!("method parameter `{}` = {shown}", path_text(&path))
}

/// A random JSON value (depth at most `depth`) whose object keys are mostly the scene's key
/// names, so that it sometimes gets past the first few checks.
pub(crate) fn random_json(rng: &mut Pcg64, depth: u32) -> Value {
    const NAMES: &[&str] = &[
        "version",
        "particle_radius_m",
        "duration_s",
        "domain",
        "fluid_blocks",
        "solids",
        "min",
        "max",
        "type",
        "shape",
        "pressure",
        "turbulence",
        "time_step",
        "x",
    ];
    let leaf = depth == 0 || rng.random_bool(0.3);
    if leaf {
        return match rng.random_range(0..6u32) {
            0 => json!(null),
            1 => json!(rng.random_bool(0.5)),
            2 => json!(rng.random_range(-3..5i64)),
            3 => json!((rng.random::<f64>() - 0.5) * 10f64.powi(rng.random_range(-8..9i32))),
            4 => extreme_value(rng),
            _ => json!(pick(rng, NAMES).copied().unwrap_or("")),
        };
    }
    if rng.random_bool(0.5) {
        let n = rng.random_range(0..5usize);
        Value::Array((0..n).map(|_| random_json(rng, depth - 1)).collect())
    } else {
        let n = rng.random_range(0..6usize);
        let mut m = Map::new();
        for _ in 0..n {
            let k = pick(rng, NAMES).copied().unwrap_or("x").to_owned();
            m.insert(k, random_json(rng, depth - 1));
        }
        Value::Object(m)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::SeedableRng;

    #[test]
    fn paths_are_written_as_errors_write_them_and_resolve() {
        let mut doc = json!({"solids": [{"shape": {"radius_m": 1}}], "x": 2});
        let paths = all_paths(&doc);
        let texts: Vec<String> = paths.iter().map(|p| path_text(p)).collect();
        assert!(texts.contains(&"solids[0].shape.radius_m".to_owned()), "{texts:?}");
        let p = paths
            .iter()
            .find(|p| path_text(p) == "solids[0].shape.radius_m")
            .unwrap();
        assert_eq!(node_mut(&mut doc, p), Some(&mut json!(1)));
    }

    #[test]
    fn every_mutation_changes_a_scene_and_is_described() {
        let corpus = SeedCorpus::new(&crate::MethodRegistry::with_builtins());
        let seed = &corpus.seeds()[0].value;
        let mut rng = Pcg64::seed_from_u64(1);
        let mut counter = 0;
        let mut changed = 0;
        for _ in 0..500 {
            let mut doc = seed.clone();
            let what = mutate(&mut doc, &corpus, &mut rng, &mut counter);
            assert!(!what.is_empty());
            changed += usize::from(doc != *seed);
        }
        assert!(changed > 400, "{changed} of 500 changed the scene");
    }
}
