//! Residual plots like the paper's Figs. 2 and 5-7: one panel per actuator, residual against
//! time, known failure intervals shaded. PNG or SVG by the file's extension.

use anyhow::{bail, Context};
use plotters::coord::Shift;
use plotters::prelude::*;
use std::path::Path;
use std::sync::Once;

/// DejaVu Sans (Bitstream Vera licence, see `assets/DejaVuSans-LICENSE`), embedded so that
/// plots render the same on every machine, with no system font library.
static FONT: &[u8] = include_bytes!("../assets/DejaVuSans.ttf");

fn register_font() {
    static ONCE: Once = Once::new();
    ONCE.call_once(|| {
        // The embedded file is a valid TrueType font; a failure leaves text unrendered.
        let _ = plotters::style::register_font("sans-serif", FontStyle::Normal, FONT);
    });
}

/// What to draw.
/// One actuator's windowed delivered-fraction estimates, one per residual sample.
pub type Estimates = Vec<Option<monitoring::delivered::Estimate>>;

pub struct ResidualPlot<'a> {
    /// Title above the panels (the record's name).
    pub title: &'a str,
    /// Label of the residual axis (with units).
    pub y_label: &'a str,
    /// Time of each residual sample, s.
    pub time: &'a [f64],
    /// One residual per actuator.
    pub residuals: &'a [Vec<f64>],
    /// Actuator names (panel titles).
    pub names: &'a [String],
    /// Intervals to shade per actuator: `(actuator, start, end)` (known faults).
    pub shaded: &'a [(usize, f64, f64)],
    /// Alarm intervals per actuator, drawn as a bar along the top of the panel.
    pub alarms: &'a [(usize, f64, f64)],
    /// Sensor alarms (sensor banks): `(sensor name, start, end)`, drawn as a bar along the
    /// foot of every panel with the sensor's name.
    pub sensor_alarms: &'a [(String, f64, f64)],
    /// The windowed RMS statistic and the threshold of each actuator, when calibrated.
    pub statistic: Option<(&'a [Vec<f64>], &'a [f64])>,
    /// With a delivered-fraction calibration: per actuator the windowed estimate at each
    /// residual sample, and the half-width of the band around 1 that raises no alarm (at the
    /// calibration's excitation, longest window). Drawn in a panel of its own.
    pub delivered: Option<(&'a [Estimates], &'a [f64])>,
    /// Known delivered fractions: `(actuator, start, end, fraction)`, drawn in that panel.
    pub truth_fraction: &'a [(usize, f64, f64, f64)],
    /// With the drift tracked: the frequency scale, drawn in a panel of its own at the foot.
    pub scale: Option<ScalePanel<'a>>,
}

/// The frequency-scale panel: the tracked scale with its 95% interval, the healthy range and
/// the structure alarms.
#[derive(Debug, Clone, Copy)]
pub struct ScalePanel<'a> {
    /// The scale at each update.
    pub series: &'a [monitoring::drift::ScalePoint],
    /// The healthy range `(low, high)`, if calibrated.
    pub healthy: Option<(f64, f64)>,
    /// The structure alarms `(start, end)`.
    pub alarms: &'a [(f64, f64)],
    /// The true scale (simulated records), if known.
    pub truth: Option<f64>,
}

/// A tick label for `v` on an axis reaching `lim` in magnitude: plain decimals with as many
/// digits as the axis needs (`50`, `-100`, `0.25`), scientific notation only for very large or
/// small axes, and a plain `0`.
fn tick(v: f64, lim: f64) -> String {
    let lim = lim.abs();
    if v.abs() < 1e-9 * lim {
        return "0".into();
    }
    if (1e-3..1e5).contains(&lim) {
        let digits = (1.0 - lim.log10().floor()).clamp(0.0, 5.0) as usize;
        format!("{v:.digits$}")
    } else {
        format!("{v:.1e}")
    }
}

/// Min/max decimation to at most `2 * buckets` points, keeping every peak.
fn decimate(t: &[f64], y: &[f64], buckets: usize) -> Vec<(f64, f64)> {
    let n = t.len();
    if n <= 2 * buckets {
        return t.iter().copied().zip(y.iter().copied()).collect();
    }
    let size = n.div_ceil(buckets);
    let mut out = Vec::with_capacity(2 * buckets);
    for chunk in (0..n).step_by(size) {
        let end = (chunk + size).min(n);
        let (mut lo, mut hi) = (chunk, chunk);
        for k in chunk..end {
            if y[k] < y[lo] {
                lo = k;
            }
            if y[k] > y[hi] {
                hi = k;
            }
        }
        let (a, b) = if lo <= hi { (lo, hi) } else { (hi, lo) };
        out.push((t[a], y[a]));
        if b != a {
            out.push((t[b], y[b]));
        }
    }
    out
}

