//! The structure at another frequency scale (method.md section 9).
//!
//! If every stiffness scales by `s^2` and the damping ratios stay, the continuous model
//! `(A_c, B_c, C, D)` becomes `(s A_c, s B_c, C, D)` for acceleration outputs: the force to
//! acceleration transfer function obeys `G_s(p) = G(p / s)`. Displacement outputs scale by
//! `s^-2` more and velocity outputs by `s^-1` (their `C` and `D`).
//!
//! From a discrete model sampled with a zero-order hold, `A = exp(A_c dt)` and
//! `B = A_c^-1 (A - I) B_c`, so the drifted model is
//!
//! $$A_s = A^s, \qquad B_s = (A_s - I)(A - I)^{-1} B$$
//!
//! (every factor a function of `A`, so they commute), which this module evaluates in modal
//! coordinates: `A = V diag(lambda) V^-1`, `lambda -> lambda^s` on the principal branch and
//! `B`'s modal rows scaled by `(lambda^s - 1) / (lambda - 1)` (`s` at `lambda = 1`). A pole
//! on the negative real axis has no continuous equivalent: the model is refused.
use crate::{ModelError, StateSpace};
use faer::linalg::solvers::Solve;
use faer::{c64, Mat};
use thiserror::Error;

/// What the outputs of a model measure: each scales differently with the frequencies.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum OutputKind {
    /// Accelerations (`C`, `D` unchanged).
    #[default]
    Acceleration,
    /// Velocities (`C`, `D` scaled by `1 / s`).
    Velocity,
    /// Displacements (`C`, `D` scaled by `1 / s^2`).
    Displacement,
}

impl OutputKind {
    /// The factor on `C` and `D` at scale `s`.
    pub fn output_factor(self, s: f64) -> f64 {
        match self {
            Self::Acceleration => 1.0,
            Self::Velocity => 1.0 / s,
            Self::Displacement => 1.0 / (s * s),
        }
    }
}

/// Why a model has no drifted counterpart.
#[derive(Debug, Error, Clone, PartialEq)]
#[non_exhaustive]
pub enum DriftError {
    /// The scale is not a positive number.
    #[error("frequency scale {0} is not a positive number")]
    Scale(f64),
    /// A pole on the negative real axis (or at the origin): no continuous model has it.
    #[error(
        "the model has a pole at z = {re:.6} (on the negative real axis or at 0): no continuous \
         model samples to it, so it has no frequency-scaled counterpart; identify the model at \
         another order or from a record resampled nearer its modes, or keep such poles fixed \
         (NegativePoles::Keep)"
    )]
    NegativeRealPole {
        /// The pole's real part.
        re: f64,
    },
    /// The eigendecomposition failed or its eigenvectors are (nearly) dependent.
    #[error(
        "the model's state matrix is not diagonalizable to working accuracy (eigenvector \
         condition {condition:.1e}): its modes cannot be scaled one by one"
    )]
    NotDiagonalizable {
        /// `||T|| ||T^-1||` of the real modal basis, or infinity when it is incomplete.
        condition: f64,
    },
    /// The result is not a valid model.
    #[error("the scaled model is invalid: {0}")]
    Model(#[from] ModelError),
}

/// Largest eigenvector condition number accepted.
const MAX_CONDITION: f64 = 1e10;

/// A model in real modal coordinates, computed once and scaled to any `s`
/// ([`ModalForm::scaled`]): what a detector that follows the drift stores.
///
/// `A` is block diagonal: a `2 x 2` block `[[re, im], [-im, re]]` for each complex pair
/// `re +- i im` (`im > 0`), a `1 x 1` block for each real pole; `B`, `C`, `D` in the same
/// coordinates. At scale `s` each block becomes the block of `lambda^s` and `B`'s rows of the
/// block are multiplied by the block of `(lambda^s - 1) / (lambda - 1)` (the blocks multiply
/// as the complex numbers they stand for).
#[derive(Debug, Clone, PartialEq)]
pub struct ModalForm {
    /// Sample time, s.
    pub dt: f64,
    /// Input names.
    pub inputs: Vec<String>,
    /// Output names.
    pub outputs: Vec<String>,
    /// One pole `[re, im]` per block, `im > 0` for a `2 x 2` block, `im = 0` for `1 x 1`.
    pub poles: Vec<[f64; 2]>,
    /// `B` in modal coordinates (`n x r`).
    pub b: Mat<f64>,
    /// `C` in modal coordinates (`q x n`).
    pub c: Mat<f64>,
    /// `D`.
    pub d: Mat<f64>,
    /// What the outputs measure.
    pub measure: OutputKind,
}

