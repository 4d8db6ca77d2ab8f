//! The two approximate Biot-Savart sums, the Barnes-Hut tree code ([`BarnesHutSummation`])
//! and the target-clustered local expansions ([`LocalExpansionSummation`]), against the
//! exact sum ([`DirectSummation`]): random, clustered, a Lamb-Oseen tube and a thin vortex
//! ring (also against the analytic ring speed of `analytic_thin_vortex_ring_speed.csv`);
//! convergence in the opening angle, thread-count and build independence and edge cases.

use rand::{RngExt, SeedableRng};
use sph_core::{Real, Vec3};
use sph_turbulence::{
    BarnesHutSummation, BiotSavartSummation, DirectSummation, LocalExpansionSummation, VortexParticles,
};

/// The velocities of `summation` at `targets`.
fn run(summation: &mut dyn BiotSavartSummation, v: &VortexParticles, targets: &[Vec3], eps: Real) -> Vec<Vec3> {
    let mut out = vec![Vec3::zeros(); targets.len()];
    summation.velocities(v, targets, eps, &mut out);
    out
}

fn tree(theta: Real) -> BarnesHutSummation {
    BarnesHutSummation::new(theta, BarnesHutSummation::DEFAULT_LEAF_SIZE).unwrap()
}

fn local(theta: Real) -> LocalExpansionSummation {
    LocalExpansionSummation::new(theta, local_expansion::DEFAULT_BOX_SIZE).unwrap()
}

use sph_turbulence::local_expansion;

/// The approximations at their defaults: the tree, and the local expansions in one level and
/// in two (whatever the vortex count).
fn approximations() -> [Box<dyn BiotSavartSummation>; 3] {
    [
        Box::new(BarnesHutSummation::default()),
        Box::new(LocalExpansionSummation::default().with_two_levels_from(usize::MAX)),
        Box::new(LocalExpansionSummation::default().with_two_levels_from(1)),
    ]
}

/// `(relative RMS error, largest error over the RMS velocity)` of `a` against `b`, in f64.
fn errors(a: &[Vec3], b: &[Vec3]) -> (f64, f64) {
    let mut e2 = 0.0f64;
    let mut u2 = 0.0f64;
    let mut emax = 0.0f64;
    for (a, b) in a.iter().zip(b) {
        let e = (0..3).map(|c| (a[c] as f64 - b[c] as f64).powi(2)).sum::<f64>();
        e2 += e;
        u2 += (0..3).map(|c| (b[c] as f64).powi(2)).sum::<f64>();
        emax = emax.max(e.sqrt());
    }
    let rms = (u2 / b.len() as f64).sqrt();
    ((e2 / u2).sqrt(), emax / rms)
}

/// `n` vortices uniform in the unit cube, strengths uniform in `[-0.5, 0.5]^3 / n` (m^3/s).
fn uniform_set(n: usize, seed: u64) -> VortexParticles {
    let mut rng = rand_pcg::Pcg64::seed_from_u64(seed);
    let mut v = VortexParticles::new();
    for _ in 0..n {
        let p = Vec3::new(rng.random(), rng.random(), rng.random());
        let s = Vec3::new(rng.random(), rng.random(), rng.random()) - Vec3::repeat(0.5);
        v.push(p, s / n as Real);
    }
    v
}

/// A standard normal number (Box-Muller).
fn normal(rng: &mut rand_pcg::Pcg64) -> Real {
    let u1: f64 = rng.random::<f64>().max(1e-300);
    let u2: f64 = rng.random();
    ((-2.0 * u1.ln()).sqrt() * (std::f64::consts::TAU * u2).cos()) as Real
}

/// `n` vortices in `blobs` Gaussian blobs (standard deviation 0.05 m, centres uniform in the
/// unit cube), each blob's strengths a common direction plus noise, so that the blobs have
/// net strengths and the whole set nearly none (the blobs' directions are paired opposite).
fn clustered_set(n: usize, blobs: usize, seed: u64) -> VortexParticles {
    let mut rng = rand_pcg::Pcg64::seed_from_u64(seed);
    let centres: Vec<Vec3> = (0..blobs)
        .map(|_| Vec3::new(rng.random(), rng.random(), rng.random()))
        .collect();
    let mut directions: Vec<Vec3> = Vec::new();
    for b in 0..blobs {
        let d = if b % 2 == 0 {
            Vec3::new(normal(&mut rng), normal(&mut rng), normal(&mut rng))
        } else {
            -directions[b - 1]
        };
        directions.push(d);
    }
    let mut v = VortexParticles::new();
    for k in 0..n {
        let b = k % blobs;
        let p = centres[b] + Vec3::new(normal(&mut rng), normal(&mut rng), normal(&mut rng)) * 0.05;
        let s = directions[b] + Vec3::new(normal(&mut rng), normal(&mut rng), normal(&mut rng)) * 0.5;
        v.push(p, s / n as Real);
    }
    v
}

