//! Case 1 (and 5): the hydrostatic tank. Gauge pressure against `rho0 |g| (H - y)` below the
//! top 2h layer, the average density error against the solver's tolerance, particles through
//! the walls, and the energy bound; at half the radius, the pressure error must fall (or stay
//! below 1 %).
//!
//! Pressures are time-averaged in horizontal layers one spacing thick over particles farther
//! than 1.5 h from the side walls and the floor: within a support radius of a wall the
//! one-sided Akinci boundary pressure (docs/methods.md section 3, as in SPlisHSPlasH) is not the
//! hydrostatic one (the wall-adjacent particle takes about 1.6 times it, the next 0.8 times),
//! although the walls carry the water's weight. The surface is the mean height of the top
//! layer plus half a spacing (a volume estimate is biased by the same wall layers).

use super::{CaseResult, Check, Level, PlotData, Tank};
use crate::builder::build_scene;
use crate::builtin::hydrostatic_tank;
use crate::error::SceneError;
use crate::registry::MethodRegistry;
use crate::runner::{RunOptions, run_scene};
use crate::scene::MethodSpec;
use crate::series::{Series, SeriesStyle};
use sph_core::Real;
use std::fmt::Write as _;

/// The strict bound on the relative RMS pressure error (fraction) of a solver.
pub fn pressure_bound(solver: &str, level: Level) -> f64 {
    let strict = if solver == "wcsph" { 0.05 } else { 0.03 };
    match level {
        Level::Quick => 2.0 * strict,
        _ => strict,
    }
}

/// What the tank measured, beyond the checks.
#[derive(Clone, Debug)]
pub struct HydrostaticOutcome {
    /// The checks and curves.
    pub result: CaseResult,
    /// The relative RMS pressure error below the top 2h (fraction).
    pub pressure_error: f64,
}