/// What [`ModalForm::new`] does with a pole on the negative real axis, which no continuous
/// model samples to.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum NegativePoles {
    /// Refuse the model ([`DriftError::NegativeRealPole`]).
    #[default]
    Refuse,
    /// Keep such a pole where it is at every scale (its `B` rows too): an identified model's
    /// negative real poles fit noise or the sampling, not a mode of the structure.
    Keep,
}

impl ModalForm {
    /// The modal form of `sys`, whose outputs measure `measure`; an error if a pole has no
    /// continuous equivalent or the modes are not separable.
    pub fn new(sys: &StateSpace, measure: OutputKind) -> Result<Self, DriftError> {
        Self::with_policy(sys, measure, NegativePoles::Refuse)
    }

    /// [`ModalForm::new`] with a rule for negative real poles.
    pub fn with_policy(
        sys: &StateSpace,
        measure: OutputKind,
        negative: NegativePoles,
    ) -> Result<Self, DriftError> {
        let eigen = crate::Eigen::of(sys.a().as_ref()).ok_or(DriftError::NotDiagonalizable {
            condition: f64::INFINITY,
        })?;
        Self::with_eigen(sys, measure, negative, &eigen)
    }

    /// [`ModalForm::with_policy`] from the eigendecomposition of `sys`'s `A` already made
    /// (identification's sweep decomposes the chosen order's `A`): the same form as from a
    /// fresh [`crate::Eigen::of`] of it. `eigen` must be of `sys.a()`.
    pub fn with_eigen(
        sys: &StateSpace,
        measure: OutputKind,
        negative: NegativePoles,
        eigen: &crate::Eigen,
    ) -> Result<Self, DriftError> {
        let n = sys.n();
        debug_assert_eq!(eigen.n(), n);
        let (lambda, v) = (&eigen.values, &eigen.vectors);
        // Real basis: [Re v, Im v] per pair (im > 0), the real eigenvector per real pole.
        let mut poles = Vec::new();
        let mut t = Mat::<f64>::zeros(n, n);
        let mut col = 0;
        let scale_a = sys.a().norm_max().max(1e-300);
        for (k, l) in lambda.iter().enumerate() {
            let real = l.im.abs() <= 1e-12 * scale_a.max(l.norm());
            if real {
                if l.re <= 0.0 && (negative == NegativePoles::Refuse || l.re == 0.0) {
                    return Err(DriftError::NegativeRealPole { re: l.re });
                }
                // The eigenvector of a real pole is real up to a phase.
                let (mut big, mut phase) = (0.0, c64::new(1.0, 0.0));
                for i in 0..n {
                    let x = v[(i, k)];
                    if x.norm() > big {
                        big = x.norm();
                        phase = x / x.norm();
                    }
                }
                if col >= n {
                    break;
                }
                for i in 0..n {
                    t[(i, col)] = (v[(i, k)] / phase).re;
                }
                poles.push([l.re, 0.0]);
                col += 1;
            } else if l.im > 0.0 {
                if col + 1 >= n {
                    return Err(DriftError::NotDiagonalizable {
                        condition: f64::INFINITY,
                    });
                }
                for i in 0..n {
                    t[(i, col)] = v[(i, k)].re;
                    t[(i, col + 1)] = v[(i, k)].im;
                }
                poles.push([l.re, l.im]);
                col += 2;
            }
        }
        if col != n {
            return Err(DriftError::NotDiagonalizable {
                condition: f64::INFINITY,
            });
        }
        let t_inv = t.partial_piv_lu().solve(Mat::<f64>::identity(n, n));
        let condition = t.norm_l2() * t_inv.norm_l2();
        if n > 0 && !(condition.is_finite() && condition <= MAX_CONDITION) {
            return Err(DriftError::NotDiagonalizable { condition });
        }
        Ok(Self {
            dt: sys.dt(),
            inputs: sys.inputs().to_vec(),
            outputs: sys.outputs().to_vec(),
            poles,
            b: &t_inv * sys.b(),
            c: sys.c() * &t,
            d: sys.d().clone(),
            measure,
        })
    }

