//! A procedural propeller: a cylindrical hub with flat, pitched blades, for the propeller
//! scenes of the MCVSPH paper (Ye et al., CGF 2024, Section 5, Figs. 5, 9, 10 and 12).
//!
//! The paper gives no propeller geometry. Its scene files (methods.md section 11) put "blades
//! of radius about 0.5 m in the horizontal plane, spinning about the vertical axis"; hub size,
//! blade count, chord, thickness and pitch are our plausible choices, every one a parameter.
//!
//! The shape, in the propeller's own frame (axis +y through the origin):
//!
//! - **Hub**: a closed cylinder of radius `hub_radius_m` from `y = -hub_length_m / 2` to
//!   `+hub_length_m / 2`.
//! - **Blades**: `blade_count` blades at equal angles about +y, the first along +x. Each is a
//!   straight plate whose cross-section is a stadium (a rectangle with semicircular leading and
//!   trailing edges) of chord `blade_chord_m` and thickness `blade_thickness_m`, its chord line
//!   tilted out of the plane of rotation by `pitch_angle_deg` about the blade's radial axis
//!   (one angle for the whole span; a real propeller's angle falls with radius). A blade runs
//!   from the axis to the tip; its tip face lies on the cylinder of radius `blade_radius_m`, so
//!   no point is farther from the axis than that. Inside the hub the chord narrows linearly
//!   toward the axis so that the blade's root face stays hidden inside the hub: blades and hub
//!   overlap, with no gap.
//!
//! Spinning with a positive angular velocity about +y (counter-clockwise seen from above), a
//! positive pitch leads with the edge that is higher and pushes the water toward -y.
//!
//! The mesh has `1 + blade_count` components (hub, blades), each closed and outward-wound;
//! they intersect, and the solid is their union.

use super::{MeshBuilder, positive_length};
use crate::mesh::TriangleMesh;
use serde::{Deserialize, Serialize};
use sph_core::{Real, SimError};
use std::f64::consts::PI;

/// Segments around the hub's circumference.
const HUB_SEGMENTS: u32 = 48;
/// Segments on each semicircular edge (leading and trailing) of a blade section.
const EDGE_SEGMENTS: usize = 8;
/// Segments on each flat face (upper and lower) of a blade section.
const FLAT_SEGMENTS: usize = 4;
/// Segments along a blade's span from the hub surface to the tip.
const SPAN_SEGMENTS: usize = 12;
/// The fraction of the hub's radius and half length the blade's root face may reach.
const ROOT_FIT: f64 = 0.9;

/// The propeller's geometry (a scene file's propeller block). Lengths in metres, the pitch in
/// degrees; the defaults fit the paper's propeller (three blades of radius 0.5 m). The paper
/// gives no other dimension: hub, chord, thickness and pitch are plausible choices.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct PropellerParams {
    /// Radius of the cylindrical hub (m). Default 0.08 m.
    pub hub_radius_m: Real,
    /// Length of the hub along the axis (m), centred on the origin. Default 0.2 m.
    pub hub_length_m: Real,
    /// Number of blades, 1 to 12, at equal angles, the first along +x. Default 3 (the paper's
    /// figures show three).
    pub blade_count: u32,
    /// Tip radius: the largest distance of a blade from the axis (m). Default 0.5 m, the
    /// authors' scene files' "blades of radius about 0.5 m".
    pub blade_radius_m: Real,
    /// Blade chord: the width of a blade section from leading to trailing edge (m). Default
    /// 0.2 m.
    pub blade_chord_m: Real,
    /// Blade thickness (m), also the diameter of the rounded leading and trailing edges.
    /// Default 0.03 m: 1.5 particle diameters at the paper's `r = 0.01 m`, so the plate is
    /// resolved.
    pub blade_thickness_m: Real,
    /// Angle of the chord line out of the plane of rotation, about the blade's radial axis
    /// (degrees), the same along the span; positive raises the leading edge (see the module
    /// docs). Default 30 degrees.
    pub pitch_angle_deg: Real,
}

impl Default for PropellerParams {
    fn default() -> Self {
        Self {
            hub_radius_m: 0.08,
            hub_length_m: 0.2,
            blade_count: 3,
            blade_radius_m: 0.5,
            blade_chord_m: 0.2,
            blade_thickness_m: 0.03,
            pitch_angle_deg: 30.0,
        }
    }
}