/// Every vortex's position, then `extra` points uniform in `[-0.2, 1.2]^3`.
fn targets_at_and_around(v: &VortexParticles, extra: usize, seed: u64) -> Vec<Vec3> {
    let mut rng = rand_pcg::Pcg64::seed_from_u64(seed);
    let mut t: Vec<Vec3> = (0..v.len()).map(|k| v.position(k)).collect();
    t.extend((0..extra).map(|_| Vec3::new(rng.random(), rng.random(), rng.random()) * 1.4 - Vec3::repeat(0.2)));
    t
}

/// A jittered lattice of `side^3` targets of spacing `spacing_m` (m), each displaced by up to
/// a tenth of the spacing along each axis.
fn jittered_lattice(side: usize, spacing_m: Real, rng: &mut rand_pcg::Pcg64) -> Vec<Vec3> {
    let mut targets = Vec::with_capacity(side * side * side);
    for i in 0..side {
        for j in 0..side {
            for k in 0..side {
                let jitter = Vec3::new(rng.random(), rng.random(), rng.random()) * (0.1 * spacing_m);
                targets.push(Vec3::new(i as Real, j as Real, k as Real) * spacing_m + jitter);
            }
        }
    }
    targets
}

/// `count` vortices at targets drawn uniformly (with replacement), strengths uniform in
/// `[-0.5, 0.5]^3 1e-6` (m^3/s): MCVSPH's samples of a flow.
fn vortices_at_random_targets(targets: &[Vec3], count: usize, rng: &mut rand_pcg::Pcg64) -> VortexParticles {
    let mut v = VortexParticles::new();
    for _ in 0..count {
        let s = Vec3::new(rng.random(), rng.random(), rng.random()) - Vec3::repeat(0.5);
        v.push(targets[rng.random_range(0..targets.len())], s * 1e-6);
    }
    v
}

/// The 1 % target of both approximations at their defaults on a set, with the largest error
/// printed.
fn check_default(label: &str, v: &VortexParticles, targets: &[Vec3], eps: Real) {
    let exact = run(&mut DirectSummation::new(), v, targets, eps);
    for mut approximation in approximations() {
        let approx = run(approximation.as_mut(), v, targets, eps);
        let (rms, max) = errors(&approx, &exact);
        let name = approximation.name();
        println!("{label}, {name}: relative RMS error {rms:.3e}, largest error {max:.3e} of the RMS velocity");
        assert!(rms < 0.01, "{label}, {name}: relative RMS error {rms}");
    }
}

#[test]
fn both_match_direct_on_a_uniform_set() {
    let v = uniform_set(4000, 1);
    check_default("uniform", &v, &targets_at_and_around(&v, 2000, 2), 0.06);
}

#[test]
fn both_match_direct_on_clustered_blobs() {
    let v = clustered_set(4000, 4, 3);
    check_default("clustered", &v, &targets_at_and_around(&v, 2000, 4), 0.02);
}

