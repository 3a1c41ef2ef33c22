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
        let n = sys.n();
        let (lambda, v) = if n == 0 {
            (Vec::new(), Mat::<c64>::zeros(0, 0))
        } else {
            let evd = sys.a().eigen().map_err(|_| DriftError::NotDiagonalizable {
                condition: f64::INFINITY,
            })?;
            let s = evd.S();
            (
                (0..n).map(|k| s[k]).collect::<Vec<c64>>(),
                evd.U().to_owned(),
            )
        };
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

    /// The model at frequency scale `s`, in modal coordinates (at `s = 1` the model the form
    /// came from, up to the change of coordinates).
    pub fn scaled(&self, s: f64) -> Result<StateSpace, DriftError> {
        if !(s.is_finite() && s > 0.0) {
            return Err(DriftError::Scale(s));
        }
        let (n, r, q) = (self.states(), self.b.ncols(), self.c.nrows());
        let one = c64::new(1.0, 0.0);
        let mut a = Mat::<f64>::zeros(n, n);
        let mut b = self.b.clone();
        let mut row = 0;
        for &[re, im] in &self.poles {
            let l = c64::new(re, im);
            if im == 0.0 && re <= 0.0 {
                // Kept where it is (NegativePoles::Keep): lambda^s = lambda, g = 1.
                if re == 0.0 {
                    return Err(DriftError::NegativeRealPole { re });
                }
                a[(row, row)] = re;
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
                a[(row, row)] = ls.re;
                for j in 0..r {
                    b[(row, j)] = g.re * self.b[(row, j)];
                }
                row += 1;
            } else {
                a[(row, row)] = ls.re;
                a[(row, row + 1)] = ls.im;
                a[(row + 1, row)] = -ls.im;
                a[(row + 1, row + 1)] = ls.re;
                for j in 0..r {
                    let (x, y) = (self.b[(row, j)], self.b[(row + 1, j)]);
                    b[(row, j)] = g.re * x + g.im * y;
                    b[(row + 1, j)] = -g.im * x + g.re * y;
                }
                row += 2;
            }
        }
        let f = self.measure.output_factor(s);
        StateSpace::new(
            a,
            b,
            Mat::from_fn(q, n, |i, j| f * self.c[(i, j)]),
            Mat::from_fn(q, r, |i, j| f * self.d[(i, j)]),
            self.dt,
            self.inputs.clone(),
            self.outputs.clone(),
        )
        .map_err(DriftError::from)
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
