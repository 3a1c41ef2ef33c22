//! Helpers of the end-to-end tests: run the real binary, check failures.
#![allow(dead_code)]

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};
use std::process::{Command, Output};
use std::sync::{Arc, Mutex, OnceLock};

/// Runs `fdi` with `args` in `dir`.
pub fn fdi(args: &[&str], dir: &Path) -> Output {
    Command::new(env!("CARGO_BIN_EXE_fdi"))
        .args(args)
        .current_dir(dir)
        .output()
        .expect("run fdi")
}

/// Runs `fdi` with `args` in `dir`, the file `stdin` (in `dir`) on its standard input, and
/// asserts that it succeeded; returns its standard output.
pub fn fdi_stdin_ok(args: &[&str], dir: &Path, stdin: &str) -> String {
    let o = Command::new(env!("CARGO_BIN_EXE_fdi"))
        .args(args)
        .current_dir(dir)
        .stdin(std::fs::File::open(dir.join(stdin)).expect("open the input"))
        .output()
        .expect("run fdi");
    assert!(o.status.success(), "fdi {args:?}: {}", stderr(&o));
    String::from_utf8(o.stdout).expect("UTF-8 output")
}

/// The sensors of the `# sensor alarm on` lines of a `--stream` output, in order.
pub fn sensor_alarms_on(text: &str) -> Vec<&str> {
    text.lines()
        .filter(|l| l.starts_with("# sensor alarm on"))
        .map(|l| l.split_whitespace().nth(4).expect("a sensor name"))
        .collect()
}

/// Runs `fdi` with `args` in `dir` and asserts that it succeeded (showing its standard
/// error if not).
pub fn fdi_ok(args: &[&str], dir: &Path) -> Output {
    let o = fdi(args, dir);
    assert!(o.status.success(), "fdi {args:?}: {}", stderr(&o));
    o
}

/// Standard error as text.
pub fn stderr(o: &Output) -> String {
    String::from_utf8_lossy(&o.stderr).into_owned()
}

/// Asserts exit code 2, a message containing every needle, no file at `out` and no
/// temporary file beside it.
pub fn assert_fails(o: &Output, needles: &[&str], out: &Path) {
    let err = stderr(o);
    assert_eq!(o.status.code(), Some(2), "stderr: {err}");
    for n in needles {
        assert!(err.contains(n), "expected {n:?} in: {err}");
    }
    assert!(!out.exists(), "{} was written", out.display());
    let dir = out.parent().unwrap();
    for entry in std::fs::read_dir(dir).unwrap() {
        let name = entry.unwrap().file_name();
        assert!(
            !name.to_string_lossy().ends_with(".tmp"),
            "temporary file {name:?} left"
        );
    }
}

/// `fdi simulate smd --out run.csv --model-out m.json` with `extra` flags, in `dir`.
pub fn simulate_smd(dir: &Path, extra: &[&str]) {
    let mut args = vec![
        "simulate",
        "smd",
        "--out",
        "run.csv",
        "--model-out",
        "m.json",
    ];
    args.extend_from_slice(extra);
    fdi_ok(&args, dir);
}

/// Copies the CSV `src` to `dst` in `dir`, the header unchanged and each data row `k`
/// (0-based) rewritten by `edit(k, fields)`.
pub fn rewrite_rows(dir: &Path, src: &str, dst: &str, edit: impl Fn(usize, &mut Vec<String>)) {
    let text = std::fs::read_to_string(dir.join(src)).expect("read the CSV");
    let mut out = String::new();
    for (i, line) in text.lines().enumerate() {
        if i == 0 {
            out.push_str(line);
        } else {
            let mut fields: Vec<String> = line.split(',').map(str::to_owned).collect();
            edit(i - 1, &mut fields);
            out.push_str(&fields.join(","));
        }
        out.push('\n');
    }
    std::fs::write(dir.join(dst), out).expect("write the CSV");
}

/// The alarms of entry `name` in group `group` (`actuators` or `sensors`) of an events file.
pub fn event_alarms<'a>(
    ev: &'a serde_json::Value,
    group: &str,
    name: &str,
) -> &'a Vec<serde_json::Value> {
    ev[group]
        .as_array()
        .unwrap()
        .iter()
        .find(|a| a["name"] == name)
        .unwrap_or_else(|| panic!("no {group} entry {name} in {ev}"))["alarms"]
        .as_array()
        .unwrap()
}

/// `fdi identify h1.csv --inputs u1,u2 --outputs OUTPUTS --out m.json` with identify's
/// settings `ident` (none: its defaults), in `dir`: the truss's healthy record modelled.
pub fn identify_truss(dir: &Path, outputs: &str, ident: &[&str]) {
    let mut args = vec![
        "identify",
        "h1.csv",
        "--inputs",
        "u1,u2",
        "--outputs",
        outputs,
        "--out",
        "m.json",
    ];
    args.extend_from_slice(ident);
    fdi_ok(&args, dir);
}

