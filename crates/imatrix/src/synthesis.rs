//! Synthesis of the detection equations.
//!
//! Notation of `method.md` sections 2 and 3: `Y_0`, `Y_k = C A^(k-1) B` the Markov
//! parameters, `Y_k^j` their column `j`, `O` the `pq x n` observability matrix with block
//! rows `C A^a`, `a = 0..p-1`.
//!
//! For each actuator `i`, the interaction system (Eq. 9-10)
//!
//! $$CM_i\,[O,\ T_j\ (j \ne i)] = -[C A^p,\ C\mathcal{C}_j\ (j \ne i)]$$
//!
//! with, per other actuator `j`, `m_u` columns (`m_u = p - 1` for displacement output,
//! `m_u = p` for acceleration output): column `b` of `T_j` has block row `a` equal to
//! `Y_(a-b)^j` for `a >= b` (with `Y_0 = 0` in the displacement variant, Eq. 6; `Y_0 = D`
//! in the acceleration variant, Eq. 25) and zero above; column `b` of `C C_j` is
//! `Y_(p-b)^j`. It is solved for the minimum-norm `CM_i` (SVD pseudo-inverse with a relative
//! cut-off). `N_i` is the unit projection of `Y_s^i` onto the orthogonal complement of the
//! other actuators' `Y_s^j` (Eq. 14), `s = 1` (`C B`) for displacement and `s = 0` (`D`) for
//! acceleration output. The coefficients follow Eq. 21-22 (Eq. 28 for acceleration):
//! `[a_p .. a_1, a_0] = [N_i' CM_i, N_i']`, `[b_p .. b_1] = -N_i'(C C_i + CM_i T_i)` (the last
//! of these is `-N_i' C B_i` in the displacement variant), and `b_0 = -N_i' D_i` (zero for
//! displacement output).
//!
//! The existence condition (Eq. 12 and its acceleration analogue) is that the interaction
//! system has at least as many unknowns per row as equations: `p q >= n + (r - 1) m_u`, i.e.
//! `p (q - r + 1) >= n - r + 1` (displacement) or `p (q - r + 1) >= n` (acceleration).

use crate::equations::{ActuatorEquation, Diagnostics, Equations};
use crate::SynthesisError;
use faer::Mat;
use lti::StateSpace;
use rayon::prelude::*;
use serde::{Deserialize, Serialize};

/// Which detection equations to build.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Variant {
    /// Displacement or velocity output, `D = 0` (Eq. 2-22).
    Displacement,
    /// Acceleration output, `D != 0` (Eq. 25-28).
    Acceleration,
}

impl Variant {
    /// `displacement` or `acceleration`.
    pub fn name(self) -> &'static str {
        match self {
            Variant::Displacement => "displacement",
            Variant::Acceleration => "acceleration",
        }
    }

    /// Columns per other actuator in the interaction system.
    fn input_columns(self, p: usize) -> usize {
        match self {
            Variant::Displacement => p.saturating_sub(1),
            Variant::Acceleration => p,
        }
    }
}

