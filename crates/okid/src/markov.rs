//! Observer, system and observer-gain Markov parameters.

use crate::solve::prediction_errors;
use crate::{Diagnostics, Fit, IoRecord};
use faer::Mat;
use lti::kernel::dot;

/// The result of [`crate::identify`]: the observer Markov parameters, and from them the
/// system and observer-gain Markov parameters on demand.
#[derive(Debug, Clone)]
pub struct Markov {
    d: Mat<f64>,
    ybar1: Vec<Mat<f64>>,
    ybar2: Vec<Mat<f64>>,
    /// How the fit went.
    pub diagnostics: Diagnostics,
    /// Where its time went: `okid gram` (the Gram matrix of the regressors), `okid solve`
    /// (its factorization, condition estimate and solve) and `okid markov` (the prediction
    /// errors and their whiteness, and beside them the system Markov parameters
    /// [`crate::identify_and_system`] is asked for); not part of the result, so not
    /// compared.
    pub timings: lti::timing::Timings,
}

impl Markov {
    pub(crate) fn from_fit(
        fit: Fit,
        r: usize,
        q: usize,
        l: usize,
        lags: usize,
        records: &[IoRecord<'_>],
        system: usize,
    ) -> (Self, Vec<Mat<f64>>) {
        let start = std::time::Instant::now();
        // The first `system` system Markov parameters beside the prediction errors.
        let (errors, ys) = rayon::join(
            || prediction_errors(records, &fit, r, q, l),
            || system_markov(&fit.d, &fit.ybar1, &fit.ybar2, system),
        );
        let mut prediction_error = Vec::with_capacity(q);
        let mut whiteness_max = Vec::with_capacity(q);
        let mut whiteness_outside = Vec::with_capacity(q);
        let mut direct_term_se = Mat::<f64>::zeros(q, r);
        for c in 0..q {
            let (mut ee, mut yy, mut count) = (0.0, 0.0, 0usize);
            for (rec, e) in records.iter().zip(&errors) {
                let n = rec.outputs[0].len();
                ee += dot(&e[c], &e[c]);
                yy += dot(&rec.outputs[c][l..n], &rec.outputs[c][l..n]);
                count += e[c].len();
            }
            prediction_error.push(if yy > 0.0 { (ee / yy).sqrt() } else { 0.0 });
            // Residual variance with the fitted unknowns' degrees of freedom taken out.
            let sigma2 = ee / (count.saturating_sub(fit.rank)).max(1) as f64;
            for j in 0..r {
                direct_term_se[(c, j)] = (sigma2 * fit.d_variance[j]).sqrt();
            }
            let bound = 1.96 / (count as f64).sqrt();
            let (mut worst, mut outside) = (0.0f64, 0usize);
            let lags = lags.min(count.saturating_sub(1));
            for tau in 1..=lags {
                let mut acc = 0.0;
                for e in &errors {
                    let e = &e[c];
                    if e.len() > tau {
                        acc += dot(&e[tau..], &e[..e.len() - tau]);
                    }
                }
                let rho = if ee > 0.0 { acc / ee } else { 0.0 };
                worst = worst.max(rho.abs());
                outside += usize::from(rho.abs() > bound);
            }
            whiteness_max.push(worst);
            whiteness_outside.push(if lags > 0 {
                outside as f64 / lags as f64
            } else {
                0.0
            });
        }
        let diagnostics = Diagnostics {
            observer_order: l,
            equations: fit.equations,
            unknowns: r + l * (r + q),
            solver: fit.solver,
            gram_condition: fit.gram_condition,
            rank: fit.rank,
            prediction_error,
            whiteness_max,
            whiteness_outside,
            direct_term_se,
        };
        let mut timings = fit.timings;
        timings.add("okid markov", start.elapsed().as_secs_f64(), 1);
        let markov = Self {
            timings,
            d: fit.d,
            ybar1: fit.ybar1,
            ybar2: fit.ybar2,
            diagnostics,
        };
        (markov, ys)
    }

    /// Observer order `l`.
    pub fn observer_order(&self) -> usize {
        self.ybar1.len()
    }

    /// The identified direct term `D = Y_0` (`q x r`).
    pub fn d(&self) -> &Mat<f64> {
        &self.d
    }

    /// Observer Markov parameters `Ybar1_j = C Abar^(j-1) (B + G D)` (`q x r`), `j = 1..l`.
    pub fn observer_input(&self) -> &[Mat<f64>] {
        &self.ybar1
    }

    /// Observer Markov parameters `Ybar2_j = -C Abar^(j-1) G` (`q x q`), `j = 1..l`.
    pub fn observer_output(&self) -> &[Mat<f64>] {
        &self.ybar2
    }

    /// System Markov parameters `Y_0 = D, Y_k = C A^(k-1) B`, `k = 0..count` (exclusive), by
    /// `Y_k = Ybar1_k + sum_{i=1..k} Ybar2_i Y_(k-i)` (terms with an index past `l` vanish).
    pub fn system(&self, count: usize) -> Vec<Mat<f64>> {
        system_markov(&self.d, &self.ybar1, &self.ybar2, count)
    }

    /// Observer-gain Markov parameters `Yo_k = C A^(k-1) G` (`q x q`), `k = 1..=count`, by
    /// `Yo_1 = -Ybar2_1`, `Yo_k = -Ybar2_k + sum_{i=1..k-1} Ybar2_i Yo_(k-i)`.
    pub fn observer_gain(&self, count: usize) -> Vec<Mat<f64>> {
        let l = self.observer_order();
        let q = self.d.nrows();
        let mut yo: Vec<Mat<f64>> = Vec::with_capacity(count);
        for k in 1..=count {
            let mut v = if k <= l {
                -&self.ybar2[k - 1]
            } else {
                Mat::zeros(q, q)
            };
            for i in 1..k.min(l + 1) {
                v += &self.ybar2[i - 1] * &yo[k - i - 1];
            }
            yo.push(v);
        }
        yo
    }
}

/// [`Markov::system`] from the direct term and the observer Markov parameters.
fn system_markov(
    d: &Mat<f64>,
    ybar1: &[Mat<f64>],
    ybar2: &[Mat<f64>],
    count: usize,
) -> Vec<Mat<f64>> {
    let l = ybar1.len();
    let (q, r) = (d.nrows(), d.ncols());
    // Row-major copies: the recursion is `count l` products of small blocks, whose cost is
    // the per-product overhead of a matrix type rather than the arithmetic.
    let flat = |m: &Mat<f64>| -> Vec<f64> {
        (0..m.nrows())
            .flat_map(|a| (0..m.ncols()).map(move |b| m[(a, b)]))
            .collect()
    };
    let ybar2: Vec<Vec<f64>> = ybar2.iter().map(flat).collect();
    let mut y: Vec<Vec<f64>> = Vec::with_capacity(count);
    for k in 0..count {
        let mut yk = if k == 0 {
            flat(d)
        } else if k <= l {
            flat(&ybar1[k - 1])
        } else {
            vec![0.0; q * r]
        };
        if k > 0 {
            for i in 1..=k.min(l) {
                let (g, prev) = (&ybar2[i - 1], &y[k - i]);
                for a in 0..q {
                    for c in 0..q {
                        let gac = g[a * q + c];
                        for b in 0..r {
                            yk[a * r + b] += gac * prev[c * r + b];
                        }
                    }
                }
            }
        }
        y.push(yk);
    }
    y.iter()
        .map(|v| Mat::from_fn(q, r, |a, b| v[a * r + b]))
        .collect()
}
