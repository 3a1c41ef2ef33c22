//! Reads the criterion results of `cargo bench -p fdi-perf`, fits the scaling exponents,
//! plots the curves log-log, checks the large problems for correctness, and prints the
//! markdown section of docs/performance.md.
//!
//!     perf-report [CRITERION_DIR] [FIGURE.png]
//!
//! (defaults `target/criterion` and `docs/figures/scaling.png`); `scripts/scaling.sh` runs it.

use anyhow::{bail, Context, Result};
use fdi_perf::sweep::*;
use fdi_perf::{
    filter_flops, interaction_size, isolation_check, okid_flops, product_flops, structure,
};
use imatrix::{minimal_horizon, Variant};
use plotters::prelude::*;
use std::path::{Path, PathBuf};

static FONT: &[u8] = include_bytes!("../../../fdi-cli/assets/DejaVuSans.ttf");

/// Median time of one benchmark, seconds.
fn median(dir: &Path, group: &str, id: &str) -> Result<f64> {
    let path = dir.join(group).join(id).join("new").join("estimates.json");
    let text = std::fs::read_to_string(&path).with_context(|| {
        format!(
            "reading {}; run `cargo bench -p fdi-perf` first (scripts/scaling.sh does)",
            path.display()
        )
    })?;
    let v: serde_json::Value =
        serde_json::from_str(&text).with_context(|| format!("parsing {}", path.display()))?;
    v["median"]["point_estimate"]
        .as_f64()
        .map(|ns| ns * 1e-9)
        .with_context(|| format!("{}: no median.point_estimate", path.display()))
}

/// One scaling curve: parameter values, median times, and the work per point.
struct Curve {
    title: &'static str,
    x_label: &'static str,
    xs: Vec<f64>,
    ts: Vec<f64>,
    /// Work of each point: flops (counted) or, for the SVD-based steps, the flops of the
    /// dense products of the same sizes (see [`fdi_perf::product_flops`]).
    flops: Vec<f64>,
    /// Whether `flops` are product equivalents rather than a count.
    svd: bool,
}

impl Curve {
    fn read(
        dir: &Path,
        group: &'static str,
        title: &'static str,
        x_label: &'static str,
        params: &[usize],
        svd: bool,
        flops: impl Fn(usize) -> f64,
    ) -> Result<Self> {
        let mut ts = Vec::new();
        for &p in params {
            ts.push(median(dir, group, &p.to_string())?);
        }
        Ok(Curve {
            title,
            x_label,
            xs: params.iter().map(|&p| p as f64).collect(),
            ts,
            flops: params.iter().map(|&p| flops(p)).collect(),
            svd,
        })
    }

    /// Least-squares slope and intercept of `log t` against `log x`.
    fn fit(&self) -> (f64, f64) {
        self.fit_from(0)
    }

    /// Slope over the upper half of the points (from the middle one on), where fixed
    /// overheads no longer count.
    fn upper_slope(&self) -> f64 {
        self.fit_from((self.xs.len() - 1) / 2).0
    }

    fn fit_from(&self, first: usize) -> (f64, f64) {
        let lx: Vec<f64> = self.xs[first..].iter().map(|x| x.ln()).collect();
        let ly: Vec<f64> = self.ts[first..].iter().map(|t| t.ln()).collect();
        let n = lx.len() as f64;
        let (mx, my) = (lx.iter().sum::<f64>() / n, ly.iter().sum::<f64>() / n);
        let sxy: f64 = lx.iter().zip(&ly).map(|(x, y)| (x - mx) * (y - my)).sum();
        let sxx: f64 = lx.iter().map(|x| (x - mx) * (x - mx)).sum();
        let slope = sxy / sxx;
        (slope, my - slope * mx)
    }

    /// Achieved GFLOP/s at the largest point (product-equivalent GFLOP/s for an SVD step).
    fn rate(&self) -> f64 {
        let k = self.xs.len() - 1;
        self.flops[k] / self.ts[k] * 1e-9
    }

