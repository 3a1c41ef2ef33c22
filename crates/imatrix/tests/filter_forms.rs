//! The streaming and batch filters give the same numbers.

mod common;

use common::{normal, random_system};
use imatrix::{synthesize, ResidualFilter, SynthesisParams};
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;

#[test]
fn streaming_equals_batch_bit_for_bit() {
    for (seed, (n, r, q)) in [(6, 3, 3), (12, 2, 4), (20, 1, 1), (9, 4, 5)]
        .into_iter()
        .enumerate()
    {
        let mut rng = ChaCha8Rng::seed_from_u64(seed as u64);
        let sys = random_system(&mut rng, n, r, q, seed % 2 == 1, 0.95);
        let det = synthesize(&sys, &SynthesisParams::default()).unwrap();
        let len = 500;
        let u: Vec<Vec<f64>> = (0..r)
            .map(|_| (0..len).map(|_| normal(&mut rng)).collect())
            .collect();
        let y: Vec<Vec<f64>> = (0..q)
            .map(|_| (0..len).map(|_| normal(&mut rng)).collect())
            .collect();
        let yr: Vec<&[f64]> = y.iter().map(Vec::as_slice).collect();
        let ur: Vec<&[f64]> = u.iter().map(Vec::as_slice).collect();
        let batch = imatrix::residuals(&det, &yr, &ur).unwrap();
        let mut f = ResidualFilter::new(&det).unwrap();
        let p = det.horizon;
        let (mut ys, mut us) = (vec![0.0; q], vec![0.0; r]);
        for k in 0..len {
            for c in 0..q {
                ys[c] = y[c][k];
            }
            for c in 0..r {
                us[c] = u[c][k];
            }
            match f.push(&ys, &us) {
                None => assert!(k < p),
                Some(e) => {
                    for i in 0..r {
                        assert_eq!(e[i].to_bits(), batch[i][k - p].to_bits(), "sample {k}");
                    }
                }
            }
        }
    }
}

#[test]
fn too_short_a_record_is_an_error() {
    let mut rng = ChaCha8Rng::seed_from_u64(1);
    let sys = random_system(&mut rng, 4, 1, 2, false, 0.9);
    let det = synthesize(&sys, &SynthesisParams::default()).unwrap();
    let short = vec![0.0; det.horizon];
    let err = imatrix::residuals(&det, &[&short, &short], &[&short]).unwrap_err();
    assert!(
        matches!(err, imatrix::FilterError::TooShort { .. }),
        "{err}"
    );
}
