//! Property test over seeded random stable systems: an error injected on actuator j leaves
//! every other residual at rounding level and lights residual j.

use crate::common::{max_abs, random_system, run};
use imatrix::{synthesize, SynthesisParams, Variant};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

#[test]
fn isolation_holds_on_random_systems() {
    let mut cases = 0;
    let mut worst: f64 = 0.0;
    for seed in 0..240u64 {
        let mut rng = ChaCha8Rng::seed_from_u64(seed);
        let r = rng.random_range(1..=4);
        // C B has rank at most n: with fewer states than actuators none is isolable.
        let n = rng.random_range(r.max(2)..=30);
        let q = rng.random_range(r..=r + 3);
        let variant = if seed % 2 == 0 {
            Variant::Displacement
        } else {
            Variant::Acceleration
        };
        let sys = random_system(&mut rng, n, r, q, variant == Variant::Acceleration, 0.9);
        let minimal = imatrix::minimal_horizon(n, r, q, variant).unwrap();
        let p = if seed % 3 == 0 {
            minimal + rng.random_range(1..=5)
        } else {
            minimal
        };
        let det = synthesize(
            &sys,
            &SynthesisParams {
                horizon: Some(p),
                variant: Some(variant),
                ..Default::default()
            },
        )
        .unwrap_or_else(|e| panic!("seed {seed}: n {n} r {r} q {q}: {e}"));
        let j = rng.random_range(0..r);
        let len = 3 * p + 200;
        let e = run(&sys, &det, &mut rng, len, Some((j, p + 50..p + 150)));
        let lit = max_abs(&e[j]);
        assert!(lit > 1e-6, "seed {seed}: residual {j} not lit ({lit:e})");
        for (i, ei) in e.iter().enumerate().filter(|&(i, _)| i != j) {
            let ratio = max_abs(ei) / lit;
            worst = worst.max(ratio);
            if ratio > 1e-10 {
                let d = &det.actuators[i].diagnostics;
                eprintln!("seed {seed} n {n} r {r} q {q} p {p} {variant:?} ratio {ratio:e} eq9 {:e} kappa {:e}", d.eq9_residual, d.singular_values[0] / d.singular_values.last().unwrap());
            }
            assert!(
                ratio <= 1e-8,
                "seed {seed}: n {n} r {r} q {q} p {p} {variant:?}: residual {i} = {ratio:e} of residual {j}"
            );
        }
        // Before the fault everything is at rounding level, residual j included.
        let pre = max_abs(&e[j][..50]);
        assert!(
            pre <= 1e-8 * lit,
            "seed {seed}: residual {j} before the fault {pre:e}"
        );
        cases += 1;
    }
    assert!(cases >= 200);
    eprintln!("worst leak ratio over {cases} systems: {worst:e}");
}