/// A straight Lamb-Oseen tube (`omega = G / (pi r_c^2) exp(-r^2 / r_c^2)` along z, vortex
/// particles on a lattice of spacing `h` in a column of length 40 `r_c`): the strength is all
/// one sign, so the monopole dominates far away and the near field is a long, dense leaf row.
#[test]
fn both_match_direct_on_a_lamb_oseen_tube() {
    let h: f64 = 0.02;
    let rc = 3.0 * h;
    let cut = 3.0 * rc;
    let (nr, nz) = ((cut / h).ceil() as i64, (20.0 * rc / h).round() as i64);
    let mut v = VortexParticles::new();
    for i in -nr..=nr {
        for j in -nr..=nr {
            let (x, y) = (i as f64 * h, j as f64 * h);
            let r2 = x * x + y * y;
            if r2 > cut * cut {
                continue;
            }
            let omega = 1.0 / (std::f64::consts::PI * rc * rc) * (-r2 / (rc * rc)).exp();
            for k in -nz..=nz {
                v.push(
                    Vec3::new(x as Real, y as Real, (k as f64 * h) as Real),
                    Vec3::new(0.0, 0.0, (omega * h * h * h) as Real),
                );
            }
        }
    }
    let mut targets: Vec<Vec3> = (0..v.len()).step_by(5).map(|k| v.position(k)).collect();
    let mut rng = rand_pcg::Pcg64::seed_from_u64(5);
    targets.extend((0..2000).map(|_| {
        Vec3::new(
            ((rng.random::<f64>() - 0.5) * 8.0 * rc) as Real,
            ((rng.random::<f64>() - 0.5) * 8.0 * rc) as Real,
            ((rng.random::<f64>() - 0.5) * 50.0 * rc) as Real,
        )
    }));
    println!("{} vortices, {} targets", v.len(), targets.len());
    check_default("Lamb-Oseen tube", &v, &targets, h as Real);
}

/// `U 4 pi R / G` of a thin ring of `R / a` from the uniform-core column of the validation file.
fn analytic_uniform_core(r_over_a: f64) -> f64 {
    let path = concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/../sph-scenes/data/validation/analytic_thin_vortex_ring_speed.csv"
    );
    let text = std::fs::read_to_string(path).unwrap_or_else(|e| panic!("{path}: {e}"));
    let mut lines = text.lines().filter(|l| !l.starts_with('#'));
    let header: Vec<&str> = lines.next().unwrap().split(',').map(str::trim).collect();
    let col = |name: &str| header.iter().position(|h| *h == name).unwrap();
    let (ra, uniform) = (col("R_over_a"), col("uniform_core"));
    lines
        .filter(|l| !l.trim().is_empty())
        .map(|l| {
            l.split(',')
                .map(|x| x.trim().parse::<f64>().unwrap())
                .collect::<Vec<_>>()
        })
        .find(|f| (f[ra] - r_over_a).abs() < 1e-9)
        .map(|f| f[uniform])
        .unwrap_or_else(|| panic!("no row R/a = {r_over_a}"))
}

/// A thin vortex ring: one filament of vortex particles of circulation `G`, spacing
/// `h = eps / 4`, along a circle of radius `R`, with the Rosenhead-Moore core `eps`. Its
/// self-induced speed at the centreline (the mean axial velocity at the particles), by the
/// approximations within 1 % of the direct sum, and all against Kelvin's uniform-core formula.
///
/// The core model: the file's general thin-core formula
/// `U = G / (4 pi R) [ln(8 R / a) - 1/2 + (4 pi^2 / G^2) int_0^a r v(r)^2 dr]` with the swirl
/// of a straight Rosenhead-Moore filament, `v(r) = G r / (2 pi (r^2 + eps^2))`, gives
/// `int = ln(a / eps) - 1/2` for `a >> eps`, so `U = G / (4 pi R) [ln(8 R / eps) - 1]`:
/// Kelvin's uniform core `ln(8 R / a) - 1/4` with the effective radius `a = e^(3/4) eps`. The
/// ring is set up with `R / a = 50` (a row of the file, so no interpolation), i.e.
/// `R / eps = 50 e^(3/4) = 106`.
///
/// Tolerances: the direct sum within 0.1 % of the formula (its remainder is
/// `O((eps / R)^2 ln(R / eps))`, 4e-4 here, and the discretisation is a periodic trapezoidal
/// rule of a smooth integrand at `h = eps / 4`, exponentially accurate: measured 2e-5); the
/// tree within 1 % of the direct sum (its accuracy target) and so within 1.1 % of the
/// formula (measured at the defaults: 0.3 % below both).
#[test]
fn both_give_the_thin_vortex_ring_speed() {
    let (radius, gamma, r_over_a) = (1.0f64, 1.0f64, 50.0f64);
    let eps = radius / r_over_a * (-0.75f64).exp();
    let h_target = eps / 4.0;
    let n = (std::f64::consts::TAU * radius / h_target).ceil() as usize;
    let h = std::f64::consts::TAU * radius / n as f64;
    let mut v = VortexParticles::new();
    for k in 0..n {
        let phi = std::f64::consts::TAU * k as f64 / n as f64;
        let (s, c) = phi.sin_cos();
        v.push(
            Vec3::new((radius * c) as Real, (radius * s) as Real, 0.0),
            Vec3::new((-s * gamma * h) as Real, (c * gamma * h) as Real, 0.0),
        );
    }
    let targets: Vec<Vec3> = (0..n).map(|k| v.position(k)).collect();
    let exact = run(&mut DirectSummation::new(), &v, &targets, eps as Real);
    let mean_axial = |u: &[Vec3]| u.iter().map(|u| u.z as f64).sum::<f64>() / u.len() as f64;
    let expected = analytic_uniform_core(r_over_a) * gamma / (4.0 * std::f64::consts::PI * radius);
    let u_direct = mean_axial(&exact);
    assert!(
        ((u_direct - expected) / expected).abs() < 0.001,
        "direct: {u_direct} vs analytic {expected}"
    );
    for mut approximation in approximations() {
        let name = approximation.name();
        let approx = run(approximation.as_mut(), &v, &targets, eps as Real);
        let u_approx = mean_axial(&approx);
        let (rms, max) = errors(&approx, &exact);
        println!(
            "ring of {n} vortices, R / eps = {:.1}: U direct {u_direct:.6}, {name} {u_approx:.6}, analytic {expected:.6} m/s; \
             {name} vs direct: relative RMS {rms:.3e}, largest {max:.3e}",
            radius / eps
        );
        assert!(rms < 0.01, "{name} vs direct: {rms}");
        assert!(((u_approx - u_direct) / u_direct).abs() < 0.01);
        assert!(
            ((u_approx - expected) / expected).abs() < 0.011,
            "{name}: {u_approx} vs analytic {expected}"
        );
    }
}

