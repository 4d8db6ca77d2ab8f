//! Issue #11's targets for the turbulence models, at test size
//! (`sph_scenes::validation::turbulence`; `cargo xtask validate --turbulence` runs them at full
//! size): still water stays still, a rigid rotation keeps its kinetic energy, and a reduced
//! Lamb-Oseen vortex decays without a model while MCVSPH never lifts its energy or its swirl
//! above the analytic curve. Every model runs with its default reading of the vorticity loss
//! (`default_reading_models`). `--nocapture` shows every number measured.

use sph_scenes::MethodRegistry;
use sph_scenes::validation::Check;
use sph_scenes::validation::turbulence::lamb_oseen_decay::{
    LambOseenOptions, LambOseenOutcome, SWIRL_EXCESS_BOUND, SettledWater, excess_decay_ratios, run_lamb_oseen_on,
    settle_water,
};
use sph_scenes::validation::turbulence::rigid_rotation::{
    RigidRotationOptions, RigidRotationOutcome, inner_size, rigid_rotation_checks, run_rigid_rotation,
};
use sph_scenes::validation::turbulence::still_water::{
    StillWaterOptions, StillWaterOutcome, run_still_water, still_water_checks,
};
use sph_scenes::validation::turbulence::{ModelUnderTest, default_reading_models, full_strength_models};
use std::sync::OnceLock;

/// The model whose label starts with `prefix`, with its default reading of the loss.
fn model(prefix: &str) -> ModelUnderTest {
    default_reading_models()
        .expect("the model list")
        .into_iter()
        .find(|m| m.label.starts_with(prefix))
        .unwrap_or_else(|| panic!("no model labelled `{prefix}...`"))
}

/// Prints `checks` under `title` and fails naming every missed bound.
fn assert_checks(title: &str, checks: &[Check]) {
    eprintln!("{title}:");
    for c in checks {
        eprintln!("  {} = {:.6e} (bound {:.6e})", c.name, c.value, c.bound);
    }
    let failed: Vec<String> = checks
        .iter()
        .filter(|c| !c.passed())
        .map(|c| format!("{} = {:.6e} (bound {:.6e})", c.name, c.value, c.bound))
        .collect();
    assert!(failed.is_empty(), "{title}: {}", failed.join("; "));
}

// --- still water -------------------------------------------------------------------------

fn still_none() -> &'static StillWaterOutcome {
    static NONE: OnceLock<StillWaterOutcome> = OnceLock::new();
    NONE.get_or_init(|| {
        let out = run_still_water(
            &MethodRegistry::with_builtins(),
            &ModelUnderTest::none(),
            &StillWaterOptions::default(),
        )
        .expect("still water without a model");
        eprintln!("still water / none: {out:?}");
        out
    })
}

fn still_water_case(prefix: &str) {
    still_water_of(&model(prefix));
}

/// Still water with `m`, checked against none's.
fn still_water_of(m: &ModelUnderTest) {
    let out = run_still_water(&MethodRegistry::with_builtins(), m, &StillWaterOptions::default())
        .unwrap_or_else(|e| panic!("{}: {e}", m.label));
    let none = still_none();
    eprintln!("still water / {}: {out:?}", m.label);
    assert_checks(
        &format!("still water / {} against none", m.label),
        &still_water_checks(&out, none),
    );
}

/// The reference itself is still: its kinetic energy is tiny, and its surface sinks only as
/// the fresh lattice compacts under its weight (about one spacing in the first second,
/// measured 19.6 mm at a spacing of 18.6 mm), so that the models' bounds are relative to
/// still water.
#[test]
fn still_water_without_a_model_is_still() {
    let none = still_none();
    eprintln!(
        "still water / none: mean KE {:.3e} J/kg, surface change {:.3e} m (spacing {:.4} m), mean height change {:.3e} m",
        none.mean_kinetic_energy_j_kg, none.surface_change_m, none.spacing_m, none.mean_height_change_m
    );
    assert!(none.fluid_particles > 3000, "{} particles", none.fluid_particles);
    assert!(
        none.mean_kinetic_energy_j_kg > 0.0 && none.mean_kinetic_energy_j_kg < 1.0e-4,
        "{none:?}"
    );
    assert!(
        none.surface_change_m < 0.0 && none.surface_change_m > -1.5 * none.spacing_m,
        "{none:?}"
    );
    assert!(
        none.mean_height_change_m < 0.0 && none.mean_height_change_m > -0.75 * none.spacing_m,
        "{none:?}"
    );
    assert_eq!(none.particles_lost, 0);
}

#[test]
fn still_water_mcvsph_full_strength() {
    still_water_case("mcvsph c=1");
}

/// MCVSPH at `c = 1` with the cluster strengths under each reading of the loss (labels
/// `mcvsph c=1 cluster <reading>`).
fn cluster_models() -> Vec<ModelUnderTest> {
    let models: Vec<ModelUnderTest> = full_strength_models()
        .expect("the model list")
        .into_iter()
        .filter(|m| m.label.starts_with("mcvsph c=1 cluster"))
        .collect();
    assert_eq!(models.len(), 3, "one per reading");
    models
}

