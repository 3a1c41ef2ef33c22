//! The eigenvalues of a symmetric tridiagonal matrix by the root-free QL and QR algorithm
//! (Pal, Walker and Kahan; LAPACK's `dsterf`).
//!
//! The implicit QL (or QR) algorithm with Wilkinson's shift, rewritten on the squares of the
//! off-diagonal entries so that a step needs no square root: with `c`, `s` the squared
//! cosine and sine of each rotation,
//!
//! $$r = p + e_i^2,\quad c = p / r,\quad s = e_i^2 / r,\quad
//!   \gamma' = c\,(d_i - \sigma) - s\,\gamma,\quad d_{i+1} = \gamma + (d_i - \gamma'),
//!   \quad p = \gamma'^2 / c.$$
//!
//! Each block of the matrix (split where an off-diagonal entry is below `eps` of its
//! neighbours' geometric mean) is iterated from the end whose diagonal entry is the
//! smaller: QL, or QR as QL on the block reversed. Faster than the QR algorithm with rotations (faer's, without vectors)
//! and more accurate: a 2000-square matrix graded as a Gram matrix in 37 ms against 61 ms
//! (`cargo bench -p era -- tridiagonal`), each eigenvalue within `O(sqrt(n))` units of
//! `eps ||T||` of bisection's (at most 21.5 units in the tests, faer's up to 112).
//!
//! # References
//! - W. Kahan, B. N. Parlett, "How far should you go with the Lanczos process?", in *Sparse
//!   Matrix Computations*, Academic Press, 1976 (the root-free iteration, after Pal and
//!   Walker).
//! - B. N. Parlett, *The Symmetric Eigenvalue Problem*, SIAM, 1998, section 8.15.
//! - E. Anderson et al., *LAPACK Users' Guide*, 3rd ed., SIAM, 1999 (`dsterf`, `dlae2`).

/// Iterations per eigenvalue at most, on average (LAPACK's `MAXIT`).
const MAX_ITERATIONS: usize = 30;

/// The eigenvalues of `[[a, b], [b, c]]`, the larger in absolute value first (`dlae2`).
fn eigenvalues_2x2(a: f64, b: f64, c: f64) -> (f64, f64) {
    let sm = a + c;
    let adf = (a - c).abs();
    let ab = (b + b).abs();
    let (acmx, acmn) = if a.abs() > c.abs() { (a, c) } else { (c, a) };
    let rt = if adf > ab {
        adf * (1.0 + (ab / adf).powi(2)).sqrt()
    } else if adf < ab {
        ab * (1.0 + (adf / ab).powi(2)).sqrt()
    } else {
        ab * std::f64::consts::SQRT_2
    };
    if sm != 0.0 {
        let rt1 = 0.5 * (sm + rt.copysign(sm));
        // The smaller from the determinant: no cancellation.
        (rt1, (acmx / rt1) * acmn - (b / rt1) * b)
    } else {
        (0.5 * rt, -0.5 * rt)
    }
}

/// `sqrt(x^2 + 1)` without overflow.
fn hypot1(x: f64) -> f64 {
    x.hypot(1.0)
}

