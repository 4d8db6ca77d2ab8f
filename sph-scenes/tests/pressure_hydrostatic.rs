//! A hydrostatic tank against `p = rho0 |g| depth`: the physics tests of the pressure solvers
//! (docs/methods.md sections 4 to 6).
//!
//! The tank: 16 x 20 x 16 = 5120 particles (r = 0.01 m) sampled at `s = 0.8^(1/3) 2r`, so that
//! the lattice reads rho0 (docs/methods.md section 0), in an open box of two Akinci layers at the
//! same spacing. The first wall layer sits 1.067 s from the outer fluid layer: measured so
//! that the outer layer reads the bulk density at t = 0 (at 1.0 s it reads 4 % high with two
//! layers and 10 % high with one, and the start is violent). Viscosity 0.01 m^2/s, free slip.
//!
//! What is measured, and why so:
//! - **Surface height** from the top particles (mean height of the top layer plus s / 2). The
//!   water's volume does not give it: under the one-sided Akinci pressure of IISPH and DFSPH
//!   the wall-adjacent layers move about 3 mm toward the walls while their neighbours move
//!   away, so the effective wall position is not the sampled one and a volume estimate puts
//!   the surface 5 mm too high.
//! - **Pressures** in horizontal bins one spacing thick, time-averaged over the measuring
//!   window, over particles farther than 1.5 h from every wall. Within about one support
//!   radius of a wall the one-sided boundary pressure of docs/methods.md section 3 (and
//!   SPlisHSPlasH) is not the hydrostatic one: a particle next to a wall takes about 1.6 times
//!   the hydrostatic pressure, and the layer behind it 0.8 times (printed by the tests). The
//!   walls still carry the water's weight, which [`dfsph_pressure_is_hydrostatic`] checks by
//!   summing the boundary force.
//! - **The time step** is capped at 2 ms. With the specified warm start (half the previous
//!   step's pressure), every step has to rebuild half of the hydrostatic pressure; the density
//!   error this leaves is about `0.3 g dt^2 / H` (measured 0.02 % at 5 ms for H = 0.37 m),
//!   and relaxed Jacobi removes such a smooth error only by moving it to the free surface,
//!   about N^2 sweeps for N layers. At the default cap of 5 ms the solve stalls at its
//!   100-sweep limit with 0.031 % (three times the tolerance) every step; at 2 ms it
//!   converges in about 60 sweeps. Iterations grow like dt^2, so the cost per simulated
//!   second hardly depends on the cap.

use sph_boundary::{akinci_volumes, sample_box_container};
use sph_core::{
    Boundary, CubicSpline, Fluid, NoTurbulence, PressureSolver, Real, Simulation, SimulationConfig, SolveReport,
    StaticMotion, StepMetrics, Vec3,
};
use sph_pressure::{DfsphSolver, IisphSolver, WcsphParams, WcsphSolver};
use std::sync::OnceLock;

const R: Real = 0.01;
const RHO0: f64 = 1000.0;
const G: f64 = 9.81;
const NX: usize = 16;
const NY: usize = 20;
const NZ: usize = 16;
const WALL_LAYERS: usize = 2;
/// Distance from the first wall layer to the outer fluid layer, in spacings.
const WALL_GAP: Real = 1.067;
/// The cap on the time step of the implicit solvers (see the module docs).
const DT_MAX_S: Real = 2.0e-3;
/// Settling time of DFSPH before the measuring windows.
const SETTLE_S: f64 = 0.6;
/// The measuring window of DFSPH and IISPH.
const WINDOW_S: f64 = 0.2;

/// The fluid spacing `0.8^(1/3) 2r` (m).
fn spacing() -> Real {
    (0.8 as Real).powf(1.0 / 3.0) * 2.0 * R
}

/// The support radius h = 4r (m).
fn support() -> Real {
    4.0 * R
}

/// The first wall layer: the container's inner faces (the top is open).
fn walls() -> (Vec3, Vec3) {
    let s = spacing();
    let g = WALL_GAP - 0.5;
    (
        Vec3::new(-g, -g, -g) * s,
        Vec3::new(NX as Real + g, NY as Real + 3.5, NZ as Real + g) * s,
    )
}

fn fluid_block() -> Fluid {
    let s = spacing();
    let mut fluid = Fluid::new(R, RHO0 as Real);
    for i in 0..NX {
        for j in 0..NY {
            for k in 0..NZ {
                let x = Vec3::new(i as Real + 0.5, j as Real + 0.5, k as Real + 0.5) * s;
                fluid.push(x, Vec3::zeros());
            }
        }
    }
    fluid
}

