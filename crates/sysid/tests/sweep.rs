//! The physical-mode sweep on a small Hankel matrix: to half its smaller side
//! ([`sysid::sweep_max`]), where the FE modes line up and the noise does not.

use sysid::IdentifyParams;
use testbeds::truss;

/// The truss at observer order 200 and order 160 (a `400 x 400` Hankel matrix of `200 x 200`
/// blocks, two outputs): the sweep stops at 200, and its consistent columns are the FE
/// modes. Swept to 368 (92% of the Hankel matrix's directions), eight columns that begin at
/// orders 146-260 and match no FE mode were rated consistent, and the FE modes of 252-402 Hz
/// were not (the truss record of seed 777).
#[test]
fn a_small_hankel_matrix_is_swept_to_half_its_side() {
    let rec = truss::simulate(&truss::SimOptions {
        seed: 31,
        ..Default::default()
    });
    let id = crate::common::identify_truss(
        &rec,
        &[0, 3],
        &IdentifyParams {
            order: Some(160),
            observer_order: Some(200),
            ..Default::default()
        },
    );
    let fe: Vec<f64> = truss::fe_modes(&truss::fe_model())
        .iter()
        .map(|m| m.frequency_hz)
        .collect();
    let (mut fe_rated, mut spurious) = (Vec::new(), Vec::new());
    for pm in id.physical_modes.iter().filter(|m| m.reported()) {
        let f = pm.frequency_hz;
        if fe.iter().any(|&g| (f - g).abs() < 0.005 * g) {
            fe_rated.push(f);
        } else {
            spurious.push(f);
        }
    }
    eprintln!("FE modes rated consistent: {fe_rated:?}; others: {spurious:?}");
    let s = &id.settings;
    assert_eq!((s.alpha * 2, s.beta * 2), (400, 400), "{s:?}");
    assert_eq!(sysid::sweep_max(400, 400), 200);
    let stab = id.stabilization.as_ref().expect("a sweep");
    assert_eq!(stab.orders, sysid::order_sweep(200));
    assert!(fe_rated.len() >= 9, "{fe_rated:?}; others {spurious:?}");
    assert!(
        fe_rated.iter().filter(|&&f| f > 250.0).count() >= 4,
        "{fe_rated:?}"
    );
    assert!(spurious.len() <= 3, "{spurious:?}; FE {fe_rated:?}");
}

/// The shortest records identify at their defaults: 24 samples of one input and one output
/// give a `1 x 1` Hankel matrix, whose sweep holds no order (half of one side is 0), and the
/// order then comes from the singular values: one state.
#[test]
fn a_hankel_matrix_of_one_row_still_realizes_one_state() {
    use lti::IoRecord;
    use testbeds::smd;
    let rec = smd::simulate(
        &smd::model(smd::Output::Displacement),
        &smd::SimOptions {
            seconds: 23.0 * smd::DT,
            ..Default::default()
        },
    );
    let (u, y) = (&rec.commanded[0][..], &rec.outputs[0][..]);
    assert_eq!(u.len(), 24);
    let id = sysid::identify(
        &[IoRecord {
            inputs: &[u],
            outputs: &[y],
        }],
        smd::DT,
        vec!["u1".into()],
        vec!["y1".into()],
        &IdentifyParams::default(),
    )
    .unwrap();
    let s = &id.settings;
    assert_eq!((s.alpha, s.beta), (1, 1), "{s:?}");
    assert_eq!(id.model.n(), 1);
}