/// An error unless `path` ends in `.png` or `.svg`.
pub fn check_extension(path: &Path) -> anyhow::Result<&'static str> {
    match path
        .extension()
        .and_then(|e| e.to_str())
        .map(str::to_ascii_lowercase)
        .as_deref()
    {
        Some("png") => Ok(".png"),
        Some("svg") => Ok(".svg"),
        _ => bail!(
            "{}: plots are written as .png or .svg; use one of these extensions",
            path.display()
        ),
    }
}

/// A picture that can be drawn on any plotters backend.
trait Figure {
    /// Canvas size, pixels.
    fn size(&self) -> (u32, u32);
    /// Draws the picture.
    fn draw<DB: DrawingBackend>(&self, root: &DrawingArea<DB, Shift>) -> anyhow::Result<()>
    where
        DB::ErrorType: 'static;
}

impl Figure for ResidualPlot<'_> {
    fn size(&self) -> (u32, u32) {
        let per = if self.delivered.is_some() { 2 } else { 1 };
        let extra = u32::from(self.scale.is_some());
        (1200, 60 + 280 * (per * self.residuals.len() as u32 + extra))
    }
    fn draw<DB: DrawingBackend>(&self, root: &DrawingArea<DB, Shift>) -> anyhow::Result<()>
    where
        DB::ErrorType: 'static,
    {
        draw(root, self)
    }
}

/// Renders `fig` into a temporary file beside `path` (tracked, so that an interrupt removes
/// it) and renames it into place, like every output of fdi.
fn write_figure(path: &Path, fig: &impl Figure) -> anyhow::Result<()> {
    register_font();
    let suffix = check_extension(path)?;
    let dir = match path.parent() {
        Some(p) if !p.as_os_str().is_empty() => p,
        _ => Path::new("."),
    };
    let tmp = tempfile::Builder::new()
        .prefix(".fdi-plot-")
        .suffix(suffix)
        .tempfile_in(dir)
        .with_context(|| format!("creating a temporary file in {}", dir.display()))?;
    let tmp_path = tmp.path().to_owned();
    files::atomic::track(&tmp_path);
    let rendered = (|| -> anyhow::Result<()> {
        let failed =
            |e: &dyn std::fmt::Display| anyhow::anyhow!("rendering {}: {e}", path.display());
        if suffix == ".png" {
            let (w, h) = fig.size();
            let mut rgb = vec![0u8; 3 * w as usize * h as usize];
            {
                let root = BitMapBackend::with_buffer(&mut rgb, (w, h)).into_drawing_area();
                fig.draw(&root)?;
                root.present().map_err(|e| failed(&e))?;
            }
            encode_png(tmp.as_file(), &rgb, (w, h)).map_err(|e| failed(&e))?;
        } else {
            let root = SVGBackend::new(&tmp_path, fig.size()).into_drawing_area();
            fig.draw(&root)?;
            root.present().map_err(|e| failed(&e))?;
        }
        #[cfg(unix)]
        {
            use std::os::unix::fs::PermissionsExt;
            let _ = std::fs::set_permissions(&tmp_path, std::fs::Permissions::from_mode(0o644));
        }
        tmp.persist(path)
            .map_err(|e| e.error)
            .with_context(|| format!("writing {}", path.display()))?;
        Ok(())
    })();
    files::atomic::untrack(&tmp_path);
    rendered
}

/// Encodes an image of 8-bit RGB pixels, rows from the top, as PNG (the `png` crate: the
/// bitmap backend's own encoder would bring in a whole image library for this).
fn encode_png(
    out: impl std::io::Write,
    rgb: &[u8],
    (w, h): (u32, u32),
) -> Result<(), png::EncodingError> {
    let mut encoder = png::Encoder::new(std::io::BufWriter::new(out), w, h);
    encoder.set_color(png::ColorType::Rgb);
    encoder.set_depth(png::BitDepth::Eight);
    let mut writer = encoder.write_header()?;
    writer.write_image_data(rgb)?;
    writer.finish()
}