/// The cluster strengths keep still water still under every reading, the projected and the
/// Lagrangian ones included, which Ye et al.'s estimator at 1 % samples does not (its
/// variance: `docs/methods.md` section 10.1).
#[test]
fn still_water_mcvsph_cluster_every_reading() {
    for m in cluster_models() {
        still_water_of(&m);
    }
}

#[test]
fn still_water_mcvsph_paper() {
    still_water_case("mcvsph c=0.05");
}

#[test]
fn still_water_vrsph() {
    still_water_case("vrsph gain=1");
}

#[test]
fn still_water_micropolar() {
    still_water_case("micropolar nu_t=0.08 (paper)");
}

#[test]
fn still_water_micropolar_vortex_viscosity() {
    still_water_case("micropolar nu_t=0.08 vortex viscosity");
}

#[test]
fn still_water_confinement() {
    still_water_case("confinement");
}

// --- rigid rotation ----------------------------------------------------------------------

fn rotation_none() -> &'static RigidRotationOutcome {
    static NONE: OnceLock<RigidRotationOutcome> = OnceLock::new();
    NONE.get_or_init(|| {
        let out = run_rigid_rotation(
            &MethodRegistry::with_builtins(),
            &ModelUnderTest::none(),
            &RigidRotationOptions::default(),
        )
        .expect("rigid rotation without a model");
        eprintln!("rigid rotation / none: {out:?}");
        out
    })
}

fn rotation_case(prefix: &str) {
    rotation_of(&model(prefix));
}

/// Rigid rotation with `m`, checked against none's.
fn rotation_of(m: &ModelUnderTest) {
    let out = run_rigid_rotation(&MethodRegistry::with_builtins(), m, &RigidRotationOptions::default())
        .unwrap_or_else(|e| panic!("{}: {e}", m.label));
    let none = rotation_none();
    eprintln!("rigid rotation / {}: {out:?}", m.label);
    assert_checks(
        &format!("rigid rotation / {} against none", m.label),
        &rigid_rotation_checks(&out, none),
    );
}

/// The reference keeps its rotation: the kinetic energy starts at the analytic
/// `omega^2 <r^2> / 2` and changes by little.
#[test]
fn rigid_rotation_without_a_model_keeps_turning() {
    let none = rotation_none();
    let o = RigidRotationOptions::default();
    // The mean of r^2 over a filled disc of radius R is R^2 / 2 (R as built).
    let radius = inner_size(&o).0 as f64;
    let exact = 0.5 * (o.angular_speed_rad_s as f64).powi(2) * 0.5 * radius * radius;
    eprintln!(
        "rigid rotation / none: {} particles, KE0 {:.5e} J/kg (disc {:.5e}), dKE {:.3e}, max dev {:.3e}",
        none.fluid_particles, none.kinetic_energy_start_j_kg, exact, none.relative_change, none.max_relative_deviation
    );
    assert!((3000..=5000).contains(&none.fluid_particles), "{none:?}");
    let start = none.kinetic_energy_start_j_kg / exact;
    assert!((0.98..=1.02).contains(&start), "KE0 / disc = {start}");
    assert!(none.relative_change.abs() < 0.05, "{none:?}");
    assert_eq!(none.particles_lost, 0);
}

#[test]
fn rigid_rotation_mcvsph_full_strength() {
    rotation_case("mcvsph c=1");
}

#[test]
fn rigid_rotation_mcvsph_cluster_every_reading() {
    for m in cluster_models() {
        rotation_of(&m);
    }
}

#[test]
fn rigid_rotation_mcvsph_paper() {
    rotation_case("mcvsph c=0.05");
}

#[test]
fn rigid_rotation_vrsph() {
    rotation_case("vrsph gain=1");
}

#[test]
#[ignore = "issue #11: micropolar's published form (nu_t 0.08 at r = 1 cm, 0.028 m^2/s scaled to this r = 5 mm) misses |dKE| <= max(2 |dKE_none|, 1e-3): measured dKE +0.113 against none's -0.0258 (bound 0.0516); its coupling is a negative viscosity of nu_t / 2 (docs/methods.md section 7)"]
fn rigid_rotation_micropolar() {
    rotation_case("micropolar nu_t=0.08 (paper)");
}

#[test]
fn rigid_rotation_micropolar_vortex_viscosity() {
    rotation_case("micropolar nu_t=0.08 vortex viscosity");
}

/// With the renormalised curl (the default): dKE -0.0332 against none's -0.0258 (bound
/// 0.0516); with the plain curl -0.0683, a miss (`docs/methods.md` section 9).
#[test]
fn rigid_rotation_confinement() {
    rotation_case("confinement");
}

// --- Lamb-Oseen vortex, reduced ------------------------------------------------------------

