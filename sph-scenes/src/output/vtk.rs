//! VTK particle frames for ParaView (and VisIt, meshio, pyvista, splashsurf):
//!
//! - [`vtu_bytes`]: the XML unstructured-grid format (`.vtu`, VTK file format version 1.0),
//!   little-endian binary data in one appended section, base64-encoded as VTK's own writer
//!   does by default (so that the file is valid XML, and readers that accept only encoded
//!   appended data, such as the `vtkio` crate splashsurf 0.14 uses, read it too): each array
//!   a 64-bit byte count followed by its bytes, encoded together; one vertex cell
//!   (`VTK_VERTEX`, type 1) per particle so that ParaView draws the points without a `Glyph`
//!   filter, and every attribute as a point-data array of its name (vectors as 3-component
//!   arrays);
//! - [`legacy_vtk_bytes`]: the legacy format (`.vtk`, `DataFile Version 3.0`, binary, so
//!   big-endian as that format requires), an unstructured grid of vertex cells with the same
//!   point data, for readers that know only the legacy format;
//! - [`PvdCollection`]: the `.pvd` collection listing each frame's file with its simulated
//!   time, so that ParaView plays a sequence at the right times.
//!
//! Layouts follow "VTK File Formats" (Kitware, VTK User's Guide, chapter 19, and the VTK
//! file-format documentation at docs.vtk.org).

use super::particle_frame::{AttributeValues, ParticleFrame};
use std::fmt::Write as _;

/// The VTK data-type name of an attribute's values.
fn vtk_type(values: &AttributeValues) -> &'static str {
    match values {
        AttributeValues::Float(_) => "Float32",
        AttributeValues::Int(_) => "Int32",
    }
}

/// An XML-safe attribute value (field names are identifiers, but a registered field may be
/// named by a downstream crate).
fn xml_escape(s: &str) -> String {
    s.replace('&', "&amp;")
        .replace('<', "&lt;")
        .replace('>', "&gt;")
        .replace('"', "&quot;")
}

/// The bytes of one appended-data block: its byte count as a UInt64, then the data.
fn block(data: &[u8]) -> Vec<u8> {
    let mut out = Vec::with_capacity(8 + data.len());
    out.extend_from_slice(&(data.len() as u64).to_le_bytes());
    out.extend_from_slice(data);
    out
}

/// The little-endian bytes of `values`.
fn le_bytes<T: Copy, const N: usize>(values: &[T], bytes: impl Fn(T) -> [u8; N]) -> Vec<u8> {
    values.iter().flat_map(|v| bytes(*v)).collect()
}

