//! The detector file: read back as written, and refused with the reason when it is not one.

use imatrix::{synthesize, SynthesisParams};
use monitoring::Detector;

#[test]
fn detector_file_round_trip_and_bad_files() {
    let sys = testbeds::smd::model(testbeds::smd::Output::Displacement);
    let det = Detector::from(synthesize(&sys, &SynthesisParams::default()).unwrap());
    let path = std::path::Path::new("d.json");
    let back = Detector::from_json(&det.to_json(), path).unwrap();
    assert_eq!(back, det);
    let text = det
        .to_json()
        .replacen("\"version\": 1", "\"version\": 9", 1);
    assert!(matches!(
        Detector::from_json(&text, path),
        Err(monitoring::DetectorFileError::Version { .. })
    ));
    // The Eq. 9 cut-off's taper: kept; a file written before it was kept was solved with
    // the hard cut; one below 1 is refused.
    let tapered = Detector::from(
        synthesize(
            &sys,
            &SynthesisParams {
                taper: 4.0,
                ..Default::default()
            },
        )
        .unwrap(),
    );
    assert_eq!((det.taper, tapered.taper), (1.0, 4.0));
    let text = tapered.to_json();
    assert_eq!(Detector::from_json(&text, path).unwrap(), tapered);
    let old = det.to_json().replacen("\"taper\": 1.0,", "", 1);
    assert!(!old.contains("taper"));
    assert_eq!(Detector::from_json(&old, path).unwrap(), det);
    let bad = text.replacen("\"taper\": 4.0", "\"taper\": 0.5", 1);
    let err = Detector::from_json(&bad, path).unwrap_err();
    assert!(err.to_string().contains("taper = 0.5"), "{err}");
    let mut short = det.clone();
    short.actuators[1].b.pop();
    let err = Detector::from_json(&short.to_json(), path).unwrap_err();
    assert!(err.to_string().contains("b_0..b_p"), "{err}");
}