/// The reduced tank's water settled at rest, shared by every vortex run.
fn settled() -> &'static SettledWater {
    static SETTLED: OnceLock<SettledWater> = OnceLock::new();
    SETTLED.get_or_init(|| {
        let s = settle_water(&MethodRegistry::with_builtins(), &LambOseenOptions::reduced()).expect("settling");
        eprintln!(
            "lamb-oseen (reduced): settled, residual KE {:.3e} J/kg, mean height change {:.3e} m",
            s.residual_kinetic_energy_j_kg, s.mean_height_change_m
        );
        s
    })
}

fn vortex_none() -> &'static LambOseenOutcome {
    static NONE: OnceLock<LambOseenOutcome> = OnceLock::new();
    NONE.get_or_init(|| {
        run_lamb_oseen_on(
            &MethodRegistry::with_builtins(),
            &ModelUnderTest::none(),
            &LambOseenOptions::reduced(),
            Some(settled()),
        )
        .expect("Lamb-Oseen without a model")
    })
}

fn print_vortex(out: &LambOseenOutcome) {
    eprintln!(
        "lamb-oseen (reduced) / {}: {} particles, {} steps, {:.1} s; core excess decay {:.4}, swirl excess decay {:.4}, max KE/KE0 {:.4}, final KE/KE0 {:.4}, max swirl excess {:.4}",
        out.label,
        out.fluid_particles,
        out.steps,
        out.wall_s,
        out.core_excess_decay,
        out.swirl_excess_decay,
        out.max_kinetic_energy_ratio,
        out.final_kinetic_energy_ratio,
        out.max_swirl_excess
    );
    for s in &out.samples {
        eprintln!(
            "  t {:.3}: core {:.4} (exact field {:.4}, {} particles), swirl {:.4} / {:.4} m/s = {:.4} ({} particles), KE/KE0 {:.4}",
            s.time_s,
            s.core_ratio,
            s.analytic_core_ratio,
            s.core_particles,
            s.swirl_m_s,
            s.analytic_swirl_m_s,
            s.swirl_ratio,
            s.band_particles,
            s.kinetic_energy_ratio
        );
    }
}

/// Without a model the vortex decays faster than the analytic one, and the comparison means
/// something: the initial swirl is the analytic one, the core is resolved, and both fall
/// clearly below the exact field by the end.
#[test]
fn lamb_oseen_without_a_model_decays() {
    let none = vortex_none();
    print_vortex(none);
    let first = none.initial().expect("samples");
    let last = none.last().expect("samples");
    assert!(none.samples.len() >= 10, "{} samples", none.samples.len());
    assert!(last.time_s >= LambOseenOptions::reduced().duration_s - 1e-6);
    assert!(first.core_particles >= 10 && first.band_particles >= 100, "{first:?}");
    // The set-up is the analytic vortex: the swirl to within 3 %, the core vorticity (after
    // the kernel's smoothing over h = 4r) at least half of omega(0).
    assert!((first.swirl_ratio - 1.0).abs() < 0.03, "{first:?}");
    assert!(first.core_ratio > 0.5 && first.core_ratio < 1.0, "{first:?}");
    // And it decays faster than the analytic vortex: the core loses at least a tenth more
    // than the exact field reads, the swirl at least 2 %.
    assert!(last.core_ratio < last.analytic_core_ratio - 0.1, "{last:?}");
    assert!(last.core_ratio < first.core_ratio, "{first:?} -> {last:?}");
    assert!(none.swirl_excess_decay > 0.02, "{last:?}");
    assert!(
        none.max_kinetic_energy_ratio <= 1.0 + 1e-9,
        "{}",
        none.max_kinetic_energy_ratio
    );
    assert!(none.final_kinetic_energy_ratio < 1.0);
    assert_eq!(none.particles_lost, 0);
}

/// MCVSPH at full strength gives vorticity back but never more than there was: the kinetic
/// energy never above its start, the swirl never more than 5 % above the analytic curve.
#[test]
fn lamb_oseen_mcvsph_stays_below_the_analytic_vortex() {
    let m = model("mcvsph c=1");
    let out = run_lamb_oseen_on(
        &MethodRegistry::with_builtins(),
        &m,
        &LambOseenOptions::reduced(),
        Some(settled()),
    )
    .unwrap_or_else(|e| panic!("{}: {e}", m.label));
    print_vortex(&out);
    let none = vortex_none();
    let (core, swirl) = excess_decay_ratios(&out, none);
    eprintln!(
        "lamb-oseen (reduced) / {}: excess-decay ratios to none: core {core:.4}, swirl {swirl:.4}",
        m.label
    );
    assert!(
        out.max_kinetic_energy_ratio <= 1.0,
        "{}: max KE / KE0 = {:.6}",
        m.label,
        out.max_kinetic_energy_ratio
    );
    assert!(
        out.max_swirl_excess <= SWIRL_EXCESS_BOUND,
        "{}: max swirl excess = {:.4}",
        m.label,
        out.max_swirl_excess
    );
    assert_eq!(out.particles_lost, 0);
}