/// The `.vtu` bytes of `frame`: points, vertex cells and every attribute as point data.
pub fn vtu_bytes(frame: &ParticleFrame) -> Vec<u8> {
    use base64::Engine as _;
    let n = frame.len();
    let positions: Vec<f32> = frame.positions.iter().flatten().copied().collect();
    let connectivity: Vec<i64> = (0..n as i64).collect();
    let offsets: Vec<i64> = (1..=n as i64).collect();
    let mut blocks: Vec<Vec<u8>> = vec![
        block(&le_bytes(&positions, f32::to_le_bytes)),
        block(&le_bytes(&connectivity, i64::to_le_bytes)),
        block(&le_bytes(&offsets, i64::to_le_bytes)),
        block(&vec![1u8; n]), // VTK_VERTEX
    ];
    for a in &frame.attributes {
        blocks.push(block(&match &a.values {
            AttributeValues::Float(v) => le_bytes(v, f32::to_le_bytes),
            AttributeValues::Int(v) => le_bytes(v, i32::to_le_bytes),
        }));
    }
    // Each block is encoded on its own; offsets count encoded characters after the `_`.
    let engine = base64::engine::general_purpose::STANDARD;
    let encoded: Vec<String> = blocks.iter().map(|b| engine.encode(b)).collect();
    let mut at = Vec::with_capacity(encoded.len());
    let mut offset = 0usize;
    for e in &encoded {
        at.push(offset);
        offset += e.len();
    }
    let (points_at, connectivity_at, offsets_at, types_at) = (at[0], at[1], at[2], at[3]);
    let attribute_at = &at[4..];

    let mut xml = String::with_capacity(offset + 4096);
    let _ = writeln!(xml, "<?xml version=\"1.0\"?>");
    let _ = writeln!(
        xml,
        "<VTKFile type=\"UnstructuredGrid\" version=\"1.0\" byte_order=\"LittleEndian\" header_type=\"UInt64\">"
    );
    let _ = writeln!(xml, "  <UnstructuredGrid>");
    let _ = writeln!(xml, "    <FieldData>");
    let _ = writeln!(
        xml,
        "      <DataArray type=\"Float64\" Name=\"TimeValue\" NumberOfTuples=\"1\" format=\"ascii\">{:e}</DataArray>",
        frame.time_s
    );
    let _ = writeln!(xml, "    </FieldData>");
    let _ = writeln!(xml, "    <Piece NumberOfPoints=\"{n}\" NumberOfCells=\"{n}\">");
    let _ = writeln!(xml, "      <PointData>");
    for (a, at) in frame.attributes.iter().zip(attribute_at) {
        let _ = writeln!(
            xml,
            "        <DataArray type=\"{}\" Name=\"{}\" NumberOfComponents=\"{}\" format=\"appended\" offset=\"{at}\"/>",
            vtk_type(&a.values),
            xml_escape(&a.name),
            a.components
        );
    }
    let _ = writeln!(xml, "      </PointData>");
    let _ = writeln!(xml, "      <Points>");
    let _ = writeln!(
        xml,
        "        <DataArray type=\"Float32\" Name=\"Points\" NumberOfComponents=\"3\" format=\"appended\" offset=\"{points_at}\"/>"
    );
    let _ = writeln!(xml, "      </Points>");
    let _ = writeln!(xml, "      <Cells>");
    for (name, ty, at) in [
        ("connectivity", "Int64", connectivity_at),
        ("offsets", "Int64", offsets_at),
        ("types", "UInt8", types_at),
    ] {
        let _ = writeln!(
            xml,
            "        <DataArray type=\"{ty}\" Name=\"{name}\" format=\"appended\" offset=\"{at}\"/>"
        );
    }
    let _ = writeln!(xml, "      </Cells>");
    let _ = writeln!(xml, "    </Piece>");
    let _ = writeln!(xml, "  </UnstructuredGrid>");
    xml.push_str("  <AppendedData encoding=\"base64\">\n   _");
    for e in &encoded {
        xml.push_str(e);
    }
    xml.push_str("\n  </AppendedData>\n</VTKFile>\n");
    xml.into_bytes()
}

/// The legacy `.vtk` bytes of `frame` (binary, big-endian): an unstructured grid of vertex
/// cells, scalars as `SCALARS`, vectors as `VECTORS`, integers as `int` scalars.
pub fn legacy_vtk_bytes(frame: &ParticleFrame) -> Vec<u8> {
    let n = frame.len();
    let mut out = Vec::with_capacity(n * (12 + 12 + frame.attributes.len() * 12) + 512);
    let text = |out: &mut Vec<u8>, s: &str| out.extend_from_slice(s.as_bytes());
    text(
        &mut out,
        &format!(
            "# vtk DataFile Version 3.0\nsph particles, t = {:e} s\nBINARY\nDATASET UNSTRUCTURED_GRID\nPOINTS {n} float\n",
            frame.time_s
        ),
    );
    for p in &frame.positions {
        for c in p {
            out.extend_from_slice(&c.to_be_bytes());
        }
    }
    text(&mut out, &format!("\nCELLS {n} {}\n", 2 * n));
    for i in 0..n as i32 {
        out.extend_from_slice(&1i32.to_be_bytes());
        out.extend_from_slice(&i.to_be_bytes());
    }
    text(&mut out, &format!("\nCELL_TYPES {n}\n"));
    for _ in 0..n {
        out.extend_from_slice(&1i32.to_be_bytes());
    }
    text(&mut out, "\n");
    if !frame.attributes.is_empty() {
        text(&mut out, &format!("POINT_DATA {n}\n"));
    }
    for a in &frame.attributes {
        // Legacy names may not hold white space.
        let name: String = a
            .name
            .chars()
            .map(|c| if c.is_whitespace() { '_' } else { c })
            .collect();
        match (&a.values, a.components) {
            (AttributeValues::Float(v), 3) => {
                text(&mut out, &format!("VECTORS {name} float\n"));
                v.iter().for_each(|x| out.extend_from_slice(&x.to_be_bytes()));
            }
            (AttributeValues::Float(v), c) => {
                text(&mut out, &format!("SCALARS {name} float {c}\nLOOKUP_TABLE default\n"));
                v.iter().for_each(|x| out.extend_from_slice(&x.to_be_bytes()));
            }
            (AttributeValues::Int(v), c) => {
                text(&mut out, &format!("SCALARS {name} int {c}\nLOOKUP_TABLE default\n"));
                v.iter().for_each(|x| out.extend_from_slice(&x.to_be_bytes()));
            }
        }
        text(&mut out, "\n");
    }
    out
}

