use crate::kernel::dot;
use crate::ModelError;
use faer::Mat;

/// A discrete-time state-space model with its sample time and channel names.
///
/// $$x(k+1) = A x(k) + B u(k), \qquad y(k) = C x(k) + D u(k)$$
///
/// `a` is `n x n`, `b` is `n x r`, `c` is `q x n`, `d` is `q x r`; `inputs` has `r` names
/// and `outputs` has `q`. [`StateSpace::new`] checks all of it, so a value of this type is
/// always consistent and finite.
#[derive(Debug, Clone)]
pub struct StateSpace {
    a: Mat<f64>,
    b: Mat<f64>,
    c: Mat<f64>,
    d: Mat<f64>,
    dt: f64,
    inputs: Vec<String>,
    outputs: Vec<String>,
}

/// The lowest natural frequency (Hz) of the oscillating discrete poles `poles` (sampled at
/// `dt`) damped at most `max_damping`; `None` without one.
pub fn lowest_mode_hz(poles: &[faer::c64], dt: f64, max_damping: f64) -> Option<f64> {
    poles
        .iter()
        .filter(|l| l.im > 0.0)
        .map(|&l| pole_frequency_damping(l, dt))
        .filter(|&(f, z)| f > 0.0 && f.is_finite() && (0.0..=max_damping).contains(&z))
        .map(|(f, _)| f)
        .min_by(f64::total_cmp)
}

/// Natural frequency (Hz) and damping ratio of the discrete pole `lambda` sampled at `dt`:
/// `s = ln(lambda) / dt`, `f = |s| / (2 pi)`, `zeta = -Re(s) / |s|`. The zero pole (no
/// continuous counterpart) gives `(0, 1)`.
pub fn pole_frequency_damping(lambda: faer::c64, dt: f64) -> (f64, f64) {
    if lambda.norm() == 0.0 {
        return (0.0, 1.0);
    }
    let s = lambda.ln() / dt;
    let w = s.norm();
    let zeta = if w > 0.0 { -s.re / w } else { 1.0 };
    (w / (2.0 * std::f64::consts::PI), zeta)
}

impl StateSpace {
    /// Builds a model, checking shapes, finiteness, the sample time and the channel names.
    pub fn new(
        a: Mat<f64>,
        b: Mat<f64>,
        c: Mat<f64>,
        d: Mat<f64>,
        dt: f64,
        inputs: Vec<String>,
        outputs: Vec<String>,
    ) -> Result<Self, ModelError> {
        let (n, r, q) = (a.nrows(), inputs.len(), outputs.len());
        if r == 0 || q == 0 {
            return Err(ModelError::Empty {
                inputs: r,
                outputs: q,
            });
        }
        check_shape("a", &a, n, n, "square, n x n")?;
        check_shape("b", &b, n, r, "n states x r inputs")?;
        check_shape("c", &c, q, n, "q outputs x n states")?;
        check_shape("d", &d, q, r, "q outputs x r inputs")?;
        for (name, m) in [("a", &a), ("b", &b), ("c", &c), ("d", &d)] {
            check_finite(name, m)?;
        }
        if !(dt.is_finite() && dt > 0.0) {
            return Err(ModelError::BadSampleTime(dt));
        }
        check_names("input", &inputs)?;
        check_names("output", &outputs)?;
        Ok(Self {
            a,
            b,
            c,
            d,
            dt,
            inputs,
            outputs,
        })
    }

    /// Same model with default channel names `u1..ur` and `y1..yq`.
    pub fn with_default_names(
        a: Mat<f64>,
        b: Mat<f64>,
        c: Mat<f64>,
        d: Mat<f64>,
        dt: f64,
    ) -> Result<Self, ModelError> {
        let inputs = (1..=b.ncols()).map(|i| format!("u{i}")).collect();
        let outputs = (1..=c.nrows()).map(|i| format!("y{i}")).collect();
        Self::new(a, b, c, d, dt, inputs, outputs)
    }

    /// State matrix `A` (`n x n`).
    pub fn a(&self) -> &Mat<f64> {
        &self.a
    }
    /// Input matrix `B` (`n x r`).
    pub fn b(&self) -> &Mat<f64> {
        &self.b
    }
    /// Output matrix `C` (`q x n`).
    pub fn c(&self) -> &Mat<f64> {
        &self.c
    }
    /// Direct term `D` (`q x r`).
    pub fn d(&self) -> &Mat<f64> {
        &self.d
    }
    /// Sample time in seconds.
    pub fn dt(&self) -> f64 {
        self.dt
    }
    /// Input channel names, one per column of `B`.
    pub fn inputs(&self) -> &[String] {
        &self.inputs
    }
    /// Output channel names, one per row of `C`.
    pub fn outputs(&self) -> &[String] {
        &self.outputs
    }
    /// Number of states `n`.
    pub fn n(&self) -> usize {
        self.a.nrows()
    }
    /// Number of inputs `r`.
    pub fn r(&self) -> usize {
        self.inputs.len()
    }
    /// Number of outputs `q`.
    pub fn q(&self) -> usize {
        self.outputs.len()
    }

