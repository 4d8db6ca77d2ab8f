//! Houdini's classic binary geometry format (`.bgeo`, "Bgeo" version 5, the format Houdini
//! wrote before version 12 and still reads; Houdini 12 and later write a different, JSON-based
//! `.bgeo` unless told to write `.bhclassic`). It is the BGEO that partio and splashsurf read.
//!
//! A frame is written as a point cloud with one particle-system primitive over all its points,
//! as partio's original writer did, so that Houdini shows a particle system; `P` is written
//! with the homogeneous fourth coordinate 1, the frame's `velocity` attribute as Houdini's
//! `v`, and every other attribute (`density`, `vorticity`, `id`, registered fields) under its
//! own name. [`bgeo_gz_bytes`] is the same file gzip-compressed (`.bgeo.gz`), which partio,
//! Houdini and splashsurf also read (splashsurf detects the compression from the gzip header
//! and wants the file name to end in `.bgeo`).
//!
//! # Layout
//!
//! Every number is big-endian; `i32` and `f32` are 4 bytes, `u16` 2, `str` is a `u16` byte
//! length followed by the bytes (no terminator).
//!
//! 1. Header: the magic `Bgeo`, the version character `V` (1 byte), the version `i32` 5, then
//!    eight `i32` counts: points, primitives, point groups (0), primitive groups (0), point
//!    attributes, vertex attributes (0), primitive attributes and detail attributes (0).
//! 2. The point attribute dictionary, one entry per attribute after `P` (which is implicit):
//!    `str` name, `u16` size (values per point), `i32` type (0 float, 1 int, 5 vector; Houdini
//!    also has 2 string and 4 index, which this writer does not use for points) and `size`
//!    default values of 4 bytes each (all zero here). Scalar floats are type 0 with size 1,
//!    3-component floats type 5 with size 3, integers type 1.
//! 3. The points, one after the other: `P` as 4 `f32` (x, y, z, w = 1), then each attribute's
//!    `size` values (`f32` or `i32`) in dictionary order.
//! 4. Only when there are points: the primitive attribute dictionary, here the single index
//!    attribute `generator` (`str` name, `u16` size 1, `i32` type 4, `i32` 1 string, `str`
//!    "sph"), then the one primitive: `i32` type 0x8000 (particle system), `i32` vertex count
//!    (every point), each vertex's point index as a `u16` when the file has at most 65 535
//!    points and as an `i32` otherwise, then the primitive's attribute values (`i32` 0, the
//!    index of "sph"). An empty frame has no primitive and no primitive attribute, as partio's
//!    current writer always writes.
//! 5. No groups and no detail attributes; the trailer bytes 0x00 0xff (the binary form of the
//!    ASCII format's `beginExtra` / `endExtra`).
//!
//! # References
//!
//! - SideFX, "Houdini Geometry File Format (.geo / .bgeo)": the sections, counts and the
//!   attribute dictionary (`name size type defaults`), of which `.bgeo` is the binary form.
//! - partio (github.com/wdas/partio), `src/lib/io/BGEO.cpp`: the binary header, the
//!   dictionary entry (`u16` name length, `u16` size, `i32` type, defaults), `P` as 4 values
//!   with w = 1, the trailer 0x00 0xff; its first writer (2010) wrote the `generator`
//!   primitive attribute and the 0x8000 particle-system primitive, its reader takes `i32`
//!   vertex indices when there are 2^16 points or more and `u16` below. (That first writer
//!   switched only above 2^16 points, disagreeing with its own reader at exactly 65 536; this
//!   writer follows the reader, as do independent writers such as Naiad's `Bgeo.cpp`, which
//!   switches above `u16::MAX`.) partio's current writer writes no primitive.
//! - splashsurf (github.com/InteractiveComputerGraphics/splashsurf),
//!   `splashsurf_lib/src/io/bgeo_format.rs`: requires the magic `Bgeo` and version 5, accepts
//!   point attribute types 0, 1 and 5 only, reads `P` as 3 floats and the fourth as an extra
//!   float, then the attributes in dictionary order, and ignores everything after the points.
//!
//! Checked against two readers this project did not write: splashsurf_lib 0.14.1's
//! (`io::bgeo_format::load_bgeo_file`, plain and gzip-compressed, 0 to 100 000 points: the
//! counts, attribute names, kinds and every value) and partio's (`partinfo`, which also reads
//! the primitive section: with a detail attribute spliced in after it, partio read that
//! attribute's value back for 5, 65 535 and 65 536 points, so the section has the length it
//! expects with `u16` and with `i32` indices); and against the `splashsurf reconstruct` command
//! line by `cargo xtask interop`, which reconstructs the same mesh from this format, PLY and
//! VTK. Not checked in Houdini itself.