/// Runs the tank with `solver` at `radius_scale` times the scene's radius.
pub fn run_hydrostatic(
    registry: &MethodRegistry,
    solver: &str,
    level: Level,
    radius_scale: Real,
) -> Result<HydrostaticOutcome, SceneError> {
    let mut scene = hydrostatic_tank();
    scene.pressure = MethodSpec::named(solver);
    scene.particle_radius_m *= radius_scale;
    // Settling is physical (sloshing damped by the viscosity), so it takes about as long at
    // every resolution. The refined tank (8 times the particles, twice the steps) measures over
    // 0.6 to 0.9 s, when its kinetic energy is below 2e-5 of the potential energy, to keep the
    // suite within its 15 minutes.
    let (duration, settle) = match (level, radius_scale < 1.0) {
        (Level::Quick, _) => (1.2, 0.8),
        (_, false) => (2.0, 1.4),
        (_, true) => (0.9, 0.6),
    };
    scene.duration_s = duration as Real;
    let tank = Tank::of(&scene, "the hydrostatic tank")?;
    let (inner_min, inner_max) = (tank.faces_min, tank.faces_max);
    let mut built = build_scene(&scene, registry)?;
    let tolerance = built
        .resolved
        .pressure
        .params
        .get("max_density_error_percent")
        .and_then(|v| v.as_f64());
    let sim = &built.simulation;
    let n0 = sim.fluid.len();
    let h = sim.kernel().support_radius() as f64;
    let spacing = (sim.fluid.rest_volume() as f64).cbrt();
    let g = (scene.gravity_m_s2[1] as f64).abs();
    let rho0 = scene.rest_density_kg_m3 as f64;

    // Time-averaged pressure per depth bin over the measurement window.
    let bins = ((inner_max[1] - inner_min[1]) as f64 / spacing).ceil() as usize + 2;
    let mut sum_p = vec![0.0f64; bins];
    let mut count = vec![0usize; bins];
    let mut surface_sum = 0.0;
    let mut samples = 0usize;
    let mut worst_density_error = 0.0f64;
    let mut through_walls = 0usize;
    let mut particle_count_changed = false;
    let summary = run_scene(&mut built, &RunOptions::in_memory(duration, None), |sim, m| {
        let f = &sim.fluid;
        let outside = f.positions.iter().filter(|p| tank.outside(p)).count();
        through_walls = through_walls.max(outside);
        particle_count_changed |= f.len() != n0;
        if m.time < settle {
            return;
        }
        worst_density_error = worst_density_error.max(m.density_error_avg_percent);
        let Some(field) = f.fields.find("pressure") else { return };
        let p = f.fields.scalar(field);
        let top = f.positions.iter().map(|x| x.y as f64).fold(f64::MIN, f64::max);
        let (sum_top, n_top) = f
            .positions
            .iter()
            .filter(|x| x.y as f64 > top - 0.5 * spacing)
            .fold((0.0, 0usize), |(s, n), x| (s + x.y as f64, n + 1));
        surface_sum += sum_top / n_top.max(1) as f64 + 0.5 * spacing;
        samples += 1;
        let margin = 1.5 * h;
        for i in 0..f.len() {
            let x = f.positions[i];
            let interior = (x.x - inner_min[0]) as f64 > margin
                && (inner_max[0] - x.x) as f64 > margin
                && (x.z - inner_min[2]) as f64 > margin
                && (inner_max[2] - x.z) as f64 > margin
                && (x.y - inner_min[1]) as f64 > margin;
            if !interior {
                continue;
            }
            let b = ((f.positions[i].y - inner_min[1]) as f64 / spacing) as usize;
            if b < bins {
                sum_p[b] += p[i] as f64;
                count[b] += 1;
            }
        }
    })?;
    let surface = if samples > 0 {
        surface_sum / samples as f64
    } else {
        f64::NAN
    };
    let mut csv = String::from("y_m,depth_m,pressure_pa,reference_pa\n");
    let (mut num, mut den) = (0.0, 0.0);
    let mut sim_curve = Vec::new();
    let mut ref_curve = Vec::new();
    for b in 0..bins {
        if count[b] == 0 {
            continue;
        }
        let y = inner_min[1] as f64 + (b as f64 + 0.5) * spacing;
        let depth = surface - y;
        let p = sum_p[b] / count[b] as f64;
        let reference = rho0 * g * depth.max(0.0);
        let _ = writeln!(csv, "{y:.6},{depth:.6},{p:.4},{reference:.4}");
        sim_curve.push((depth, p));
        ref_curve.push((depth, reference));
        if depth >= 2.0 * h {
            num += (p - reference).powi(2);
            den += reference * reference;
        }
    }
    let pressure_error = if den > 0.0 { (num / den).sqrt() } else { f64::NAN };
    let mut checks = vec![Check::at_most(
        "pressure relative RMS error below top 2h",
        pressure_error,
        pressure_bound(solver, level),
    )];
    if solver != "wcsph" {
        if let Some(tol) = tolerance {
            // The solver stops when its predicted density meets the tolerance; the density
            // summed after the step differs from the prediction by second-order terms (about
            // 1e-6 % at 2 ms), so the actual error may sit a hair above: 1 % of the tolerance.
            let bound = if level == Level::Quick { 2.0 * tol } else { 1.01 * tol };
            checks.push(Check::at_most(
                "max over settled steps of the average density error (%)",
                worst_density_error,
                bound,
            ));
        }
    } else {
        checks.push(Check::report(
            "max over settled steps of the average density error (%)",
            worst_density_error,
        ));
    }
    checks.push(Check::at_most("particles through walls", through_walls as f64, 0.0));
    checks.push(Check::at_most(
        "fluid particle count changed",
        particle_count_changed as u8 as f64,
        0.0,
    ));
    checks.push(Check::at_most(
        "energy rise / initial potential energy",
        summary.max_energy_rise_fraction(),
        0.005,
    ));
    checks.push(Check::report("surface height (m)", surface));
    checks.push(Check::report("fluid particles", n0 as f64));
    let case = if radius_scale == 1.0 {
        "hydrostatic".to_owned()
    } else {
        format!("hydrostatic r x {radius_scale}")
    };
    let plot = PlotData {
        title: format!("{case}: pressure against depth ({solver})"),
        x_label: "depth below the surface (m)".into(),
        y_label: "gauge pressure (Pa)".into(),
        series: vec![
            Series {
                name: format!("{solver}, time-averaged layers"),
                points: sim_curve,
                style: SeriesStyle::Points,
            },
            Series {
                name: "rho0 g depth".into(),
                points: ref_curve,
                style: SeriesStyle::Line,
            },
        ],
    };
    Ok(HydrostaticOutcome {
        result: CaseResult {
            case,
            solver: solver.to_owned(),
            checks,
            csv,
            plot: Some(plot),
        },
        pressure_error,
    })
}
