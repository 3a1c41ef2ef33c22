//! Identification of the real, ill-conditioned painter-street records (fixtures/): the stages
//! mdof times (OKID, then ERA at one order) and the whole chain (`sysid::identify`: OKID,
//! ERA, the stabilization sweep and physical modes, fit), at the settings of
//! `scripts/compare-real.sh` (fdi's default observer order `l` for the record, Hankel `l/2 x
//! l/2` blocks, fdi's default order within it, the records taken to start at rest, one band),
//! and OKID with the orthogonal solve it took on these records before the spectral one.
//!
//! `cargo bench -p fdi-perf --bench real`

use criterion::{criterion_group, criterion_main, Criterion};
use lti::IoRecord;
use okid::{InitialState, OkidParams, Solver};
use std::hint::black_box;
use std::path::Path;
use std::time::Duration;

/// (file, l, Hankel blocks, order): the settings scripts/compare-real.sh derives.
const RECORDS: [(&str, usize, usize, usize); 3] = [
    ("RioDell_14Sep2012_71842255.csv", 199, 99, 292),
    ("ferndale_28jan2015_72387946.csv", 141, 70, 208),
    ("riodell_19oct2014_72330211.csv", 114, 57, 168),
];

fn real(c: &mut Criterion) {
    let mut g = c.benchmark_group("painter-street");
    g.sample_size(10)
        .warm_up_time(Duration::from_millis(500))
        .measurement_time(Duration::from_secs(8));
    let dir = Path::new(env!("CARGO_MANIFEST_DIR")).join("../../fixtures/painter-street");
    let names = |s: &str| s.split(',').map(String::from).collect::<Vec<_>>();
    let (inputs, outputs) = (names("g3,g17,g20"), names("d7,d9,d4"));
    for (file, l, k, n) in RECORDS {
        let rec = files::record::Record::read_csv(&dir.join(file)).expect("fixture");
        let (dt, _) = rec.timing(None).expect("time column");
        let u = rec.channels(&inputs).expect("inputs");
        let y = rec.channels(&outputs).expect("outputs");
        let io = [IoRecord {
            inputs: &u,
            outputs: &y,
        }];
        let short = file.split('_').take(2).collect::<Vec<_>>().join("-");
        let okid_params = |solver| OkidParams {
            observer_order: Some(l),
            initial_state: InitialState::Rest,
            solver,
            ..Default::default()
        };
        let era_params = era::EraParams {
            order: Some(n),
            alpha: Some(k),
            beta: Some(k),
            data_correlation: None,
        };
        g.bench_function(format!("{short}-okid-era"), |b| {
            b.iter(|| {
                let m = okid::identify(black_box(&io), &okid_params(Solver::Auto)).expect("okid");
                era::realize(&m.system(2 * k + 1), &era_params).expect("era")
            })
        });
        g.bench_function(format!("{short}-okid-orthogonal"), |b| {
            b.iter(|| {
                okid::identify(black_box(&io), &okid_params(Solver::Orthogonal)).expect("okid")
            })
        });
        let params = sysid::IdentifyParams {
            order: Some(n),
            observer_order: Some(l),
            alpha: Some(k),
            beta: Some(k),
            okid: okid_params(Solver::Auto),
            mode_band: sysid::ModeBand::Records,
            ..Default::default()
        };
        g.bench_function(format!("{short}-identify"), |b| {
            b.iter(|| {
                sysid::identify(black_box(&io), dt, inputs.clone(), outputs.clone(), &params)
                    .expect("identify")
            })
        });
    }
    g.finish();
}

criterion_group!(benches, real);
criterion_main!(benches);