    /// Number of states.
    pub fn states(&self) -> usize {
        self.b.nrows()
    }

    /// The form without its poles on or outside the unit circle (`|lambda| >= 1`, with their
    /// rows of `B` and columns of `C`): the model's stable part, what a simulation from rest
    /// over a long record can follow. An identified model's unstable poles are spurious
    /// (design's 344-state a1, a2, a3 truss model has 25, `|lambda|` up to 1.11) and
    /// harmless to its detectors, whose equations use no simulation; simulated, one at
    /// 1.0001 grows 3e6-fold over 150 s at 1 kHz. Scaling keeps a pole inside the circle
    /// (`|lambda^s| = |lambda|^s`), so the stable part at every scale is this one scaled.
    /// The form itself where every pole is inside.
    pub fn stable(&self) -> ModalForm {
        let inside = |p: &[f64; 2]| p[0].hypot(p[1]) < 1.0;
        if self.poles.iter().all(inside) {
            return self.clone();
        }
        let mut rows = Vec::with_capacity(self.states());
        let mut poles = Vec::with_capacity(self.poles.len());
        let mut row = 0;
        for p in &self.poles {
            let size = if p[1] == 0.0 { 1 } else { 2 };
            if inside(p) {
                poles.push(*p);
                rows.extend(row..row + size);
            }
            row += size;
        }
        let (r, q) = (self.b.ncols(), self.c.nrows());
        ModalForm {
            dt: self.dt,
            inputs: self.inputs.clone(),
            outputs: self.outputs.clone(),
            poles,
            b: Mat::from_fn(rows.len(), r, |i, j| self.b[(rows[i], j)]),
            c: Mat::from_fn(q, rows.len(), |i, j| self.c[(i, rows[j])]),
            d: self.d.clone(),
            measure: self.measure,
        }
    }

    /// The response from rest to `inputs` (one slice per input, of equal lengths) of the model
    /// the form came from, as [`StateSpace::simulate`] gives it but in `O(n (r + q))` work per
    /// sample instead of `O(n^2)`: the state update is one `2 x 2` (or `1 x 1`) block per
    /// mode ([`ModalSim`]). Equal to the dense simulation to rounding times the eigenvector
    /// condition (at most `MAX_CONDITION`). For a 368-state model identified from the truss,
    /// over 50,000 samples, 119 ms against 9.2 s with the dense `A`, which is read whole
    /// (1 MB) at every sample (`cargo bench -p fdi-perf --bench stages -- simulate`; a
    /// 160-state model 48 ms, where updating one block at a time took 249 ms).
    ///
    /// # Panics
    /// If `inputs` is not one slice per input, of equal lengths (as [`StateSpace::simulate`]).
    pub fn simulate(&self, inputs: &[&[f64]]) -> Vec<Vec<f64>> {
        use crate::statespace::input_length;
        let (r, q) = (self.b.ncols(), self.c.nrows());
        let len = input_length(inputs, r);
        let mut sim = self.simulator();
        let mut out = vec![vec![0.0; len]; q];
        let (mut u, mut y) = (vec![0.0; r], vec![0.0; q]);
        for k in 0..len {
            for (v, inp) in u.iter_mut().zip(inputs) {
                *v = inp[k];
            }
            sim.step(&u, &mut y);
            for (o, v) in out.iter_mut().zip(&y) {
                o[k] = *v;
            }
        }
        out
    }

    /// The model's state, at rest, to be advanced sample by sample ([`ModalSim::step`]).
    pub fn simulator(&self) -> ModalSim {
        ModalSim::new(self)
    }