fn tank_boundary() -> Boundary {
    let (lo, hi) = walls();
    let kernel = CubicSpline::for_particle_radius(R);
    let points = sample_box_container(lo, hi, spacing(), WALL_LAYERS, true);
    let volumes = akinci_volumes(&points, &kernel);
    let mut boundary = Boundary::new();
    boundary.add_body("tank", points, volumes, Box::new(StaticMotion), 0.0);
    boundary
}

fn simulation(fluid: Fluid, solver: Box<dyn PressureSolver>, dt_max_s: Real) -> Simulation {
    let mut config = SimulationConfig {
        viscosity_m2_s: 0.01,
        floor_height_m: walls().0.y,
        ..SimulationConfig::default()
    };
    config.time_step.max_s = dt_max_s;
    Simulation::new(fluid, tank_boundary(), config, solver, Box::new(NoTurbulence)).unwrap()
}

fn pressure_of(sim: &Simulation) -> &[Real] {
    let id = sim
        .fluid
        .fields
        .find("pressure")
        .expect("every solver fills `pressure`");
    sim.fluid.fields.scalar(id)
}

/// Mean height of the top layer plus half a spacing (m).
fn surface_height(fluid: &Fluid) -> f64 {
    let s = spacing() as f64;
    let top = fluid.positions.iter().map(|x| x.y as f64).fold(f64::MIN, f64::max);
    let (sum, n) = fluid
        .positions
        .iter()
        .map(|x| x.y as f64)
        .filter(|&y| y > top - 0.5 * s)
        .fold((0.0, 0usize), |(a, n), y| (a + y, n + 1));
    sum / n as f64 + 0.5 * s
}

/// Horizontal distance to the nearest side wall, and height above the floor layer (m).
fn wall_distances(x: &Vec3) -> (f64, f64) {
    let (lo, hi) = walls();
    let side = (x.x - lo.x).min(hi.x - x.x).min(x.z - lo.z).min(hi.z - x.z);
    (side as f64, (x.y - lo.y) as f64)
}

/// The distance from the walls beyond which the pressure is compared with rho0 g z (m).
fn wall_margin() -> f64 {
    1.5 * support() as f64
}

/// Farther than [`wall_margin`] from every side wall (the floor is handled per bin).
fn interior(x: &Vec3) -> bool {
    wall_distances(x).0 > wall_margin()
}

/// Whether every particle is inside the container (strictly inside its first wall layer).
fn contained(fluid: &Fluid) -> bool {
    let (lo, hi) = walls();
    fluid
        .positions
        .iter()
        .all(|x| x.x > lo.x && x.x < hi.x && x.y > lo.y && x.z > lo.z && x.z < hi.z)
}

/// Time-averaged per-bin sums: bins of one spacing in height.
#[derive(Clone, Debug, Default)]
struct Profile {
    p: Vec<f64>,
    y: Vec<f64>,
    rho: Vec<f64>,
    n: Vec<usize>,
}

impl Profile {
    fn add(&mut self, sim: &Simulation, keep: impl Fn(&Vec3) -> bool) {
        let s = spacing() as f64;
        let p = pressure_of(sim);
        if self.n.is_empty() {
            let bins = NY + 6;
            *self = Self {
                p: vec![0.0; bins],
                y: vec![0.0; bins],
                rho: vec![0.0; bins],
                n: vec![0; bins],
            };
        }
        for (i, x) in sim.fluid.positions.iter().enumerate() {
            if !keep(x) {
                continue;
            }
            let b = ((x.y as f64 / s).floor().max(0.0) as usize).min(self.n.len() - 1);
            self.p[b] += p[i] as f64;
            self.y[b] += x.y as f64;
            self.rho[b] += sim.fluid.densities[i] as f64;
            self.n[b] += 1;
        }
    }

    /// `(lower edge, mean height, mean pressure, mean density)` of the non-empty bins.
    fn bins(&self) -> Vec<(f64, f64, f64, f64)> {
        let s = spacing() as f64;
        (0..self.n.len())
            .filter(|&b| self.n[b] > 0)
            .map(|b| {
                let n = self.n[b] as f64;
                (b as f64 * s, self.y[b] / n, self.p[b] / n, self.rho[b] / n)
            })
            .collect()
    }
}

/// The record of one solver over a window of steps.
#[derive(Debug, Default)]
struct Window {
    metrics: Vec<StepMetrics>,
    density_reports: Vec<SolveReport>,
    interior: Profile,
    full: Profile,
    surface_m: f64,
    contained: bool,
    /// Time-averaged vertical boundary force on the fluid over its weight (DFSPH only).
    floor_force_over_weight: f64,
}