/// Writes the residual plot to `path` (`.png` or `.svg`).
pub fn residuals(path: &Path, plot: &ResidualPlot<'_>) -> anyhow::Result<()> {
    write_figure(path, plot)
}

fn draw<DB: DrawingBackend>(
    root: &DrawingArea<DB, Shift>,
    plot: &ResidualPlot<'_>,
) -> anyhow::Result<()>
where
    DB::ErrorType: 'static,
{
    let err = |e: DrawingAreaErrorKind<DB::ErrorType>| anyhow::anyhow!("drawing the plot: {e:?}");
    root.fill(&WHITE).map_err(err)?;
    let root = root.titled(plot.title, ("sans-serif", 26)).map_err(err)?;
    let per = if plot.delivered.is_some() { 2 } else { 1 };
    let extra = usize::from(plot.scale.is_some());
    let panels = root.split_evenly((per * plot.residuals.len().max(1) + extra, 1));
    // The time axis from 0 when the record starts there (its first residual is at p dt).
    let (t0, t1) = match (plot.time.first(), plot.time.last()) {
        (Some(&a), Some(&b)) if b > a => (if a >= 0.0 && a < 0.1 * b { 0.0 } else { a }, b),
        _ => (0.0, 1.0),
    };
    if let (Some(scale), Some(panel)) = (plot.scale, panels.last()) {
        draw_scale(panel, &scale, (t0, t1))?;
    }
    for (i, e) in plot.residuals.iter().enumerate() {
        let panel = &panels[per * i];
        if let Some((est, band)) = plot.delivered {
            draw_delivered(&panels[per * i + 1], plot, i, &est[i], band[i], (t0, t1))?;
        }
        let peak = e.iter().fold(0.0f64, |m, v| m.max(v.abs()));
        let shading = if plot.shaded.iter().any(|s| s.0 == i) {
            ", pink: known fault"
        } else {
            ""
        };
        let sensors = if plot.sensor_alarms.is_empty() {
            ""
        } else {
            "; purple bar: sensor alarms"
        };
        let caption = if plot.statistic.is_some() {
            format!(
                "actuator {} (blue: residual; right, log scale: green windowed RMS, red threshold; orange bar: alarms{sensors}{shading})",
                plot.names[i]
            )
        } else {
            format!("actuator {} (blue: residual{shading})", plot.names[i])
        };
        let lim = if peak > 0.0 { 1.08 * peak } else { 1.0 };
        // The windowed RMS and its threshold on their own (right, logarithmic) axis: on the
        // residual's axis a threshold of 1 sits on the zero line of a +-100 plot.
        let level_range = plot.statistic.map(|(levels, thresholds)| {
            let (mut lo, mut hi) = (thresholds[i], thresholds[i]);
            for &v in levels[i].iter().filter(|v| **v > 0.0 && v.is_finite()) {
                lo = lo.min(v);
                hi = hi.max(v);
            }
            if !(lo > 0.0 && hi > lo) {
                (0.5, 2.0)
            } else {
                (lo / 1.5, hi * 1.5)
            }
        });
        let mut chart = ChartBuilder::on(panel)
            .caption(caption, ("sans-serif", 20))
            .margin(12)
            .margin_right(if level_range.is_some() { 12 } else { 28 })
            .x_label_area_size(40)
            .y_label_area_size(90)
            .right_y_label_area_size(if level_range.is_some() { 80 } else { 0 })
            .build_cartesian_2d(t0..t1, -lim..lim)
            .map_err(err)?
            .set_secondary_coord(t0..t1, {
                let (lo, hi) = level_range.unwrap_or((0.5, 2.0));
                (lo..hi).log_scale()
            });
        chart
            .configure_mesh()
            .x_desc("time (s)")
            .y_desc(plot.y_label)
            .label_style(("sans-serif", 15))
            .axis_desc_style(("sans-serif", 16))
            .y_label_formatter(&|v| tick(*v, lim))
            .x_label_formatter(&|v| tick(*v, t1))
            .light_line_style(WHITE.mix(0.0))
            .draw()
            .map_err(err)?;
        for &(_, a, b) in plot.shaded.iter().filter(|s| s.0 == i) {
            chart
                .draw_series(std::iter::once(Rectangle::new(
                    [(a, -lim), (b, lim)],
                    RGBColor(255, 205, 205).filled(),
                )))
                .map_err(err)?;
        }
        for &(_, a, b) in plot.alarms.iter().filter(|s| s.0 == i) {
            chart
                .draw_series(std::iter::once(Rectangle::new(
                    [(a, 0.9 * lim), (b, lim)],
                    RGBColor(255, 140, 0).filled(),
                )))
                .map_err(err)?;
        }
        for (name, a, b) in plot.sensor_alarms {
            chart
                .draw_series(std::iter::once(Rectangle::new(
                    [(*a, -lim), (*b, -0.9 * lim)],
                    RGBColor(128, 0, 160).filled(),
                )))
                .map_err(err)?;
            chart
                .draw_series(std::iter::once(Text::new(
                    name.clone(),
                    (*a, -0.82 * lim),
                    ("sans-serif", 14).into_font().color(&RGBColor(128, 0, 160)),
                )))
                .map_err(err)?;
        }
        chart
            .draw_series(LineSeries::new(
                decimate(plot.time, e, 3000),
                BLUE.stroke_width(1),
            ))
            .map_err(err)?;
        if let Some((levels, thresholds)) = plot.statistic {
            chart
                .configure_secondary_axes()
                .y_desc("windowed RMS")
                .label_style(("sans-serif", 15))
                .axis_desc_style(("sans-serif", 16))
                .y_label_formatter(&|v| format!("{v:.0e}"))
                .draw()
                .map_err(err)?;
            let positive: Vec<(f64, f64)> = decimate(plot.time, &levels[i], 3000)
                .into_iter()
                .filter(|(_, v)| *v > 0.0)
                .collect();
            chart
                .draw_secondary_series(LineSeries::new(
                    positive,
                    RGBColor(0, 140, 0).stroke_width(2),
                ))
                .map_err(err)?;
            let thr = thresholds[i];
            chart
                .draw_secondary_series(std::iter::once(PathElement::new(
                    vec![(t0, thr), (t1, thr)],
                    RED.stroke_width(2),
                )))
                .map_err(err)?;
        }
    }
    Ok(())
}