use super::particle_frame::{AttributeValues, FrameAttribute, ParticleFrame};
use flate2::Compression;
use flate2::write::GzEncoder;
use std::io::Write as _;

/// Houdini's attribute type codes (classic format).
const TYPE_FLOAT: i32 = 0;
const TYPE_INT: i32 = 1;
const TYPE_INDEX: i32 = 4;
const TYPE_VECTOR: i32 = 5;

/// The primitive type code of a particle system.
const PRIMITIVE_PARTICLES: i32 = 0x8000;

/// The most points whose indices are written as `u16`.
const MAX_SHORT_INDEXED_POINTS: usize = u16::MAX as usize;

/// The primitive attribute that names the particle system's source.
const GENERATOR_ATTRIBUTE: &str = "generator";
const GENERATOR: &str = "sph";

/// The name Houdini gives an attribute of the frame: `v` for `velocity`, the frame's name
/// otherwise.
fn houdini_name(name: &str) -> &str {
    if name == "velocity" { "v" } else { name }
}

fn put_u16(out: &mut Vec<u8>, v: u16) {
    out.extend_from_slice(&v.to_be_bytes());
}

fn put_i32(out: &mut Vec<u8>, v: i32) {
    out.extend_from_slice(&v.to_be_bytes());
}

fn put_f32(out: &mut Vec<u8>, v: f32) {
    out.extend_from_slice(&v.to_be_bytes());
}

fn put_str(out: &mut Vec<u8>, s: &str) {
    let len = u16::try_from(s.len()).expect("a BGEO name or string is at most 65 535 bytes");
    put_u16(out, len);
    out.extend_from_slice(s.as_bytes());
}

fn count(n: usize, what: &str) -> i32 {
    i32::try_from(n).unwrap_or_else(|_| panic!("BGEO stores the {what} count as an i32; {n} is too many"))
}

/// The dictionary size and type code of an attribute.
fn size_and_type(a: &FrameAttribute) -> (u16, i32) {
    let size = u16::try_from(a.components).expect("an attribute has at most 65 535 components");
    let kind = match (&a.values, a.components) {
        (AttributeValues::Int(_), _) => TYPE_INT,
        (AttributeValues::Float(_), 3) => TYPE_VECTOR,
        (AttributeValues::Float(_), _) => TYPE_FLOAT,
    };
    (size, kind)
}