/// The error falls with the opening angle (a table over theta), and `theta -> 0` opens every
/// node down to the leaves (the tree) or makes every vortex near (the local expansions): the
/// direct sum up to f32 rounding.
#[test]
fn the_error_falls_with_the_opening_angle() {
    let v = clustered_set(3000, 6, 6);
    let targets = targets_at_and_around(&v, 1000, 7);
    let eps = 0.02;
    let exact = run(&mut DirectSummation::new(), &v, &targets, eps);
    let build = |name: &str, theta: Real| -> Box<dyn BiotSavartSummation> {
        match name {
            "tree" => Box::new(tree(theta)),
            _ => Box::new(local(theta)),
        }
    };
    for name in ["tree", "local"] {
        let mut previous: Option<f64> = None;
        println!("{name}: theta | relative RMS error | largest / RMS velocity");
        for theta in [0.2, 0.3, 0.5, 0.7, 1.0] {
            let (rms, max) = errors(&run(build(name, theta).as_mut(), &v, &targets, eps), &exact);
            println!("{theta} | {rms:.3e} | {max:.3e}");
            if let Some(p) = previous {
                assert!(rms > 0.8 * p, "{name}, theta {theta}: {rms} after {p}");
            }
            previous = Some(rms);
        }
        let (rms, max) = errors(&run(build(name, 1e-6).as_mut(), &v, &targets, eps), &exact);
        println!("1e-6 | {rms:.3e} | {max:.3e}");
        let tol = if cfg!(feature = "f64") { 1e-12 } else { 1e-5 };
        assert!(rms < tol && max < 10.0 * tol, "{name}, theta 1e-6: {rms}, {max}");
    }
}

#[test]
fn results_are_bit_identical_for_one_and_two_threads() {
    let v = clustered_set(3000, 4, 8);
    let targets = targets_at_and_around(&v, 3000, 9);
    for k in 0..3 {
        let in_pool = |threads: usize| {
            let pool = rayon::ThreadPoolBuilder::new().num_threads(threads).build().unwrap();
            pool.install(|| run(approximations()[k].as_mut(), &v, &targets, 0.02))
        };
        let one = in_pool(1);
        assert_eq!(one, in_pool(2));
        // And again with the same (reused) summation: the rebuild is deterministic too.
        let mut s = approximations().into_iter().nth(k).unwrap();
        let first = run(s.as_mut(), &v, &targets, 0.02);
        assert_eq!(first, run(s.as_mut(), &v, &targets, 0.02), "{}", s.name());
        assert_eq!(first, one, "{}", s.name());
    }
}