/// `fdi monitor DETECTOR RECORD --out r.csv --events e.json` in `dir`; the events.
pub fn monitor_events(dir: &Path, detector: &str, record: &str) -> serde_json::Value {
    fdi_ok(
        &[
            "monitor", detector, record, "--out", "r.csv", "--events", "e.json",
        ],
        dir,
    );
    serde_json::from_str(&std::fs::read_to_string(dir.join("e.json")).unwrap()).unwrap()
}

/// `fdi synthesize m.json --calibrate h2.csv --min-contrast 1 --out det.json` in `dir`; what
/// it printed. The identifications of these tests are deliberately the plain ones (not `fdi
/// design`): their total-failure contrast is 3-8 on the truss at 150 Hz and 1.5% noise and
/// 1.5-4 on the Section III system at 1% noise, below the default bar of 10, and the matched
/// filter still sees partial faults.
pub fn calibrate(dir: &Path) -> String {
    let o = fdi_ok(
        &[
            "synthesize",
            "m.json",
            "--calibrate",
            "h2.csv",
            "--min-contrast",
            "1",
            "--out",
            "det.json",
        ],
        dir,
    );
    String::from_utf8_lossy(&o.stdout).into_owned()
}

/// `fdi identify h1.csv --inputs INPUTS --outputs OUTPUTS --order ORDER --out m.json`, then
/// [`calibrate`] on `h2.csv`, in `dir`; what synthesize printed.
pub fn identify_and_calibrate(dir: &Path, inputs: &str, outputs: &str, order: &str) -> String {
    fdi_ok(
        &[
            "identify",
            "h1.csv",
            "--inputs",
            inputs,
            "--outputs",
            outputs,
            "--order",
            order,
            "--out",
            "m.json",
        ],
        dir,
    );
    calibrate(dir)
}

/// The truss's detector of `outputs`: `fdi identify` (settings `ident`) on a healthy record
/// (seed 1, `simulate truss` flags `base`), `fdi synthesize --calibrate --min-contrast 1` on a
/// second (seed 2), copied into `d` as `det.json`; returns what synthesize printed. Each
/// setting is built once per test binary (the drift and delivered-fraction cases share
/// five of them) in a directory of its own under cargo's test scratch space.
pub fn truss_detector(d: &Path, outputs: &str, base: &[&str], ident: &[&str]) -> String {
    type Built = Arc<OnceLock<(PathBuf, String)>>;
    static BUILT: Mutex<BTreeMap<String, Built>> = Mutex::new(BTreeMap::new());
    let key = format!("{outputs} {base:?} {ident:?}");
    let once = BUILT
        .lock()
        .unwrap()
        .entry(key.clone())
        .or_default()
        .clone();
    let (det, printed) = once.get_or_init(|| {
        let slug: String = key
            .chars()
            .map(|c| if c.is_ascii_alphanumeric() { c } else { '_' })
            .collect();
        let dir = Path::new(env!("CARGO_TARGET_TMPDIR")).join(format!("truss-{slug}"));
        let _ = std::fs::remove_dir_all(&dir);
        std::fs::create_dir_all(&dir).unwrap();
        for (seed, out) in [("1", "h1.csv"), ("2", "h2.csv")] {
            let mut args = vec!["simulate", "truss", "--seed", seed, "--out", out];
            args.extend_from_slice(base);
            fdi_ok(&args, &dir);
        }
        identify_truss(&dir, outputs, ident);
        let printed = calibrate(&dir);
        (dir.join("det.json"), printed)
    });
    std::fs::copy(det, d.join("det.json")).unwrap();
    printed.clone()
}

/// Two healthy 100 s records of the Section III system with 1% noise, `h1.csv` (seed 1) and
/// `h2.csv` (seed 2), in `dir`.
pub fn healthy_smd_pair(dir: &Path) {
    for (seed, out) in [("1", "h1.csv"), ("2", "h2.csv")] {
        fdi_ok(
            &[
                "simulate",
                "smd",
                "--seconds",
                "100",
                "--noise",
                "0.01",
                "--seed",
                seed,
                "--out",
                out,
            ],
            dir,
        );
    }
}

/// A data CSV's text with column `col` (0-based, the header kept) set to `value` on every
/// row: a channel that never moves.
pub fn hold_column(text: &str, col: usize, value: &str) -> String {
    let rows: Vec<String> = text
        .lines()
        .enumerate()
        .map(|(k, l)| {
            let mut f: Vec<&str> = l.split(',').collect();
            if k > 0 {
                f[col] = value;
            }
            f.join(",")
        })
        .collect();
    rows.join("\n")
}
