//! Property tests: what fdi writes, fdi reads back exactly.

use faer::Mat;
use files::model_file::ModelFile;
use files::record::{write_csv_to, Record};
use lti::StateSpace;
use proptest::prelude::*;
use std::path::Path;

fn finite() -> impl Strategy<Value = f64> {
    prop_oneof![
        -1e6f64..1e6,
        -1e-12f64..1e-12,
        Just(0.0),
        Just(-0.0),
        any::<f64>().prop_filter("finite", |v| v.is_finite()),
    ]
}

proptest! {
    #[test]
    fn data_csv_round_trip(
        cols in 1usize..5,
        rows in 1usize..40,
        seed_values in proptest::collection::vec(finite(), 1..200),
        names in proptest::collection::hash_set("[a-z][a-z0-9_]{0,6}", 5),
    ) {
        let names: Vec<String> = names.into_iter().filter(|n| n != "t" && n != "time").take(cols).collect();
        prop_assume!(names.len() == cols);
        let columns: Vec<Vec<f64>> = (0..cols)
            .map(|c| (0..rows).map(|k| seed_values[(c * rows + k) % seed_values.len()]).collect())
            .collect();
        let time: Vec<f64> = (0..rows).map(|k| k as f64 * 0.25).collect();
        let mut header = vec!["t".to_string()];
        header.extend(names.iter().cloned());
        let mut refs: Vec<&[f64]> = vec![&time];
        refs.extend(columns.iter().map(Vec::as_slice));
        let mut buf = Vec::new();
        write_csv_to(&mut buf, &header, &refs).unwrap();
        let rec = Record::from_reader(&buf[..], Path::new("p.csv"), None).unwrap();
        prop_assert_eq!(&rec.names, &names);
        for (a, b) in rec.columns.iter().zip(&columns) {
            prop_assert_eq!(a.len(), b.len());
            for (x, y) in a.iter().zip(b) {
                prop_assert_eq!(x.to_bits() == y.to_bits() || (*x == 0.0 && *y == 0.0), true);
            }
        }
        prop_assert_eq!(rec.time.as_ref().unwrap(), &time);
    }

    #[test]
    fn model_file_round_trip(n in 0usize..6, r in 1usize..4, q in 1usize..4, values in proptest::collection::vec(finite(), 1..80), dt in 1e-6f64..10.0) {
        let v = |k: usize| values[k % values.len()];
        let a = Mat::from_fn(n, n, |i, j| v(i * n + j));
        let b = Mat::from_fn(n, r, |i, j| v(7 + i * r + j));
        let c = Mat::from_fn(q, n, |i, j| v(13 + i * n + j));
        let d = Mat::from_fn(q, r, |i, j| v(29 + i * r + j));
        let sys = StateSpace::with_default_names(a, b, c, d, dt).unwrap();
        let back = ModelFile::from_json(&ModelFile::new(sys.clone()).to_json(), Path::new("m.json")).unwrap();
        let m = &back.model;
        prop_assert_eq!((m.n(), m.r(), m.q()), (n, r, q));
        prop_assert_eq!(m.dt(), dt);
        for (x, y) in [(m.a(), sys.a()), (m.b(), sys.b()), (m.c(), sys.c()), (m.d(), sys.d())] {
            for j in 0..x.ncols() {
                for i in 0..x.nrows() {
                    prop_assert_eq!(x[(i, j)], y[(i, j)]);
                }
            }
        }
    }
}