/// The two-level local sum on a lattice large against its units (64 000 targets, 1 % of
/// them vortices, as MCVSPH's samples), where the units take most vortices into their
/// expansions: within the 1 % of the direct sum, as the one-level sum, and not the same
/// numbers (the second level is used).
#[test]
fn two_levels_match_direct_on_a_large_lattice() {
    let mut rng = rand_pcg::Pcg64::seed_from_u64(12);
    let d: Real = 0.02;
    let side = 40;
    let targets = jittered_lattice(side, d, &mut rng);
    let n = targets.len();
    let v = vortices_at_random_targets(&targets, n / 100, &mut rng);
    let exact = run(&mut DirectSummation::new(), &v, &targets, 2.0 * d);
    let one = run(
        &mut LocalExpansionSummation::default().with_two_levels_from(usize::MAX),
        &v,
        &targets,
        2.0 * d,
    );
    let two = run(
        &mut LocalExpansionSummation::default().with_two_levels_from(1),
        &v,
        &targets,
        2.0 * d,
    );
    let (rms_one, _) = errors(&one, &exact);
    let (rms_two, max_two) = errors(&two, &exact);
    println!("lattice: relative RMS error one level {rms_one:.3e}, two levels {rms_two:.3e} (largest {max_two:.3e})");
    assert!(rms_two < 0.01 && rms_one < 0.01, "{rms_one}, {rms_two}");
    let (difference, _) = errors(&two, &one);
    assert!(
        difference > 1e-5,
        "the two levels gave the one-level numbers ({difference})"
    );
}

/// The AVX2 build (where the CPU has it) and the portable build of the tree give the same
/// bits (the same source, with no fused multiply-add); its AVX-512 build, which fuses the far
/// field's multiply-adds, is within a few units of f32's last place of them. The local
/// expansions give the same bits in every build.
#[test]
fn simd_and_portable_builds_give_the_same_bits() {
    let v = clustered_set(3000, 4, 10);
    let targets = targets_at_and_around(&v, 2000, 11);
    for quadrupole in [true, false] {
        // The widest build this CPU has (AVX-512, AVX2 or portable), AVX2 at most, portable.
        let widest = run(&mut tree(0.7).with_quadrupole(quadrupole), &v, &targets, 0.02);
        let avx2 = run(
            &mut tree(0.7).with_quadrupole(quadrupole).at_most_avx2(),
            &v,
            &targets,
            0.02,
        );
        let portable = run(
            &mut tree(0.7).with_quadrupole(quadrupole).portable(),
            &v,
            &targets,
            0.02,
        );
        eprintln!("widest build: {}", tree(0.7).build_name());
        assert_eq!(avx2, portable, "quadrupole {quadrupole}: AVX2 build");
        if tree(0.7).build_name() == "avx512" {
            // Relative to the field's RMS: f32 round-off summed over a few hundred terms.
            let (rms, max) = errors(&widest, &portable);
            eprintln!("quadrupole {quadrupole}: AVX-512 against portable: relative RMS {rms:.2e}, max {max:.2e}");
            assert!(
                rms < 1e-6 && max < 1e-5,
                "quadrupole {quadrupole}: AVX-512 build {rms:.2e} {max:.2e}"
            );
            assert_ne!(widest, portable, "the AVX-512 build fuses its multiply-adds");
        } else {
            assert_eq!(widest, portable, "quadrupole {quadrupole}: widest build");
        }
    }
    let widest = run(&mut LocalExpansionSummation::default(), &v, &targets, 0.02);
    let portable = run(&mut LocalExpansionSummation::default().portable(), &v, &targets, 0.02);
    eprintln!(
        "local: widest build {}",
        LocalExpansionSummation::default().build_name()
    );
    assert_eq!(widest, portable, "local expansions: widest build");
}

#[test]
fn no_vortices_give_zeros() {
    let v = VortexParticles::new();
    let targets = vec![Vec3::new(0.1, 0.2, 0.3); 5];
    for mut approximation in approximations() {
        let mut out = vec![Vec3::repeat(1.0); 5];
        approximation.velocities(&v, &targets, 0.01, &mut out);
        assert!(out.iter().all(|u| *u == Vec3::zeros()), "{}", approximation.name());
    }
}