    /// The last table column: the rate against the dense product's, or for an SVD step how
    /// many dense products of the same size its time would buy.
    fn against(&self, peak: f64) -> String {
        if self.svd {
            format!("{:.1} products of the same size", peak / self.rate())
        } else {
            format!(
                "{:.1} GFLOP/s, {:.0}% of the product's",
                self.rate(),
                100.0 * self.rate() / peak
            )
        }
    }
}

/// Axis label: plain below 10^5 for whole numbers, else `1e-3` style.
fn tick(v: &f64) -> String {
    if *v >= 1.0 && *v < 1e5 && v.fract() == 0.0 {
        format!("{v:.0}")
    } else {
        format!("{v:.0e}")
    }
}

fn plot(curves: &[Curve], path: &Path) -> Result<()> {
    let _ = plotters::style::register_font("sans-serif", FontStyle::Normal, FONT);
    let name = path
        .file_name()
        .map_or("scaling.png".into(), |n| n.to_string_lossy());
    let tmp = path.with_file_name(format!(".{name}.tmp"));
    let size = (1400u32, 1500u32);
    let mut pixels = vec![0u8; 3 * (size.0 * size.1) as usize];
    {
        let root = BitMapBackend::with_buffer(&mut pixels, size).into_drawing_area();
        root.fill(&WHITE)?;
        let panels = root.split_evenly((4, 2));
        for (curve, area) in curves.iter().zip(panels) {
            let (slope, icpt) = curve.fit();
            let (x0, x1) = (curve.xs[0] / 1.3, curve.xs[curve.xs.len() - 1] * 1.3);
            let tmin = curve.ts.iter().cloned().fold(f64::INFINITY, f64::min);
            let tmax = curve.ts.iter().cloned().fold(0.0, f64::max);
            let mut chart = ChartBuilder::on(&area)
                .caption(
                    format!(
                        "{}: t ~ x^{slope:.2} (upper half {:.2})",
                        curve.title,
                        curve.upper_slope()
                    ),
                    ("sans-serif", 20),
                )
                .margin(12)
                .x_label_area_size(40)
                .y_label_area_size(70)
                .build_cartesian_2d((x0..x1).log_scale(), (tmin / 2.0..tmax * 2.0).log_scale())?;
            chart
                .configure_mesh()
                .x_desc(curve.x_label)
                .y_desc("median time (s)")
                .x_labels(6)
                .y_labels(6)
                .light_line_style(WHITE)
                .y_label_formatter(&tick)
                .x_label_formatter(&tick)
                .label_style(("sans-serif", 14))
                .draw()?;
            let fit = [x0, x1].map(|x| (x, (icpt + slope * x.ln()).exp()));
            chart.draw_series(LineSeries::new(fit, RED.stroke_width(1)))?;
            chart.draw_series(
                curve
                    .xs
                    .iter()
                    .zip(&curve.ts)
                    .map(|(&x, &t)| Circle::new((x, t), 5, BLUE.filled())),
            )?;
        }
        root.present()?;
    }
    // 8-bit RGB rows, as PNG.
    let file =
        std::fs::File::create(&tmp).with_context(|| format!("creating {}", tmp.display()))?;
    let mut png = png::Encoder::new(std::io::BufWriter::new(file), size.0, size.1);
    png.set_color(png::ColorType::Rgb);
    png.set_depth(png::BitDepth::Eight);
    let mut writer = png.write_header()?;
    writer.write_image_data(&pixels)?;
    writer.finish()?;
    std::fs::rename(&tmp, path).with_context(|| format!("writing {}", path.display()))?;
    Ok(())
}