    /// The form at frequency scale `s` in the same coordinates: its poles `lambda^s`, `B`'s
    /// rows of each block times the block of `(lambda^s - 1) / (lambda - 1)`, `C` and `D`
    /// times the outputs' factor ([`OutputKind::output_factor`]). Kept negative real poles
    /// ([`NegativePoles::Keep`]) stay where they are.
    pub fn scaled_form(&self, s: f64) -> Result<ModalForm, DriftError> {
        if !(s.is_finite() && s > 0.0) {
            return Err(DriftError::Scale(s));
        }
        let r = self.b.ncols();
        let one = c64::new(1.0, 0.0);
        let mut b = self.b.clone();
        let mut poles = Vec::with_capacity(self.poles.len());
        let mut row = 0;
        for &[re, im] in &self.poles {
            let l = c64::new(re, im);
            if im == 0.0 && re <= 0.0 {
                // Kept where it is (NegativePoles::Keep): lambda^s = lambda, g = 1.
                if re == 0.0 {
                    return Err(DriftError::NegativeRealPole { re });
                }
                poles.push([re, 0.0]);
                row += 1;
                continue;
            }
            let ls = (l.ln() * s).exp();
            let d = l - one;
            // (lambda^s - 1) / (lambda - 1), with its limit at lambda = 1.
            let g = if d.norm() < 1e-9 {
                c64::new(s, 0.0) + l.ln() * (s * (s - 1.0) * 0.5)
            } else {
                (ls - one) / d
            };
            if im == 0.0 {
                poles.push([ls.re, 0.0]);
                for j in 0..r {
                    b[(row, j)] = g.re * self.b[(row, j)];
                }
                row += 1;
            } else {
                poles.push([ls.re, ls.im]);
                for j in 0..r {
                    let (x, y) = (self.b[(row, j)], self.b[(row + 1, j)]);
                    b[(row, j)] = g.re * x + g.im * y;
                    b[(row + 1, j)] = -g.im * x + g.re * y;
                }
                row += 2;
            }
        }
        let f = self.measure.output_factor(s);
        Ok(ModalForm {
            dt: self.dt,
            inputs: self.inputs.clone(),
            outputs: self.outputs.clone(),
            poles,
            b,
            c: Mat::from_fn(self.c.nrows(), self.c.ncols(), |i, j| f * self.c[(i, j)]),
            d: Mat::from_fn(self.d.nrows(), self.d.ncols(), |i, j| f * self.d[(i, j)]),
            measure: self.measure,
        })
    }

    /// The model at frequency scale `s`, in modal coordinates (at `s = 1` the model the form
    /// came from, up to the change of coordinates).
    pub fn scaled(&self, s: f64) -> Result<StateSpace, DriftError> {
        let f = self.scaled_form(s)?;
        let n = f.states();
        let mut a = Mat::<f64>::zeros(n, n);
        let mut row = 0;
        for &[re, im] in &f.poles {
            a[(row, row)] = re;
            if im == 0.0 {
                row += 1;
            } else {
                a[(row, row + 1)] = im;
                a[(row + 1, row)] = -im;
                a[(row + 1, row + 1)] = re;
                row += 2;
            }
        }
        StateSpace::new(a, f.b, f.c, f.d, f.dt, f.inputs, f.outputs).map_err(DriftError::from)
    }
}

/// A modal form's state, advanced one sample at a time ([`ModalForm::simulator`]): the
/// pairs' first and second states and the real poles' held as separate arrays (with their
/// poles, `B` rows input by input and `C` columns output by output), so that each update is
/// a few loops over modes that the compiler vectorizes.
#[derive(Debug, Clone)]
pub struct ModalSim {
    re: Vec<f64>,
    im: Vec<f64>,
    rr: Vec<f64>,
    /// Input-major `B` rows of the pairs' first and second states and the real poles.
    b0: Vec<f64>,
    b1: Vec<f64>,
    br: Vec<f64>,
    /// Output-major `C` columns, likewise.
    c0: Vec<f64>,
    c1: Vec<f64>,
    cr: Vec<f64>,
    /// `D`, output-major.
    d: Vec<f64>,
    x0: Vec<f64>,
    x1: Vec<f64>,
    xr: Vec<f64>,
    r: usize,
    q: usize,
}

impl ModalSim {
    fn new(form: &ModalForm) -> Self {
        let (r, q) = (form.b.ncols(), form.c.nrows());
        let (mut first, mut second, mut real) = (Vec::new(), Vec::new(), Vec::new());
        let (mut re, mut im, mut rr) = (Vec::new(), Vec::new(), Vec::new());
        let mut row = 0;
        for &[pr, pi] in &form.poles {
            if pi == 0.0 {
                real.push(row);
                rr.push(pr);
                row += 1;
            } else {
                first.push(row);
                second.push(row + 1);
                re.push(pr);
                im.push(pi);
                row += 2;
            }
        }
        let gather_b = |rows: &[usize]| -> Vec<f64> {
            (0..r)
                .flat_map(|j| rows.iter().map(move |&i| form.b[(i, j)]))
                .collect()
        };
        let gather_c = |rows: &[usize]| -> Vec<f64> {
            (0..q)
                .flat_map(|o| rows.iter().map(move |&i| form.c[(o, i)]))
                .collect()
        };
        let (np, nr) = (first.len(), real.len());
        Self {
            b0: gather_b(&first),
            b1: gather_b(&second),
            br: gather_b(&real),
            c0: gather_c(&first),
            c1: gather_c(&second),
            cr: gather_c(&real),
            d: (0..q)
                .flat_map(|o| (0..r).map(move |j| form.d[(o, j)]))
                .collect(),
            re,
            im,
            rr,
            x0: vec![0.0; np],
            x1: vec![0.0; np],
            xr: vec![0.0; nr],
            r,
            q,
        }
    }