#[test]
fn one_vortex_and_coincident_vortices_match_direct() {
    let mut one = VortexParticles::new();
    one.push(Vec3::new(0.3, 0.2, 0.1), Vec3::new(0.0, 0.0, 1.0));
    let mut stack = VortexParticles::new();
    for k in 0..100 {
        stack.push(Vec3::new(0.3, 0.2, 0.1), Vec3::new(1.0, -0.5, k as Real / 100.0));
    }
    let targets = [
        Vec3::new(0.3, 0.2, 0.1),
        Vec3::new(0.31, 0.2, 0.1),
        Vec3::new(1.0, -2.0, 0.5),
        Vec3::new(0.3, 0.2, 0.2),
    ];
    for (label, v) in [("one vortex", &one), ("100 at one point", &stack)] {
        for eps in [0.0, 0.05] {
            let exact = run(&mut DirectSummation::new(), v, &targets, eps);
            for mut approximation in approximations() {
                let name = approximation.name();
                let approx = run(approximation.as_mut(), v, &targets, eps);
                assert_eq!(
                    approx[0],
                    Vec3::zeros(),
                    "{label}, {name}: a vortex at the target contributes nothing"
                );
                for (a, e) in approx.iter().zip(&exact) {
                    assert!(
                        (a - e).norm() <= 1e-5 * e.norm(),
                        "{label}, {name}, eps {eps}: {a:?} vs {e:?}"
                    );
                }
            }
        }
    }
}

#[test]
fn targets_on_vortices_without_a_core_give_no_nan() {
    let v = uniform_set(2000, 10);
    let targets = targets_at_and_around(&v, 0, 11);
    let exact = run(&mut DirectSummation::new(), &v, &targets, 0.0);
    for mut approximation in approximations() {
        let approx = run(approximation.as_mut(), &v, &targets, 0.0);
        assert!(approx.iter().all(|u| u.iter().all(|c| c.is_finite())));
        let (rms, _) = errors(&approx, &exact);
        assert!(rms < 0.01, "{}, eps = 0: {rms}", approximation.name());
    }
}

#[test]
fn bad_parameters_are_refused_naming_the_field() {
    for theta in [0.0, -0.5, 1.5, Real::NAN, Real::INFINITY] {
        let e = BarnesHutSummation::new(theta, 16).unwrap_err().to_string();
        assert!(e.contains("opening_angle"), "{theta}: {e}");
    }
    for leaf in [0, 1_000_000] {
        let e = BarnesHutSummation::new(0.5, leaf).unwrap_err().to_string();
        assert!(e.contains("leaf_size"), "{leaf}: {e}");
    }
    let s = BarnesHutSummation::new(1.0, 1).unwrap();
    assert_eq!((s.opening_angle(), s.leaf_size(), s.name()), (1.0, 1, "tree"));
    for theta in [0.0, -0.5, 1.5, Real::NAN, Real::INFINITY] {
        let e = LocalExpansionSummation::new(theta, 16).unwrap_err().to_string();
        assert!(e.contains("opening_angle"), "{theta}: {e}");
    }
    for size in [0, 1_000_000] {
        let e = LocalExpansionSummation::new(0.5, size).unwrap_err().to_string();
        assert!(e.contains("box_size"), "{size}: {e}");
    }
    let s = LocalExpansionSummation::new(1.0, 1).unwrap();
    assert_eq!((s.opening_angle(), s.box_size(), s.name()), (1.0, 1, "local"));
}