/// The eigenvalues of the symmetric tridiagonal matrix of diagonal `diag` and subdiagonal
/// `sub` (one shorter), ascending. `None` when the iteration does not converge within
/// 30 iterations per eigenvalue on average (LAPACK's `MAXIT`), or an entry is not finite.
pub fn eigenvalues(diag: &[f64], sub: &[f64]) -> Option<Vec<f64>> {
    let n = diag.len();
    if diag.iter().chain(sub).any(|x| !x.is_finite()) || sub.len() + 1 < n.max(1) {
        return None;
    }
    let mut d = diag.to_vec();
    // e[i] couples d[i] and d[i + 1]; e[n - 1] is unused.
    let mut e: Vec<f64> = (0..n)
        .map(|i| if i + 1 < n { sub[i] } else { 0.0 })
        .collect();
    if n <= 1 {
        return Some(d);
    }
    let eps = f64::EPSILON / 2.0;
    let eps2 = eps * eps;
    let safmin = f64::MIN_POSITIVE;
    let ssfmax = (1.0 / safmin).sqrt() / 3.0;
    let ssfmin = safmin.sqrt() / eps2;
    let max_iterations = MAX_ITERATIONS * n;
    let mut total = 0;
    let mut l1 = 0;
    while l1 < n {
        if l1 > 0 {
            e[l1 - 1] = 0.0;
        }
        // The block [l1, m]: up to the first negligible off-diagonal entry.
        let mut m = l1;
        while m + 1 < n {
            if e[m].abs() <= d[m].abs().sqrt() * d[m + 1].abs().sqrt() * eps {
                e[m] = 0.0;
                break;
            }
            m += 1;
        }
        let (lsv, lendsv) = (l1, m);
        l1 = m + 1;
        if lendsv == lsv {
            continue;
        }
        // Scaled into range where the squares neither overflow nor underflow.
        let block_norm = (lsv..=lendsv)
            .map(|i| d[i].abs())
            .chain((lsv..lendsv).map(|i| e[i].abs()))
            .fold(0.0, f64::max);
        if block_norm == 0.0 {
            continue;
        }
        let scale = if block_norm > ssfmax {
            ssfmax / block_norm
        } else if block_norm < ssfmin {
            ssfmin / block_norm
        } else {
            1.0
        };
        if scale != 1.0 {
            d[lsv..=lendsv].iter_mut().for_each(|x| *x *= scale);
            e[lsv..lendsv].iter_mut().for_each(|x| *x *= scale);
        }
        e[lsv..lendsv].iter_mut().for_each(|x| *x *= *x);
        // The QR iteration from the bottom is the QL iteration of the block reversed (`J T J`,
        // the same eigenvalues, sorted below).
        if d[lendsv].abs() < d[lsv].abs() {
            d[lsv..=lendsv].reverse();
            e[lsv..lendsv].reverse();
        }
        let converged = ql(
            &mut d,
            &mut e,
            lsv,
            lendsv,
            eps2,
            &mut total,
            max_iterations,
        );
        if scale != 1.0 {
            d[lsv..=lendsv].iter_mut().for_each(|x| *x /= scale);
        }
        if !converged {
            return None;
        }
    }
    if d.iter().any(|x| !x.is_finite()) {
        return None;
    }
    d.sort_by(f64::total_cmp);
    Some(d)
}

/// The QL iteration on the block `[l, lend]` (`l < lend`) of `d` and the squared `e`.
fn ql(
    d: &mut [f64],
    e: &mut [f64],
    mut l: usize,
    lend: usize,
    eps2: f64,
    total: &mut usize,
    max_iterations: usize,
) -> bool {
    loop {
        // A negligible off-diagonal entry below l.
        let mut m = l;
        while m < lend {
            if e[m].abs() <= eps2 * (d[m] * d[m + 1]).abs() {
                break;
            }
            m += 1;
        }
        if m < lend {
            e[m] = 0.0;
        }
        let mut p = d[l];
        if m == l {
            // An eigenvalue.
            d[l] = p;
            l += 1;
            if l > lend {
                return true;
            }
            continue;
        }
        if m == l + 1 {
            let (rt1, rt2) = eigenvalues_2x2(d[l], e[l].sqrt(), d[l + 1]);
            d[l] = rt1;
            d[l + 1] = rt2;
            e[l] = 0.0;
            l += 2;
            if l > lend {
                return true;
            }
            continue;
        }
        if *total == max_iterations {
            return false;
        }
        *total += 1;
        // Wilkinson's shift from the leading 2 x 2 block.
        let rte = e[l].sqrt();
        let mut sigma = (d[l + 1] - p) / (2.0 * rte);
        let r = hypot1(sigma);
        sigma = p - rte / (sigma + r.copysign(sigma));
        let (mut c, mut s) = (1.0, 0.0);
        let mut gamma = d[m] - sigma;
        p = gamma * gamma;
        for i in (l..m).rev() {
            let bb = e[i];
            let r = p + bb;
            if i != m - 1 {
                e[i + 1] = s * r;
            }
            let oldc = c;
            c = p / r;
            s = bb / r;
            let oldgam = gamma;
            let alpha = d[i];
            gamma = c * (alpha - sigma) - s * oldgam;
            d[i + 1] = oldgam + (alpha - gamma);
            p = if c != 0.0 {
                (gamma * gamma) / c
            } else {
                oldc * bb
            };
        }
        e[l] = s * p;
        d[l] = sigma + gamma;
    }
}

#[cfg(test)]
pub(crate) mod tests {
    use super::*;
    use rand::{Rng, SeedableRng};
    use rand_chacha::ChaCha8Rng;

    /// A tridiagonal matrix of entries uniform in `(-1, 1)`.
    pub(crate) fn random(n: usize, rng: &mut ChaCha8Rng) -> (Vec<f64>, Vec<f64>) {
        let diag = (0..n).map(|_| rng.random_range(-1.0..1.0)).collect();
        let sub = (0..n - 1).map(|_| rng.random_range(-1.0..1.0)).collect();
        (diag, sub)
    }