    /// Renames the channels (same counts required).
    pub fn with_names(self, inputs: Vec<String>, outputs: Vec<String>) -> Result<Self, ModelError> {
        Self::new(self.a, self.b, self.c, self.d, self.dt, inputs, outputs)
    }

    /// The first `count` Markov parameters `Y_0 = D`, `Y_k = C A^(k-1) B` (each `q x r`).
    ///
    /// `A^k B` is carried forward one multiplication at a time, so the cost is
    /// `count` products of `n x n` by `n x r`.
    pub fn markov(&self, count: usize) -> Vec<Mat<f64>> {
        let mut out = Vec::with_capacity(count);
        if count == 0 {
            return out;
        }
        out.push(self.d.clone());
        let mut akb = self.b.clone();
        for k in 1..count {
            out.push(&self.c * &akb);
            if k + 1 < count {
                akb = &self.a * &akb;
            }
        }
        out
    }

    /// Eigenvalues of `A` (the discrete-time poles).
    pub fn poles(&self) -> Vec<faer::c64> {
        if self.n() == 0 {
            return Vec::new();
        }
        // The eigenvalue solver of faer only fails to converge on pathological input;
        // a finite matrix (checked in `new`) converges.
        self.a.eigenvalues().unwrap_or_default()
    }

    /// The lowest natural frequency (Hz) of its oscillating poles damped at most
    /// `max_damping` ([`pole_frequency_damping`]): a first-mode frequency for defaults that
    /// scale with the structure's period. `None` without one.
    pub fn lowest_mode_hz(&self, max_damping: f64) -> Option<f64> {
        lowest_mode_hz(&self.poles(), self.dt, max_damping)
    }

    /// Spectral radius of `A` (`< 1` for a stable model).
    pub fn spectral_radius(&self) -> f64 {
        self.poles().iter().map(|l| l.norm()).fold(0.0, f64::max)
    }

    /// Simulates the model from the state `x0` (zero when `None`) under the inputs, one
    /// slice per input channel, all of the same length `N`. Returns one `Vec` of length `N`
    /// per output channel.
    ///
    /// # Panics
    /// If the number of input slices is not `r`, their lengths differ, or `x0` does not have
    /// `n` entries: these are programming errors, not data errors.
    pub fn simulate(&self, inputs: &[&[f64]], x0: Option<&[f64]>) -> Vec<Vec<f64>> {
        let (n, r, q) = (self.n(), self.r(), self.q());
        let len = input_length(inputs, r);
        // Row-major copies: each step is a few dense row-by-vector products.
        let (a, b, c, d) = (
            row_major(&self.a),
            row_major(&self.b),
            row_major(&self.c),
            row_major(&self.d),
        );
        let mut x = match x0 {
            Some(x0) => {
                assert_eq!(x0.len(), n, "simulate: x0 has n entries");
                x0.to_vec()
            }
            None => vec![0.0; n],
        };
        let mut xn = vec![0.0; n];
        let mut uk = vec![0.0; r];
        let mut out = vec![vec![0.0; len]; q];
        for k in 0..len {
            for (j, u) in inputs.iter().enumerate() {
                uk[j] = u[k];
            }
            for (i, o) in out.iter_mut().enumerate() {
                o[k] = dot(&c[i * n..(i + 1) * n], &x) + dot(&d[i * r..(i + 1) * r], &uk);
            }
            for (i, xi) in xn.iter_mut().enumerate() {
                *xi = dot(&a[i * n..(i + 1) * n], &x) + dot(&b[i * r..(i + 1) * r], &uk);
            }
            std::mem::swap(&mut x, &mut xn);
        }
        out
    }
}

fn check_shape(
    name: &'static str,
    m: &Mat<f64>,
    expected_rows: usize,
    expected_cols: usize,
    why: &'static str,
) -> Result<(), ModelError> {
    if m.nrows() != expected_rows || m.ncols() != expected_cols {
        return Err(ModelError::Shape {
            name,
            rows: m.nrows(),
            cols: m.ncols(),
            expected_rows,
            expected_cols,
            why,
        });
    }
    Ok(())
}

fn check_finite(name: &'static str, m: &Mat<f64>) -> Result<(), ModelError> {
    for j in 0..m.ncols() {
        for i in 0..m.nrows() {
            let value = m[(i, j)];
            if !value.is_finite() {
                return Err(ModelError::NonFinite {
                    name,
                    row: i,
                    col: j,
                    value,
                });
            }
        }
    }
    Ok(())
}

fn check_names(kind: &'static str, names: &[String]) -> Result<(), ModelError> {
    for (i, name) in names.iter().enumerate() {
        if name.trim().is_empty() {
            return Err(ModelError::BadName {
                kind,
                name: name.clone(),
                problem: "empty",
            });
        }
        if names[..i].contains(name) {
            return Err(ModelError::BadName {
                kind,
                name: name.clone(),
                problem: "duplicated",
            });
        }
    }
    Ok(())
}