/// Not a check: the tables behind the defaults (`cargo test --release -p sph-turbulence
/// --test fast_biot_savart -- --ignored --nocapture`).
#[test]
#[ignore = "a measurement, not a check: prints the error and time tables behind the tree's defaults (run with -- --ignored --nocapture)"]
fn measure_error_and_time() {
    let sets: Vec<(&str, VortexParticles, Real)> = vec![
        ("uniform 20k", uniform_set(20_000, 21), 0.03),
        ("clustered 20k", clustered_set(20_000, 6, 22), 0.01),
    ];
    for (label, v, eps) in &sets {
        let targets = targets_at_and_around(v, 5000, 23);
        let t0 = std::time::Instant::now();
        let exact = run(&mut DirectSummation::new(), v, &targets, *eps);
        let t_direct = t0.elapsed().as_secs_f64();
        println!("{label}: direct {t_direct:.3} s");
        for quadrupole in [false, true] {
            for leaf in [16, 32, 64, 128] {
                for theta in [0.2, 0.3, 0.5, 0.7, 1.0] {
                    let mut s = BarnesHutSummation::new(theta, leaf)
                        .unwrap()
                        .with_quadrupole(quadrupole);
                    run(&mut s, v, &targets, *eps);
                    let t0 = std::time::Instant::now();
                    let approx = run(&mut s, v, &targets, *eps);
                    let t = t0.elapsed().as_secs_f64();
                    let (rms, max) = errors(&approx, &exact);
                    println!(
                        "  quad {quadrupole} leaf {leaf:3} theta {theta}: rms {rms:.2e} max {max:.2e} time {t:.4} s ({:.1}x)",
                        t_direct / t
                    );
                }
            }
        }
    }
}

/// Not a check: the local expansions' table of `docs/methods.md` section 10.4: error and time
/// against the direct sum and the tree at 59 319 targets on a jittered lattice (spacing
/// 0.02 m, MCVSPH's benchmark) for vortex counts from 50 to 40 000, and over the opening
/// angle and the box size at 593 and 2 373 vortices.
#[test]
#[ignore = "a measurement, not a check: prints the local expansions' error and time tables (run with -- --ignored --nocapture --test-threads=1)"]
fn measure_local_expansions() {
    let mut rng = rand_pcg::Pcg64::seed_from_u64(1);
    let d: Real = 0.02;
    let targets = jittered_lattice(39, d, &mut rng);
    let n = targets.len();
    let best_of = |s: &mut dyn BiotSavartSummation, v: &VortexParticles| {
        let mut out = run(s, v, &targets, 2.0 * d);
        let mut best = f64::MAX;
        for _ in 0..5 {
            let t0 = std::time::Instant::now();
            out = run(s, v, &targets, 2.0 * d);
            best = best.min(t0.elapsed().as_secs_f64());
        }
        (out, best * 1e3)
    };
    for count in [50usize, 150, 593, 2373, 6000, 12_000, 24_000, 40_000] {
        let v = vortices_at_random_targets(&targets, count, &mut rng);
        let (exact, t_direct) = best_of(&mut DirectSummation::new(), &v);
        let (tree_out, t_tree) = best_of(&mut BarnesHutSummation::default(), &v);
        println!(
            "{count} x {n}: direct {t_direct:.2} ms, tree {t_tree:.2} ms (rms {:.2e})",
            errors(&tree_out, &exact).0
        );
        let shapes: &[(Real, usize)] = if count == 593 || count == 2373 {
            &[(0.5, 128), (0.6, 64), (0.6, 128), (0.6, 256), (0.7, 128), (0.9, 128)]
        } else {
            &[(0.6, 128)]
        };
        for &(theta, size) in shapes {
            let (out, t) = best_of(&mut LocalExpansionSummation::new(theta, size).unwrap(), &v);
            let (rms, max) = errors(&out, &exact);
            println!(
                "  local theta {theta} box {size}: {t:.2} ms ({:.2} of direct), rms {rms:.2e}, max {max:.2e}",
                t / t_direct
            );
        }
    }
}

/// Not a check: the local expansions against the tree at MCVSPH's 1 % on jittered lattices
/// of 59 319, 300 763 and 1 000 000 targets (`docs/methods.md` section 10.4), where the
/// boxes' occupancy matters.
#[test]
#[ignore = "a measurement, not a check: prints the local expansions' and the tree's times at 1 % up to a million targets (run with -- --ignored --nocapture --test-threads=1)"]
fn measure_local_against_the_tree_at_scale() {
    let mut rng = rand_pcg::Pcg64::seed_from_u64(1);
    let d: Real = 0.02;
    for side in [39usize, 67, 100] {
        let targets = jittered_lattice(side, d, &mut rng);
        let n = targets.len();
        let v = vortices_at_random_targets(&targets, n / 100, &mut rng);
        for (mut s, label) in approximations()
            .into_iter()
            .zip(["tree", "local, one level", "local, two levels"])
        {
            run(s.as_mut(), &v, &targets, 2.0 * d);
            let t0 = std::time::Instant::now();
            for _ in 0..3 {
                run(s.as_mut(), &v, &targets, 2.0 * d);
            }
            let t = t0.elapsed().as_secs_f64() / 3.0;
            println!(
                "{n} targets x {} vortices: {label} {:.1} ms ({:.0} ns per target)",
                v.len(),
                t * 1e3,
                t * 1e9 / n as f64
            );
        }
    }
}

