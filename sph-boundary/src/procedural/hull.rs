//! A procedural boat hull for the MCVSPH paper's boat scene (Ye et al., CGF 2024, Section 5,
//! Fig. 12: a boat moving forward, pushed by a propeller at 60 r/min).
//!
//! The paper gives no hull geometry; this is a plausible small-boat shape at the scale of a 2
//! to 6 m basin, every dimension a parameter. In the hull's own frame (bow toward +x, up +y):
//!
//! - **Length**: `x` from `-length_m / 2` (a flat, vertical transom stern) to `+length_m / 2`
//!   (the stem).
//! - **Cross-section**: keel at `y = 0`, a flat closed deck at `y = depth_m`, half-breadth at
//!   height `y` of `beam_m / 2 * (1 - ((depth_m - y) / depth_m)^n)^(1/n)` with
//!   `n = `[`SECTION_EXPONENT`] (a superellipse's lower half): full beam at the deck, the sides
//!   vertical there, narrowing in a rounded V to the keel.
//! - **Plan**: the section keeps its full breadth over the stern part (the parallel midbody)
//!   and, over the front `bow_fraction` of the length, is scaled across by `1 - u^2` (`u` from 0
//!   at the start of the bow to 1 at the stem): a parabolic waterline that joins the midbody
//!   with a continuous tangent and closes in a vertical stem line at `x = length_m / 2`.
//!
//! The depth scales neither along the length nor with the bow (no sheer, no keel rise). The mesh
//! is one closed, outward-wound component.

use super::{MeshBuilder, positive_length};
use crate::mesh::TriangleMesh;
use serde::{Deserialize, Serialize};
use sph_core::{Real, SimError};
use std::f64::consts::FRAC_PI_2;

/// The exponent `n` of the superellipse cross-section: 2 would be a half ellipse (a round
/// bilge), larger values a flatter bottom and harder bilge, 1 a straight V. 2.5: a rounded V.
pub const SECTION_EXPONENT: f64 = 2.5;
/// Segments on each side of the section, from the keel to the deck edge.
const SIDE_SEGMENTS: usize = 12;
/// Segments across the deck.
const DECK_SEGMENTS: usize = 8;
/// Segments along the parallel midbody.
const MIDBODY_SEGMENTS: usize = 16;
/// Segments along the bow, the last one closing at the stem.
const BOW_SEGMENTS: usize = 16;

/// The hull's geometry (a scene file's hull block), lengths in metres. The defaults are a
/// small boat for a basin a few metres across; the paper gives no dimensions.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct HullParams {
    /// Overall length from transom to stem, along x (m). Default 1.2 m.
    pub length_m: Real,
    /// Beam: the largest breadth, at the deck of the midbody, along z (m). Default 0.4 m.
    pub beam_m: Real,
    /// Depth from keel (y = 0) to deck (m). Default 0.25 m.
    pub depth_m: Real,
    /// The front fraction of the length over which the hull narrows to the stem, in (0, 1].
    /// Default 0.3.
    pub bow_fraction: Real,
}

impl Default for HullParams {
    fn default() -> Self {
        Self {
            length_m: 1.2,
            beam_m: 0.4,
            depth_m: 0.25,
            bow_fraction: 0.3,
        }
    }
}

impl HullParams {
    /// Checks every range; errors name the key as `{path}.field` and what is allowed: positive,
    /// finite `length_m`, `beam_m`, `depth_m`; `bow_fraction` in (0, 1].
    pub fn validate(&self, path: &str) -> Result<(), SimError> {
        positive_length(path, "length_m", self.length_m)?;
        positive_length(path, "beam_m", self.beam_m)?;
        positive_length(path, "depth_m", self.depth_m)?;
        if !(self.bow_fraction > 0.0 && self.bow_fraction <= 1.0) {
            return Err(SimError::invalid(
                format!("{path}.bow_fraction"),
                self.bow_fraction,
                "a fraction of the length in (0, 1]",
            ));
        }
        Ok(())
    }
}

/// The full-breadth section's side from the keel (k = 0) to the deck edge (k =
/// `SIDE_SEGMENTS`): `(half_breadth, y)` per point, for a beam and depth.
fn side(beam: f64, depth: f64) -> Vec<(f64, f64)> {
    (0..=SIDE_SEGMENTS)
        .map(|k| {
            let theta = FRAC_PI_2 * k as f64 / SIDE_SEGMENTS as f64;
            let e = 2.0 / SECTION_EXPONENT;
            (0.5 * beam * theta.sin().powf(e), depth * (1.0 - theta.cos().powf(e)))
        })
        .collect()
}