/// The common length of a simulation's input slices, one per input of `r`.
///
/// # Panics
/// If there are not `r` slices or their lengths differ (programming errors).
pub(crate) fn input_length(inputs: &[&[f64]], r: usize) -> usize {
    assert_eq!(inputs.len(), r, "simulate: one input slice per model input");
    let len = inputs.first().map_or(0, |u| u.len());
    assert!(
        inputs.iter().all(|u| u.len() == len),
        "simulate: input slices of equal length"
    );
    len
}

/// `m`'s entries row by row, for the row-by-vector products of a simulation step.
pub(crate) fn row_major(m: &Mat<f64>) -> Vec<f64> {
    let mut v = Vec::with_capacity(m.nrows() * m.ncols());
    for i in 0..m.nrows() {
        for j in 0..m.ncols() {
            v.push(m[(i, j)]);
        }
    }
    v
}

#[cfg(test)]
mod tests {
    use super::*;

    fn scalar(a: f64, b: f64, c: f64, d: f64) -> StateSpace {
        let m = |v: f64| Mat::from_fn(1, 1, |_, _| v);
        StateSpace::with_default_names(m(a), m(b), m(c), m(d), 0.1).unwrap()
    }

    #[test]
    fn markov_of_scalar_system() {
        let sys = scalar(0.5, 2.0, 3.0, 0.25);
        let y = sys.markov(5);
        assert_eq!(y[0][(0, 0)], 0.25);
        for (k, yk) in y.iter().enumerate().skip(1) {
            assert!((yk[(0, 0)] - 6.0 * 0.5f64.powi(k as i32 - 1)).abs() < 1e-15);
        }
    }

    #[test]
    fn simulated_impulse_response_is_the_markov_sequence() {
        let sys = scalar(0.9, 1.0, 2.0, 0.5);
        let mut u = vec![0.0; 8];
        u[0] = 1.0;
        let y = sys.simulate(&[&u], None);
        let markov = sys.markov(8);
        for k in 0..8 {
            assert!((y[0][k] - markov[k][(0, 0)]).abs() < 1e-15);
        }
    }

    #[test]
    fn rejects_bad_shapes_values_and_names() {
        let m = |r, c| Mat::<f64>::zeros(r, c);
        let err = StateSpace::with_default_names(m(2, 2), m(3, 1), m(1, 2), m(1, 1), 0.1);
        assert!(matches!(err, Err(ModelError::Shape { name: "b", .. })));
        let mut a = m(2, 2);
        a[(1, 0)] = f64::NAN;
        let err = StateSpace::with_default_names(a, m(2, 1), m(1, 2), m(1, 1), 0.1);
        assert!(matches!(
            err,
            Err(ModelError::NonFinite {
                name: "a",
                row: 1,
                col: 0,
                ..
            })
        ));
        let err = StateSpace::with_default_names(m(2, 2), m(2, 1), m(1, 2), m(1, 1), 0.0);
        assert!(matches!(err, Err(ModelError::BadSampleTime(_))));
        let err = StateSpace::new(
            m(1, 1),
            m(1, 2),
            m(1, 1),
            m(1, 2),
            0.1,
            vec!["u".into(), "u".into()],
            vec!["y".into()],
        );
        assert!(matches!(
            err,
            Err(ModelError::BadName {
                problem: "duplicated",
                ..
            })
        ));
    }

    #[test]
    fn the_lowest_mode_is_the_slowest_lightly_damped_pair() {
        use faer::c64;
        let dt = 0.01;
        // Poles of modes at 3 Hz (2%), 1 Hz (40%: too heavily damped) and 8 Hz (1%), and a
        // real pole.
        let pole = |f: f64, z: f64| {
            let w = 2.0 * std::f64::consts::PI * f;
            let s = c64::new(-z * w, w * (1.0 - z * z).sqrt());
            (s * dt).exp()
        };
        let poles = [
            pole(3.0, 0.02),
            pole(1.0, 0.4),
            pole(8.0, 0.01),
            c64::new(0.9, 0.0),
        ];
        let all: Vec<c64> = poles.iter().flat_map(|&p| [p, p.conj()]).collect();
        let f = lowest_mode_hz(&all, dt, 0.2).unwrap();
        assert!((f - 3.0).abs() < 1e-9, "{f}");
        assert!((lowest_mode_hz(&all, dt, 0.5).unwrap() - 1.0).abs() < 1e-9);
        assert_eq!(lowest_mode_hz(&[c64::new(0.5, 0.0)], dt, 0.2), None);
        let (f, z) = pole_frequency_damping(pole(8.0, 0.01), dt);
        assert!((f - 8.0).abs() < 1e-9 && (z - 0.01).abs() < 1e-12);
    }
}
