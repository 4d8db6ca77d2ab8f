//! Test 2: particles discretising a straight Lamb-Oseen vortex tube give, at the tube's
//! middle, the analytic swirl of `analytic_lamb_oseen_profile.csv`, kept in the workspace at
//! `sph-scenes/data/validation/` (or in `SPH_VALIDATION_DIR`, as for `cargo xtask validate`).

use sph_core::{Real, Vec3};
use sph_turbulence::{BiotSavartSummation, DirectSummation, VortexParticles};
use std::path::PathBuf;

/// Rows `(r / r_c, u_theta 2 pi r_c / G, omega pi r_c^2 / G)` of the validation file.
fn profile() -> Vec<(f64, f64, f64)> {
    let dir = std::env::var_os("SPH_VALIDATION_DIR")
        .map(PathBuf::from)
        .unwrap_or_else(|| PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../sph-scenes/data/validation"));
    let path = dir.join("analytic_lamb_oseen_profile.csv");
    let text = std::fs::read_to_string(&path).unwrap_or_else(|e| panic!("{}: {e}", path.display()));
    let mut lines = text.lines().filter(|l| !l.starts_with('#'));
    let header: Vec<&str> = lines.next().unwrap().split(',').collect();
    let col = |name: &str| header.iter().position(|h| h.trim() == name).unwrap();
    let (r, u, w) = (col("r_over_rc"), col("u_theta_nd"), col("omega_nd"));
    lines
        .filter(|l| !l.trim().is_empty())
        .map(|l| {
            let f: Vec<f64> = l.split(',').map(|x| x.trim().parse().unwrap()).collect();
            (f[r], f[u], f[w])
        })
        .collect()
}

/// `u_theta_nd` at `r / r_c`, linear between the rows (spaced 0.05: error below 1e-4).
fn interpolate(rows: &[(f64, f64, f64)], r: f64) -> f64 {
    let k = rows.windows(2).position(|w| w[0].0 <= r && r <= w[1].0).unwrap();
    let (a, b) = (rows[k], rows[k + 1]);
    a.1 + (b.1 - a.1) * (r - a.0) / (b.0 - a.0)
}

#[test]
fn straight_lamb_oseen_tube_gives_the_analytic_swirl() {
    let rows = profile();
    // Our vorticity formula is the file's: omega pi r_c^2 / G = exp(-(r / r_c)^2).
    for &(r, _, w) in &rows {
        assert!((w - (-r * r).exp()).abs() < 1e-8, "omega_nd at r / r_c = {r}");
    }

    let d: f64 = 0.02; // particle spacing (m)
    let rc = 4.0 * d; // core radius of the vortex: four spacings
    let gamma = 1.0; // circulation (m^2/s)
    let radius_cut = 4.0 * rc; // vorticity beyond: exp(-16), nothing
    let half_length = 30.0 * rc; // end effect at r = 3 r_c: 1 - 1 / sqrt(1 + (3/30)^2) = 0.5 %
    let (nr, nz) = ((radius_cut / d).ceil() as i64, (half_length / d).round() as i64);
    let mut vortices = VortexParticles::new();
    for i in -nr..=nr {
        for j in -nr..=nr {
            let (x, y) = (i as f64 * d, j as f64 * d);
            let r2 = x * x + y * y;
            if r2 > radius_cut * radius_cut {
                continue;
            }
            let omega = gamma / (std::f64::consts::PI * rc * rc) * (-r2 / (rc * rc)).exp();
            let strength = Vec3::new(0.0, 0.0, (omega * d * d * d) as Real);
            for k in -nz..=nz {
                vortices.push(Vec3::new(x as Real, y as Real, (k as f64 * d) as Real), strength);
            }
        }
    }
    // Targets: the particles of the middle slice with 0.5 <= r / r_c <= 3 (the particle
    // itself is excluded by the regularisation, as the k != i of Eq. (27)).
    let mut targets = Vec::new();
    let mut expected = Vec::new();
    for i in -nr..=nr {
        for j in -nr..=nr {
            let (x, y) = (i as f64 * d, j as f64 * d);
            let r = (x * x + y * y).sqrt() / rc;
            if (0.5..=3.0).contains(&r) {
                targets.push(Vec3::new(x as Real, y as Real, 0.0));
                expected.push((
                    r,
                    y.atan2(x),
                    interpolate(&rows, r) * gamma / (2.0 * std::f64::consts::PI * rc),
                ));
            }
        }
    }
    // A small core radius: the Rosenhead-Moore smoothing lowers the swirl inside the core.
    // Worst errors measured with this tube: 1.7 % at eps = 0 (lattice discreteness), 1.9 % at
    // d / 10, 2.8 % at d / 4, 5.7 % at d / 2, 14 % at d (at r = 0.5 r_c).
    let core_radius = 0.1 * d;
    let mut u = vec![Vec3::zeros(); targets.len()];
    DirectSummation::new().velocities(&vortices, &targets, core_radius as Real, &mut u);
    let mut worst: f64 = 0.0;
    for (ui, &(r, phi, u_theta)) in u.iter().zip(&expected) {
        let e_theta = Vec3::new(-phi.sin() as Real, phi.cos() as Real, 0.0);
        let swirl = ui.dot(&e_theta) as f64;
        let radial = (ui - e_theta * swirl as Real).norm() as f64;
        let err = (swirl - u_theta).abs() / u_theta;
        worst = worst.max(err);
        assert!(
            err < 0.03,
            "r / r_c = {r}: u_theta {swirl:.5} vs analytic {u_theta:.5} ({:.2} %)",
            100.0 * err
        );
        assert!(radial < 0.01 * u_theta, "r / r_c = {r}: non-swirl part {radial:.2e}");
    }
    println!(
        "{} vortex particles, {} targets at 0.5 <= r / r_c <= 3, core radius {core_radius} m: largest swirl error {:.3} %",
        vortices.len(),
        targets.len(),
        100.0 * worst
    );
}