/// A panel against time over `t0..t1` with `y` in `lo..hi`: its caption, axes (the `y`
/// labels with `digits` decimals) and light mesh, for the delivered-fraction and scale
/// panels.
fn time_panel<'a, DB: DrawingBackend>(
    panel: &'a DrawingArea<DB, Shift>,
    caption: &str,
    y_desc: &str,
    digits: usize,
    (t0, t1): (f64, f64),
    (lo, hi): (f64, f64),
) -> anyhow::Result<
    ChartContext<
        'a,
        DB,
        Cartesian2d<plotters::coord::types::RangedCoordf64, plotters::coord::types::RangedCoordf64>,
    >,
>
where
    DB::ErrorType: 'static,
{
    let err = |e: DrawingAreaErrorKind<DB::ErrorType>| anyhow::anyhow!("drawing the plot: {e:?}");
    let mut chart = ChartBuilder::on(panel)
        .caption(caption, ("sans-serif", 18))
        .margin(12)
        .margin_right(28)
        .x_label_area_size(40)
        .y_label_area_size(90)
        .build_cartesian_2d(t0..t1, lo..hi)
        .map_err(err)?;
    chart
        .configure_mesh()
        .x_desc("time (s)")
        .y_desc(y_desc)
        .y_labels(6)
        .y_label_formatter(&|v| format!("{v:.digits$}"))
        .x_label_formatter(&|v| tick(*v, t1))
        .label_style(("sans-serif", 15))
        .axis_desc_style(("sans-serif", 16))
        .light_line_style(WHITE.mix(0.0))
        .draw()
        .map_err(err)?;
    Ok(chart)
}