/// Settings of [`synthesize`].
#[derive(Debug, Clone, PartialEq)]
pub struct SynthesisParams {
    /// Horizon `p`; `None` picks the smallest that satisfies the existence condition.
    pub horizon: Option<usize>,
    /// Variant; `None` picks [`Variant::Acceleration`] when `D` is numerically nonzero
    /// (see `direct_term_tol`) and, with `direct_term_se`, significant; otherwise
    /// [`Variant::Displacement`].
    pub variant: Option<Variant>,
    /// Relative singular-value cut-off of the minimum-norm solve of Eq. 9: singular values
    /// below `rel_tol * s_max` are treated as zero. Default `1e-10`: well above the rounding
    /// level of the system matrix (about `1e-16 * max(pq, m)`), so directions that are zero in
    /// exact arithmetic are not inverted, and well below the information in an identified
    /// model.
    pub rel_tol: f64,
    /// Width of the cut-off, at least 1: the singular values between `rel_tol s_max / taper`
    /// and `rel_tol s_max taper` are inverted with a weight that rises smoothly from 0 to 1
    /// (a cubic smoothstep in `log s`, 1/2 at the cut-off), those below weighted 0 and those
    /// above 1 ([`cutoff_weight`]). Default 1: the hard cut of the paper's pseudo-inverse.
    /// The drift tracking synthesizes its family of detectors with the file's taper: with a
    /// hard cut a singular value that crosses it as the scale moves makes them jump, and 4
    /// smooths them (method.md, "The cut-off's taper", with what it fixed and broke).
    pub taper: f64,
    /// `D` counts as numerically zero when `||D||_F <= direct_term_tol * (||D||_F + ||C B||_F)`.
    /// Default `1e-8`.
    pub direct_term_tol: f64,
    /// An actuator is isolable when the part of its `C B_i` (or `D_i`) orthogonal to the other
    /// actuators' is larger than `isolation_tol` times the whole. Default `1e-8`.
    pub isolation_tol: f64,
    /// Standard errors of the model's `D` entries (`q` rows of `r`), as identification
    /// estimates them (`okid::Diagnostics::direct_term_se`). With them the automatic variant
    /// also needs `D` to stand out of its uncertainty: some entry above
    /// [`DIRECT_TERM_Z`] standard errors. Noise in the `D` of a displacement record then
    /// does not choose the acceleration variant. Default `None` (exact models).
    pub direct_term_se: Option<Vec<Vec<f64>>>,
    /// Solve the actuators' systems in parallel (rayon). Default `true`.
    pub parallel: bool,
    /// Largest interaction system (`pq x m` entries, Eq. 9) built; a horizon that needs more
    /// is refused before anything is allocated. Default [`MAX_SYSTEM_ENTRIES`].
    pub max_system_entries: usize,
}

/// The weight of singular value `s` in the solve of Eq. 9 with cut-off `cutoff` and taper
/// `taper` ([`SynthesisParams::taper`]): 0 at or below `cutoff / taper`, 1 at or above
/// `cutoff * taper`, `t^2 (3 - 2 t)` between with `t` the position of `log s` in that
/// interval (1/2 at the cut-off, continuous with its slope). With `taper = 1`, the hard cut:
/// 1 above the cut-off, 0 at or below it.
pub fn cutoff_weight(s: f64, cutoff: f64, taper: f64) -> f64 {
    if s.is_nan() || s <= 0.0 {
        return 0.0;
    }
    if taper <= 1.0 {
        return if s > cutoff { 1.0 } else { 0.0 };
    }
    let (lo, hi) = (cutoff / taper, cutoff * taper);
    if s <= lo {
        0.0
    } else if s >= hi {
        1.0
    } else {
        let t = (s / lo).ln() / (hi / lo).ln();
        t * t * (3.0 - 2.0 * t)
    }
}

/// What is wrong with a taper ([`SynthesisParams::taper`]), if anything: it must be a finite
/// number of at least 1.
pub fn taper_problem(taper: f64) -> Option<String> {
    (!(taper.is_finite() && taper >= 1.0)).then(|| {
        format!("taper = {taper}: the width of the Eq. 9 cut-off is a number of at least 1 (1: the hard cut)")
    })
}

/// The default limit on the entries of one actuator's interaction system: `2^25` (256 MiB
/// of `f64`; with its SVD about a gigabyte per actuator solved at once, and minutes of work).
pub const MAX_SYSTEM_ENTRIES: usize = 1 << 25;

/// Entries `pq x (n + (r - 1) m_u)` of the interaction system at horizon `p`, `None` on
/// overflow.
fn system_entries(n: usize, r: usize, q: usize, p: usize, variant: Variant) -> Option<usize> {
    let m = variant
        .input_columns(p)
        .checked_mul(r - 1)?
        .checked_add(n)?;
    p.checked_mul(q)?.checked_mul(m)
}

impl Default for SynthesisParams {
    fn default() -> Self {
        Self {
            horizon: None,
            variant: None,
            rel_tol: 1e-10,
            taper: 1.0,
            direct_term_tol: 1e-8,
            isolation_tol: 1e-8,
            direct_term_se: None,
            parallel: true,
            max_system_entries: MAX_SYSTEM_ENTRIES,
        }
    }
}

