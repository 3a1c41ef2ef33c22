//! The eigendecomposition of a real state matrix, computed once and read by everything that
//! needs a model's poles and modes.
//!
//! Identification decomposes the chosen order's `A` in its stabilization sweep; the modes
//! (EMAC, MPC) and the modal form the fit simulates in read the same values and vectors
//! instead of decomposing the same matrix twice more. Computed here the same way wherever it
//! is computed ([`faer::Mat::eigen`], on the calling thread under
//! [`crate::threads::deterministic`]), so a decomposition handed on gives the bits a fresh
//! one would.

use faer::{c64, Mat, MatRef};

/// Eigenvalues and eigenvectors of a real square matrix: `A V = V diag(values)`.
#[derive(Debug, Clone)]
pub struct Eigen {
    /// The eigenvalues, in faer's order (a complex pair adjacent, the positive imaginary
    /// part first).
    pub values: Vec<c64>,
    /// The eigenvectors, one column per value (`n x n`).
    pub vectors: Mat<c64>,
}

impl Eigen {
    /// The eigendecomposition of `a` (square); `None` where it does not converge or `a` is
    /// not finite.
    pub fn of(a: MatRef<'_, f64>) -> Option<Self> {
        let n = a.nrows();
        if n == 0 {
            return Some(Self {
                values: Vec::new(),
                vectors: Mat::zeros(0, 0),
            });
        }
        let evd = a.eigen().ok()?;
        let s = evd.S();
        Some(Self {
            values: (0..n).map(|k| s[k]).collect(),
            vectors: evd.U().to_owned(),
        })
    }

    /// The order of the decomposed matrix.
    pub fn n(&self) -> usize {
        self.values.len()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A rotation-and-decay block and a real pole: the pair's values `m e^(+-i w)` and
    /// `A v = lambda v` for every column, to rounding.
    #[test]
    fn the_decomposition_reproduces_the_matrix_action() {
        let (m, w) = (0.98_f64, 0.3_f64);
        let a = Mat::from_fn(3, 3, |i, j| match (i, j) {
            (0, 0) | (1, 1) => m * w.cos(),
            (0, 1) => -m * w.sin(),
            (1, 0) => m * w.sin(),
            (2, 2) => 0.5,
            (2, 0) => 0.1,
            _ => 0.0,
        });
        let e = Eigen::of(a.as_ref()).unwrap();
        assert_eq!(e.n(), 3);
        let pair = e
            .values
            .iter()
            .filter(|l| (l.norm() - m).abs() < 1e-14)
            .count();
        assert_eq!(pair, 2, "{:?}", e.values);
        assert!(e
            .values
            .iter()
            .any(|l| (l.re - 0.5).abs() < 1e-14 && l.im == 0.0));
        for (k, &l) in e.values.iter().enumerate() {
            for i in 0..3 {
                let av: c64 = (0..3).map(|j| e.vectors[(j, k)] * a[(i, j)]).sum();
                assert!((av - e.vectors[(i, k)] * l).norm() < 1e-14, "column {k}");
            }
        }
        assert!(Eigen::of(Mat::<f64>::zeros(0, 0).as_ref()).unwrap().n() == 0);
        let bad = Mat::from_fn(2, 2, |_, _| f64::NAN);
        assert!(Eigen::of(bad.as_ref()).is_none());
    }
}