/// Steps `sim` for `seconds`, recording every step.
fn run_window(sim: &mut Simulation, seconds: f64, floor_force: bool) -> Window {
    let mut w = Window {
        contained: true,
        ..Window::default()
    };
    let start = sim.time();
    let mut force = 0.0;
    while sim.time() - start < seconds {
        let m = sim.step().unwrap();
        w.metrics.push(m);
        w.density_reports.push(sim.last_solve_reports().1);
        w.contained &= contained(&sim.fluid);
        w.interior.add(sim, interior);
        w.full.add(sim, |_| true);
        w.surface_m += surface_height(&sim.fluid);
        if floor_force {
            force += boundary_force_over_weight(sim);
        }
    }
    let steps = w.metrics.len() as f64;
    w.surface_m /= steps;
    w.floor_force_over_weight = force / steps;
    w
}

/// The vertical force the boundary exerts on the fluid through DFSPH's one-sided pressure term
/// `-sum_b V_b kappa_i ∇W_ib` with `kappa_i = rho0 p_i / rho_i^2`, over the fluid's weight.
fn boundary_force_over_weight(sim: &Simulation) -> f64 {
    let nb = &sim.neighbors;
    let p = pressure_of(sim);
    let mut force = 0.0;
    for i in 0..sim.fluid.len() {
        let rho = sim.fluid.densities[i] as f64;
        let kappa = RHO0 * p[i] as f64 / (rho * rho);
        for k in nb.boundary.range(i) {
            let b = nb.boundary.indices[k] as usize;
            force -= sim.boundary.volumes[b] as f64 * kappa * nb.boundary.gradients[k].y as f64;
        }
    }
    force / (G * sim.fluid.len() as f64)
}

/// Bins deeper than 2h, and with `off_floor` only those whose lower edge is farther than
/// [`wall_margin`] from the floor layer: `(depth, pressure, rho0 g depth)`.
fn deep_bins(profile: &Profile, surface_m: f64, off_floor: bool) -> Vec<(f64, f64, f64)> {
    let two_h = 2.0 * support() as f64;
    let floor = walls().0.y as f64;
    profile
        .bins()
        .into_iter()
        .filter(|&(lower, _, _, _)| !off_floor || lower - floor > wall_margin())
        .map(|(_, y, p, _)| (surface_m - y, p, RHO0 * G * (surface_m - y)))
        .filter(|&(depth, _, _)| depth > two_h)
        .collect()
}

/// DFSPH settled, then a window of DFSPH and a window of IISPH from the same settled state.
struct Settled {
    dfsph: Window,
    iisph: Window,
}

fn settled() -> &'static Settled {
    static SETTLED: OnceLock<Settled> = OnceLock::new();
    SETTLED.get_or_init(|| {
        let mut sim = simulation(fluid_block(), Box::new(DfsphSolver::default()), DT_MAX_S);
        while sim.time() < SETTLE_S {
            sim.step().unwrap();
        }
        let state = sim.fluid.clone();
        let dfsph = run_window(&mut sim, WINDOW_S, true);
        let mut swapped = simulation(state, Box::new(IisphSolver::default()), DT_MAX_S);
        let iisph = run_window(&mut swapped, WINDOW_S, false);
        Settled { dfsph, iisph }
    })
}