/// The smallest horizon `p >= 1` that satisfies the existence condition: Eq. 12,
/// `p (q - r + 1) >= n - r + 1`, for displacement output, `p (q - r + 1) >= n` for
/// acceleration output.
pub fn minimal_horizon(
    n: usize,
    r: usize,
    q: usize,
    variant: Variant,
) -> Result<usize, SynthesisError> {
    if q < r || r == 0 {
        return Err(SynthesisError::TooFewOutputs { q, r });
    }
    let need = match variant {
        Variant::Displacement => (n + 1).saturating_sub(r),
        Variant::Acceleration => n,
    };
    Ok(need.div_ceil(q - r + 1).max(1))
}

fn frobenius(m: &Mat<f64>) -> f64 {
    m.norm_l2()
}

/// How many standard errors an entry of `D` must reach for the automatic variant to take it
/// as nonzero: 5 (a two-sided normal tail of 6e-7, so that even many entries of a zero `D`
/// stay below it by chance).
pub const DIRECT_TERM_Z: f64 = 5.0;

/// The largest `|D_cj| / se_cj` (`NaN`-free: an entry with zero standard error counts when
/// `D_cj` is nonzero).
pub fn direct_term_z(d: &Mat<f64>, se: &[Vec<f64>]) -> f64 {
    let mut z = 0.0f64;
    for (c, row) in se.iter().enumerate().take(d.nrows()) {
        for (j, &e) in row.iter().enumerate().take(d.ncols()) {
            let v = d[(c, j)].abs();
            let t = if e > 0.0 {
                v / e
            } else if v > 0.0 {
                f64::INFINITY
            } else {
                0.0
            };
            z = z.max(t);
        }
    }
    z
}

fn pick_variant(model: &StateSpace, params: &SynthesisParams) -> Variant {
    if let Some(v) = params.variant {
        return v;
    }
    let d = frobenius(model.d());
    let cb = frobenius(&(model.c() * model.b()));
    let numerically_nonzero = d > params.direct_term_tol * (d + cb);
    let significant = params
        .direct_term_se
        .as_ref()
        .is_none_or(|se| direct_term_z(model.d(), se) > DIRECT_TERM_Z);
    if numerically_nonzero && significant {
        Variant::Acceleration
    } else {
        Variant::Displacement
    }
}

/// Builds the detection equation of every actuator of `model` (Eq. 9-22, or Eq. 25-28 for
/// acceleration output).
///
/// Errors: fewer outputs than inputs, a horizon below the existence condition, an actuator
/// whose direct influence lies in the span of the others'.
pub fn synthesize(
    model: &StateSpace,
    params: &SynthesisParams,
) -> Result<Equations, SynthesisError> {
    let (n, r, q) = (model.n(), model.r(), model.q());
    if !(params.rel_tol.is_finite() && (0.0..1.0).contains(&params.rel_tol)) {
        return Err(SynthesisError::BadParameter(format!(
            "rel_tol = {} must be in [0, 1)",
            params.rel_tol
        )));
    }
    if let Some(problem) = taper_problem(params.taper) {
        return Err(SynthesisError::BadParameter(problem));
    }
    let dt = model.dt();
    if !(crate::equations::MIN_DT..=crate::equations::MAX_DT).contains(&dt) {
        return Err(SynthesisError::BadParameter(format!(
            "the model's sample time {dt} s is outside {:e}..={:e} s, the range a detector may have",
            crate::equations::MIN_DT,
            crate::equations::MAX_DT
        )));
    }
    let variant = pick_variant(model, params);
    let minimal = minimal_horizon(n, r, q, variant)?;
    let p = params.horizon.unwrap_or(minimal);
    if p < minimal {
        return Err(SynthesisError::InfeasibleHorizon {
            p,
            minimal,
            n,
            q,
            r,
            variant: variant.name(),
            condition: match variant {
                Variant::Displacement => "p (q - r + 1) >= n - r + 1, Eq. 12",
                Variant::Acceleration => "p (q - r + 1) >= n",
            },
        });
    }
    let fits = |p: usize| {
        system_entries(n, r, q, p, variant).is_some_and(|e| e <= params.max_system_entries)
    };
    if !fits(p) {
        // The largest horizon that fits (the entries grow with p).
        let largest = lti::search::largest_holding(minimal, p, fits);
        return Err(SynthesisError::TooLarge {
            p,
            entries: system_entries(n, r, q, p, variant),
            limit: params.max_system_entries,
            largest,
        });
    }

    // Markov parameters Y_0 .. Y_p, with Y_0 = 0 in the displacement variant.
    let mut markov = model.markov(p + 1);
    let ignored_d = match variant {
        Variant::Displacement => {
            let norm = frobenius(&markov[0]);
            markov[0] = Mat::zeros(q, r);
            norm
        }
        Variant::Acceleration => 0.0,
    };

    // O (pq x n) and C A^p, one product by A per block row.
    let mut obs = Mat::<f64>::zeros(p * q, n);
    let mut cak = model.c().clone();
    for a in 0..p {
        obs.submatrix_mut(a * q, 0, q, n).copy_from(&cak);
        cak = &cak * model.a();
    }
    let cap = cak;

    let shared = Shared {
        model,
        variant,
        p,
        markov: &markov,
        obs: &obs,
        cap: &cap,
        params,
    };
    let solve = |i: usize| shared.actuator(i);
    let results: Vec<Result<ActuatorEquation, SynthesisError>> = if params.parallel {
        (0..r).into_par_iter().map(solve).collect()
    } else {
        (0..r).map(solve).collect()
    };
    // The first failing actuator in input order, whatever the thread schedule.
    let mut actuators = results.into_iter().collect::<Result<Vec<_>, _>>()?;
    if ignored_d > 0.0 {
        for a in &mut actuators {
            a.diagnostics.ignored_direct_term = ignored_d;
        }
    }
    Ok(Equations {
        dt: model.dt(),
        variant,
        horizon: p,
        states: n,
        inputs: model.inputs().to_vec(),
        outputs: model.outputs().to_vec(),
        rel_tol: params.rel_tol,
        taper: params.taper,
        actuators,
    })
}

