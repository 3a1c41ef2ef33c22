//! Synthesis errors are typed and say what to do.

mod common;

use common::random_system;
use faer::Mat;
use imatrix::{synthesize, SynthesisError, SynthesisParams, Variant};
use lti::StateSpace;
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;

#[test]
fn infeasible_horizon_names_the_minimum() {
    let sys = testbeds::smd::model(testbeds::smd::Output::Displacement);
    let err = synthesize(
        &sys,
        &SynthesisParams {
            horizon: Some(3),
            ..Default::default()
        },
    )
    .unwrap_err();
    assert!(matches!(
        err,
        SynthesisError::InfeasibleHorizon {
            p: 3,
            minimal: 4,
            ..
        }
    ));
    assert!(err.to_string().contains("--horizon 4"), "{err}");
}

#[test]
fn fewer_outputs_than_actuators() {
    let mut rng = ChaCha8Rng::seed_from_u64(2);
    let sys = random_system(&mut rng, 5, 3, 2, false, 0.9);
    let err = synthesize(&sys, &SynthesisParams::default()).unwrap_err();
    assert!(
        matches!(err, SynthesisError::TooFewOutputs { q: 2, r: 3 }),
        "{err}"
    );
}

#[test]
fn an_actuator_in_the_span_of_the_others_cannot_be_isolated() {
    let mut rng = ChaCha8Rng::seed_from_u64(3);
    let base = random_system(&mut rng, 6, 2, 3, false, 0.9);
    // Actuator 3 pushes where actuators 1 and 2 push together.
    let b = Mat::from_fn(6, 3, |i, j| {
        if j < 2 {
            base.b()[(i, j)]
        } else {
            base.b()[(i, 0)] - 2.0 * base.b()[(i, 1)]
        }
    });
    let sys = StateSpace::with_default_names(
        base.a().clone(),
        b,
        base.c().clone(),
        Mat::zeros(3, 3),
        0.01,
    )
    .unwrap();
    let err = synthesize(
        &sys,
        &SynthesisParams {
            variant: Some(Variant::Displacement),
            ..Default::default()
        },
    )
    .unwrap_err();
    match &err {
        SynthesisError::NotIsolable { name, .. } => assert_eq!(name, "u1"),
        other => panic!("{other}"),
    }
    assert!(err.to_string().contains("cannot be isolated"));
}

#[test]
fn detector_file_round_trip_and_bad_files() {
    let sys = testbeds::smd::model(testbeds::smd::Output::Displacement);
    let det = synthesize(&sys, &SynthesisParams::default()).unwrap();
    let path = std::path::Path::new("d.json");
    let back = imatrix::Detector::from_json(&det.to_json(), path).unwrap();
    assert_eq!(back, det);
    let text = det
        .to_json()
        .replacen("\"version\": 1", "\"version\": 9", 1);
    assert!(matches!(
        imatrix::Detector::from_json(&text, path),
        Err(imatrix::DetectorFileError::Version { .. })
    ));
    let mut short = det.clone();
    short.actuators[1].b.pop();
    let err = imatrix::Detector::from_json(&short.to_json(), path).unwrap_err();
    assert!(err.to_string().contains("b_0..b_p"), "{err}");
}
