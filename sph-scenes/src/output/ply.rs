//! Binary little-endian PLY particle frames, readable by ParaView, Houdini, Blender and
//! splashsurf: `x y z vx vy vz density vorticity id`, then every field registered on the
//! fluid (scalars as one property, vectors as `name_x name_y name_z`).

// PLY stores 32-bit floats whatever `Real` is: the casts are no-ops for f32 only.
#![allow(clippy::unnecessary_cast)]

use sph_core::{FieldView, Fluid};
use std::fmt::Write as _;

/// The PLY bytes of the fluid's current state (positions in m, velocities in m/s, density
/// in kg/m^3, vorticity magnitude in 1/s).
pub fn ply_bytes(fluid: &Fluid) -> Vec<u8> {
    let fields = fluid.fields.named();
    let n = fluid.len();
    let mut header = String::new();
    let _ = writeln!(
        header,
        "ply\nformat binary_little_endian 1.0\ncomment written by sph (sph-scenes)"
    );
    let _ = writeln!(header, "element vertex {n}");
    for p in ["x", "y", "z", "vx", "vy", "vz", "density", "vorticity"] {
        let _ = writeln!(header, "property float {p}");
    }
    let _ = writeln!(header, "property uint id");
    for f in &fields {
        match f.data {
            FieldView::Scalar(_) => {
                let _ = writeln!(header, "property float {}", f.name);
            }
            FieldView::Vector(_) => {
                for c in ["x", "y", "z"] {
                    let _ = writeln!(header, "property float {}_{c}", f.name);
                }
            }
        }
    }
    header.push_str("end_header\n");
    let per = 4 * 9
        + fields
            .iter()
            .map(|f| if matches!(f.data, FieldView::Scalar(_)) { 4 } else { 12 })
            .sum::<usize>();
    let mut out = Vec::with_capacity(header.len() + per * n);
    out.extend_from_slice(header.as_bytes());
    let put = |v: f32, out: &mut Vec<u8>| out.extend_from_slice(&v.to_le_bytes());
    for i in 0..n {
        let (x, v) = (fluid.positions[i], fluid.velocities[i]);
        for c in [
            x.x,
            x.y,
            x.z,
            v.x,
            v.y,
            v.z,
            fluid.densities[i],
            fluid.vorticity[i].norm(),
        ] {
            put(c as f32, &mut out);
        }
        out.extend_from_slice(&fluid.ids[i].to_le_bytes());
        for f in &fields {
            match f.data {
                FieldView::Scalar(s) => put(s[i] as f32, &mut out),
                FieldView::Vector(s) => {
                    for c in s[i].iter() {
                        put(*c as f32, &mut out);
                    }
                }
            }
        }
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;
    use sph_core::Vec3;

    #[test]
    fn header_and_payload_sizes_agree() {
        let mut f = Fluid::new(0.01, 1000.0);
        let w = f.register_vector_field("micro_rotation").unwrap();
        f.push(Vec3::new(1.0, 2.0, 3.0), Vec3::new(-1.0, 0.0, 0.5));
        f.push(Vec3::zeros(), Vec3::zeros());
        f.fields.vector_mut(w)[0] = Vec3::new(7.0, 8.0, 9.0);
        let bytes = ply_bytes(&f);
        let text = String::from_utf8_lossy(&bytes);
        let end = text.find("end_header\n").unwrap() + "end_header\n".len();
        assert!(text.contains("element vertex 2"));
        assert!(text.contains("property float micro_rotation_z"));
        let per = 8 * 4 + 4 + 3 * 4;
        assert_eq!(bytes.len() - end, 2 * per);
        let x = f32::from_le_bytes(bytes[end..end + 4].try_into().unwrap());
        assert_eq!(x, 1.0);
        let mz = f32::from_le_bytes(bytes[end + per - 4..end + per].try_into().unwrap());
        assert_eq!(mz, 9.0);
    }
}