/// The frequency-scale panel: the tracked scale (blue) with its 95% interval (light blue),
/// the healthy range (green), the structure alarms (orange bar) and the truth (black).
fn draw_scale<DB: DrawingBackend>(
    panel: &DrawingArea<DB, Shift>,
    scale: &ScalePanel<'_>,
    (t0, t1): (f64, f64),
) -> anyhow::Result<()>
where
    DB::ErrorType: 'static,
{
    let err = |e: DrawingAreaErrorKind<DB::ErrorType>| anyhow::anyhow!("drawing the plot: {e:?}");
    // The axis spans the scale, its intervals, the healthy range and the truth.
    // Intervals before the estimate has a spread (the tracking's whole range) are not drawn.
    let narrow = |p: &&monitoring::drift::ScalePoint| p.ci[1] - p.ci[0] < 0.02;
    let mut vals: Vec<f64> = scale.series.iter().map(|p| p.scale).collect();
    vals.extend(scale.series.iter().filter(narrow).flat_map(|p| p.ci));
    if let Some((a, b)) = scale.healthy {
        vals.extend([a, b]);
    }
    vals.extend(scale.truth);
    let lo = vals.iter().copied().fold(1.0f64, f64::min);
    let hi = vals.iter().copied().fold(1.0f64, f64::max);
    let pad = 0.1 * (hi - lo).max(1e-3);
    let (lo, hi) = (lo - pad, hi + pad);
    let mut chart = time_panel(
        panel,
        "frequency scale (blue: tracked, 95% interval; green: healthy range; orange bar: structure alarms; black: truth)",
        "frequency scale",
        4,
        (t0, t1),
        (lo, hi),
    )?;
    if let Some((a, b)) = scale.healthy {
        chart
            .draw_series(std::iter::once(Rectangle::new(
                [(t0, a), (t1, b)],
                RGBColor(200, 235, 200).filled(),
            )))
            .map_err(err)?;
    }
    chart
        .draw_series(scale.series.iter().filter(narrow).map(|p| {
            PathElement::new(
                vec![(p.t, p.ci[0].max(lo)), (p.t, p.ci[1].min(hi))],
                RGBColor(150, 180, 255).stroke_width(3),
            )
        }))
        .map_err(err)?;
    chart
        .draw_series(LineSeries::new(
            scale.series.iter().map(|p| (p.t, p.scale)),
            BLUE.stroke_width(2),
        ))
        .map_err(err)?;
    if let Some(s) = scale.truth {
        chart
            .draw_series(std::iter::once(PathElement::new(
                vec![(t0, s), (t1, s)],
                BLACK.stroke_width(1),
            )))
            .map_err(err)?;
    }
    let bar = hi - 0.04 * (hi - lo);
    for &(a, b) in scale.alarms {
        chart
            .draw_series(std::iter::once(Rectangle::new(
                [(a, bar), (b.min(t1), hi)],
                RGBColor(255, 140, 0).filled(),
            )))
            .map_err(err)?;
    }
    Ok(())
}

/// The delivered-fraction panel of actuator `i`: the estimate (blue) with its 95% interval
/// (light blue), the no-alarm band around 1 (green), the true fractions (black, with
/// `--truth`).
fn draw_delivered<DB: DrawingBackend>(
    panel: &DrawingArea<DB, Shift>,
    plot: &ResidualPlot<'_>,
    i: usize,
    est: &[Option<monitoring::delivered::Estimate>],
    band: f64,
    (t0, t1): (f64, f64),
) -> anyhow::Result<()>
where
    DB::ErrorType: 'static,
{
    let err = |e: DrawingAreaErrorKind<DB::ErrorType>| anyhow::anyhow!("drawing the plot: {e:?}");
    let truth: Vec<(f64, f64, f64)> = plot
        .truth_fraction
        .iter()
        .filter(|f| f.0 == i)
        .map(|f| (f.1, f.2, f.3))
        .collect();
    let (mut lo, mut hi) = (0.0f64, 1.0f64);
    for e in est.iter().flatten() {
        lo = lo.min(e.ci[0]);
        hi = hi.max(e.ci[1]);
    }
    for &(_, _, g) in &truth {
        lo = lo.min(g);
        hi = hi.max(g);
    }
    // Clamped before the margin: an interval of a quiet stretch (no excitation, no
    // information) can be as wide as one likes.
    let (lo, hi) = (lo.max(-3.0), hi.min(3.0));
    let pad = 0.08 * (hi - lo).max(0.1);
    let (lo, hi) = (lo - pad, hi + pad);
    let caption = format!(
        "actuator {}: delivered fraction (blue: estimate, 95% interval; green: no-alarm band{})",
        plot.names[i],
        if truth.is_empty() {
            ""
        } else {
            "; pink: known fault, black: its fraction"
        }
    );
    let mut chart = time_panel(panel, &caption, "delivered fraction", 2, (t0, t1), (lo, hi))?;
    chart
        .draw_series(std::iter::once(Rectangle::new(
            [(t0, 1.0 - band), (t1, 1.0 + band)],
            RGBColor(200, 235, 200).filled(),
        )))
        .map_err(err)?;
    for &(_, a, b) in plot.shaded.iter().filter(|s| s.0 == i) {
        chart
            .draw_series(std::iter::once(Rectangle::new(
                [(a, lo), (b, hi)],
                RGBColor(255, 225, 225).filled(),
            )))
            .map_err(err)?;
    }
    // The interval as thin vertical bars, decimated like the residual.
    let times: Vec<f64> = plot.time.to_vec();
    let pick = |f: fn(&monitoring::delivered::Estimate) -> f64| -> Vec<f64> {
        est.iter().map(|e| e.as_ref().map_or(f64::NAN, f)).collect()
    };
    let (g, l, h) = (pick(|e| e.delivered), pick(|e| e.ci[0]), pick(|e| e.ci[1]));
    let step = (times.len() / 1500).max(1);
    chart
        .draw_series(
            (0..times.len())
                .step_by(step)
                .filter(|&k| l[k].is_finite() && h[k].is_finite())
                .map(|k| {
                    PathElement::new(
                        vec![(times[k], l[k]), (times[k], h[k])],
                        RGBColor(150, 180, 255).stroke_width(1),
                    )
                }),
        )
        .map_err(err)?;
    // One line per stretch with an estimate: none is drawn across a stretch without one
    // (no command there, or the window still filling).
    let mut runs: Vec<Vec<(f64, f64)>> = vec![Vec::new()];
    for k in (0..times.len()).step_by(step) {
        match runs.last_mut() {
            Some(run) if g[k].is_finite() => run.push((times[k], g[k])),
            Some(run) if !run.is_empty() => runs.push(Vec::new()),
            _ => {}
        }
    }
    for run in runs.into_iter().filter(|r| !r.is_empty()) {
        chart
            .draw_series(LineSeries::new(run, BLUE.stroke_width(2)))
            .map_err(err)?;
    }
    for &(a, b, f) in &truth {
        chart
            .draw_series(std::iter::once(PathElement::new(
                vec![(a, f), (b, f)],
                BLACK.stroke_width(2),
            )))
            .map_err(err)?;
    }
    Ok(())
}

