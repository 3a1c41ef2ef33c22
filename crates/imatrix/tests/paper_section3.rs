//! The paper's Section III example (Fig. 2), on the exact model.

use imatrix::{synthesize, SynthesisParams, Variant};
use testbeds::smd::{self, Output, SimOptions};

/// Residuals of the Fig. 2 record, and for each actuator and residual sample whether the
/// actuator's error window `z_i(k-p..k)` is entirely zero.
fn fig2(output: Output, p: Option<usize>) -> (imatrix::Equations, Vec<Vec<f64>>, Vec<Vec<bool>>) {
    let model = smd::model(output);
    let det = synthesize(
        &model,
        &SynthesisParams {
            horizon: p,
            ..Default::default()
        },
    )
    .unwrap();
    let rec = smd::simulate(
        &model,
        &SimOptions {
            output,
            faults: smd::fig2_faults(),
            seed: 11,
            ..Default::default()
        },
    );
    let y: Vec<&[f64]> = rec.outputs.iter().map(Vec::as_slice).collect();
    let u: Vec<&[f64]> = rec.commanded.iter().map(Vec::as_slice).collect();
    let e = imatrix::residuals(&det, &y, &u).unwrap();
    let p = det.horizon;
    let quiet = (0..3)
        .map(|i| {
            (p..rec.t.len())
                .map(|k| (k - p..=k).all(|s| rec.applied[i][s] == rec.commanded[i][s]))
                .collect()
        })
        .collect();
    (det, e, quiet)
}

fn check_isolation(e: &[Vec<f64>], quiet: &[Vec<bool>], label: &str) {
    for i in 0..3 {
        let healthy = e[i]
            .iter()
            .zip(&quiet[i])
            .filter(|(_, &q)| q)
            .fold(0.0f64, |m, (v, _)| m.max(v.abs()));
        let faulty = e[i]
            .iter()
            .zip(&quiet[i])
            .filter(|(_, &q)| !q)
            .fold(0.0f64, |m, (v, _)| m.max(v.abs()));
        assert!(
            faulty > 1e-3,
            "{label}: actuator {i} residual not lit ({faulty:e})"
        );
        assert!(
            healthy <= 1e-8 * faulty,
            "{label}: actuator {i}: healthy {healthy:e} vs faulty {faulty:e}"
        );
    }
}

#[test]
fn fig2_is_reproduced_at_the_papers_horizon_and_larger() {
    for p in [None, Some(4), Some(5), Some(8), Some(12)] {
        let (det, e, quiet) = fig2(Output::Displacement, p);
        assert_eq!(det.variant, Variant::Displacement);
        assert_eq!(det.horizon, p.unwrap_or(4));
        for a in &det.actuators {
            // The system has a condition number near 1e9 at p = 4, so rounding leaves ~1e-10.
            assert!(a.diagnostics.eq9_residual < 1e-8, "{:?}", a.diagnostics);
        }
        check_isolation(&e, &quiet, &format!("p = {}", det.horizon));
    }
}

#[test]
fn acceleration_variant_on_the_same_system() {
    for p in [None, Some(9)] {
        let (det, e, quiet) = fig2(Output::Acceleration, p);
        assert_eq!(det.variant, Variant::Acceleration);
        assert_eq!(det.horizon, p.unwrap_or(6));
        check_isolation(&e, &quiet, &format!("acceleration, p = {}", det.horizon));
    }
}

#[test]
fn residual_is_lit_exactly_where_its_actuator_failed() {
    // Each residual is nonzero on (most of) its own failure intervals and nowhere else, as
    // in Fig. 2: the time between the onset and the end (plus p samples) is lit.
    let (det, e, quiet) = fig2(Output::Displacement, None);
    let p = det.horizon;
    for (i, f) in [(0usize, (10.0, 15.0)), (1, (10.0, 15.0)), (2, (15.0, 35.0))] {
        let k0 = (f.0 / smd::DT) as usize + 1 - p;
        let k1 = (f.1 / smd::DT) as usize - p;
        let lit = (k0..k1).filter(|&k| e[i][k].abs() > 1e-6).count();
        assert!(
            lit as f64 > 0.9 * (k1 - k0) as f64,
            "actuator {i}: {lit} of {}",
            k1 - k0
        );
        assert!(!quiet[i][k0]);
    }
}