/// The classic BGEO bytes of `frame` (see the module docs for the layout).
///
/// # Panics
///
/// If an attribute has a different number of values than `components` times the number of
/// particles, or if a count or name does not fit the format (more than `i32::MAX` particles,
/// a name longer than 65 535 bytes).
pub fn bgeo_bytes(frame: &ParticleFrame) -> Vec<u8> {
    let n = frame.len();
    for a in &frame.attributes {
        let len = match &a.values {
            AttributeValues::Float(v) => v.len(),
            AttributeValues::Int(v) => v.len(),
        };
        assert_eq!(
            len,
            n * a.components,
            "attribute `{}`: {len} values for {n} particles of {} components",
            a.name,
            a.components
        );
    }
    let has_primitive = n > 0;
    let wide_indices = n > MAX_SHORT_INDEXED_POINTS;
    let words_per_point = 4 + frame.attributes.iter().map(|a| a.components).sum::<usize>();
    let index_bytes = if wide_indices { 4 } else { 2 };
    let mut out = Vec::with_capacity(128 + 64 * frame.attributes.len() + n * (4 * words_per_point + index_bytes));

    // Header.
    out.extend_from_slice(b"Bgeo");
    out.push(b'V');
    put_i32(&mut out, 5);
    put_i32(&mut out, count(n, "point"));
    put_i32(&mut out, i32::from(has_primitive));
    put_i32(&mut out, 0); // point groups
    put_i32(&mut out, 0); // primitive groups
    put_i32(&mut out, count(frame.attributes.len(), "point attribute"));
    put_i32(&mut out, 0); // vertex attributes
    put_i32(&mut out, i32::from(has_primitive)); // primitive attributes: `generator`
    put_i32(&mut out, 0); // detail attributes

    // Point attribute dictionary.
    for a in &frame.attributes {
        let (size, kind) = size_and_type(a);
        put_str(&mut out, houdini_name(&a.name));
        put_u16(&mut out, size);
        put_i32(&mut out, kind);
        for _ in 0..size {
            put_i32(&mut out, 0);
        }
    }

    // Points.
    for (i, p) in frame.positions.iter().enumerate() {
        for &c in p {
            put_f32(&mut out, c);
        }
        put_f32(&mut out, 1.0);
        for a in &frame.attributes {
            let range = i * a.components..(i + 1) * a.components;
            match &a.values {
                AttributeValues::Float(v) => v[range].iter().for_each(|&x| put_f32(&mut out, x)),
                AttributeValues::Int(v) => v[range].iter().for_each(|&x| put_i32(&mut out, x)),
            }
        }
    }

    // One particle system over every point, with its `generator` attribute.
    if has_primitive {
        put_str(&mut out, GENERATOR_ATTRIBUTE);
        put_u16(&mut out, 1);
        put_i32(&mut out, TYPE_INDEX);
        put_i32(&mut out, 1); // strings in the index
        put_str(&mut out, GENERATOR);

        put_i32(&mut out, PRIMITIVE_PARTICLES);
        put_i32(&mut out, count(n, "point"));
        if wide_indices {
            (0..n).for_each(|i| put_i32(&mut out, i as i32));
        } else {
            (0..n).for_each(|i| put_u16(&mut out, i as u16));
        }
        put_i32(&mut out, 0); // `generator`: the index of "sph"
    }

    // Trailer.
    out.extend_from_slice(&[0x00, 0xff]);
    out
}

/// [`bgeo_bytes`] gzip-compressed (`.bgeo.gz`).
pub fn bgeo_gz_bytes(frame: &ParticleFrame) -> Vec<u8> {
    let raw = bgeo_bytes(frame);
    let mut gz = GzEncoder::new(Vec::with_capacity(raw.len() / 2), Compression::default());
    gz.write_all(&raw).expect("writing to memory cannot fail");
    gz.finish().expect("writing to memory cannot fail")
}

#[cfg(test)]
mod tests {
    //! A reader written from the format description (SideFX's geo format page, partio's and
    //! splashsurf's readers), sharing nothing with the writer above.

    use super::*;
    use std::io::Read as _;