struct IdentificationPlot<'a> {
    title: &'a str,
    singular_values: &'a [f64],
    order: usize,
    stab: &'a era::stabilization::Stabilization,
    physical: &'a [era::physical::PhysicalMode],
    fmax: f64,
}

impl Figure for IdentificationPlot<'_> {
    fn size(&self) -> (u32, u32) {
        (1200, 1000)
    }
    fn draw<DB: DrawingBackend>(&self, root: &DrawingArea<DB, Shift>) -> anyhow::Result<()>
    where
        DB::ErrorType: 'static,
    {
        draw_identification(
            root,
            self.title,
            self.singular_values,
            self.order,
            self.stab,
            self.physical,
            self.fmax,
        )
    }
}

/// The identification picture: Hankel singular values (log scale, chosen order marked) and
/// the stabilization diagram (frequency against order to `fmax`; classes of
/// `era::stabilization`), the physical modes marked.
pub fn identification(
    path: &Path,
    title: &str,
    singular_values: &[f64],
    order: usize,
    stab: &era::stabilization::Stabilization,
    physical: &[era::physical::PhysicalMode],
    fmax: f64,
) -> anyhow::Result<()> {
    write_figure(
        path,
        &IdentificationPlot {
            title,
            singular_values,
            order,
            stab,
            physical,
            fmax,
        },
    )
}