/// A ParaView collection (`.pvd`): each frame's file, relative to the collection's folder,
/// with its simulated time.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct PvdCollection {
    entries: Vec<(f64, String)>,
}

impl PvdCollection {
    /// An empty collection.
    pub fn new() -> Self {
        Self::default()
    }

    /// A collection of these (time, file) entries.
    pub fn from_entries(entries: Vec<(f64, String)>) -> Self {
        Self { entries }
    }

    /// The (time, file) entries, in order.
    pub fn entries(&self) -> &[(f64, String)] {
        &self.entries
    }

    /// Adds the frame `file` at `time_s`.
    pub fn push(&mut self, time_s: f64, file: impl Into<String>) {
        self.entries.push((time_s, file.into()));
    }

    /// The frames listed, in order.
    pub fn len(&self) -> usize {
        self.entries.len()
    }

    /// Whether no frame is listed.
    pub fn is_empty(&self) -> bool {
        self.entries.is_empty()
    }

    /// The collection's XML.
    pub fn to_xml(&self) -> String {
        let mut xml = String::from(
            "<?xml version=\"1.0\"?>\n<VTKFile type=\"Collection\" version=\"0.1\" byte_order=\"LittleEndian\">\n  <Collection>\n",
        );
        for (t, file) in &self.entries {
            let _ = writeln!(
                xml,
                "    <DataSet timestep=\"{t:e}\" group=\"\" part=\"0\" file=\"{}\"/>",
                xml_escape(file)
            );
        }
        xml.push_str("  </Collection>\n</VTKFile>\n");
        xml
    }
}

#[cfg(test)]
mod tests {
    use super::super::particle_frame::FrameAttribute;
    use super::*;

    fn frame() -> ParticleFrame {
        ParticleFrame {
            time_s: 0.25,
            positions: vec![[1.0, 2.0, 3.0], [-1.0, 0.5, 0.0]],
            attributes: vec![
                FrameAttribute {
                    name: "velocity".into(),
                    components: 3,
                    values: AttributeValues::Float(vec![0.1, 0.2, 0.3, 0.4, 0.5, 0.6]),
                },
                FrameAttribute {
                    name: "density".into(),
                    components: 1,
                    values: AttributeValues::Float(vec![998.0, 1002.0]),
                },
                FrameAttribute {
                    name: "id".into(),
                    components: 1,
                    values: AttributeValues::Int(vec![7, 9]),
                },
            ],
        }
    }

    /// A reader of the appended section written from the format's description: the
    /// `offset` of the array named `name` counts base64 characters after the `_` to the
    /// array's encoding of a UInt64 byte count and the data.
    fn appended_array(bytes: &[u8], name: &str) -> Vec<u8> {
        use base64::Engine as _;
        let text = String::from_utf8(bytes.to_vec()).expect("an encoded file is text");
        let tag = text
            .find(&format!("Name=\"{name}\""))
            .unwrap_or_else(|| panic!("no array {name}"));
        let rest = &text[tag..];
        let off_at = rest.find("offset=\"").unwrap() + "offset=\"".len();
        let offset: usize = rest[off_at..rest[off_at..].find('"').unwrap() + off_at]
            .parse()
            .unwrap();
        let data = &text[text.find(" _").unwrap() + 2..];
        // The byte count's 8 bytes and the data are one base64 run of 4-character groups.
        let head = base64::engine::general_purpose::STANDARD
            .decode(&data[offset..offset + 12])
            .unwrap();
        let len = u64::from_le_bytes(head[..8].try_into().unwrap()) as usize;
        let chars = (8 + len).div_ceil(3) * 4;
        let all = base64::engine::general_purpose::STANDARD
            .decode(&data[offset..offset + chars])
            .unwrap();
        all[8..].to_vec()
    }

