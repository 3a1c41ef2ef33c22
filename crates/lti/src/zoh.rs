//! Exact zero-order-hold discretisation.
//!
//! With the input held constant over each sample, the continuous model
//! `x' = A_c x + B_c u, y = C x + D u` becomes
//!
//! $$A = e^{A_c \Delta t}, \qquad B = \int_0^{\Delta t} e^{A_c s}\,ds\, B_c,$$
//!
//! and both come from one matrix exponential of the augmented matrix (Van Loan 1978):
//!
//! $$\exp\left(\begin{bmatrix} A_c & B_c \\ 0 & 0\end{bmatrix}\Delta t\right)
//!   = \begin{bmatrix} A & B \\ 0 & I\end{bmatrix}.$$
//!
//! `C` and `D` are unchanged.
//!
//! # References
//! - C. Van Loan, "Computing integrals involving the matrix exponential", IEEE Trans.
//!   Automatic Control 23(3), 1978, doi:10.1109/TAC.1978.1101743.
//! - G. H. Golub, C. F. Van Loan, *Matrix Computations*, 4th ed., Algorithm 9.3.1
//!   (scaling and squaring with a diagonal Padé approximant).

use crate::{ModelError, StateSpace};
use faer::linalg::solvers::Solve;
use faer::Mat;

/// Degree of the diagonal Padé approximant used by [`expm`]. With the scaled matrix of
/// infinity-norm at most 1/2, its relative truncation error bound is below `1e-16`.
const PADE_DEGREE: usize = 8;

/// Matrix exponential `e^M` by scaling and squaring with a degree-8 diagonal Padé approximant.
///
/// # Panics
/// If `m` is not square.
pub fn expm(m: &Mat<f64>) -> Mat<f64> {
    assert_eq!(m.nrows(), m.ncols(), "expm: square matrix");
    let n = m.nrows();
    let norm = inf_norm(m);
    // Scale so that ||M / 2^s||_inf <= 1/2.
    let s = if norm > 0.5 {
        (norm / 0.5).log2().ceil() as i32
    } else {
        0
    };
    let scale = 0.5f64.powi(s);
    let x = Mat::from_fn(n, n, |i, j| m[(i, j)] * scale);

    // N = sum c_k X^k, D = sum (-1)^k c_k X^k, c_k = c_{k-1} (q - k + 1) / (k (2q - k + 1)).
    let q = PADE_DEGREE;
    let mut c = 1.0;
    let mut num = Mat::<f64>::identity(n, n);
    let mut den = Mat::<f64>::identity(n, n);
    let mut power = Mat::<f64>::identity(n, n);
    for k in 1..=q {
        c *= (q - k + 1) as f64 / (k * (2 * q - k + 1)) as f64;
        power = &power * &x;
        let sign = if k % 2 == 0 { 1.0 } else { -1.0 };
        for j in 0..n {
            for i in 0..n {
                num[(i, j)] += c * power[(i, j)];
                den[(i, j)] += sign * c * power[(i, j)];
            }
        }
    }
    // D is well conditioned for ||X|| <= 1/2 (Golub & Van Loan, Lemma 9.3.2).
    let mut e = den.partial_piv_lu().solve(&num);
    for _ in 0..s {
        e = &e * &e;
    }
    e
}

fn inf_norm(m: &Mat<f64>) -> f64 {
    (0..m.nrows())
        .map(|i| (0..m.ncols()).map(|j| m[(i, j)].abs()).sum::<f64>())
        .fold(0.0, f64::max)
}

