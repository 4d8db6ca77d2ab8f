//! Binary little-endian PLY particle frames, readable by ParaView, Houdini, Blender and
//! splashsurf: `x y z`, then every attribute of the frame (`velocity` as `vx vy vz`, other
//! vectors as `NAME_x NAME_y NAME_z`, scalars as one `float` property, integers as `int`).
//! With every field: `x y z vx vy vz density vorticity vorticity_vector_x .. id` and the
//! registered fields.

use super::particle_frame::{AttributeValues, ParticleFrame};
use std::fmt::Write as _;

/// The PLY property names of one attribute.
fn property_names(name: &str, components: usize) -> Vec<String> {
    match (name, components) {
        ("velocity", 3) => vec!["vx".into(), "vy".into(), "vz".into()],
        (_, 3) => ["x", "y", "z"].iter().map(|c| format!("{name}_{c}")).collect(),
        (_, 1) => vec![name.to_owned()],
        (_, c) => (0..c).map(|k| format!("{name}_{k}")).collect(),
    }
}

/// The PLY bytes of `frame`.
pub fn ply_bytes(frame: &ParticleFrame) -> Vec<u8> {
    let n = frame.len();
    let mut header = String::new();
    let _ = writeln!(
        header,
        "ply\nformat binary_little_endian 1.0\ncomment written by sph (sph-scenes), t = {:e} s",
        frame.time_s
    );
    let _ = writeln!(header, "element vertex {n}");
    for p in ["x", "y", "z"] {
        let _ = writeln!(header, "property float {p}");
    }
    for a in &frame.attributes {
        let ty = match a.values {
            AttributeValues::Float(_) => "float",
            AttributeValues::Int(_) => "int",
        };
        for p in property_names(&a.name, a.components) {
            let _ = writeln!(header, "property {ty} {p}");
        }
    }
    header.push_str("end_header\n");
    let per = 12 + 4 * frame.attributes.iter().map(|a| a.components).sum::<usize>();
    let mut out = Vec::with_capacity(header.len() + per * n);
    out.extend_from_slice(header.as_bytes());
    for i in 0..n {
        for c in frame.positions[i] {
            out.extend_from_slice(&c.to_le_bytes());
        }
        for a in &frame.attributes {
            let range = i * a.components..(i + 1) * a.components;
            match &a.values {
                AttributeValues::Float(v) => v[range].iter().for_each(|x| out.extend_from_slice(&x.to_le_bytes())),
                AttributeValues::Int(v) => v[range].iter().for_each(|x| out.extend_from_slice(&x.to_le_bytes())),
            }
        }
    }
    out
}

#[cfg(test)]
mod tests {
    use super::super::particle_frame::{FieldSelection, ParticleFrame};
    use super::*;
    use sph_core::{Fluid, Vec3};

    #[test]
    fn header_and_payload_sizes_agree() {
        let mut f = Fluid::new(0.01, 1000.0);
        let w = f.register_vector_field("micro_rotation").unwrap();
        f.push(Vec3::new(1.0, 2.0, 3.0), Vec3::new(-1.0, 0.0, 0.5));
        f.push(Vec3::zeros(), Vec3::zeros());
        f.fields.vector_mut(w)[0] = Vec3::new(7.0, 8.0, 9.0);
        let bytes = ply_bytes(&ParticleFrame::of_fluid(&f, 0.0, &FieldSelection::All));
        let text = String::from_utf8_lossy(&bytes);
        let end = text.find("end_header\n").unwrap() + "end_header\n".len();
        assert!(text.contains("element vertex 2"));
        for p in [
            "float vx",
            "float vorticity",
            "float vorticity_vector_z",
            "int id",
            "float micro_rotation_z",
        ] {
            assert!(text.contains(&format!("property {p}\n")), "{p}");
        }
        // x y z, v, density, |omega|, omega, id, micro_rotation.
        let per = 4 * (3 + 3 + 1 + 1 + 3 + 1 + 3);
        assert_eq!(bytes.len() - end, 2 * per);
        let x = f32::from_le_bytes(bytes[end..end + 4].try_into().unwrap());
        assert_eq!(x, 1.0);
        let mz = f32::from_le_bytes(bytes[end + per - 4..end + per].try_into().unwrap());
        assert_eq!(mz, 9.0);
    }
}