fn draw_identification<DB: DrawingBackend>(
    root: &DrawingArea<DB, Shift>,
    title: &str,
    sv: &[f64],
    order: usize,
    stab: &era::stabilization::Stabilization,
    physical: &[era::physical::PhysicalMode],
    nyquist: f64,
) -> anyhow::Result<()>
where
    DB::ErrorType: 'static,
{
    use era::stabilization::PoleClass;
    let err = |e: DrawingAreaErrorKind<DB::ErrorType>| anyhow::anyhow!("drawing the plot: {e:?}");
    root.fill(&WHITE).map_err(err)?;
    let root = root.titled(title, ("sans-serif", 26)).map_err(err)?;
    let (top, bottom) = root.split_vertically(380);
    let shown: Vec<(f64, f64)> = sv
        .iter()
        .enumerate()
        .filter(|(_, v)| **v > 0.0)
        .map(|(k, v)| ((k + 1) as f64, *v))
        .collect();
    let (lo, hi) = shown
        .iter()
        .fold((f64::INFINITY, 0.0f64), |(lo, hi), (_, v)| {
            (lo.min(*v), hi.max(*v))
        });
    let (lo, hi) = if lo.is_finite() && hi > 0.0 {
        (lo / 2.0, hi * 2.0)
    } else {
        (1e-16, 1.0)
    };
    let kmax = shown.len().max(2) as f64;
    let mut chart = ChartBuilder::on(&top)
        .caption(
            format!("Hankel singular values (order {order} marked)"),
            ("sans-serif", 20),
        )
        .margin(12)
        .x_label_area_size(40)
        .y_label_area_size(90)
        .build_cartesian_2d(0.0..kmax + 1.0, (lo..hi).log_scale())
        .map_err(err)?;
    chart
        .configure_mesh()
        .x_desc("index")
        .y_desc("singular value")
        .label_style(("sans-serif", 15))
        .axis_desc_style(("sans-serif", 16))
        .x_label_formatter(&|v| tick(*v, kmax))
        .y_label_formatter(&|v| format!("{v:.0e}"))
        .draw()
        .map_err(err)?;
    chart
        .draw_series(LineSeries::new(shown.iter().copied(), BLUE.stroke_width(2)))
        .map_err(err)?;
    chart
        .draw_series(std::iter::once(PathElement::new(
            vec![(order as f64, lo), (order as f64, hi)],
            RED.stroke_width(2),
        )))
        .map_err(err)?;
    let omax = stab.orders.last().copied().unwrap_or(2) as f64;
    let mut chart = ChartBuilder::on(&bottom)
        .caption("stabilization: filled = stable (f 1%, damping 5%, MAC 0.98), ring = f only, dot = new; orange = physical mode (line only: low band); red = order", ("sans-serif", 16))
        .margin(12)
        .x_label_area_size(40)
        .y_label_area_size(90)
        .build_cartesian_2d(0.0..nyquist, 0.0..omax + 2.0)
        .map_err(err)?;
    chart
        .configure_mesh()
        .x_desc("frequency (Hz)")
        .y_desc("model order")
        .label_style(("sans-serif", 15))
        .axis_desc_style(("sans-serif", 16))
        .x_label_formatter(&|v| tick(*v, nyquist))
        .y_label_formatter(&|v| tick(*v, omax))
        .draw()
        .map_err(err)?;
    // The physical modes: a band of their spread over the orders they hold at.
    let orange = RGBColor(230, 120, 0);
    for m in physical.iter().filter(|m| m.frequency_hz <= nyquist) {
        let half = m.frequency_spread.max(nyquist * 0.002);
        // A mode of the low band (another rate, whose orders are not this sweep's): its line
        // only.
        let own = m
            .sample_rate_hz
            .is_none_or(|r| (r - 2.0 * nyquist).abs() <= 1e-6 * r);
        if own {
            chart
                .draw_series(std::iter::once(Rectangle::new(
                    [
                        (m.frequency_hz - half, m.orders[0] as f64),
                        (m.frequency_hz + half, m.orders[1] as f64),
                    ],
                    orange.mix(0.35).filled(),
                )))
                .map_err(err)?;
        }
        chart
            .draw_series(std::iter::once(PathElement::new(
                vec![(m.frequency_hz, 0.0), (m.frequency_hz, omax + 2.0)],
                orange.stroke_width(1),
            )))
            .map_err(err)?;
    }
    for (n, poles) in stab.orders.iter().zip(&stab.poles) {
        let y = *n as f64;
        chart
            .draw_series(poles.iter().filter(|p| p.frequency_hz <= nyquist).map(|p| {
                let at = (p.frequency_hz, y);
                match p.class {
                    PoleClass::Stable => Circle::new(at, 4, RGBColor(0, 130, 0).filled()),
                    PoleClass::Frequency => Circle::new(at, 4, BLUE.stroke_width(1)),
                    PoleClass::New => Circle::new(at, 1, RGBColor(150, 150, 150).filled()),
                }
            }))
            .map_err(err)?;
    }
    chart
        .draw_series(std::iter::once(PathElement::new(
            vec![(0.0, order as f64), (nyquist, order as f64)],
            RED.stroke_width(2),
        )))
        .map_err(err)?;
    Ok(())
}

struct DesignPlot<'a> {
    title: &'a str,
    design: &'a design::Design,
}

impl Figure for DesignPlot<'_> {
    fn size(&self) -> (u32, u32) {
        (1200, 700)
    }
    fn draw<DB: DrawingBackend>(&self, root: &DrawingArea<DB, Shift>) -> anyhow::Result<()>
    where
        DB::ErrorType: 'static,
    {
        draw_design(root, self.title, self.design)
    }
}

