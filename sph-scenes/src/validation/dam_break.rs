//! Case 2 (with 3 and 4): the collapse of a square water column against Martin and Moyce
//! (1952). The surge front Z(T) = x_front / a and the residual height H(tau) = eta / a at the
//! back wall, T = tau = t sqrt(g / a). Front: the largest x of fluid within 2h of the floor,
//! ignoring particles with fewer than 5 neighbours; height: the largest y of fluid within 2h
//! of the back wall, likewise. Both add half a particle spacing (the particle's extent), so
//! that Z(0) = H(0) = 1.

use super::reference::{ReferenceTable, validation_dir};
use super::{CaseResult, Check, Level, PlotData, Tank, fitted_slope, interpolate};
use crate::builder::build_scene;
use crate::builtin::{MARTIN_MOYCE_COLUMN_M, martin_moyce_dam_break};
use crate::error::SceneError;
use crate::registry::MethodRegistry;
use crate::runner::{RunOptions, run_scene};
use crate::scene::MethodSpec;
use crate::series::{Series, SeriesStyle};
use sph_core::Simulation;
use std::fmt::Write as _;

/// The bounds of the case at a level: (shifted RMS of Z, slope deviation, H deviation).
pub fn bounds(level: Level) -> (f64, f64, f64) {
    match level {
        Level::Quick => (0.15, 0.30, 0.12),
        _ => (0.08, 0.15, 0.06),
    }
}

/// Particles across the column at a level.
pub fn particles_across(level: Level) -> usize {
    match level {
        Level::Quick => 20,
        Level::Full => 40,
        Level::Fine => 80,
    }
}

/// `(x_front, eta)` of the current state (m), each with half a spacing added.
pub fn front_and_height(sim: &Simulation) -> (f64, f64) {
    let f = &sim.fluid;
    let h = sim.kernel().support_radius();
    let half = 0.5 * (f.rest_volume() as f64).cbrt();
    let mut front = f64::MIN;
    let mut height = f64::MIN;
    for i in 0..f.len() {
        if sim.neighbors.fluid.count(i) < 5 {
            continue;
        }
        let p = f.positions[i];
        if p.y < 2.0 * h {
            front = front.max(p.x as f64);
        }
        if p.x < 2.0 * h {
            height = height.max(p.y as f64);
        }
    }
    (front + half, height + half)
}

/// RMS of the relative error of `sim` (sorted by T) at the reference points in
/// `[lo, hi]`, with the simulation read at `T + shift`.
pub fn rms_relative_error(sim: &[(f64, f64)], reference: &[(f64, f64)], lo: f64, hi: f64, shift: f64) -> f64 {
    let errs: Vec<f64> = reference
        .iter()
        .filter(|r| r.0 >= lo && r.0 <= hi)
        .filter_map(|r| interpolate(sim, r.0 + shift).map(|z| (z - r.1) / r.1))
        .collect();
    if errs.is_empty() {
        return f64::NAN;
    }
    (errs.iter().map(|e| e * e).sum::<f64>() / errs.len() as f64).sqrt()
}

/// The shift in `[-max, max]` (step 0.005) minimising [`rms_relative_error`], and that error.
pub fn best_shift(sim: &[(f64, f64)], reference: &[(f64, f64)], lo: f64, hi: f64, max: f64) -> (f64, f64) {
    let steps = (max / 0.005).round() as i64;
    (-steps..=steps)
        .map(|k| {
            let s = k as f64 * 0.005;
            (s, rms_relative_error(sim, reference, lo, hi, s))
        })
        .filter(|(_, e)| e.is_finite())
        .fold(
            (0.0, f64::NAN),
            |best, c| if best.1.is_nan() || c.1 < best.1 { c } else { best },
        )
}

/// What the dam break measured.
#[derive(Clone, Debug)]
pub struct DamBreakOutcome {
    /// Checks and curves.
    pub result: CaseResult,
    /// Shifted RMS relative error of Z (fraction).
    pub shifted_front_error: f64,
}