    /// Back to rest.
    pub fn reset(&mut self) {
        self.x0.fill(0.0);
        self.x1.fill(0.0);
        self.xr.fill(0.0);
    }

    /// One sample: the outputs `y = C x + D u` of the state before it, then the state
    /// advanced by the inputs `u` (`x <- A x + B u`).
    ///
    /// # Panics
    /// If `u` is not one value per input or `y` one per output.
    pub fn step(&mut self, u: &[f64], y: &mut [f64]) {
        assert!(
            u.len() == self.r && y.len() == self.q,
            "one value per input and output"
        );
        #[cfg(target_arch = "x86_64")]
        {
            if std::arch::is_x86_feature_detected!("avx") {
                // SAFETY: the processor has AVX (checked just above).
                unsafe { self.step_avx(u, y) };
                return;
            }
        }
        self.step_body(u, y);
    }

    /// [`ModalSim::step`] in AVX registers: the same operations in the same order (no fused
    /// multiply-adds), so the same bits, four values per instruction instead of two.
    #[cfg(target_arch = "x86_64")]
    #[target_feature(enable = "avx")]
    fn step_avx(&mut self, u: &[f64], y: &mut [f64]) {
        self.step_body(u, y);
    }

    #[inline(always)]
    fn step_body(&mut self, u: &[f64], y: &mut [f64]) {
        let r = self.r;
        let (np, nr) = (self.x0.len(), self.xr.len());
        for (o, v) in y.iter_mut().enumerate() {
            let mut acc = crate::kernel::dot(&self.c0[o * np..(o + 1) * np], &self.x0)
                + crate::kernel::dot(&self.c1[o * np..(o + 1) * np], &self.x1)
                + crate::kernel::dot(&self.cr[o * nr..(o + 1) * nr], &self.xr);
            for (dj, uj) in self.d[o * r..(o + 1) * r].iter().zip(u) {
                acc += dj * uj;
            }
            *v = acc;
        }
        // The block [[re, im], [-im, re]] of each pair and each real pole, with the first
        // input's B u; then the other inputs' (the update is linear in them).
        let pairs = self.x0.iter_mut().zip(self.x1.iter_mut());
        let poles = self.re.iter().zip(&self.im);
        if r == 0 {
            for ((x0, x1), (re, im)) in pairs.zip(poles) {
                let (a, b) = (*x0, *x1);
                *x0 = re * a + im * b;
                *x1 = -im * a + re * b;
            }
            for (x, a) in self.xr.iter_mut().zip(&self.rr) {
                *x *= a;
            }
            return;
        }
        let u_first = u[0];
        let (b0f, b1f, brf) = (&self.b0[..np], &self.b1[..np], &self.br[..nr]);
        for (((x0, x1), (re, im)), (b0, b1)) in pairs.zip(poles).zip(b0f.iter().zip(b1f)) {
            let (a, b) = (*x0, *x1);
            *x0 = re * a + im * b + b0 * u_first;
            *x1 = -im * a + re * b + b1 * u_first;
        }
        for ((x, a), b) in self.xr.iter_mut().zip(&self.rr).zip(brf) {
            *x = a * *x + b * u_first;
        }
        for (j, &uj) in u.iter().enumerate().skip(1) {
            let axpy = |acc: &mut [f64], b: &[f64]| {
                for (a, b) in acc.iter_mut().zip(b) {
                    *a += b * uj;
                }
            };
            axpy(&mut self.x0, &self.b0[j * np..(j + 1) * np]);
            axpy(&mut self.x1, &self.b1[j * np..(j + 1) * np]);
            axpy(&mut self.xr, &self.br[j * nr..(j + 1) * nr]);
        }
    }
}