/// The design picture: every candidate's score against its model order, one line per
/// observer order (at the smallest horizon), longer horizons as crosses, the winner ringed.
pub fn design(path: &Path, title: &str, design: &design::Design) -> anyhow::Result<()> {
    write_figure(path, &DesignPlot { title, design })
}

fn draw_design<DB: DrawingBackend>(
    root: &DrawingArea<DB, Shift>,
    title: &str,
    d: &design::Design,
) -> anyhow::Result<()>
where
    DB::ErrorType: 'static,
{
    let err = |e: DrawingAreaErrorKind<DB::ErrorType>| anyhow::anyhow!("drawing the plot: {e:?}");
    root.fill(&WHITE).map_err(err)?;
    let root = root.titled(title, ("sans-serif", 26)).map_err(err)?;
    let ok: Vec<&design::Candidate> = d.candidates.iter().filter(|c| c.failed.is_none()).collect();
    let nmax = ok.iter().map(|c| c.order).max().unwrap_or(2) as f64;
    let smax = ok.iter().map(|c| c.score).fold(1.0f64, f64::max);
    let mut chart = ChartBuilder::on(&root)
        .caption(
            "worst-actuator contrast on held-out healthy data (a total failure's residual RMS over the healthy one); ring = chosen",
            ("sans-serif", 18),
        )
        .margin(16)
        .x_label_area_size(44)
        .y_label_area_size(70)
        .build_cartesian_2d(0.0..nmax * 1.05, 0.0..smax * 1.1)
        .map_err(err)?;
    chart
        .configure_mesh()
        .x_desc("model order n")
        .y_desc("score")
        .label_style(("sans-serif", 15))
        .axis_desc_style(("sans-serif", 16))
        .x_label_formatter(&|v| tick(*v, nmax))
        .y_label_formatter(&|v| tick(*v, smax))
        .draw()
        .map_err(err)?;
    let mut ls: Vec<usize> = ok.iter().map(|c| c.observer_order).collect();
    ls.sort_unstable();
    ls.dedup();
    // The smallest horizon of each order: the candidates scored without a horizon search.
    let base = |c: &design::Candidate| {
        !ok.iter().any(|o| {
            o.observer_order == c.observer_order && o.order == c.order && o.horizon < c.horizon
        })
    };
    for (k, l) in ls.iter().enumerate() {
        let color = Palette99::pick(k).to_rgba();
        let mut pts: Vec<(f64, f64)> = ok
            .iter()
            .filter(|c| c.observer_order == *l && base(c))
            .map(|c| (c.order as f64, c.score))
            .collect();
        pts.sort_by(|a, b| a.0.total_cmp(&b.0));
        chart
            .draw_series(LineSeries::new(pts.iter().copied(), color.stroke_width(2)))
            .map_err(err)?
            .label(format!("observer order {l}"))
            .legend(move |(x, y)| {
                PathElement::new(vec![(x, y), (x + 20, y)], color.stroke_width(2))
            });
        chart
            .draw_series(pts.iter().map(|&p| Circle::new(p, 3, color.filled())))
            .map_err(err)?;
        chart
            .draw_series(
                ok.iter()
                    .filter(|c| c.observer_order == *l && !base(c))
                    .map(|c| Cross::new((c.order as f64, c.score), 6, color.stroke_width(2))),
            )
            .map_err(err)?;
    }
    let w = &d.candidates[d.chosen];
    chart
        .draw_series(std::iter::once(Circle::new(
            (w.order as f64, w.score),
            10,
            RED.stroke_width(3),
        )))
        .map_err(err)?;
    chart
        .configure_series_labels()
        .position(SeriesLabelPosition::LowerRight)
        .background_style(WHITE.mix(0.85))
        .border_style(BLACK)
        .label_font(("sans-serif", 15))
        .draw()
        .map_err(err)?;
    Ok(())
}

#[cfg(test)]
mod tests {
    #[test]
    fn decimation_keeps_the_peaks() {
        let t: Vec<f64> = (0..100_000).map(|k| k as f64).collect();
        let mut y = vec![0.0; 100_000];
        y[77_777] = 5.0;
        y[12_345] = -3.0;
        let d = super::decimate(&t, &y, 1000);
        assert!(d.len() <= 2000);
        assert!(d.contains(&(77_777.0, 5.0)) && d.contains(&(12_345.0, -3.0)));
    }
}