impl PropellerParams {
    /// Checks every range; errors name the key as `{path}.field` and what is allowed:
    /// positive hub radius and length; `blade_count` in 1..=12; `blade_radius_m` above
    /// `hub_radius_m`; a positive `blade_chord_m` below `2 sqrt(blade_radius_m^2 -
    /// hub_radius_m^2)` (so the tip face clears the hub); a positive `blade_thickness_m` below
    /// the chord and at most `hub_radius_m` and `hub_length_m / 2` (so the root hides in the
    /// hub); `|pitch_angle_deg| < 90`.
    pub fn validate(&self, path: &str) -> Result<(), SimError> {
        positive_length(path, "hub_radius_m", self.hub_radius_m)?;
        positive_length(path, "hub_length_m", self.hub_length_m)?;
        if !(1..=12).contains(&self.blade_count) {
            return Err(SimError::invalid(
                format!("{path}.blade_count"),
                self.blade_count,
                "an integer from 1 to 12",
            ));
        }
        if !(self.blade_radius_m > self.hub_radius_m && self.blade_radius_m.is_finite()) {
            return Err(SimError::invalid(
                format!("{path}.blade_radius_m"),
                self.blade_radius_m,
                format!("a finite length in metres above hub_radius_m ({})", self.hub_radius_m),
            ));
        }
        let (rh, r) = (f64::from(self.hub_radius_m), f64::from(self.blade_radius_m));
        let max_chord = 2.0 * (r * r - rh * rh).sqrt();
        let chord = f64::from(self.blade_chord_m);
        if !(chord > 0.0 && chord < max_chord) {
            return Err(SimError::invalid(
                format!("{path}.blade_chord_m"),
                self.blade_chord_m,
                format!(
                    "a positive length in metres below 2 sqrt(blade_radius_m^2 - hub_radius_m^2) = {max_chord:.6} m"
                ),
            ));
        }
        let max_thickness = self.hub_radius_m.min(0.5 * self.hub_length_m);
        let t = self.blade_thickness_m;
        if !(t > 0.0 && t < self.blade_chord_m && t <= max_thickness) {
            return Err(SimError::invalid(
                format!("{path}.blade_thickness_m"),
                t,
                format!(
                    "a positive length in metres below blade_chord_m ({}) and at most hub_radius_m and \
                     hub_length_m / 2 ({max_thickness})",
                    self.blade_chord_m
                ),
            ));
        }
        if self.pitch_angle_deg.is_nan() || self.pitch_angle_deg.abs() >= 90.0 {
            return Err(SimError::invalid(
                format!("{path}.pitch_angle_deg"),
                self.pitch_angle_deg,
                "an angle in degrees strictly between -90 and 90",
            ));
        }
        Ok(())
    }

    /// The chord at the blade's root (on the axis): the full chord, narrowed so that the root
    /// section lies within `ROOT_FIT` of the hub's radius and half length.
    fn root_chord(&self) -> f64 {
        let (c, t) = (f64::from(self.blade_chord_m), f64::from(self.blade_thickness_m));
        let (rh, half_len) = (f64::from(self.hub_radius_m), 0.5 * f64::from(self.hub_length_m));
        let p = f64::from(self.pitch_angle_deg).to_radians();
        let (sin_p, cos_p) = (p.sin().abs(), p.cos());
        // A section of chord c reaches ((c - t) / 2) cos p + t / 2 from its centre in the plane of
        // rotation and ((c - t) / 2) |sin p| + t / 2 along the axis.
        let mut root = c.min(t + 2.0 * (ROOT_FIT * rh - 0.5 * t) / cos_p);
        if sin_p > 0.0 {
            root = root.min(t + 2.0 * (ROOT_FIT * half_len - 0.5 * t) / sin_p);
        }
        root
    }
}

/// The blade section: a stadium of chord `chord` and thickness `thickness` as `(a, b)` points
/// (`a` along the chord, `b` across it), counter-clockwise, `2 (EDGE_SEGMENTS + FLAT_SEGMENTS)`
/// of them. Every chord gives the same number of points in the same order.
fn stadium(chord: f64, thickness: f64) -> Vec<(f64, f64)> {
    let rho = 0.5 * thickness;
    let flat = 0.5 * (chord - thickness);
    let mut points = Vec::with_capacity(2 * (EDGE_SEGMENTS + FLAT_SEGMENTS));
    for side in [1.0, -1.0] {
        // The rounded edge at a = side * flat, from b = -side * rho to b = side * rho.
        for k in 0..EDGE_SEGMENTS {
            let angle = -0.5 * PI + PI * k as f64 / EDGE_SEGMENTS as f64;
            points.push((side * (flat + rho * angle.cos()), side * rho * angle.sin()));
        }
        // The flat face at b = side * rho, from a = side * flat to a = -side * flat.
        for k in 0..FLAT_SEGMENTS {
            let a = flat - 2.0 * flat * k as f64 / FLAT_SEGMENTS as f64;
            points.push((side * a, side * rho));
        }
    }
    points
}