/// The model `sys` (outputs measuring `outputs`) at frequency scale `s`: every natural
/// frequency times `s`, damping ratios and mode shapes kept (method.md section 9).
pub fn frequency_scaled(
    sys: &StateSpace,
    s: f64,
    outputs: OutputKind,
) -> Result<StateSpace, DriftError> {
    ModalForm::new(sys, outputs)?.scaled(s)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::zoh::discretize;

    /// The stable part drops the blocks on or outside the unit circle with their rows of
    /// `B` and columns of `C` (a complex pair at 1.05, a real pole at -1.0), keeps the rest in
    /// order, and simulates as the form built from the kept blocks alone; a form whose poles
    /// are all inside is its own stable part. The whole form overflows over 20,000 rows.
    #[test]
    fn the_stable_part_drops_the_poles_outside_the_unit_circle() {
        let polar = |r: f64, w: f64| [r * w.cos(), r * w.sin()];
        let poles = vec![
            polar(0.98, 0.3),
            polar(1.05, 0.9),
            [0.7, 0.0],
            [-1.0, 0.0],
            polar(0.9, 1.4),
        ];
        // States: 0-1, 2-3 (unstable), 4, 5 (on the circle), 6-7.
        let b = Mat::from_fn(8, 2, |i, j| 0.1 + 0.05 * (i as f64) - 0.2 * j as f64);
        let c = Mat::from_fn(3, 8, |i, j| ((i * 8 + j) as f64 * 0.37).sin());
        let d = Mat::from_fn(3, 2, |i, j| 0.01 * (i + 2 * j) as f64);
        let form = ModalForm {
            dt: 0.01,
            inputs: vec!["u1".into(), "u2".into()],
            outputs: vec!["y1".into(), "y2".into(), "y3".into()],
            poles: poles.clone(),
            b: b.clone(),
            c: c.clone(),
            d: d.clone(),
            measure: OutputKind::Acceleration,
        };
        let kept = [0usize, 1, 4, 6, 7];
        let by_hand = ModalForm {
            poles: vec![poles[0], poles[2], poles[4]],
            b: Mat::from_fn(5, 2, |i, j| b[(kept[i], j)]),
            c: Mat::from_fn(3, 5, |i, j| c[(i, kept[j])]),
            ..form.clone()
        };
        let stable = form.stable();
        assert_eq!(stable, by_hand);
        assert_eq!(stable.states(), 5);
        assert_eq!(by_hand.stable(), by_hand);
        let u: Vec<Vec<f64>> = (0..2)
            .map(|j| {
                (0..20_000)
                    .map(|k| ((k * (3 + j)) as f64 * 0.01).sin())
                    .collect()
            })
            .collect();
        let us: Vec<&[f64]> = u.iter().map(Vec::as_slice).collect();
        assert!(form.simulate(&us).iter().flatten().any(|v| !v.is_finite()));
        let y = stable.simulate(&us);
        assert!(y.iter().flatten().all(|v| v.is_finite()));
        assert_eq!(y, by_hand.simulate(&us));
        // Scaled, the stable part is the scaled form's.
        assert_eq!(
            stable.scaled_form(0.97).unwrap().simulate(&us),
            by_hand.scaled_form(0.97).unwrap().simulate(&us)
        );
    }

    #[test]
    fn the_modal_simulation_is_the_dense_one() {
        // A random stable model with complex pairs, real poles (one negative) and D.
        let n = 9;
        let mut seed = 7u64;
        let mut next = || {
            seed = seed
                .wrapping_mul(6364136223846793005)
                .wrapping_add(1442695040888963407);
            (seed >> 11) as f64 / (1u64 << 53) as f64 - 0.5
        };
        let mut blocks = Mat::<f64>::zeros(n, n);
        for k in 0..3 {
            let (r, w) = (0.97 - 0.1 * k as f64, 0.3 + 0.7 * k as f64);
            let (re, im) = (r * w.cos(), r * w.sin());
            let i = 2 * k;
            blocks[(i, i)] = re;
            blocks[(i, i + 1)] = im;
            blocks[(i + 1, i)] = -im;
            blocks[(i + 1, i + 1)] = re;
        }
        blocks[(6, 6)] = 0.8;
        blocks[(7, 7)] = -0.6;
        blocks[(8, 8)] = 0.3;
        let t = Mat::<f64>::from_fn(n, n, |i, j| next() + if i == j { 2.0 } else { 0.0 });
        let t_inv = t.partial_piv_lu().solve(Mat::<f64>::identity(n, n));
        let a = &t * &blocks * &t_inv;
        let b = Mat::<f64>::from_fn(n, 2, |_, _| next());
        let c = Mat::<f64>::from_fn(3, n, |_, _| next());
        let d = Mat::<f64>::from_fn(3, 2, |_, _| next());
        let sys = StateSpace::with_default_names(a, b, c, d, 0.01).unwrap();
        let form =
            ModalForm::with_policy(&sys, OutputKind::Acceleration, NegativePoles::Keep).unwrap();
        let u: Vec<Vec<f64>> = (0..2)
            .map(|_| (0..3000).map(|_| next()).collect())
            .collect();
        let us: Vec<&[f64]> = u.iter().map(Vec::as_slice).collect();
        let dense = sys.simulate(&us, None);
        let modal = form.simulate(&us);
        for (yd, ym) in dense.iter().zip(&modal) {
            let rms = (yd.iter().map(|v| v * v).sum::<f64>() / yd.len() as f64).sqrt();
            let err = yd
                .iter()
                .zip(ym)
                .map(|(a, b)| (a - b).abs())
                .fold(0.0, f64::max);
            assert!(rms > 0.1 && err < 1e-10 * rms, "{err} against {rms}");
        }
        // At another scale: the scaled form's simulation is the scaled dense model's, and
        // both differ from the unscaled response (the negative pole kept where it is).
        for s in [0.97, 1.04] {
            let scaled = form.scaled_form(s).unwrap();
            let dense = form.scaled(s).unwrap().simulate(&us, None);
            let modal_s = scaled.simulate(&us);
            for ((yd, ym), y1) in dense.iter().zip(&modal_s).zip(&modal) {
                let rms = (yd.iter().map(|v| v * v).sum::<f64>() / yd.len() as f64).sqrt();
                let max_diff = |a: &[f64], b: &[f64]| {
                    a.iter()
                        .zip(b)
                        .map(|(a, b)| (a - b).abs())
                        .fold(0.0, f64::max)
                };
                assert!(max_diff(yd, ym) < 1e-10 * rms, "{s}");
                assert!(max_diff(ym, y1) > 1e-3 * rms, "{s}");
            }
        }
        assert!(form.scaled_form(0.0).is_err() && form.scaled_form(f64::NAN).is_err());
        // The wide-register step (AVX, where the processor has it) is the portable one,
        // bit for bit: the same operations in the same order.
        let (mut wide, mut plain) = (form.simulator(), form.simulator());
        let (mut yw, mut yp) = (vec![0.0; 3], vec![0.0; 3]);
        for (k, (&u0, &u1)) in u[0].iter().zip(&u[1]).enumerate() {
            let row = [u0, u1];
            wide.step(&row, &mut yw);
            plain.step_body(&row, &mut yp);
            let bits = |y: &[f64]| y.iter().map(|v| v.to_bits()).collect::<Vec<_>>();
            assert_eq!(bits(&yw), bits(&yp), "row {k}");
        }
        // Reset goes back to rest.
        let mut sim = form.simulator();
        let mut y = vec![0.0; 3];
        sim.step(&[1.0, -1.0], &mut y);
        sim.step(&[0.0, 0.0], &mut y);
        assert!(y.iter().any(|v| *v != 0.0));
        sim.reset();
        sim.step(&[0.0, 0.0], &mut y);
        assert!(y.iter().all(|v| *v == 0.0));
    }

    /// Two modes (3 Hz and 11 Hz, 2% damping), one force, two outputs measuring `kind`, in
    /// continuous form with stiffness scaled by `s^2`.
    fn continuous(s: f64, kind: OutputKind) -> (Mat<f64>, Mat<f64>, Mat<f64>, Mat<f64>) {
        let w = [
            2.0 * std::f64::consts::PI * 3.0 * s,
            2.0 * std::f64::consts::PI * 11.0 * s,
        ];
        let z = 0.02;
        let phi_u = [0.8, -0.5];
        let phi_y = [[1.0, 0.6], [0.4, -1.2]];
        let mut a = Mat::zeros(4, 4);
        let mut b = Mat::zeros(4, 1);
        let mut c = Mat::zeros(2, 4);
        let mut d = Mat::zeros(2, 1);
        for m in 0..2 {
            a[(2 * m, 2 * m + 1)] = 1.0;
            a[(2 * m + 1, 2 * m)] = -w[m] * w[m];
            a[(2 * m + 1, 2 * m + 1)] = -2.0 * z * w[m];
            b[(2 * m + 1, 0)] = phi_u[m];
            for i in 0..2 {
                match kind {
                    OutputKind::Displacement => c[(i, 2 * m)] = phi_y[i][m],
                    OutputKind::Velocity => c[(i, 2 * m + 1)] = phi_y[i][m],
                    OutputKind::Acceleration => {
                        c[(i, 2 * m)] = -w[m] * w[m] * phi_y[i][m];
                        c[(i, 2 * m + 1)] = -2.0 * z * w[m] * phi_y[i][m];
                        d[(i, 0)] += phi_y[i][m] * phi_u[m];
                    }
                }
            }
        }
        (a, b, c, d)
    }

    fn sampled(s: f64, kind: OutputKind) -> StateSpace {
        let (a, b, c, d) = continuous(s, kind);
        let names = |p: &str, k: usize| (1..=k).map(|i| format!("{p}{i}")).collect::<Vec<_>>();
        discretize(&a, &b, &c, &d, 0.005, names("u", 1), names("y", 2)).unwrap()
    }

    #[test]
    fn the_scaled_model_has_the_scaled_structures_markov_parameters() {
        for kind in [
            OutputKind::Acceleration,
            OutputKind::Velocity,
            OutputKind::Displacement,
        ] {
            for s in [0.95, 0.99, 1.02, 1.05] {
                let got = frequency_scaled(&sampled(1.0, kind), s, kind).unwrap();
                let want = sampled(s, kind);
                let (g, w) = (got.markov(60), want.markov(60));
                let scale = w.iter().map(|m| m.norm_max()).fold(0.0, f64::max);
                for (k, (g, w)) in g.iter().zip(&w).enumerate() {
                    let err = (g - w).norm_max();
                    assert!(err < 1e-9 * scale, "{kind:?} s = {s}, Y_{k}: {err:e}");
                }
                // Not the unscaled model (the test would pass for an identity otherwise).
                let base = sampled(1.0, kind).markov(60);
                let moved = (base[20].clone() - &w[20]).norm_max();
                assert!(moved > 1e-3 * scale, "{kind:?} s = {s}");
            }
        }
    }

    #[test]
    fn poles_move_by_the_scale_and_scale_one_is_the_model() {
        let sys = sampled(1.0, OutputKind::Acceleration);
        let form = ModalForm::new(&sys, OutputKind::Acceleration).unwrap();
        let (same, want) = (form.scaled(1.0).unwrap().markov(40), sys.markov(40));
        for (g, w) in same.iter().zip(&want) {
            assert!((g - w).norm_max() < 1e-12 * want[1].norm_max());
        }
        let moved = form.scaled(1.03).unwrap();
        let mut want: Vec<f64> = sys.poles().iter().map(|p| p.ln().im).collect();
        let mut got: Vec<f64> = moved.poles().iter().map(|p| p.ln().im).collect();
        want.sort_by(f64::total_cmp);
        got.sort_by(f64::total_cmp);
        for (g, w) in got.iter().zip(&want) {
            assert!((g - 1.03 * w).abs() < 1e-9, "{g} vs 1.03 x {w}");
        }
    }

    #[test]
    fn a_negative_real_pole_is_refused() {
        let sys = StateSpace::with_default_names(
            Mat::from_fn(2, 2, |i, j| [[-0.5, 0.0], [0.0, 0.9]][i][j]),
            Mat::from_fn(2, 1, |_, _| 1.0),
            Mat::from_fn(1, 2, |_, _| 1.0),
            Mat::zeros(1, 1),
            0.01,
        )
        .unwrap();
        let err = frequency_scaled(&sys, 1.01, OutputKind::Acceleration).unwrap_err();
        assert!(
            matches!(err, DriftError::NegativeRealPole { re } if re == -0.5),
            "{err}"
        );
        assert!(matches!(
            frequency_scaled(
                &sampled(1.0, OutputKind::Velocity),
                0.0,
                OutputKind::Velocity
            ),
            Err(DriftError::Scale(_))
        ));
    }
}
