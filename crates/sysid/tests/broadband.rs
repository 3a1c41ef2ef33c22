//! Broadband data keep their modes at the default Hankel size: 80 lightly damped modes from
//! 10 to 400 Hz, two inputs, two outputs (`testbeds::random::structure`), white-noise
//! inputs and 1% sensor noise.

use lti::IoRecord;
use sysid::{identify_with, Computed, IdentifyParams};

/// Modes of the true model found within 1% in frequency by the identified one.
fn found(truth: &lti::StateSpace, id: &sysid::Identified) -> usize {
    let dt = truth.dt();
    truth
        .poles()
        .into_iter()
        .filter(|l| l.im > 0.0)
        .filter(|&l| {
            let f = era::pole_frequency_damping(l, dt).0;
            id.modes
                .iter()
                .any(|m| (m.frequency_hz - f).abs() < 0.01 * f)
        })
        .count()
}

#[test]
#[ignore = "second tier (long): cargo test --workspace --release -- --ignored"]
fn eighty_modes_at_the_default_hankel_size() {
    let truth = testbeds::random::structure(160, 2, 2, true, 5);
    let len = 50_000;
    let mut rng = testbeds::signals::rng(6);
    let u = testbeds::signals::white_noise(&mut rng, 2, len, 1.0);
    let refs: Vec<&[f64]> = u.iter().map(Vec::as_slice).collect();
    let mut y = truth.simulate(&refs, None);
    testbeds::signals::add_relative_noise(&mut rng, &mut y, 0.01);
    let yr: Vec<&[f64]> = y.iter().map(Vec::as_slice).collect();
    let rec = [IoRecord {
        inputs: &refs,
        outputs: &yr,
    }];
    let names = |p: &str| vec![format!("{p}1"), format!("{p}2")];
    // One OKID fit for every Hankel size (what `identify` would fit each time).
    let fit = okid::identify(
        &rec,
        &okid::OkidParams {
            observer_order: Some(1000),
            ..Default::default()
        },
    )
    .unwrap();
    let run = |alpha: Option<usize>| {
        identify_with(
            &rec,
            truth.dt(),
            names("u"),
            names("y"),
            &IdentifyParams {
                order: Some(160),
                observer_order: Some(1000),
                alpha,
                beta: alpha,
                ..Default::default()
            },
            Some(Computed {
                markov: &fit,
                factored: None,
            }),
        )
        .unwrap()
    };
    let default = run(None);
    let half = run(Some(500));
    let (d, h) = (found(&truth, &default), found(&truth, &half));
    eprintln!(
        "80 modes: {d} found at the default Hankel ({} blocks), {h} at 500 blocks",
        default.settings.alpha
    );
    // The rest of docs/performance.md's table (printed, not asserted).
    for blocks in [250, 750] {
        eprintln!(
            "80 modes: {} found at {blocks} blocks",
            found(&truth, &run(Some(blocks)))
        );
    }
    assert_eq!(default.settings.alpha, 1000);
    assert!(d >= 78, "{d} of 80 modes within 1%");
    assert!(
        d > h,
        "the larger Hankel matrix must find more: {d} against {h}"
    );
}