/// The hull as a triangle mesh (see the module docs): one closed, outward-wound component,
/// bow toward +x, keel on y = 0. Parameters are expected to pass [`HullParams::validate`].
/// At the defaults: 2 072 triangles.
pub fn hull_mesh(params: &HullParams) -> TriangleMesh {
    let length = f64::from(params.length_m);
    let depth = f64::from(params.depth_m);
    let bow = f64::from(params.bow_fraction) * length;
    let stern_x = -0.5 * length;
    let stem_x = 0.5 * length;
    let bow_start = stem_x - bow;
    let side = side(f64::from(params.beam_m), depth);
    let half_beam = side[SIDE_SEGMENTS].0;

    // One ring, counter-clockwise about +x: keel, up the port side (z < 0), across the deck,
    // down the starboard side. `level[i]` is the side point a ring point sits at the height of
    // (the deck points at the deck edge's), which is where it meets the stem.
    let mut section: Vec<(f64, f64)> = Vec::new();
    let mut level: Vec<usize> = Vec::new();
    for (k, &(z, y)) in side.iter().enumerate() {
        section.push((-z, y));
        level.push(k);
    }
    for k in 1..DECK_SEGMENTS {
        section.push((-half_beam + 2.0 * half_beam * k as f64 / DECK_SEGMENTS as f64, depth));
        level.push(SIDE_SEGMENTS);
    }
    for k in (1..=SIDE_SEGMENTS).rev() {
        section.push(side[k]);
        level.push(k);
    }
    let n = section.len() as u32;

    // Stations: the midbody (if any) from the transom, then the bow short of the stem.
    let mut stations: Vec<(f64, f64)> = Vec::new();
    if bow_start > stern_x {
        for j in 0..MIDBODY_SEGMENTS {
            let f = j as f64 / MIDBODY_SEGMENTS as f64;
            stations.push((stern_x + f * (bow_start - stern_x), 1.0));
        }
    }
    for j in 0..BOW_SEGMENTS {
        let u = j as f64 / BOW_SEGMENTS as f64;
        stations.push((bow_start + u * bow, 1.0 - u * u));
    }

    let mut mesh = MeshBuilder::default();
    let rings: Vec<u32> = stations
        .iter()
        .map(|&(x, scale)| mesh.ring(&section.iter().map(|&(z, y)| [x, y, scale * z]).collect::<Vec<_>>()))
        .collect();
    for w in rings.windows(2) {
        mesh.join_rings(w[0], w[1], n);
    }
    // Transom: a fan about a point inside the (convex) section, facing -x.
    let transom_center = mesh.vertex([stern_x, 0.5 * depth, 0.0]);
    mesh.fan(transom_center, rings[0], n, false);
    // Stem: the last ring closes onto a vertical line of points at the side points' heights;
    // the port and starboard sides meet there, and the deck closes to its top point.
    let stem: Vec<u32> = side.iter().map(|&(_, y)| mesh.vertex([stem_x, y, 0.0])).collect();
    let last = rings[rings.len() - 1];
    for i in 0..n {
        let j = (i + 1) % n;
        let (si, sj) = (stem[level[i as usize]], stem[level[j as usize]]);
        mesh.triangles.push([last + i, last + j, sj]);
        if si != sj {
            mesh.triangles.push([last + i, sj, si]);
        }
    }
    mesh.build()
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::procedural::checks;

    fn shapes() -> Vec<HullParams> {
        let d = HullParams::default();
        vec![
            d.clone(),
            HullParams {
                bow_fraction: 1.0,
                ..d.clone()
            },
            HullParams {
                bow_fraction: 0.05,
                length_m: 3.0,
                beam_m: 1.0,
                depth_m: 0.4,
            },
            HullParams {
                length_m: 0.3,
                beam_m: 0.1,
                depth_m: 0.05,
                bow_fraction: 0.5,
            },
        ]
    }

    #[test]
    fn defaults_validate_and_bad_values_name_their_key() {
        let ok = HullParams::default();
        assert!(ok.validate("hull").is_ok());
        let cases: Vec<(&str, HullParams)> = vec![
            (
                "length_m",
                HullParams {
                    length_m: 0.0,
                    ..ok.clone()
                },
            ),
            (
                "length_m",
                HullParams {
                    length_m: Real::INFINITY,
                    ..ok.clone()
                },
            ),
            (
                "beam_m",
                HullParams {
                    beam_m: -1.0,
                    ..ok.clone()
                },
            ),
            (
                "depth_m",
                HullParams {
                    depth_m: Real::NAN,
                    ..ok.clone()
                },
            ),
            (
                "bow_fraction",
                HullParams {
                    bow_fraction: 0.0,
                    ..ok.clone()
                },
            ),
            (
                "bow_fraction",
                HullParams {
                    bow_fraction: 1.5,
                    ..ok.clone()
                },
            ),
        ];
        for (field, bad) in cases {
            let msg = bad.validate("scene.boat.hull").unwrap_err().to_string();
            assert!(msg.contains(&format!("scene.boat.hull.{field}")), "{msg}");
        }
    }

    #[test]
    fn closed_oriented_one_component_no_degenerate_triangles() {
        for p in shapes() {
            p.validate("hull").unwrap();
            let mesh = hull_mesh(&p);
            checks::assert_closed_and_oriented(&mesh);
            assert_eq!(checks::components(&mesh).len(), 1, "{p:?}");
            let min_area = checks::min_triangle_area(&mesh);
            assert!(min_area > 1e-12, "{p:?}: smallest triangle {min_area:e} m^2");
        }
    }

    #[test]
    fn default_mesh_size() {
        let mesh = hull_mesh(&HullParams::default());
        assert_eq!(mesh.triangles.len(), 2072);
        println!(
            "hull: {} vertices, {} triangles",
            mesh.vertices.len(),
            mesh.triangles.len()
        );
    }

    #[test]
    fn volume_matches_a_fine_integration_of_the_section() {
        for p in shapes() {
            let mesh = hull_mesh(&p);
            let (length, beam, depth) = (f64::from(p.length_m), f64::from(p.beam_m), f64::from(p.depth_m));
            let beta = f64::from(p.bow_fraction);
            // Section area: midpoint rule over the height, 200 000 strips.
            let strips = 200_000;
            let dy = depth / strips as f64;
            let area: f64 = (0..strips)
                .map(|k| {
                    let y = (k as f64 + 0.5) * dy;
                    let w = (1.0 - ((depth - y) / depth).powf(SECTION_EXPONENT)).powf(1.0 / SECTION_EXPONENT);
                    beam * w * dy
                })
                .sum();
            // Plan: full section over the midbody, scaled by 1 - u^2 over the bow (mean 2/3).
            let expected = area * length * ((1.0 - beta) + beta * 2.0 / 3.0);
            let got = checks::signed_volume(&mesh);
            let rel = (got - expected) / expected;
            println!(
                "hull {p:?}: volume {got:.6e} m^3, integration {expected:.6e} m^3, {:+.3} %",
                100.0 * rel
            );
            assert!(got > 0.0 && rel.abs() < 0.02, "{p:?}: {got} vs {expected}");
        }
    }

    #[test]
    fn bounds_match_length_beam_and_depth() {
        for p in shapes() {
            let mesh = hull_mesh(&p);
            let (lo, hi) = checks::bounds(&mesh);
            let (length, beam, depth) = (f64::from(p.length_m), f64::from(p.beam_m), f64::from(p.depth_m));
            let want_lo = [-0.5 * length, 0.0, -0.5 * beam];
            let want_hi = [0.5 * length, depth, 0.5 * beam];
            for k in 0..3 {
                assert!(
                    (lo[k] - want_lo[k]).abs() < 1e-6 && (hi[k] - want_hi[k]).abs() < 1e-6,
                    "{p:?}: {lo:?} {hi:?}"
                );
            }
        }
    }

    #[test]
    fn section_narrows_toward_the_keel_and_bow_toward_the_stem() {
        let p = HullParams::default();
        let mesh = hull_mesh(&p);
        let breadth = |x: f64, y: f64| {
            let hits = checks::ray_hits(&mesh, &mesh.triangles, [x, y, 0.0], [0.0, 0.0, 1.0]);
            assert_eq!(hits.len(), 2, "at x = {x}, y = {y}: {hits:?}");
            hits[1] - hits[0]
        };
        // Midbody: breadth grows with height, close to the section formula.
        let mut previous = 0.0;
        for y in [0.02, 0.06, 0.11, 0.17, 0.23] {
            let b = breadth(-0.2, y);
            let d = f64::from(p.depth_m);
            let exact = f64::from(p.beam_m) * (1.0 - ((d - y) / d).powf(SECTION_EXPONENT)).powf(1.0 / SECTION_EXPONENT);
            assert!(
                b > previous && (b - exact).abs() < 0.02 * exact,
                "y = {y}: {b} vs {exact}"
            );
            previous = b;
        }
        // Bow: breadth at mid-depth falls toward the stem.
        let mut previous = f64::INFINITY;
        for x in [0.25, 0.35, 0.45, 0.55, 0.59] {
            let b = breadth(x, 0.123);
            assert!(b < previous, "x = {x}: {b}");
            previous = b;
        }
    }
}
