//! The spectral solve (eigendecomposition of the Gram matrix, directions below its rounding
//! level dropped) against the orthogonal one (QR of the data matrix): on noisy but
//! ill-conditioned records, which `Solver::Auto` gives it, the same Markov parameters as
//! accurate; on clean rank-deficient records `Solver::Auto` keeps the orthogonal solve.

use faer::Mat;
use lti::StateSpace;
use okid::{identify, IoRecord, OkidParams, Solver};
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use rand_distr::{Distribution, StandardNormal};

fn normal(rng: &mut ChaCha8Rng) -> f64 {
    StandardNormal.sample(rng)
}

/// Two modes (0.01 and 0.02 cycles per sample, 2% and 1% damping), 2 inputs, 2 outputs, with D.
fn system() -> StateSpace {
    let mut a = Mat::<f64>::zeros(4, 4);
    for (k, (f, z)) in [(0.01f64, 0.02f64), (0.02, 0.01)].into_iter().enumerate() {
        let w = 2.0 * std::f64::consts::PI * f;
        let (re, im) = (-z * w, w * (1.0 - z * z).sqrt());
        let m = re.exp();
        a[(2 * k, 2 * k)] = m * im.cos();
        a[(2 * k, 2 * k + 1)] = -m * im.sin();
        a[(2 * k + 1, 2 * k)] = m * im.sin();
        a[(2 * k + 1, 2 * k + 1)] = m * im.cos();
    }
    let b = Mat::from_fn(4, 2, |i, j| {
        [[1.0, 0.3], [-0.5, 0.8], [0.4, -1.0], [0.7, 0.2]][i][j]
    });
    let c = Mat::from_fn(2, 4, |i, j| {
        [[1.0, 0.2, 0.7, -0.4], [0.1, 1.0, -0.3, 0.5]][i][j]
    });
    let d = Mat::from_fn(2, 2, |i, j| [[0.3, 0.0], [0.1, -0.2]][i][j]);
    StateSpace::with_default_names(a, b, c, d, 1.0).unwrap()
}

/// White noise low-passed by eight one-pole stages (down 3 dB near 0.01 cycles per sample,
/// about 1e-16 in power at the Nyquist frequency), plus `floor` white noise: most of the band is nearly empty, as in a record sampled far
/// above its content, so the lagged regressors are nearly collinear.
fn oversampled(rng: &mut ChaCha8Rng, len: usize, floor: f64) -> Vec<f64> {
    let mut s = [0.0; 8];
    let g = 0.2;
    (0..len)
        .map(|_| {
            s[0] += g * (normal(rng) - s[0]);
            for k in 1..8 {
                s[k] += g * (s[k - 1] - s[k]);
            }
            s[7] + floor * normal(rng)
        })
        .collect()
}

fn truth(sys: &StateSpace, count: usize) -> Vec<Mat<f64>> {
    let (a, b, c, d) = (sys.a(), sys.b(), sys.c(), sys.d());
    let mut out = vec![d.to_owned()];
    let mut akb = b.to_owned();
    for _ in 1..count {
        out.push(c * &akb);
        akb = a * &akb;
    }
    out
}

fn error(got: &[Mat<f64>], want: &[Mat<f64>]) -> f64 {
    let top = want.iter().map(|m| m.norm_l2()).fold(0.0, f64::max);
    got.iter()
        .zip(want)
        .map(|(g, w)| (g - w).norm_l2())
        .fold(0.0, f64::max)
        / top
}

fn solve(u: &[Vec<f64>], y: &[Vec<f64>], l: usize, solver: Solver) -> okid::Markov {
    let ur: Vec<&[f64]> = u.iter().map(Vec::as_slice).collect();
    let yr: Vec<&[f64]> = y.iter().map(Vec::as_slice).collect();
    identify(
        &[IoRecord {
            inputs: &ur,
            outputs: &yr,
        }],
        &OkidParams {
            observer_order: Some(l),
            solver,
            ..Default::default()
        },
    )
    .unwrap()
}