/// Every step's actual compression (`density_error_avg_percent`, measured after the step on the
/// new positions) against the solver's own converged prediction and its tolerance.
///
/// The solver stops on the first-order prediction of the density (with rest volumes it is the
/// exact first-order Taylor expansion of the summation density); the summation density at the
/// new positions differs from it by second-order terms, `O((dt |v_ij| / h)^2)`. Measured on
/// this tank: |actual - predicted| is at most 1e-5 %, a thousandth of the tolerance. While the
/// fluid still moves (0.3 to 0.8 s) it is positive on average, +1.3e-6 % at dt = 2 ms and
/// +3.7e-7 % at 1 ms (it scales with dt^2): the error counts compression only, so at the
/// particles the solve leaves exactly at rho0 a second-order perturbation of either sign
/// becomes a non-negative error. At rest (the measuring window) its mean is of either sign
/// (-6e-7 % for DFSPH). Since the solve stops as soon as its prediction meets the tolerance,
/// the actual error can exceed the tolerance by that much: the check allows 1 % of the
/// tolerance for it and separately requires actual and predicted to agree to 1 % of the
/// tolerance, which a first-order mismatch (current instead of rest volumes, or IISPH's
/// `d_bi` diagonal term, which leaves 0.0094 % actual for 0.0016 % predicted on the first
/// step of the window) breaks by far.
fn check_tolerance_every_step(name: &str, w: &Window) {
    let mut max_gap = f64::MIN;
    let mut mean_gap = 0.0;
    let mut max_actual = 0.0f64;
    let mut iterations = (u32::MAX, 0u32, 0u64);
    for (m, r) in w.metrics.iter().zip(&w.density_reports) {
        let tol = r.tolerance_percent as f64;
        let actual = m.density_error_avg_percent;
        let predicted = r.error_percent as f64;
        assert!(r.converged, "{name} step {}: solve hit its limit: {r:?}", m.step);
        assert!(predicted <= tol, "{name} step {}: {r:?}", m.step);
        assert!(
            (actual - predicted).abs() <= 0.01 * tol,
            "{name} step {}: actual {actual} % vs predicted {predicted} %",
            m.step
        );
        assert!(
            actual <= 1.01 * tol,
            "{name} step {}: actual {actual} % > tolerance {tol} %",
            m.step
        );
        max_gap = max_gap.max(actual - predicted);
        mean_gap += actual - predicted;
        max_actual = max_actual.max(actual);
        iterations = (
            iterations.0.min(r.iterations),
            iterations.1.max(r.iterations),
            iterations.2 + r.iterations as u64,
        );
    }
    let steps = w.metrics.len();
    println!(
        "{name}: {steps} steps, density error max {max_actual:.6} % (tolerance {} %), \
         actual - predicted: mean {:.2e} %, max {max_gap:.2e} %, iterations {}..{} (mean {:.1}), dt {:.2e} s",
        w.density_reports[0].tolerance_percent,
        mean_gap / steps as f64,
        iterations.0,
        iterations.1,
        iterations.2 as f64 / steps as f64,
        w.metrics.last().unwrap().dt
    );
}

fn print_profile(name: &str, w: &Window) {
    println!("{name}: surface {:.4} m (from the top layer)", w.surface_m);
    for ((_, y, p, rho), (_, yf, pf, _)) in w.interior.bins().into_iter().zip(w.full.bins()) {
        let expect = RHO0 * G * (w.surface_m - y);
        let expect_full = RHO0 * G * (w.surface_m - yf);
        println!(
            "  y {y:.4}  interior p {p:8.1} Pa / rho0 g z {expect:8.1} = {:.4}  rho {rho:.2}  | all columns {:.4}",
            p / expect,
            pf / expect_full
        );
    }
}

/// (1) After settling, DFSPH holds the actual average compression at its tolerance every step.
#[test]
fn dfsph_holds_its_density_tolerance_every_step() {
    let w = &settled().dfsph;
    assert!(w.contained, "a particle left the tank");
    check_tolerance_every_step("dfsph", w);
}

/// (2) The DFSPH pressure at depth z is rho0 |g| z within 5 % below the top 2h, and the walls
/// carry the water's weight.
#[test]
fn dfsph_pressure_is_hydrostatic() {
    let w = &settled().dfsph;
    print_profile("dfsph", w);
    let bins = deep_bins(&w.interior, w.surface_m, true);
    assert!(bins.len() >= 10, "{} bins", bins.len());
    for (depth, p, expect) in bins {
        assert!(
            (p - expect).abs() <= 0.05 * expect,
            "depth {depth:.4} m: {p:.1} Pa vs rho0 g z = {expect:.1} Pa ({:.2} %)",
            100.0 * (p / expect - 1.0)
        );
    }
    println!("dfsph: boundary force / weight = {:.4}", w.floor_force_over_weight);
    assert!(
        (w.floor_force_over_weight - 1.0).abs() < 0.01,
        "the walls carry {:.4} of the weight",
        w.floor_force_over_weight
    );
}