/// Runs the Martin and Moyce column with `solver` at the level's resolution.
pub fn run_dam_break(registry: &MethodRegistry, solver: &str, level: Level) -> Result<DamBreakOutcome, SceneError> {
    let dir = validation_dir();
    let front_ref = ReferenceTable::read(&dir.join("mm1952_n2_1_a2.25in_front.csv"))?.pairs("T", "Z")?;
    let height_ref = ReferenceTable::read(&dir.join("mm1952_n2_1_a2.25in_height.csv"))?.pairs("tau", "H")?;
    let a = MARTIN_MOYCE_COLUMN_M as f64;
    let mut scene = martin_moyce_dam_break(particles_across(level));
    scene.pressure = MethodSpec::named(solver);
    let tank = Tank::of(&scene, "the dam-break tank")?;
    let mut built = build_scene(&scene, registry)?;
    let n0 = built.simulation.fluid.len();
    let time_unit = (a / 9.81f64).sqrt();
    let mut z_curve = Vec::new();
    let mut h_curve = Vec::new();
    let (x0, y0) = front_and_height(&built.simulation);
    z_curve.push((0.0, x0 / a));
    h_curve.push((0.0, y0 / a));
    let mut outside = 0usize;
    let mut count_changed = false;
    let summary = run_scene(
        &mut built,
        &RunOptions::in_memory(scene.duration_s as f64, None),
        |sim, m| {
            let (x, y) = front_and_height(sim);
            let t = m.time / time_unit;
            z_curve.push((t, x / a));
            h_curve.push((t, y / a));
            count_changed |= sim.fluid.len() != n0;
            let out = sim.fluid.positions.iter().filter(|p| tank.outside(p)).count();
            outside = outside.max(out);
        },
    )?;
    let (rms_bound, slope_bound, h_bound) = bounds(level);
    let unshifted = rms_relative_error(&z_curve, &front_ref, 0.8, 3.0, 0.0);
    let (shift, shifted) = best_shift(&z_curve, &front_ref, 0.8, 3.0, 0.2);
    let sim_slope = fitted_slope(&z_curve, 1.4, 3.0).unwrap_or(f64::NAN);
    let exp_slope = fitted_slope(&front_ref, 1.4, 3.0).unwrap_or(f64::NAN);
    let slope_deviation = (sim_slope / exp_slope - 1.0).abs();
    let h_deviation = height_ref
        .iter()
        .filter(|r| r.0 <= 2.5)
        .filter_map(|r| interpolate(&h_curve, r.0).map(|h| (h - r.1).abs()))
        .fold(0.0f64, f64::max);
    let checks = vec![
        Check::report("RMS relative error of Z, 0.8 <= T <= 3, no shift", unshifted),
        Check::at_most("RMS relative error of Z, best shift |dT| <= 0.2", shifted, rms_bound),
        Check::report("best shift dT", shift),
        Check::report("slope dZ/dT over 1.4 <= T <= 3 (simulation)", sim_slope),
        Check::report("slope dZ/dT over 1.4 <= T <= 3 (experiment)", exp_slope),
        Check::at_most("relative slope deviation", slope_deviation, slope_bound),
        Check::at_most("max |H - H_exp| for tau <= 2.5", h_deviation, h_bound),
        Check::at_most("fluid particle count changed", count_changed as u8 as f64, 0.0),
        Check::at_most("particles through the walls", outside as f64, 0.0),
        Check::at_most(
            "energy rise / initial potential energy",
            summary.max_energy_rise_fraction(),
            0.005,
        ),
        Check::report("fluid particles", n0 as f64),
    ];
    let mut csv = String::from("T,Z_sim,H_sim\n");
    for (z, hh) in z_curve.iter().zip(&h_curve) {
        let _ = writeln!(csv, "{:.5},{:.5},{:.5}", z.0, z.1, hh.1);
    }
    let case = format!("dam-break {} across", particles_across(level));
    let plot = PlotData {
        title: format!(
            "Martin and Moyce (1952), n^2 = 1: {solver}, {} particles across",
            particles_across(level)
        ),
        x_label: "T = t sqrt(g / a)".into(),
        y_label: "Z = x_front / a,  H = eta / a".into(),
        series: vec![
            Series {
                name: format!("Z, {solver}"),
                points: z_curve,
                style: SeriesStyle::Line,
            },
            Series {
                name: "Z, Martin and Moyce".into(),
                points: front_ref,
                style: SeriesStyle::Points,
            },
            Series {
                name: format!("H, {solver}"),
                points: h_curve,
                style: SeriesStyle::Line,
            },
            Series {
                name: "H, Martin and Moyce".into(),
                points: height_ref,
                style: SeriesStyle::Points,
            },
        ],
    };
    Ok(DamBreakOutcome {
        result: CaseResult {
            case,
            solver: solver.to_owned(),
            checks,
            csv,
            plot: Some(plot),
        },
        shifted_front_error: shifted,
    })
}
