//! The same answer on any machine: identify, synthesize and design write byte-identical
//! files with 1, 2 and 4 threads (on the truss's 50,000-sample record, where faer's own
//! parallel kernels, left on, gave a realization that differed in its last digits with two
//! threads, and a design whose scores differed in the second decimal).

use crate::common::fdi_ok;
use std::process::Command;

fn run(args: &[&str], dir: &std::path::Path, threads: usize) {
    let o = Command::new(env!("CARGO_BIN_EXE_fdi"))
        .args(args)
        .current_dir(dir)
        .env("RAYON_NUM_THREADS", threads.to_string())
        .output()
        .expect("run fdi");
    assert!(
        o.status.success(),
        "fdi {args:?} with {threads} threads: {}",
        String::from_utf8_lossy(&o.stderr)
    );
}

/// `fdi identify h1.csv` of u1, u2 to a1, a4 with `settings`, to `out`.
fn identify(settings: &[&str], out: &str, dir: &std::path::Path, threads: usize) {
    let mut args = vec![
        "identify",
        "h1.csv",
        "--inputs",
        "u1,u2",
        "--outputs",
        "a1,a4",
    ];
    args.extend_from_slice(settings);
    args.extend(["--out", out]);
    run(&args, dir, threads);
}

#[test]
fn files_are_byte_identical_with_1_2_and_4_threads() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    fdi_ok(&["simulate", "truss", "--seed", "1", "--out", "h1.csv"], d);
    fdi_ok(&["simulate", "truss", "--seed", "3", "--out", "h2.csv"], d);
    let mut files: Vec<Vec<Vec<u8>>> = Vec::new();
    for threads in [1, 2, 4] {
        let (m, det, des) = (
            format!("m{threads}.json"),
            format!("det{threads}.json"),
            format!("design{threads}.json"),
        );
        identify(&["--order", "40", "--observer-order", "62"], &m, d, threads);
        run(
            &["synthesize", &m, "--calibrate", "h2.csv", "--out", &det],
            d,
            threads,
        );
        run(
            &[
                "design",
                "h1.csv",
                "h2.csv",
                "--inputs",
                "u1,u2",
                "--outputs",
                "a1,a4",
                "--observer-orders",
                "62",
                "--orders",
                "20,40",
                "--out",
                &des,
            ],
            d,
            threads,
        );
        files.push(
            [m, det, des]
                .iter()
                .map(|f| std::fs::read(d.join(f)).unwrap())
                .collect(),
        );
    }
    for (k, name) in ["model", "detector", "design's detector"]
        .iter()
        .enumerate()
    {
        assert!(
            files[1][k] == files[0][k] && files[2][k] == files[0][k],
            "the {name} file differs with the number of threads"
        );
    }
}

/// At identify's defaults (observer order 1000, a 2000 x 2000 Hankel matrix, 4002 unknowns
/// per output): the Gram matrix's factor with its rows split between threads, the Hankel
/// matrix's Gram path with its tridiagonalization split in two and its divide and conquer on
/// the pool, the sweep's orders on the pool; the model file byte-identical with 1, 2 and 4
/// threads. The other test's small settings take none of those paths.
#[test]
#[ignore = "second tier (long): cargo test --workspace --release -- --ignored"]
fn identify_at_its_defaults_is_byte_identical_with_1_2_and_4_threads() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    fdi_ok(&["simulate", "truss", "--seed", "1", "--out", "h1.csv"], d);
    let models: Vec<Vec<u8>> = [1, 2, 4]
        .iter()
        .map(|&threads| {
            let m = format!("m{threads}.json");
            identify(&[], &m, d, threads);
            std::fs::read(d.join(&m)).unwrap()
        })
        .collect();
    let text = String::from_utf8_lossy(&models[0]);
    assert!(
        text.contains("\"observer_order\": 1000") || text.contains("\"observer_order\":1000"),
        "not the defaults' observer order"
    );
    assert!(
        models[1] == models[0] && models[2] == models[0],
        "the model file differs with the number of threads"
    );
}