/// (4) IISPH meets its tolerance every step on the settled tank, and its pressures agree with
/// DFSPH's within 2 % below the top 2h.
#[test]
fn iisph_meets_its_tolerance_and_agrees_with_dfsph() {
    let s = settled();
    assert!(s.iisph.contained, "a particle left the tank");
    check_tolerance_every_step("iisph", &s.iisph);
    print_profile("iisph", &s.iisph);
    for (profile, what) in [
        ((&s.dfsph.interior, &s.iisph.interior), "interior"),
        ((&s.dfsph.full, &s.iisph.full), "all columns"),
    ] {
        let d = deep_bins(profile.0, s.dfsph.surface_m, false);
        let i = deep_bins(profile.1, s.dfsph.surface_m, false);
        assert_eq!(d.len(), i.len());
        let mut worst = 0.0f64;
        for ((depth, pd, _), (_, pi, _)) in d.iter().zip(&i) {
            let rel = (pi - pd) / pd;
            worst = worst.max(rel.abs());
            assert!(
                rel.abs() <= 0.02,
                "{what}, depth {depth:.4} m: IISPH {pi:.1} Pa vs DFSPH {pd:.1} Pa ({:.2} %)",
                100.0 * rel
            );
        }
        println!("iisph vs dfsph ({what}): largest difference {:.2} %", 100.0 * worst);
    }
}

/// (3) WCSPH compresses by about g H / c_s^2 at the bottom (within a factor 1.5), and no
/// particle ever passes a wall.
#[test]
fn wcsph_compresses_by_g_h_over_c_squared_and_stays_in_the_tank() {
    let given = WcsphParams::default();
    let mut sim = simulation(
        fluid_block(),
        Box::new(WcsphSolver::new(given.clone()).unwrap()),
        5.0e-3,
    );
    // The stiffness the solver took for this tank's speed scale (Mach number 0.1).
    let params = WcsphParams {
        stiffness_pa: given.stiffness_for_pa(RHO0 as Real, sim.reference_speed_m_s()),
        ..given
    };
    let c = params.sound_speed_m_s(RHO0 as Real) as f64;
    let (settle, window) = (1.0, 0.5);
    // The acoustic period 4 H / c is about 0.08 s: the window averages over six of them.
    // The compression against depth over the interior (farther than 1.5 h from the side
    // walls and the floor, deeper than 2h), fitted by a line and read at the depth of the
    // bottom layer. The wall-adjacent layer itself is not hydrostatic: its density carries the
    // one-sided Akinci boundary term (it reads 1.6 times the fitted value), as its pressure
    // does under DFSPH and IISPH (see the module docs).
    let (mut sx, mut sy, mut sxx, mut sxy, mut samples) = (0.0, 0.0, 0.0, 0.0, 0usize);
    let mut bottom_depth = 0.0;
    let mut windows = 0usize;
    let mut dt_max = 0.0f64;
    while sim.time() < settle + window {
        let m = sim.step().unwrap();
        dt_max = dt_max.max(m.dt);
        assert!(contained(&sim.fluid), "a particle passed a wall at step {}", m.step);
        if sim.time() < settle {
            continue;
        }
        let surface = surface_height(&sim.fluid);
        let bottom = sim.fluid.positions.iter().map(|x| x.y).fold(Real::MAX, Real::min) as f64;
        bottom_depth += surface - bottom;
        windows += 1;
        for (x, rho) in sim.fluid.positions.iter().zip(&sim.fluid.densities) {
            let (side, _) = wall_distances(x);
            let depth = surface - x.y as f64;
            let off_floor = x.y as f64 - bottom;
            if side > 1.5 * support() as f64 && off_floor > 1.5 * support() as f64 && depth > 2.0 * support() as f64 {
                let comp = *rho as f64 / RHO0 - 1.0;
                sx += depth;
                sy += comp;
                sxx += depth * depth;
                sxy += depth * comp;
                samples += 1;
            }
        }
    }
    let n = samples as f64;
    let slope = (n * sxy - sx * sy) / (n * sxx - sx * sx);
    let intercept = (sy - slope * sx) / n;
    let depth = bottom_depth / windows as f64;
    let compression = intercept + slope * depth;
    let linear = G * depth / (c * c);
    let tait = (1.0 + RHO0 * G * depth / params.stiffness_pa as f64).powf(1.0 / params.exponent as f64) - 1.0;
    let limit = 0.4 * support() as f64 / c;
    println!(
        "wcsph: c_s {c:.2} m/s, dt {dt_max:.3e} s (acoustic limit {limit:.3e} s), bottom depth {depth:.4} m, \
         compression {:.4} % vs g H / c^2 = {:.4} % (Tait {:.4} %), ratio {:.3}",
        100.0 * compression,
        100.0 * linear,
        100.0 * tait,
        compression / linear
    );
    assert!(
        dt_max <= limit * (1.0 + 1e-6),
        "dt {dt_max} above the acoustic limit {limit}"
    );
    assert!(
        compression > linear / 1.5 && compression < linear * 1.5,
        "bottom compression {compression} vs g H / c^2 = {linear}"
    );
}