    /// A tridiagonal matrix graded over twelve decades, as a Gram matrix's diagonal, its
    /// off-diagonal entries `coupling` of the diagonal's.
    pub(crate) fn graded(n: usize, coupling: f64) -> (Vec<f64>, Vec<f64>) {
        let decade = |i: usize| 10f64.powf(-12.0 * i as f64 / n as f64);
        let diag = (0..n).map(decade).collect();
        let sub = (0..n - 1).map(|i| coupling * decade(i)).collect();
        (diag, sub)
    }

    /// The `i`-th smallest eigenvalue by bisection on Sturm counts (to the last bit).
    pub(crate) fn bisect(diag: &[f64], sub: &[f64], i: usize) -> f64 {
        let n = diag.len();
        let norm = crate::inverse_iteration::Tridiagonal { diag, sub }.norm();
        let count = |x: f64| {
            let mut c = 0;
            let mut q = 1.0;
            for j in 0..n {
                q = diag[j]
                    - x
                    - if j > 0 {
                        sub[j - 1] * (sub[j - 1] / q)
                    } else {
                        0.0
                    };
                if q == 0.0 {
                    q = -f64::MIN_POSITIVE;
                }
                if q < 0.0 {
                    c += 1;
                }
            }
            c
        };
        let (mut lo, mut hi) = (-norm - 1.0, norm + 1.0);
        loop {
            let mid = 0.5 * (lo + hi);
            if mid <= lo || mid >= hi {
                return mid;
            }
            if count(mid) > i {
                hi = mid;
            } else {
                lo = mid;
            }
        }
    }

    /// Random, graded (twelve decades, as a Gram matrix's), the second difference (close
    /// pairs at both ends), split (zero off-diagonal entries), negative definite, tiny and
    /// huge (the scaling), 1 x 1 and 2 x 2: every eigenvalue within `2 sqrt(n)` units of
    /// `eps ||T||` of bisection's, ascending (a wrong sign or index in a step is off by far
    /// more).
    #[test]
    fn the_eigenvalues_are_bisections() {
        let mut rng = ChaCha8Rng::seed_from_u64(21);
        let mut cases: Vec<(&str, Vec<f64>, Vec<f64>)> = vec![
            {
                let (d, e) = random(400, &mut rng);
                ("random", d, e)
            },
            {
                let (d, e) = graded(300, 1e-2);
                ("graded", d, e)
            },
            ("laplace", vec![2.0; 500], vec![-1.0; 499]),
            ("one", vec![3.5], vec![]),
            ("two", vec![1.0, -2.0], vec![0.75]),
        ];
        let mut split: Vec<f64> = (0..200).map(|_| rng.random_range(-1.0..1.0)).collect();
        split[50] = 0.0;
        split[51] = 0.0;
        split[120] = 0.0;
        cases.push((
            "split",
            (0..201).map(|i| (i % 7) as f64 - 3.0).collect(),
            split,
        ));
        cases.push((
            "negative",
            (0..150).map(|i| -1.0 - (i as f64) * 0.01).collect(),
            vec![0.3; 149],
        ));
        for (factor, name) in [(1e-200, "tiny"), (1e200, "huge")] {
            cases.push((
                name,
                (0..100)
                    .map(|i| factor * (1.0 + (i as f64).sin()))
                    .collect(),
                (0..99).map(|i| factor * 0.5 * (i as f64).cos()).collect(),
            ));
        }
        for (name, diag, sub) in &cases {
            let got = eigenvalues(diag, sub).unwrap();
            let n = diag.len();
            assert_eq!(got.len(), n);
            let norm = crate::inverse_iteration::Tridiagonal { diag, sub }.norm();
            // Rounding of O(sqrt(n)) units of eps ||T||: at most 21.5 here (faer's QR
            // algorithm with rotations, without vectors, is off by 17-112 on these).
            let unit = f64::EPSILON * norm * (2.0 * (n as f64).sqrt()).max(8.0);
            for (i, g) in got.iter().enumerate() {
                let want = bisect(diag, sub, i);
                assert!((g - want).abs() <= unit, "{name} {i}: {g} for {want}");
                if i > 0 {
                    assert!(got[i - 1] <= *g, "{name}: not ascending at {i}");
                }
            }
        }
        assert!(eigenvalues(&[1.0, f64::NAN], &[0.5]).is_none());
        assert_eq!(eigenvalues(&[], &[]), Some(vec![]));
    }
}