/// Inputs low-passed with a white floor, outputs with 1% noise, observer order 40: Auto's
/// solve and the spectral and orthogonal solves.
fn ill_conditioned(floor: f64) -> [okid::Markov; 3] {
    let sys = system();
    let mut rng = ChaCha8Rng::seed_from_u64(5);
    let n = 20_000;
    let u: Vec<Vec<f64>> = (0..2).map(|_| oversampled(&mut rng, n, floor)).collect();
    let ur: Vec<&[f64]> = u.iter().map(Vec::as_slice).collect();
    let mut y = sys.simulate(&ur, None);
    for ch in &mut y {
        let rms = (ch.iter().map(|v| v * v).sum::<f64>() / n as f64).sqrt();
        for v in ch.iter_mut() {
            *v += 0.01 * rms * normal(&mut rng);
        }
    }
    let l = 40;
    [Solver::Auto, Solver::Spectral, Solver::Orthogonal].map(|s| solve(&u, &y, l, s))
}

#[test]
fn ill_conditioned_noisy_records_take_the_spectral_solve() {
    // A floor of 1e-4: the Gram matrix is too ill-conditioned for Cholesky (above 1e8) but
    // above its rounding level: the spectral solve drops nothing and is the orthogonal one.
    let [auto, spec, orth] = ill_conditioned(1e-4);
    assert!(
        auto.diagnostics.gram_condition > 1e8,
        "{}",
        auto.diagnostics.gram_condition
    );
    assert_eq!(auto.diagnostics.solver, Solver::Spectral);
    assert_eq!(spec.diagnostics.rank, orth.diagnostics.rank);
    let (ys, yo) = (spec.system(60), orth.system(60));
    assert!(error(&ys, &yo) < 1e-6, "{:e}", error(&ys, &yo));
}

#[test]
fn directions_below_the_rounding_level_are_dropped_at_no_loss() {
    // A floor of 1e-7: the high band's directions are below the Gram matrix's rounding level.
    // The spectral solve drops them; the orthogonal one keeps them and fits the noise there.
    // Neither recovers the impulse response the inputs did not excite, and the spectral one
    // is no further from it; both predict the outputs alike.
    let exact = truth(&system(), 60);
    let [auto, spec, orth] = ill_conditioned(1e-7);
    assert_eq!(auto.diagnostics.solver, Solver::Spectral);
    assert!(
        spec.diagnostics.rank < orth.diagnostics.rank,
        "{} {}",
        spec.diagnostics.rank,
        orth.diagnostics.rank
    );
    let (es, eo) = (
        error(&spec.system(60), &exact),
        error(&orth.system(60), &exact),
    );
    assert!(es <= 1.1 * eo, "spectral {es:e}, orthogonal {eo:e}");
    for c in 0..2 {
        let (a, b) = (
            spec.diagnostics.prediction_error[c],
            orth.diagnostics.prediction_error[c],
        );
        assert!(
            (a / b - 1.0).abs() < 1e-3,
            "output {c}: {a:e} against {b:e}"
        );
    }
}

#[test]
fn clean_rank_deficient_records_keep_the_orthogonal_solve() {
    // Noise-free: the observer regression is rank-deficient by construction (l q > n).
    let sys = system();
    let mut rng = ChaCha8Rng::seed_from_u64(9);
    let n = 3000;
    let u: Vec<Vec<f64>> = (0..2)
        .map(|_| (0..n).map(|_| normal(&mut rng)).collect())
        .collect();
    let ur: Vec<&[f64]> = u.iter().map(Vec::as_slice).collect();
    let y = sys.simulate(&ur, None);
    let auto = solve(&u, &y, 10, Solver::Auto);
    assert_eq!(auto.diagnostics.solver, Solver::Orthogonal);
    let e = error(&auto.system(40), &truth(&sys, 40));
    assert!(e < 1e-8, "{e:e}");
}