/// Singular values of the other actuators' `Y_s^j` below this fraction of the largest are
/// taken as zero when their span is projected out of `Y_s^i` (Eq. 14): the columns are
/// measured gains, so directions `1e-12` below the largest are rounding, not influence.
const SPAN_REL_TOL: f64 = 1e-12;

struct Shared<'a> {
    model: &'a StateSpace,
    variant: Variant,
    p: usize,
    markov: &'a [Mat<f64>],
    obs: &'a Mat<f64>,
    cap: &'a Mat<f64>,
    params: &'a SynthesisParams,
}

/// The minimum-norm solution of Eq. 9 and how well it holds.
struct Eq9 {
    /// `CM_i` (`q x pq`).
    cm: Mat<f64>,
    singular_values: Vec<f64>,
    rank: usize,
    cutoff: f64,
    /// `||CM_i G - R||_F / ||R||_F`.
    residual: f64,
}

impl Shared<'_> {
    /// Column `j` of `Y_k`.
    fn y(&self, k: usize, j: usize) -> faer::ColRef<'_, f64> {
        self.markov[k].col(j)
    }

    /// `N_i' Y_k^i` for a row vector `x` (`q` entries).
    fn along(&self, x: &[f64], k: usize, i: usize) -> f64 {
        let y = self.y(k, i);
        x.iter().enumerate().map(|(row, v)| v * y[row]).sum()
    }

    /// The equation of actuator `i`: the interaction system (Eq. 9-10), its minimum-norm
    /// solution, the isolating direction `N_i` (Eq. 14) and the coefficients (Eq. 21-22 or
    /// Eq. 28).
    fn actuator(&self, i: usize) -> Result<ActuatorEquation, SynthesisError> {
        let name = &self.model.inputs()[i];
        let (g, rhs) = self.interaction_system(i);
        let (unknowns, equations) = (g.nrows(), g.ncols());
        let eq9 = solve_eq9(g, rhs, self.params.rel_tol, self.params.taper).ok_or_else(|| {
            SynthesisError::Svd {
                name: name.clone(),
                rows: unknowns,
                cols: equations,
            }
        })?;
        let (nvec, gain) = self.isolating_direction(i)?;
        let (a, b) = self.coefficients(i, &nvec, &eq9.cm);
        let s_idx = match self.variant {
            Variant::Displacement => 1,
            Variant::Acceleration => 0,
        };
        let own = self.y(s_idx, i).norm_l2();
        let a_norm = a.iter().flatten().map(|v| v * v).sum::<f64>().sqrt();
        let noise_gain = a_norm * own / gain;
        Ok(ActuatorEquation {
            name: name.clone(),
            n: nvec,
            a,
            b,
            diagnostics: Diagnostics {
                eq9_residual: eq9.residual,
                rank: eq9.rank,
                unknowns,
                equations,
                cutoff: eq9.cutoff,
                singular_values: eq9.singular_values,
                gain,
                ignored_direct_term: 0.0,
                noise_gain,
            },
        })
    }

    /// Eq. 9-10: `G = [O, T_j (j != i)]` (`pq x m`) and `R = -[C A^p, C C_j (j != i)]`
    /// (`q x m`), `m = n + (r - 1) m_u`, so that `CM_i G = R`.
    fn interaction_system(&self, i: usize) -> (Mat<f64>, Mat<f64>) {
        let (n, r, q, p) = (self.model.n(), self.model.r(), self.model.q(), self.p);
        let mu = self.variant.input_columns(p);
        let m = n + (r - 1) * mu;
        let mut g = Mat::<f64>::zeros(p * q, m);
        let mut rhs = Mat::<f64>::zeros(q, m);
        g.submatrix_mut(0, 0, p * q, n).copy_from(self.obs);
        for col in 0..n {
            for row in 0..q {
                rhs[(row, col)] = -self.cap[(row, col)];
            }
        }
        let mut col = n;
        for j in (0..r).filter(|&j| j != i) {
            for b in 0..mu {
                // Column b of T_j: block row a is Y_(a-b)^j for a >= b (Eq. 6 / Eq. 25).
                for a in b..p {
                    let yk = self.y(a - b, j);
                    for row in 0..q {
                        g[(a * q + row, col)] = yk[row];
                    }
                }
                // Column b of C C_j: Y_(p-b)^j.
                let yk = self.y(p - b, j);
                for row in 0..q {
                    rhs[(row, col)] = -yk[row];
                }
                col += 1;
            }
        }
        (g, rhs)
    }

    /// Eq. 14: `N_i`, the unit projection of `Y_s^i` onto the orthogonal complement of the
    /// other actuators' `Y_s^j` (`s = 1`, `C B`, for displacement output; `s = 0`, `D`, for
    /// acceleration output), and the gain `|N_i' Y_s^i|`.
    fn isolating_direction(&self, i: usize) -> Result<(Vec<f64>, f64), SynthesisError> {
        let (r, q) = (self.model.r(), self.model.q());
        let name = &self.model.inputs()[i];
        let (s_idx, what) = match self.variant {
            Variant::Displacement => (1, "C B_i"),
            Variant::Acceleration => (0, "D_i"),
        };
        let own: Vec<f64> = (0..q).map(|row| self.y(s_idx, i)[row]).collect();
        let own_norm = own.iter().map(|v| v * v).sum::<f64>().sqrt();
        let mut nvec = own.clone();
        if r > 1 {
            let others = Mat::from_fn(q, r - 1, |row, c| {
                let j = if c < i { c } else { c + 1 };
                self.y(s_idx, j)[row]
            });
            let osvd = others.thin_svd().map_err(|_| SynthesisError::Svd {
                name: name.clone(),
                rows: q,
                cols: r - 1,
            })?;
            let os = osvd.S();
            let omax = if os.dim() > 0 { os[0] } else { 0.0 };
            let ou = osvd.U();
            for k in 0..os.dim() {
                if os[k] > SPAN_REL_TOL * omax && os[k] > 0.0 {
                    let proj: f64 = (0..q).map(|row| ou[(row, k)] * own[row]).sum();
                    for (row, nv) in nvec.iter_mut().enumerate() {
                        *nv -= proj * ou[(row, k)];
                    }
                }
            }
        }
        let n_norm = nvec.iter().map(|v| v * v).sum::<f64>().sqrt();
        let ratio = if own_norm > 0.0 {
            n_norm / own_norm
        } else {
            0.0
        };
        if !(own_norm > 0.0 && ratio > self.params.isolation_tol) {
            return Err(SynthesisError::NotIsolable {
                name: name.clone(),
                what,
                ratio,
            });
        }
        for v in &mut nvec {
            *v /= n_norm;
        }
        let gain = nvec.iter().zip(&own).map(|(a, b)| a * b).sum::<f64>().abs();
        Ok((nvec, gain))
    }

    /// Eq. 21-22 (Eq. 28 for acceleration output): `a_0 = N_i'`, `a_(p-m)` = block `m` of
    /// `N_i' CM_i`; `b_(p-b) = -(N_i' Y_(p-b)^i + sum_(a >= b) (N_i' CM_i)_a Y_(a-b)^i)` for
    /// `b = 0..p-1` (with `Y_0 = 0`, the last is `-N_i' C B_i`, as Eq. 22 has it), and
    /// `b_0 = -N_i' D_i`.
    fn coefficients(&self, i: usize, nvec: &[f64], cm: &Mat<f64>) -> (Vec<Vec<f64>>, Vec<f64>) {
        let (q, p) = (self.model.q(), self.p);
        let ncm: Vec<f64> = (0..p * q)
            .map(|c| (0..q).map(|row| nvec[row] * cm[(row, c)]).sum())
            .collect();
        let mut a = vec![vec![0.0; q]; p + 1];
        a[0] = nvec.to_vec();
        for blk in 0..p {
            a[p - blk].copy_from_slice(&ncm[blk * q..(blk + 1) * q]);
        }
        let mut b = vec![0.0; p + 1];
        for col in 0..p {
            let mut v = self.along(nvec, p - col, i);
            for blk in col..p {
                v += self.along(&ncm[blk * q..(blk + 1) * q], blk - col, i);
            }
            b[p - col] = -v;
        }
        b[0] = -self.along(nvec, 0, i);
        (a, b)
    }
}

