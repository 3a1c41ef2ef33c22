//! The streaming and batch filters give the same numbers.

use crate::common::{normal, random_system};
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
        // Longer than the streaming buffer (p + BLOCK), so that it wraps.
        let len = 2600;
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
        // Eq. 20 written out, e_i(k) = sum_m a_m y(k - m) + b_m u_i(k - m), to rounding.
        for k in [p, p + 1, len / 2, len - 1] {
            for (i, eq) in det.actuators.iter().enumerate() {
                let mut e = 0.0;
                for m in 0..=p {
                    e += eq.b[m] * u[i][k - m];
                    for (a, yc) in eq.a[m].iter().zip(&y) {
                        e += a * yc[k - m];
                    }
                }
                let got = batch[i][k - p];
                assert!(
                    (got - e).abs() <= 1e-9 * e.abs().max(1.0),
                    "{got} against {e}"
                );
            }
        }
        // Blocks of every size, mixed with single samples, and signatures.
        let sig = imatrix::signatures(&det, &ur).unwrap();
        let mut f = ResidualFilter::new(&det).unwrap();
        let row = |k: usize| -> (Vec<f64>, Vec<f64>) {
            (
                (0..q).map(|c| y[c][k]).collect(),
                (0..r).map(|c| u[c][k]).collect(),
            )
        };
        let mut k = 0;
        for size in [1, 37, 1024, 1, 200, 1025, 5, 1024, 1024]
            .into_iter()
            .cycle()
        {
            if k == len {
                break;
            }
            let m = size.min(len - k);
            let (mut yb, mut ub) = (Vec::new(), Vec::new());
            for j in k..k + m {
                let (a, b) = row(j);
                yb.extend(a);
                ub.extend(b);
            }
            let warm = f.is_warm();
            match f.extend(&yb, &ub) {
                Some((e, s)) => {
                    assert!(warm && m <= imatrix::filter::BLOCK);
                    for j in 0..m {
                        for i in 0..r {
                            let want = batch[i][k + j - p].to_bits();
                            assert_eq!(e[i * m + j].to_bits(), want, "block at {k}");
                            assert_eq!(s[i * m + j].to_bits(), sig[i][k + j - p].to_bits());
                        }
                    }
                    k += m;
                }
                None => {
                    assert!(!warm || m > imatrix::filter::BLOCK);
                    let (a, b) = row(k);
                    if let Some(e) = f.push(&a, &b) {
                        assert_eq!(e[0].to_bits(), batch[0][k - p].to_bits());
                        assert_eq!(f.signatures()[0].to_bits(), sig[0][k - p].to_bits());
                    }
                    k += 1;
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