    /// Reads big-endian values off a byte slice; every read panics past the end.
    struct Cursor<'a> {
        bytes: &'a [u8],
        at: usize,
    }

    impl<'a> Cursor<'a> {
        fn take(&mut self, n: usize) -> &'a [u8] {
            assert!(self.at + n <= self.bytes.len(), "read past the end at byte {}", self.at);
            let s = &self.bytes[self.at..self.at + n];
            self.at += n;
            s
        }
        fn u8(&mut self) -> u8 {
            self.take(1)[0]
        }
        fn u16(&mut self) -> u16 {
            u16::from_be_bytes(self.take(2).try_into().unwrap())
        }
        fn i32(&mut self) -> i32 {
            i32::from_be_bytes(self.take(4).try_into().unwrap())
        }
        fn f32(&mut self) -> f32 {
            f32::from_be_bytes(self.take(4).try_into().unwrap())
        }
        fn string(&mut self) -> String {
            let len = self.u16() as usize;
            String::from_utf8(self.take(len).to_vec()).unwrap()
        }
    }

    #[derive(Debug, PartialEq)]
    struct AttrDef {
        name: String,
        size: usize,
        kind: i32,
        defaults: Vec<i32>,
        /// The strings of an index attribute.
        strings: Vec<String>,
    }

    #[derive(Debug)]
    enum Value {
        F(f32),
        I(i32),
    }

    #[derive(Debug)]
    struct Parsed {
        /// points, prims, point groups, prim groups, point, vertex, prim and detail attributes.
        counts: [i32; 8],
        point_attrs: Vec<AttrDef>,
        /// Per point: `P` (4 floats) and then the attributes' values in dictionary order.
        points: Vec<(Vec<f32>, Vec<Value>)>,
        prim_attrs: Vec<AttrDef>,
        /// Per primitive: type, point indices, attribute words.
        prims: Vec<(i32, Vec<u32>, Vec<i32>)>,
        index_width: usize,
    }

    fn dictionary(c: &mut Cursor, n: i32) -> Vec<AttrDef> {
        (0..n)
            .map(|_| {
                let name = c.string();
                let size = c.u16() as usize;
                let kind = c.i32();
                let (mut defaults, mut strings) = (Vec::new(), Vec::new());
                match kind {
                    0 | 1 | 5 => defaults = (0..size).map(|_| c.i32()).collect(),
                    4 => {
                        let k = c.i32();
                        strings = (0..k).map(|_| c.string()).collect();
                    }
                    other => panic!("attribute `{name}` of unknown type {other}"),
                }
                AttrDef {
                    name,
                    size,
                    kind,
                    defaults,
                    strings,
                }
            })
            .collect()
    }

    fn parse(bytes: &[u8]) -> Parsed {
        let mut c = Cursor { bytes, at: 0 };
        assert_eq!(c.take(4), b"Bgeo", "magic");
        assert_eq!(c.u8(), b'V');
        assert_eq!(c.i32(), 5, "version");
        let counts: [i32; 8] = std::array::from_fn(|_| c.i32());
        let [
            n_points,
            n_prims,
            n_point_groups,
            n_prim_groups,
            n_point_attrs,
            n_vertex_attrs,
            n_prim_attrs,
            n_detail,
        ] = counts;
        assert!(n_points >= 0 && n_prims >= 0);
        assert_eq!((n_point_groups, n_prim_groups, n_vertex_attrs, n_detail), (0, 0, 0, 0));
        let point_attrs = dictionary(&mut c, n_point_attrs);
        let points = (0..n_points)
            .map(|_| {
                let p: Vec<f32> = (0..4).map(|_| c.f32()).collect();
                let mut values = Vec::new();
                for a in &point_attrs {
                    for _ in 0..a.size {
                        values.push(if a.kind == 1 {
                            Value::I(c.i32())
                        } else {
                            Value::F(c.f32())
                        });
                    }
                }
                (p, values)
            })
            .collect();
        let prim_attrs = dictionary(&mut c, n_prim_attrs);
        let prim_words: usize = prim_attrs.iter().map(|a| a.size).sum();
        // Houdini's rule: 16-bit point indices unless the file has more than 65 535 points.
        let index_width = if n_points > 65_535 { 4 } else { 2 };
        let prims = (0..n_prims)
            .map(|_| {
                let kind = c.i32();
                assert_eq!(kind, 0x8000, "only particle systems are expected");
                let k = c.i32();
                let indices = (0..k)
                    .map(|_| {
                        if index_width == 4 {
                            c.i32() as u32
                        } else {
                            u32::from(c.u16())
                        }
                    })
                    .collect();
                let words = (0..prim_words).map(|_| c.i32()).collect();
                (kind, indices, words)
            })
            .collect();
        assert_eq!(c.take(2), [0x00, 0xff], "trailer");
        assert_eq!(c.at, bytes.len(), "bytes after the trailer");
        Parsed {
            counts,
            point_attrs,
            points,
            prim_attrs,
            prims,
            index_width,
        }
    }

    fn attribute(name: &str, components: usize, values: AttributeValues) -> FrameAttribute {
        FrameAttribute {
            name: name.to_owned(),
            components,
            values,
        }
    }

    /// `n` particles with a vector (`velocity`), a scalar (`density`), an int (`id`) and a
    /// registered vector field, each value a function of the particle's index.
    fn frame(n: usize) -> ParticleFrame {
        let f = |i: usize, k: usize| (i * 7 + k) as f32 * 0.25 - 3.0;
        ParticleFrame {
            time_s: 0.5,
            positions: (0..n).map(|i| [f(i, 0), f(i, 1), -f(i, 2)]).collect(),
            attributes: vec![
                attribute(
                    "velocity",
                    3,
                    AttributeValues::Float((0..n).flat_map(|i| [f(i, 3), -f(i, 4), f(i, 5)]).collect()),
                ),
                attribute(
                    "density",
                    1,
                    AttributeValues::Float((0..n).map(|i| 1000.0 + f(i, 6)).collect()),
                ),
                attribute(
                    "id",
                    1,
                    AttributeValues::Int((0..n).map(|i| 3 * i as i32 - 1).collect()),
                ),
                attribute(
                    "micro_rotation",
                    3,
                    AttributeValues::Float((0..n).flat_map(|i| [f(i, 8), f(i, 9), f(i, 10)]).collect()),
                ),
            ],
        }
    }

    fn float(v: &Value) -> f32 {
        match v {
            Value::F(x) => *x,
            Value::I(_) => panic!("expected a float"),
        }
    }

    fn int(v: &Value) -> i32 {
        match v {
            Value::I(x) => *x,
            Value::F(_) => panic!("expected an int"),
        }
    }

    #[test]
    fn a_few_particles_read_back_with_every_attribute() {
        let frame = frame(5);
        let parsed = parse(&bgeo_bytes(&frame));
        assert_eq!(parsed.counts, [5, 1, 0, 0, 4, 0, 1, 0]);
        let dict: Vec<(&str, usize, i32)> = parsed
            .point_attrs
            .iter()
            .map(|a| (a.name.as_str(), a.size, a.kind))
            .collect();
        assert_eq!(
            dict,
            [("v", 3, 5), ("density", 1, 0), ("id", 1, 1), ("micro_rotation", 3, 5)]
        );
        assert!(parsed.point_attrs.iter().all(|a| a.defaults == vec![0; a.size]));
        for (i, (p, values)) in parsed.points.iter().enumerate() {
            let x = frame.positions[i];
            assert_eq!(p, &[x[0], x[1], x[2], 1.0], "P of point {i}");
            assert_eq!(values.len(), 3 + 1 + 1 + 3);
            let AttributeValues::Float(v) = &frame.attributes[0].values else {
                panic!()
            };
            let AttributeValues::Float(d) = &frame.attributes[1].values else {
                panic!()
            };
            let AttributeValues::Int(id) = &frame.attributes[2].values else {
                panic!()
            };
            let AttributeValues::Float(w) = &frame.attributes[3].values else {
                panic!()
            };
            let got: Vec<f32> = values[0..3].iter().map(float).collect();
            assert_eq!(got, v[3 * i..3 * i + 3], "v of point {i}");
            assert_eq!(float(&values[3]), d[i]);
            assert_eq!(int(&values[4]), id[i]);
            let got: Vec<f32> = values[5..8].iter().map(float).collect();
            assert_eq!(got, w[3 * i..3 * i + 3], "micro_rotation of point {i}");
        }
        assert_eq!(
            parsed.prim_attrs,
            [AttrDef {
                name: "generator".into(),
                size: 1,
                kind: 4,
                defaults: vec![],
                strings: vec!["sph".into()],
            }]
        );
        assert_eq!(parsed.index_width, 2);
        assert_eq!(parsed.prims, [(0x8000, (0..5).collect(), vec![0])]);
    }

    #[test]
    fn the_primitive_takes_32_bit_indices_past_65535_points() {
        // 65 535 points still fit 16-bit indices, 65 536 do not.
        for (n, width) in [(65_535usize, 2usize), (65_536, 4), (70_000, 4)] {
            let frame = frame(n);
            let bytes = bgeo_bytes(&frame);
            let parsed = parse(&bytes);
            assert_eq!(parsed.counts[0] as usize, n);
            assert_eq!(parsed.index_width, width);
            let (kind, indices, words) = &parsed.prims[0];
            assert_eq!(*kind, 0x8000);
            assert!(
                indices.iter().enumerate().all(|(i, &k)| k as usize == i),
                "indices of {n}"
            );
            assert_eq!(words, &[0]);
            let (p, values) = &parsed.points[n - 1];
            let x = frame.positions[n - 1];
            assert_eq!(p, &[x[0], x[1], x[2], 1.0]);
            assert_eq!(int(&values[4]), 3 * (n as i32 - 1) - 1);
            // The point section is 4 + 8 words per point, the primitive `width` bytes per point.
            let fixed = 5 + 4 + 8 * 4;
            let dict: usize = ["v", "density", "id", "micro_rotation"]
                .iter()
                .zip([3, 1, 1, 3])
                .map(|(name, size)| 2 + name.len() + 2 + 4 + 4 * size)
                .sum();
            let prim_dict = 2 + "generator".len() + 2 + 4 + 4 + 2 + "sph".len();
            assert_eq!(bytes.len(), fixed + dict + n * 48 + prim_dict + 8 + n * width + 4 + 2);
        }
    }

    #[test]
    fn the_gzip_variant_decompresses_to_the_plain_bytes() {
        let frame = frame(300);
        let gz = bgeo_gz_bytes(&frame);
        assert_eq!(gz[..2], [0x1f, 0x8b], "gzip magic");
        let mut plain = Vec::new();
        flate2::read::GzDecoder::new(&gz[..]).read_to_end(&mut plain).unwrap();
        assert_eq!(plain, bgeo_bytes(&frame));
        assert!(gz.len() < plain.len());
    }

    #[test]
    fn an_empty_frame_is_a_valid_file_with_its_dictionary_and_no_primitive() {
        let frame = frame(0);
        let bytes = bgeo_bytes(&frame);
        let parsed = parse(&bytes);
        assert_eq!(parsed.counts, [0, 0, 0, 0, 4, 0, 0, 0]);
        assert_eq!(parsed.point_attrs.len(), 4);
        assert!(parsed.points.is_empty() && parsed.prims.is_empty() && parsed.prim_attrs.is_empty());
        let bare = ParticleFrame {
            time_s: 0.0,
            positions: vec![],
            attributes: vec![],
        };
        let bytes = bgeo_bytes(&bare);
        assert_eq!(bytes.len(), 4 + 1 + 4 + 8 * 4 + 2);
        assert_eq!(parse(&bytes).counts, [0; 8]);
        let mut plain = Vec::new();
        flate2::read::GzDecoder::new(&bgeo_gz_bytes(&bare)[..])
            .read_to_end(&mut plain)
            .unwrap();
        assert_eq!(plain, bytes);
    }

    #[test]
    #[should_panic(expected = "attribute `density`")]
    fn an_attribute_of_the_wrong_length_is_refused() {
        let mut frame = frame(3);
        frame.attributes[1].values = AttributeValues::Float(vec![1.0; 2]);
        bgeo_bytes(&frame);
    }
}