/// Eq. 9 solved for the minimum-norm `CM_i = R G^+`, each singular value `s_k` inverted with
/// its weight [`cutoff_weight`] about `rel_tol * s_max` (with `taper = 1`, those at or below
/// it treated as zero): `CM_i = sum_k w_k / s_k (R v_k) u_k'`, from the SVD of `G` without
/// its singular vectors formed ([`crate::min_norm`]: the rotations and reflections applied
/// to `R`'s `q` rows: the synthesis of a design search's order-344 candidates, three
/// 1032-square systems, 1.05 -> 0.54 s on `cargo bench -p imatrix -- n=344`), or where that
/// is not possible (a wide `G`, or no convergence) from faer's thin SVD. `None` if that fails
/// too.
///
/// Each column of `G` and `R` is one scalar equation per row of `CM_i`; scaling an
/// equation changes neither the solution set nor its minimum-norm member, and unit columns
/// make the SVD's rounding (and the cut-off) independent of the state basis's and the
/// Markov parameters' scales. The residual is of the equations as posed (unscaled).
fn solve_eq9(mut g: Mat<f64>, mut rhs: Mat<f64>, rel_tol: f64, taper: f64) -> Option<Eq9> {
    let (rows, m, q) = (g.nrows(), g.ncols(), rhs.nrows());
    let rhs_norm = rhs.norm_l2();
    let mut col_norms = vec![1.0; m];
    for (col, cn) in col_norms.iter_mut().enumerate() {
        let norm = g.col(col).norm_l2();
        if norm > 0.0 {
            *cn = norm;
            let inv = 1.0 / norm;
            for row in 0..rows {
                g[(row, col)] *= inv;
            }
            for row in 0..q {
                rhs[(row, col)] *= inv;
            }
        }
    }
    let weight = |v: f64, smax: f64| cutoff_weight(v, rel_tol * smax, taper);
    let (s, cm) = match crate::min_norm::solve(g.as_ref(), rhs.as_ref(), weight) {
        Some(solved) => (solved.singular_values, solved.x),
        None => with_singular_vectors(g.as_ref(), rhs.as_ref(), weight)?,
    };
    let smax = s.first().copied().unwrap_or(0.0);
    let cutoff = rel_tol * smax;
    let rank = s.iter().take_while(|&&v| v > cutoff && v > 0.0).count();
    let mut resid = &(&cm * &g) - &rhs;
    for (col, norm) in col_norms.iter().enumerate() {
        for row in 0..q {
            resid[(row, col)] *= norm;
        }
    }
    let residual = if rhs_norm > 0.0 {
        resid.norm_l2() / rhs_norm
    } else {
        resid.norm_l2()
    };
    Some(Eq9 {
        cm,
        singular_values: s,
        rank,
        cutoff,
        residual,
    })
}