/// The propeller as a triangle mesh about the +y axis through the origin (see the module
/// docs): `1 + blade_count` closed, outward-wound components that overlap. Parameters are
/// expected to pass [`PropellerParams::validate`]. At the defaults: 2 208 triangles (192 for
/// the hub, 672 per blade).
pub fn propeller_mesh(params: &PropellerParams) -> TriangleMesh {
    let rh = f64::from(params.hub_radius_m);
    let half_len = 0.5 * f64::from(params.hub_length_m);
    let tip = f64::from(params.blade_radius_m);
    let chord = f64::from(params.blade_chord_m);
    let thickness = f64::from(params.blade_thickness_m);
    let pitch = f64::from(params.pitch_angle_deg).to_radians();

    let mut mesh = MeshBuilder::default();

    // Hub: rings counter-clockwise about +y (from +z toward +x), bottom to top.
    let hub_ring = |y: f64| -> Vec<[f64; 3]> {
        (0..HUB_SEGMENTS)
            .map(|k| {
                let angle = 2.0 * PI * f64::from(k) / f64::from(HUB_SEGMENTS);
                [rh * angle.sin(), y, rh * angle.cos()]
            })
            .collect()
    };
    let bottom = mesh.ring(&hub_ring(-half_len));
    let top = mesh.ring(&hub_ring(half_len));
    mesh.join_rings(bottom, top, HUB_SEGMENTS);
    let bottom_center = mesh.vertex([0.0, -half_len, 0.0]);
    let top_center = mesh.vertex([0.0, half_len, 0.0]);
    mesh.fan(bottom_center, bottom, HUB_SEGMENTS, false);
    mesh.fan(top_center, top, HUB_SEGMENTS, true);

    let root_section = stadium(params.root_chord(), thickness);
    let section = stadium(chord, thickness);
    let n = section.len() as u32;
    let (sin_p, cos_p) = pitch.sin_cos();
    for blade in 0..params.blade_count {
        let phi = 2.0 * PI * f64::from(blade) / f64::from(params.blade_count);
        // Radial axis e_r (the rotation of +x by phi about +y), tangential e_t = y x e_r (the
        // direction of motion under positive spin), chord direction d and thickness direction
        // m, pitched about e_r; (e_r, d, m) is right-handed, so counter-clockwise (a, b)
        // sections run counter-clockwise about e_r.
        let e_r = [phi.cos(), 0.0, -phi.sin()];
        let e_t = [e_r[2], 0.0, -e_r[0]];
        let d = [cos_p * e_t[0], sin_p, cos_p * e_t[2]];
        let m = [-sin_p * e_t[0], cos_p, -sin_p * e_t[2]];
        let point = |s: f64, a: f64, b: f64| -> [f64; 3] {
            [
                s * e_r[0] + a * d[0] + b * m[0],
                a * d[1] + b * m[1],
                s * e_r[2] + a * d[2] + b * m[2],
            ]
        };
        let mut part = MeshBuilder::default();
        // Root on the axis (narrowed chord), then the full section from the hub surface to the
        // tip face on the cylinder of radius `tip`: a section point at tangential offset tau
        // ends at s = sqrt(tip^2 - tau^2), and the stations between are spaced evenly per point.
        let mut rings = vec![part.ring(&root_section.iter().map(|&(a, b)| point(0.0, a, b)).collect::<Vec<_>>())];
        for j in 0..=SPAN_SEGMENTS {
            let f = j as f64 / SPAN_SEGMENTS as f64;
            let ring: Vec<[f64; 3]> = section
                .iter()
                .map(|&(a, b)| {
                    let tau = a * cos_p - b * sin_p;
                    let end = (tip * tip - tau * tau).sqrt();
                    point(rh + f * (end - rh), a, b)
                })
                .collect();
            rings.push(part.ring(&ring));
        }
        for w in rings.windows(2) {
            part.join_rings(w[0], w[1], n);
        }
        let root_center = part.vertex(point(0.0, 0.0, 0.0));
        let tip_center = part.vertex(point(tip, 0.0, 0.0));
        part.fan(root_center, rings[0], n, false);
        part.fan(tip_center, rings[rings.len() - 1], n, true);
        mesh.append(part);
    }
    mesh.build()
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::procedural::checks;

    #[test]
    fn defaults_validate_and_bad_values_name_their_key() {
        let ok = PropellerParams::default();
        assert!(ok.validate("propeller").is_ok());
        let cases: Vec<(&str, PropellerParams)> = vec![
            (
                "hub_radius_m",
                PropellerParams {
                    hub_radius_m: 0.0,
                    ..ok.clone()
                },
            ),
            (
                "hub_length_m",
                PropellerParams {
                    hub_length_m: -0.1,
                    ..ok.clone()
                },
            ),
            (
                "hub_length_m",
                PropellerParams {
                    hub_length_m: Real::NAN,
                    ..ok.clone()
                },
            ),
            (
                "blade_count",
                PropellerParams {
                    blade_count: 0,
                    ..ok.clone()
                },
            ),
            (
                "blade_count",
                PropellerParams {
                    blade_count: 13,
                    ..ok.clone()
                },
            ),
            (
                "blade_radius_m",
                PropellerParams {
                    blade_radius_m: 0.08,
                    ..ok.clone()
                },
            ),
            (
                "blade_radius_m",
                PropellerParams {
                    blade_radius_m: Real::INFINITY,
                    ..ok.clone()
                },
            ),
            (
                "blade_chord_m",
                PropellerParams {
                    blade_chord_m: 0.0,
                    ..ok.clone()
                },
            ),
            (
                "blade_chord_m",
                PropellerParams {
                    blade_chord_m: 1.0,
                    ..ok.clone()
                },
            ),
            (
                "blade_thickness_m",
                PropellerParams {
                    blade_thickness_m: 0.0,
                    ..ok.clone()
                },
            ),
            (
                "blade_thickness_m",
                PropellerParams {
                    blade_thickness_m: 0.09,
                    ..ok.clone()
                },
            ),
            (
                "blade_thickness_m",
                PropellerParams {
                    blade_thickness_m: 0.2,
                    ..ok.clone()
                },
            ),
            (
                "pitch_angle_deg",
                PropellerParams {
                    pitch_angle_deg: 90.0,
                    ..ok.clone()
                },
            ),
            (
                "pitch_angle_deg",
                PropellerParams {
                    pitch_angle_deg: -95.0,
                    ..ok.clone()
                },
            ),
        ];
        for (field, bad) in cases {
            let msg = bad.validate("scene.propeller").unwrap_err().to_string();
            assert!(msg.contains(&format!("scene.propeller.{field}")), "{msg}");
        }
    }

    /// The section area of a stadium of chord `c` and thickness `t`.
    fn stadium_area(c: f64, t: f64) -> f64 {
        (c - t) * t + PI * t * t / 4.0
    }

    fn shapes() -> Vec<PropellerParams> {
        let d = PropellerParams::default();
        vec![
            d.clone(),
            PropellerParams {
                blade_count: 1,
                pitch_angle_deg: 0.0,
                ..d.clone()
            },
            PropellerParams {
                blade_count: 5,
                pitch_angle_deg: -60.0,
                blade_chord_m: 0.3,
                ..d.clone()
            },
            PropellerParams {
                blade_count: 12,
                hub_radius_m: 0.2,
                hub_length_m: 0.1,
                ..d.clone()
            },
        ]
    }

    #[test]
    fn every_component_is_closed_oriented_and_has_positive_volume() {
        for p in shapes() {
            p.validate("p").unwrap();
            let mesh = propeller_mesh(&p);
            checks::assert_closed_and_oriented(&mesh);
            let parts = checks::components(&mesh);
            assert_eq!(parts.len(), 1 + p.blade_count as usize, "{p:?}");
            for part in &parts {
                assert!(checks::signed_volume_of(&mesh, part) > 0.0, "{p:?}");
            }
            let min_area = checks::min_triangle_area(&mesh);
            assert!(min_area > 1e-12, "{p:?}: smallest triangle {min_area:e} m^2");
        }
    }

    #[test]
    fn default_mesh_size() {
        let mesh = propeller_mesh(&PropellerParams::default());
        assert_eq!(mesh.triangles.len(), 2208);
        println!(
            "propeller: {} vertices, {} triangles",
            mesh.vertices.len(),
            mesh.triangles.len()
        );
    }

    #[test]
    fn volume_matches_hub_cylinder_plus_blade_plates() {
        for p in shapes() {
            let mesh = propeller_mesh(&p);
            let (rh, len) = (f64::from(p.hub_radius_m), f64::from(p.hub_length_m));
            let (r, c, t) = (
                f64::from(p.blade_radius_m),
                f64::from(p.blade_chord_m),
                f64::from(p.blade_thickness_m),
            );
            // Components overlap, so the signed volume counts each in full: a hub cylinder plus,
            // per blade, the root wedge (chord linear from root to full over the hub radius, the
            // area linear in the chord) and the plate from the hub surface to the tip.
            let root = rh * stadium_area(0.5 * (p.root_chord() + c), t);
            let plate = (r - rh) * stadium_area(c, t);
            let expected = PI * rh * rh * len + f64::from(p.blade_count) * (root + plate);
            let got = checks::signed_volume(&mesh);
            let rel = (got - expected) / expected;
            println!(
                "propeller {p:?}: volume {got:.6e} m^3, estimate {expected:.6e} m^3, {:+.3} %",
                100.0 * rel
            );
            assert!(rel.abs() < 0.02, "{p:?}: {got} vs {expected}");
        }
    }

    #[test]
    fn bounds_match_tip_radius_and_hub_length() {
        for p in shapes() {
            let mesh = propeller_mesh(&p);
            let r = f64::from(p.blade_radius_m);
            let max_radius = (0..mesh.vertices.len() as u32)
                .map(|i| {
                    let v = checks::v(&mesh, i);
                    v[0].hypot(v[2])
                })
                .fold(0.0, f64::max);
            assert!((max_radius - r).abs() < 1e-5 * r, "{p:?}: {max_radius}");
            let (lo, hi) = checks::bounds(&mesh);
            // The first blade's tip centre is at (r, 0, 0).
            assert!((hi[0] - r).abs() < 1e-5 * r, "{p:?}: x max {}", hi[0]);
            let (c, t) = (f64::from(p.blade_chord_m), f64::from(p.blade_thickness_m));
            let pitch = f64::from(p.pitch_angle_deg).to_radians();
            let blade_half_height = 0.5 * (c - t) * pitch.sin().abs() + 0.5 * t;
            let half_height = (0.5 * f64::from(p.hub_length_m)).max(blade_half_height);
            // The rounded edges are polygons: their highest point may fall between vertices.
            let facet = 0.5 * t * (1.0 - (PI / EDGE_SEGMENTS as f64).cos()) + 1e-6;
            for extent in [hi[1], -lo[1]] {
                assert!(
                    extent <= half_height + 1e-6 && extent >= half_height - facet,
                    "{p:?}: y {lo:?} {hi:?}"
                );
            }
            println!(
                "propeller {p:?}: max radius {max_radius:.7} m, y in [{:.6}, {:.6}]",
                lo[1], hi[1]
            );
        }
    }

    #[test]
    fn blade_thickness_at_mid_span_is_as_asked() {
        for p in shapes() {
            let mesh = propeller_mesh(&p);
            let (rh, r, t) = (
                f64::from(p.hub_radius_m),
                f64::from(p.blade_radius_m),
                f64::from(p.blade_thickness_m),
            );
            let pitch = f64::from(p.pitch_angle_deg).to_radians();
            // The first blade lies along +x: e_t = -z, the thickness direction m = (0, cos p,
            // sin p), the chord direction (0, sin p, -cos p). Shoot along m through a point a
            // little off mid-chord and off the span stations.
            let s = rh + 0.537 * (r - rh);
            let a = 0.013 * f64::from(p.blade_chord_m);
            let origin = [s, a * pitch.sin(), -a * pitch.cos()];
            let dir = [0.0, pitch.cos(), pitch.sin()];
            let hits = checks::ray_hits(&mesh, &mesh.triangles, origin, dir);
            assert_eq!(hits.len(), 2, "{p:?}: {hits:?}");
            let measured = hits[1] - hits[0];
            println!("propeller {p:?}: thickness {measured:.7} m (asked {t} m)");
            assert!((measured - t).abs() < 1e-5, "{p:?}: {measured}");
        }
    }

    #[test]
    fn blade_roots_hide_inside_the_hub() {
        for p in shapes() {
            let mesh = propeller_mesh(&p);
            let (rh, half_len) = (f64::from(p.hub_radius_m), 0.5 * f64::from(p.hub_length_m));
            let ring = 2 * (EDGE_SEGMENTS + FLAT_SEGMENTS) as u32;
            // Each blade's vertices start with its root ring.
            let per_blade = ring * (SPAN_SEGMENTS as u32 + 2) + 2;
            let hub_vertices = 2 * HUB_SEGMENTS + 2;
            for blade in 0..p.blade_count {
                for i in 0..ring {
                    let v = checks::v(&mesh, hub_vertices + blade * per_blade + i);
                    assert!(
                        v[0].hypot(v[2]) < rh && v[1].abs() < half_len,
                        "{p:?}: root vertex {v:?}"
                    );
                }
            }
        }
    }
}