/// Discretises the continuous model `(A_c, B_c, C, D)` with a zero-order hold of `dt`
/// seconds, keeping the channel names.
pub fn discretize(
    ac: &Mat<f64>,
    bc: &Mat<f64>,
    c: &Mat<f64>,
    d: &Mat<f64>,
    dt: f64,
    inputs: Vec<String>,
    outputs: Vec<String>,
) -> Result<StateSpace, ModelError> {
    if !(dt.is_finite() && dt > 0.0) {
        return Err(ModelError::BadSampleTime(dt));
    }
    let (n, r) = (ac.nrows(), bc.ncols());
    if ac.ncols() != n || bc.nrows() != n {
        // Let the model constructor report the shape with its usual message.
        return StateSpace::new(
            ac.clone(),
            bc.clone(),
            c.clone(),
            d.clone(),
            dt,
            inputs,
            outputs,
        );
    }
    let aug = Mat::from_fn(n + r, n + r, |i, j| {
        if i >= n {
            0.0
        } else if j < n {
            ac[(i, j)] * dt
        } else {
            bc[(i, j - n)] * dt
        }
    });
    let e = expm(&aug);
    let a = e.submatrix(0, 0, n, n).to_owned();
    let b = e.submatrix(0, n, n, r).to_owned();
    StateSpace::new(a, b, c.clone(), d.clone(), dt, inputs, outputs)
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::{Rng, SeedableRng};

    fn max_abs_diff(a: &Mat<f64>, b: &Mat<f64>) -> f64 {
        let mut m: f64 = 0.0;
        for j in 0..a.ncols() {
            for i in 0..a.nrows() {
                m = m.max((a[(i, j)] - b[(i, j)]).abs());
            }
        }
        m
    }

    #[test]
    fn exponential_of_a_rotation_generator() {
        // exp([[0, w], [-w, 0]] t) = [[cos, sin], [-sin, cos]], with a large w t to exercise
        // the squaring.
        let w = 37.3;
        let m = Mat::from_fn(2, 2, |i, j| match (i, j) {
            (0, 1) => w,
            (1, 0) => -w,
            _ => 0.0,
        });
        let e = expm(&m);
        let exact = Mat::from_fn(2, 2, |i, j| match (i, j) {
            (0, 0) | (1, 1) => w.cos(),
            (0, 1) => w.sin(),
            _ => -w.sin(),
        });
        assert!(max_abs_diff(&e, &exact) < 1e-12, "{:?}", e);
    }

    #[test]
    fn exponential_matches_eigen_decomposition_of_a_symmetric_matrix() {
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(7);
        for n in [1usize, 3, 8, 20] {
            let g = Mat::from_fn(n, n, |_, _| rng.random_range(-1.0..1.0));
            let s = Mat::from_fn(n, n, |i, j| 1.5 * (g[(i, j)] + g[(j, i)]));
            let evd = s.self_adjoint_eigen(faer::Side::Lower).unwrap();
            let (u, l) = (evd.U(), evd.S());
            let exact = Mat::from_fn(n, n, |i, j| {
                (0..n).map(|k| u[(i, k)] * f64::exp(l[k]) * u[(j, k)]).sum()
            });
            let scale = inf_norm(&exact);
            assert!(max_abs_diff(&expm(&s), &exact) < 1e-13 * scale, "n = {n}");
        }
    }

    #[test]
    fn zoh_of_a_first_order_lag() {
        // x' = -a x + u: A = e^{-a dt}, B = (1 - e^{-a dt}) / a.
        let (a, dt) = (3.0, 0.2);
        let one = |v: f64| Mat::from_fn(1, 1, |_, _| v);
        let sys = discretize(
            &one(-a),
            &one(1.0),
            &one(1.0),
            &one(0.0),
            dt,
            vec!["u".into()],
            vec!["y".into()],
        )
        .unwrap();
        assert!((sys.a()[(0, 0)] - (-a * dt).exp()).abs() < 1e-15);
        assert!((sys.b()[(0, 0)] - (1.0 - (-a * dt).exp()) / a).abs() < 1e-15);
    }

    #[test]
    fn zoh_of_a_double_integrator() {
        // x1' = x2, x2' = u: A = [[1, dt], [0, 1]], B = [dt^2/2, dt].
        let dt = 0.3;
        let ac = Mat::from_fn(2, 2, |i, j| if (i, j) == (0, 1) { 1.0 } else { 0.0 });
        let bc = Mat::from_fn(2, 1, |i, _| if i == 1 { 1.0 } else { 0.0 });
        let c = Mat::from_fn(1, 2, |_, j| if j == 0 { 1.0 } else { 0.0 });
        let sys = discretize(
            &ac,
            &bc,
            &c,
            &Mat::zeros(1, 1),
            dt,
            vec!["u".into()],
            vec!["y".into()],
        )
        .unwrap();
        let exact_a = Mat::from_fn(2, 2, |i, j| match (i, j) {
            (0, 1) => dt,
            (1, 0) => 0.0,
            _ => 1.0,
        });
        assert!(max_abs_diff(sys.a(), &exact_a) < 1e-15);
        assert!((sys.b()[(0, 0)] - dt * dt / 2.0).abs() < 1e-15);
        assert!((sys.b()[(1, 0)] - dt).abs() < 1e-15);
    }
}