    fn f32s(b: &[u8]) -> Vec<f32> {
        b.chunks_exact(4)
            .map(|c| f32::from_le_bytes(c.try_into().unwrap()))
            .collect()
    }

    #[test]
    fn vtu_arrays_read_back_by_their_offsets() {
        let bytes = vtu_bytes(&frame());
        let head = String::from_utf8_lossy(&bytes[..600]);
        assert!(head.contains("NumberOfPoints=\"2\" NumberOfCells=\"2\""), "{head}");
        assert_eq!(f32s(&appended_array(&bytes, "Points")), [1.0, 2.0, 3.0, -1.0, 0.5, 0.0]);
        assert_eq!(
            f32s(&appended_array(&bytes, "velocity")),
            [0.1, 0.2, 0.3, 0.4, 0.5, 0.6]
        );
        assert_eq!(f32s(&appended_array(&bytes, "density")), [998.0, 1002.0]);
        let ids: Vec<i32> = appended_array(&bytes, "id")
            .chunks_exact(4)
            .map(|c| i32::from_le_bytes(c.try_into().unwrap()))
            .collect();
        assert_eq!(ids, [7, 9]);
        let offsets: Vec<i64> = appended_array(&bytes, "offsets")
            .chunks_exact(8)
            .map(|c| i64::from_le_bytes(c.try_into().unwrap()))
            .collect();
        assert_eq!(offsets, [1, 2]);
        assert_eq!(appended_array(&bytes, "types"), [1, 1]);
        assert!(bytes.ends_with(b"</VTKFile>\n"));
    }

    #[test]
    fn empty_frames_are_whole_files() {
        let empty = ParticleFrame {
            time_s: 0.0,
            positions: vec![],
            attributes: vec![],
        };
        let bytes = vtu_bytes(&empty);
        assert!(String::from_utf8_lossy(&bytes).contains("NumberOfPoints=\"0\""));
        assert!(appended_array(&bytes, "Points").is_empty());
        let legacy = String::from_utf8(legacy_vtk_bytes(&empty)).unwrap();
        assert!(legacy.contains("POINTS 0 float") && !legacy.contains("POINT_DATA"));
    }

    #[test]
    fn legacy_sections_are_big_endian_and_sized() {
        let bytes = legacy_vtk_bytes(&frame());
        let find = |s: &str| bytes.windows(s.len()).position(|w| w == s.as_bytes()).unwrap() + s.len();
        let p = find("POINTS 2 float\n");
        let x1 = f32::from_be_bytes(bytes[p + 12..p + 16].try_into().unwrap());
        assert_eq!(x1, -1.0);
        let c = find("CELLS 2 4\n");
        assert_eq!(i32::from_be_bytes(bytes[c + 12..c + 16].try_into().unwrap()), 1);
        let v = find("VECTORS velocity float\n");
        assert_eq!(f32::from_be_bytes(bytes[v + 20..v + 24].try_into().unwrap()), 0.6);
        let i = find("SCALARS id int 1\nLOOKUP_TABLE default\n");
        assert_eq!(i32::from_be_bytes(bytes[i + 4..i + 8].try_into().unwrap()), 9);
    }

    #[test]
    fn pvd_lists_files_with_times() {
        let mut pvd = PvdCollection::new();
        pvd.push(0.0, "frame_00000.vtu");
        pvd.push(1.0 / 60.0, "frame_00001.vtu");
        let xml = pvd.to_xml();
        assert!(xml.contains("timestep=\"1.6666666666666666e-2\""), "{xml}");
        assert!(xml.contains("file=\"frame_00001.vtu\""));
        assert_eq!(pvd.len(), 2);
    }
}