/// The singular values of `g` (descending) and `sum_k w_k / s_k (R v_k) u_k'` from faer's
/// thin SVD, `w_k = weight(s_k, s_max)`. `None` if the SVD fails.
fn with_singular_vectors(
    g: faer::MatRef<'_, f64>,
    rhs: faer::MatRef<'_, f64>,
    weight: impl Fn(f64, f64) -> f64,
) -> Option<(Vec<f64>, Mat<f64>)> {
    let svd = g.thin_svd().ok()?;
    let s: Vec<f64> = (0..svd.S().dim()).map(|k| svd.S()[k]).collect();
    let smax = s.first().copied().unwrap_or(0.0);
    let weights: Vec<f64> = s.iter().map(|&v| weight(v, smax)).collect();
    let kept = weights.iter().take_while(|&&w| w > 0.0).count();
    let (u, v) = (svd.U(), svd.V());
    // (R V_k W_k S_k^-1) U_k'
    let mut rv = rhs * v.subcols(0, kept);
    for k in 0..kept {
        let inv = weights[k] / s[k];
        for row in 0..rhs.nrows() {
            rv[(row, k)] *= inv;
        }
    }
    Some((s, &rv * u.subcols(0, kept).transpose()))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_cutoff_weight_rises_smoothly_through_the_taper() {
        let (c, w) = (1e-6, 4.0);
        assert_eq!(cutoff_weight(c / w, c, w), 0.0);
        assert_eq!(cutoff_weight(0.9 * c / w, c, w), 0.0);
        assert_eq!(cutoff_weight(c * w, c, w), 1.0);
        assert_eq!(cutoff_weight(1.0, c, w), 1.0);
        assert!((cutoff_weight(c, c, w) - 0.5).abs() < 1e-12);
        // A quarter of the way up in log s: t = 1/4, 3 t^2 - 2 t^3 = 5/32.
        assert!((cutoff_weight(c / 2.0, c, w) - 5.0 / 32.0).abs() < 1e-12);
        assert!((cutoff_weight(2.0 * c, c, w) - 27.0 / 32.0).abs() < 1e-12);
        // Monotone, and continuous at both ends.
        let mut last = 0.0;
        for k in 0..=400 {
            let s = c / w * (w * w).powf(k as f64 / 400.0);
            let v = cutoff_weight(s, c, w);
            assert!(v >= last && v - last < 0.02, "{k}: {last} -> {v}");
            last = v;
        }
        // Taper 1: the hard cut; zero and negative values weigh nothing.
        assert_eq!(cutoff_weight(c * 1.0001, c, 1.0), 1.0);
        assert_eq!(cutoff_weight(c, c, 1.0), 0.0);
        assert_eq!(cutoff_weight(0.0, c, w), 0.0);
        assert_eq!(cutoff_weight(f64::NAN, c, w), 0.0);
    }

    /// `G` with singular values `1, 0.5, x` (random orthogonal factors) and a random `R`.
    fn system(x: f64) -> (Mat<f64>, Mat<f64>) {
        let q1 = Mat::from_fn(5, 3, |i, j| ((i * 7 + j * 3) as f64).sin())
            .qr()
            .compute_thin_Q();
        let q2 = Mat::from_fn(3, 3, |i, j| ((i * 5 + j * 11 + 1) as f64).cos())
            .qr()
            .compute_thin_Q();
        let sv = [1.0, 0.5, x];
        let g = Mat::from_fn(5, 3, |i, j| {
            (0..3).map(|k| q1[(i, k)] * sv[k] * q2[(j, k)]).sum()
        });
        let rhs = Mat::from_fn(2, 3, |i, j| ((i + 2 * j) as f64 * 0.7).sin() + 0.3);
        (g, rhs)
    }

    #[test]
    fn tapered_the_solution_is_continuous_where_a_singular_value_crosses_the_cutoff() {
        // The unit-column scaling moves the singular values a little: x sweeps well through
        // the cut-off (1e-3 of the largest) either way.
        let cm = |x: f64, taper: f64| solve_eq9(system(x).0, system(x).1, 1e-3, taper).unwrap();
        // The largest change of the solution, relative to it, over one step of x by `ratio`
        // from 1e-4 to 1e-2.
        let step = |taper: f64, ratio: f64| {
            let n = (100.0f64.ln() / ratio.ln()).ceil() as i32;
            (0..n)
                .map(|k| {
                    let x = 1e-4 * ratio.powi(k);
                    let (a, b) = (cm(x, taper), cm(x * ratio, taper));
                    (&a.cm - &b.cm).norm_l2() / a.cm.norm_l2().max(b.cm.norm_l2())
                })
                .fold(0.0, f64::max)
        };
        // Hard: a jump of about the whole solution, however fine the steps (its term
        // `(R v) u' / x` is most of it just above the cut-off, then gone); tapered: the change
        // shrinks with the step (about 0.29 for 2% steps, 0.07 for 0.5%).
        for ratio in [1.02, 1.005] {
            assert!(step(1.0, ratio) > 0.9, "{ratio}: {}", step(1.0, ratio));
        }
        let (coarse, fine) = (step(4.0, 1.02), step(4.0, 1.005));
        assert!(coarse < 0.4 && fine < 0.3 * coarse, "{coarse} {fine}");
        // Far from the cut-off both agree: the pseudo-inverse.
        for x in [1e-6, 0.1] {
            let (a, b) = (cm(x, 1.0), cm(x, 4.0));
            assert!((&a.cm - &b.cm).norm_l2() <= 1e-12 * a.cm.norm_l2(), "{x}");
        }
    }

    #[test]
    fn tapered_equations_are_the_pseudo_inverses_where_no_singular_value_is_in_the_taper() {
        // The Section III system: its singular values fall from the model's to the rounding
        // level. The truss's exact model (two sensors) has some within the taper.
        for (model, inside) in [
            (
                testbeds::smd::model(testbeds::smd::Output::Displacement),
                false,
            ),
            (
                testbeds::truss::model(&testbeds::truss::fe_model(), &[0, 3]),
                true,
            ),
        ] {
            let eq = |taper: f64| {
                synthesize(
                    &model,
                    &SynthesisParams {
                        taper,
                        ..Default::default()
                    },
                )
                .unwrap()
            };
            let (hard, tapered) = (eq(1.0), eq(4.0));
            assert_eq!((hard.taper, tapered.taper), (1.0, 4.0));
            let mut differ = false;
            for (h, t) in hard.actuators.iter().zip(&tapered.actuators) {
                let d = &h.diagnostics;
                let within = d
                    .singular_values
                    .iter()
                    .any(|&v| v > d.cutoff / 4.0 && v < 4.0 * d.cutoff);
                let norm = h.a.iter().flatten().map(|v| v * v).sum::<f64>().sqrt();
                let same =
                    h.a.iter()
                        .flatten()
                        .zip(t.a.iter().flatten())
                        .all(|(x, y)| (x - y).abs() <= 1e-12 * norm);
                assert_eq!(same, !within, "{}", h.name);
                differ |= !same;
                assert_eq!(d.rank, t.diagnostics.rank);
            }
            assert_eq!(differ, inside);
        }
    }

    #[test]
    fn minimal_horizon_matches_the_paper() {
        // Section III: n = 6, q = r = 3, p >= 4.
        assert_eq!(minimal_horizon(6, 3, 3, Variant::Displacement), Ok(4));
        // Acceleration: p (q - r + 1) >= n, so p >= 6.
        assert_eq!(minimal_horizon(6, 3, 3, Variant::Acceleration), Ok(6));
        // The truss: n = 160, q = r = 2.
        assert_eq!(minimal_horizon(160, 2, 2, Variant::Acceleration), Ok(160));
        assert_eq!(minimal_horizon(160, 2, 2, Variant::Displacement), Ok(159));
        assert_eq!(minimal_horizon(10, 2, 4, Variant::Acceleration), Ok(4));
        assert!(matches!(
            minimal_horizon(4, 3, 2, Variant::Displacement),
            Err(SynthesisError::TooFewOutputs { q: 2, r: 3 })
        ));
    }
}