/// Not a check: the local expansions in one level and in two on jittered lattices of
/// 12 167 to 300 763 targets with vortices at 1 %, 5 % and 20 % of them (below the tree's
/// 16 000), the measurement behind the two levels' thresholds (`docs/methods.md` section
/// 10.4). Medians of five alternated calls.
#[test]
#[ignore = "a measurement, not a check: prints the one- and two-level local sums' times (run with -- --ignored --nocapture --test-threads=1)"]
fn measure_two_levels() {
    let mut rng = rand_pcg::Pcg64::seed_from_u64(3);
    let d: Real = 0.02;
    for side in [23usize, 39, 53, 67] {
        let targets = jittered_lattice(side, d, &mut rng);
        let n = targets.len();
        for percent in [1usize, 5, 20] {
            let count = n * percent / 100;
            if count >= 16_000 {
                continue;
            }
            let v = vortices_at_random_targets(&targets, count, &mut rng);
            let mut sums = [
                LocalExpansionSummation::default().with_two_levels_from(usize::MAX),
                LocalExpansionSummation::default().with_two_levels_from(1),
            ];
            let mut times = [Vec::new(), Vec::new()];
            for _ in 0..5 {
                for (s, t) in sums.iter_mut().zip(&mut times) {
                    run(s, &v, &targets, 2.0 * d);
                    let t0 = std::time::Instant::now();
                    run(s, &v, &targets, 2.0 * d);
                    t.push(t0.elapsed().as_secs_f64());
                }
            }
            let [one, two] = times.map(|mut t| {
                t.sort_by(f64::total_cmp);
                t[2]
            });
            println!(
                "{n} targets x {count} vortices: one level {:.2} ms, two levels {:.2} ms ({:.2})",
                one * 1e3,
                two * 1e3,
                two / one
            );
        }
    }
}

/// Not a check: time and error at the benchmark's sizes (vortices a random subset of the
/// targets, as in MCVSPH and the full Biot-Savart baseline).
#[test]
#[ignore = "a measurement, not a check: prints error and time at the benchmark's sizes (run with -- --ignored --nocapture)"]
fn measure_benchmark_sizes() {
    let mut rng = rand_pcg::Pcg64::seed_from_u64(1);
    for (vortex_count, target_count) in [(600usize, 60_000usize), (10_000, 10_000), (60_000, 60_000)] {
        let targets: Vec<Vec3> = (0..target_count)
            .map(|_| Vec3::new(rng.random(), rng.random(), rng.random()) * 0.8)
            .collect();
        let mut v = VortexParticles::new();
        for k in 0..vortex_count {
            let i = if vortex_count == target_count {
                k
            } else {
                rng.random_range(0..target_count)
            };
            let s = Vec3::new(rng.random(), rng.random(), rng.random()) - Vec3::repeat(0.5);
            v.push(targets[i], s * 1e-6);
        }
        let t0 = std::time::Instant::now();
        let exact = run(&mut DirectSummation::new(), &v, &targets, 0.02);
        let t_direct = t0.elapsed().as_secs_f64();
        println!("{vortex_count} x {target_count}: direct {t_direct:.3} s");
        for quadrupole in [false, true] {
            for leaf in [16, 32, 64] {
                for theta in [0.5, 0.7, 1.0] {
                    let mut s = BarnesHutSummation::new(theta, leaf)
                        .unwrap()
                        .with_quadrupole(quadrupole);
                    run(&mut s, &v, &targets, 0.02);
                    let t0 = std::time::Instant::now();
                    let approx = run(&mut s, &v, &targets, 0.02);
                    let t = t0.elapsed().as_secs_f64();
                    let (rms, max) = errors(&approx, &exact);
                    println!(
                        "  quad {quadrupole} leaf {leaf:3} theta {theta}: rms {rms:.2e} max {max:.2e} time {t:.4} s ({:.1}x)",
                        t_direct / t
                    );
                }
            }
        }
    }
}