fn main() -> Result<()> {
    let args: Vec<String> = std::env::args().skip(1).collect();
    let dir = PathBuf::from(args.first().map_or("target/criterion", String::as_str));
    let figure = PathBuf::from(
        args.get(1)
            .map_or("docs/figures/scaling.png", String::as_str),
    );

    let matmul = median(&dir, "machine", "matmul-1024")?;
    let peak = 2.0 * 1024f64.powi(3) / matmul * 1e-9;
    let read = median(&dir, "machine", "read-256MiB")?;
    let bandwidth = (32u64 << 20) as f64 * 8.0 / read * 1e-9;

    let syn_flops = |n: usize, r: usize, q: usize| {
        let p = minimal_horizon(n, r, q, Variant::Acceleration).unwrap_or(1);
        let (m, k) = interaction_size(n, r, q, p);
        r as f64 * product_flops(m.max(k), m.min(k))
    };
    let curves = vec![
        Curve::read(
            &dir,
            "okid-length",
            "OKID vs record length (l = 100, r = q = 2)",
            "samples N",
            &OKID_LENGTH,
            false,
            |n| okid_flops(n, OKID_LAGS, 2, 2),
        )?,
        Curve::read(
            &dir,
            "okid-order",
            "OKID vs observer order (N = 2e5)",
            "observer order l",
            &OKID_ORDER,
            false,
            |l| okid_flops(OKID_ORDER_SAMPLES, l, 2, 2),
        )?,
        Curve::read(
            &dir,
            "era-order",
            "ERA vs order (Hankel n x n blocks, r = q = 2)",
            "order n",
            &ERA_ORDER,
            true,
            |n| product_flops(2 * n, 2 * n),
        )?,
        Curve::read(
            &dir,
            "synthesis-n",
            "synthesis vs n (r = q = 2, p = n)",
            "states n",
            &SYNTHESIS_N,
            true,
            |n| syn_flops(n, 2, 2),
        )?,
        Curve::read(
            &dir,
            "synthesis-r",
            "synthesis vs r (n = 64, q = r + 1)",
            "actuators r",
            &SYNTHESIS_R,
            true,
            |r| syn_flops(64, r, r + 1),
        )?,
        Curve::read(
            &dir,
            "synthesis-q",
            "synthesis vs q (n = 160, r = 2)",
            "outputs q",
            &SYNTHESIS_Q,
            true,
            |q| syn_flops(160, 2, q),
        )?,
        Curve::read(
            &dir,
            "monitor-p",
            "residual filter vs p (2e5 samples, q = r = 2)",
            "horizon p",
            &MONITOR_P,
            false,
            |p| MONITOR_SAMPLES as f64 * 2.0 * filter_flops(p, 2, 2),
        )?,
        Curve::read(
            &dir,
            "monitor-q",
            "residual filter vs q (2e5 samples, p = 40, r = 2)",
            "outputs q",
            &MONITOR_Q,
            false,
            |q| MONITOR_SAMPLES as f64 * 2.0 * filter_flops(40, 2, q),
        )?,
    ];
    plot(&curves, &figure)?;

    let syn_large = median(&dir, "large", "synthesis-n1000-r8-q16")?;
    let mon_large = median(&dir, "large", "monitor-q10-r8-10M")?;
    let mon_file = median(&dir, "monitor-file", "q10-r8-200k-rows")?;
    let check = isolation_check(&structure(1000, 8, 16, 11), 1500, 800)?;
    let (p_large, leak, faulty) = (check.horizon, check.leak, check.faulty);
    let p_mon = minimal_horizon(64, 8, 10, Variant::Acceleration)?;

    let cpu = std::fs::read_to_string("/proc/cpuinfo")
        .ok()
        .and_then(|s| {
            s.lines()
                .find(|l| l.starts_with("model name"))
                .and_then(|l| l.split(':').nth(1))
                .map(|m| m.trim().to_string())
        })
        .unwrap_or_else(|| "unknown CPU".into());
    let mem_gib = std::fs::read_to_string("/proc/meminfo")
        .ok()
        .and_then(|s| {
            s.lines()
                .find(|l| l.starts_with("MemTotal"))
                .and_then(|l| l.split_whitespace().nth(1))
                .and_then(|kb| kb.parse::<f64>().ok())
        })
        .map_or(0.0, |kb| kb / (1024.0 * 1024.0));
    let threads = rayon::current_num_threads();

    println!("## Scaling\n");
    println!(
        "Made by `scripts/scaling.sh` (criterion benchmarks `cargo bench -p fdi-perf --bench scaling \
         --bench large` and `cargo bench -p fdi-cli --bench monitor_file`, then `perf-report`) on {cpu}, {threads} threads, {mem_gib:.0} GiB. Median \
         of 10 samples per point; exponents are least-squares slopes of log time against log \
         parameter over all points shown, so fixed overheads pull them down at the small end.\n"
    );
    println!(
        "The machine's limits, measured by the same benchmarks: a 1024 x 1024 dense product (faer, \
         all threads) runs at **{peak:.1} GFLOP/s**, and a parallel read of 256 MiB at \
         **{bandwidth:.1} GB/s**.\n"
    );
    println!("![scaling curves](figures/scaling.png)\n");
    println!("| curve | points | largest point (s) | exponent, all points | exponent, upper half | at the largest point |");
    println!("|---|---|---|---|---|---|");
    for c in &curves {
        let (slope, _) = c.fit();
        let k = c.xs.len() - 1;
        println!(
            "| {} | {:.0} .. {:.0} | {:.3} | {slope:.2} | {:.2} | {} |",
            c.title,
            c.xs[0],
            c.xs[k],
            c.ts[k],
            c.upper_slope(),
            c.against(peak)
        );
    }
    let okid_len = &curves[0];
    let last = okid_len.xs.len() - 1;
    let record_mb = okid_len.xs[last] * 4.0 * 8.0 * 1e-6;
    println!(
        "\nFlop counts: OKID `(2 w + w^2) 5 P log2 P + 2 N q m + m^3 / 3` (`w = r + q`, `m = r + l w`, \
         `P` the power of two at least N: the first block row of the Gram matrix by FFT, the \
         prediction pass, Cholesky); residual filter \
         `2 (p + 1)(q + r)` per sample and actuator. An SVD has no fixed flop count, so ERA and \
         synthesis are measured in dense products of the same size (`m x k` times `k x k`, `2 m k^2` \
         flops at the measured product rate): how many such products their time would buy.\n"
    );
    println!("Where the time goes, and how far it is from the machine:\n");
    println!(
        "- **OKID** is linear in the record length (exponent {:.2} over the upper half): the first \
         block row of the Gram matrix (`2 w + w^2` FFTs of the record's length) and one prediction \
         pass; the Cholesky factor and the condition \
         estimate do not depend on N, which is the overhead at the small end. At 10^7 samples the \
         record is {record_mb:.0} MB and the fit runs at {:.1} GFLOP/s, {:.0}% of the dense \
         product's rate: the transforms and the prediction pass's inner products do few flops per \
         load, where a product reuses every load many times. Memory is not the limit: {bandwidth:.1} GB/s would stream the \
         record {:.0} times a second. Against the observer order the time grows from linear \
         (the prediction pass; the transforms do not depend on it) towards cubic (Cholesky of \
         the `m x m` Gram matrix, `m = r + l w`): \
         exponent {:.2} over the upper half. At l = 800 (m = 3202) four parts share it: the \
         diagonal recursion, the Cholesky factor, the condition estimate (24 Lanczos steps, each \
         a pass over the 82 MB Gram matrix or its factor, bound by memory bandwidth) and the \
         prediction pass.",
        okid_len.upper_slope(),
        okid_len.rate(),
        100.0 * okid_len.rate() / peak,
        bandwidth * 1e3 / record_mb,
        curves[1].upper_slope()
    );
    println!(
        "- **ERA** is one SVD of the `2n x 2n` Hankel matrix plus products of its factors: \
         exponent {:.2} over the upper half (3 for a dense SVD). At n = 640 it costs {:.1} dense \
         products of its size; the Householder bidiagonalisation alone is 1.3 products' worth of \
         flops, half of them matrix-vector products that run at memory speed, and the \
         bidiagonal SVD and the singular vectors come on top.",
        curves[2].upper_slope(),
        peak / curves[2].rate()
    );
    println!(
        "- **Synthesis** is one SVD per actuator (plus a small one for N_i), actuators in \
         parallel. Against n (r = q = 2, system `2n x 2n`): exponent {:.2} over the upper half, \
         {:.1} products' worth at n = 640. Against r at q = r + 1 (r systems of about `32 r` \
         square, so r^4 in the limit): {:.2} over the upper half. Against q at the minimal horizon \
         it falls ({:.2}): more outputs shorten the horizon `p = n / (q - r + 1)` and with it the \
         system.",
        curves[3].upper_slope(),
        peak / curves[3].rate(),
        curves[4].upper_slope(),
        curves[5].fit().0
    );
    let mega = MONITOR_SAMPLES as f64 * 1e-6;
    println!(
        "- **The residual filter** is one inner product of length `(p + 1)(q + r)` per sample and \
         actuator over a history that stays in cache, the two actuators on the two cores: \
         exponents {:.2} in p and {:.2} in q over the upper half. Throughput (samples of all \
         channels, both actuators) from {:.1} M samples/s at p = 20 to {:.1} M at p = 640, and \
         from {:.1} M at q = 2 to {:.1} M at q = 32; {:.1} and {:.1} GFLOP/s at the largest points \
         ({:.0}% and {:.0}% of the product's rate).\n",
        curves[6].upper_slope(),
        curves[7].upper_slope(),
        mega / curves[6].ts[0],
        mega / curves[6].ts[curves[6].ts.len() - 1],
        mega / curves[7].ts[0],
        mega / curves[7].ts[curves[7].ts.len() - 1],
        curves[6].rate(),
        curves[7].rate(),
        100.0 * curves[6].rate() / peak,
        100.0 * curves[7].rate() / peak
    );

    let (m, k) = interaction_size(1000, 8, 16, p_large);
    println!("## Large problems\n");
    println!(
        "- **Synthesis, n = 1000, r = 8, q = 16**: the existence condition gives p = {p_large}, so \
         each actuator's interaction system is {m} x {k}. Median **{syn_large:.1} s** for all eight \
         actuators, in parallel ({:.1} dense products of that size). Correct: on a record \
         simulated with the exact model, actuator 1 stopping at sample 800, the largest healthy \
         residual (every other actuator throughout, actuator 1 before) is **{leak:.1e}** of the \
         largest faulty one ({faulty:.2e}).",
        syn_large * peak * 1e9 / (8.0 * product_flops(m.max(k), m.min(k)))
    );
    println!(
        "- **Monitoring, 10 outputs, 8 actuators, 10^7 samples** (64-state model, p = {p_mon}; \
         residual filter and alarm statistic, batch): median **{mon_large:.2} s**, {:.2} M \
         samples/s: **{:.0} times real time** for 1 kHz data (10^7 samples are 10^4 s), {:.1} \
         GFLOP/s in the filter.",
        1e7 / mon_large * 1e-6,
        1e4 / mon_large,
        1e7 * 8.0 * filter_flops(p_mon, 8, 10) / mon_large * 1e-9
    );
    let file_rate = 2e5 / mon_file;
    println!(
        "- **The same through `fdi monitor` from a data CSV** (criterion `cargo bench -p fdi-cli \
         --bench monitor_file`: the whole command, 200,000 rows of 19 full-precision columns, 76 \
         MB): median {mon_file:.3} s, {:.0} k rows/s, **{:.0} times real time**; a 10^7-row file \
         of this shape (3.8 GB) would take about {:.0} s. The command parses on one thread while \
         the filter and the writer run on the other, and parsing the text is the bound; a program \
         that has the samples in memory gets the library's figure above.\n",
        file_rate * 1e-3,
        file_rate / 1e3,
        1e7 / file_rate
    );
    if leak > 1e-6 {
        bail!("large synthesis is not correct: healthy residual {leak:e} of the faulty one");
    }
    Ok(())
}
