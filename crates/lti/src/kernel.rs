//! The one inner product the residual filters and the OKID correlations are made of.

/// Inner product with eight independent partial sums, so the compiler can keep them in
/// vector registers. The summation order depends on the length only, so the streaming and
/// batch filters, which call it on the same slices, agree to the last bit. Always inlined,
/// so that a caller compiled for wider registers ([`crate::drift::ModalSim`]) uses them.
#[inline(always)]
pub fn dot(a: &[f64], b: &[f64]) -> f64 {
    debug_assert_eq!(a.len(), b.len());
    let mut acc = [0.0f64; 8];
    let ca = a.chunks_exact(8);
    let cb = b.chunks_exact(8);
    let (ra, rb) = (ca.remainder(), cb.remainder());
    for (x, y) in ca.zip(cb) {
        for l in 0..8 {
            acc[l] += x[l] * y[l];
        }
    }
    for (l, (x, y)) in ra.iter().zip(rb).enumerate() {
        acc[l] += x * y;
    }
    ((acc[0] + acc[4]) + (acc[1] + acc[5])) + ((acc[2] + acc[6]) + (acc[3] + acc[7]))
}

/// Whether the fused multiply-add forms run (x86-64 with AVX2 and FMA, detected once per
/// call, a cached flag): each term is then `fma(a, b, acc)`, one rounding instead of two,
/// and twice the arithmetic per instruction. Every form below takes the same choice, so
/// they agree bit for bit on one machine (the last bits differ between machines with and
/// without FMA).
#[inline]
pub fn fused() -> bool {
    #[cfg(target_arch = "x86_64")]
    {
        std::arch::is_x86_feature_detected!("avx2") && std::arch::is_x86_feature_detected!("fma")
    }
    #[cfg(not(target_arch = "x86_64"))]
    {
        false
    }
}

/// `acc + a b`, fused or not.
#[inline(always)]
fn madd<const FMA: bool>(acc: f64, a: f64, b: f64) -> f64 {
    if FMA {
        a.mul_add(b, acc)
    } else {
        acc + a * b
    }
}

/// Inner product summed left to right, one term at a time (`((a0 b0 + a1 b1) + a2 b2) ...`,
/// from `0.0`, each term fused where [`fused`] says): the order of every residual-filter
/// term, so that [`dot_seq4`] (one sample, several terms at once) and [`fir`] (several
/// samples of one term at once) agree with it, and with each other, to the last bit.
#[inline]
pub fn dot_seq(a: &[f64], b: &[f64]) -> f64 {
    debug_assert_eq!(a.len(), b.len());
    #[cfg(target_arch = "x86_64")]
    if fused() {
        // SAFETY: the processor has AVX2 and FMA (checked just above).
        return unsafe { dot_seq_fma(a, b) };
    }
    dot_seq_body::<false>(a, b)
}

#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2,fma")]
fn dot_seq_fma(a: &[f64], b: &[f64]) -> f64 {
    dot_seq_body::<true>(a, b)
}

#[inline(always)]
fn dot_seq_body<const FMA: bool>(a: &[f64], b: &[f64]) -> f64 {
    let mut acc = 0.0;
    for (x, y) in a.iter().zip(b) {
        acc = madd::<FMA>(acc, *x, *y);
    }
    acc
}

/// Four [`dot_seq`] at once, bit for bit: four independent chains of additions, which the
/// processor overlaps (a single chain waits on each addition).
///
/// # Panics
/// If the eight slices do not all have the same length.
#[inline]
pub fn dot_seq4(a: [&[f64]; 4], b: [&[f64]; 4]) -> [f64; 4] {
    let n = a[0].len();
    assert!(
        a.iter().chain(&b).all(|s| s.len() == n),
        "dot_seq4: slices of equal length"
    );
    #[cfg(target_arch = "x86_64")]
    if fused() {
        // SAFETY: the processor has AVX2 and FMA (checked just above).
        return unsafe { dot_seq4_fma(a, b) };
    }
    dot_seq4_body::<false>(a, b)
}

#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2,fma")]
fn dot_seq4_fma(a: [&[f64]; 4], b: [&[f64]; 4]) -> [f64; 4] {
    dot_seq4_body::<true>(a, b)
}

#[inline(always)]
fn dot_seq4_body<const FMA: bool>(a: [&[f64]; 4], b: [&[f64]; 4]) -> [f64; 4] {
    let n = a[0].len();
    let mut acc = [0.0f64; 4];
    for t in 0..n {
        for k in 0..4 {
            acc[k] = madd::<FMA>(acc[k], a[k][t], b[k][t]);
        }
    }
    acc
}

/// A sliding inner product (an FIR filter): `out[j] = dot_seq(coef, &x[j..j + coef.len()])`
/// for every `j`, bit for bit, vectorized along `j` (each output keeps its own left-to-right
/// sum), with AVX2 and FMA or AVX where the processor has them.
///
/// # Panics
/// If `x` has fewer than `out.len() + coef.len() - 1` values or `coef` is empty.
pub fn fir(coef: &[f64], x: &[f64], out: &mut [f64]) {
    assert!(!coef.is_empty(), "fir: at least one coefficient");
    assert!(
        x.len() + 1 >= out.len() + coef.len(),
        "fir: {} samples cannot give {} outputs of a {}-tap filter",
        x.len(),
        out.len(),
        coef.len()
    );
    #[cfg(target_arch = "x86_64")]
    {
        if fused() {
            // SAFETY: the processor has AVX2 and FMA (checked just above).
            unsafe { fir_fma(coef, x, out) };
            return;
        }
        if std::arch::is_x86_feature_detected!("avx") {
            // SAFETY: the processor has AVX (checked just above).
            unsafe { fir_avx(coef, x, out) };
            return;
        }
    }
    // Sixteen outputs at a time: eight SSE2 registers of partial sums.
    fir_body::<16, false>(coef, x, out);
}

#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2,fma")]
fn fir_fma(coef: &[f64], x: &[f64], out: &mut [f64]) {
    // Thirty-two outputs at a time: eight AVX registers of partial sums.
    fir_body::<32, true>(coef, x, out);
}

#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx")]
fn fir_avx(coef: &[f64], x: &[f64], out: &mut [f64]) {
    fir_body::<32, false>(coef, x, out);
}

/// [`fir`] computing `G` outputs together: `G` independent chains, vectorized along the
/// samples.
#[inline(always)]
fn fir_body<const G: usize, const FMA: bool>(coef: &[f64], x: &[f64], out: &mut [f64]) {
    let taps = coef.len();
    let mut groups = out.chunks_exact_mut(G);
    let mut j = 0;
    for group in &mut groups {
        let window = &x[j..j + taps + G - 1];
        let mut acc = [0.0f64; G];
        for (t, &c) in coef.iter().enumerate() {
            let xs: &[f64; G] = window[t..t + G].try_into().expect("a window of G samples");
            for k in 0..G {
                acc[k] = madd::<FMA>(acc[k], c, xs[k]);
            }
        }
        group.copy_from_slice(&acc);
        j += G;
    }
    for (k, o) in groups.into_remainder().iter_mut().enumerate() {
        *o = dot_seq_body::<FMA>(coef, &x[j + k..j + k + taps]);
    }
}

#[cfg(test)]
mod tests {
    #[test]
    fn matches_a_plain_sum_for_every_remainder() {
        for len in 0..40 {
            let a: Vec<f64> = (0..len).map(|i| (i as f64 * 0.37).sin()).collect();
            let b: Vec<f64> = (0..len).map(|i| (i as f64 * 1.3).cos()).collect();
            let plain: f64 = a.iter().zip(&b).map(|(x, y)| x * y).sum();
            assert!((super::dot(&a, &b) - plain).abs() < 1e-13, "len {len}");
            assert!((super::dot_seq(&a, &b) - plain).abs() < 1e-13, "len {len}");
        }
    }

    /// The three sequential forms give the same bits (the filters' batch and streaming
    /// paths rely on it), for every group remainder and filter length.
    #[test]
    fn sequential_forms_agree_bit_for_bit() {
        let x: Vec<f64> = (0..300).map(|i| (i as f64 * 0.731).sin() * 1e3).collect();
        for taps in [1, 2, 7, 16, 17, 99, 147] {
            let coef: Vec<f64> = (0..taps).map(|i| (i as f64 * 2.1).cos() / 3.0).collect();
            for n in [1, 15, 16, 17, 40, 300 - taps + 1] {
                let mut out = vec![0.0; n];
                super::fir(&coef, &x[..n + taps - 1], &mut out);
                for (j, o) in out.iter().enumerate() {
                    let w = &x[j..j + taps];
                    let one = super::dot_seq(&coef, w);
                    assert_eq!(o.to_bits(), one.to_bits(), "taps {taps} n {n} j {j}");
                    let four = super::dot_seq4([&coef; 4], [w, w, w, w]);
                    assert!(four.iter().all(|f| f.to_bits() == one.to_bits()));
                }
                let plain: f64 = coef.iter().zip(&x).map(|(a, b)| a * b).sum();
                assert!((out[0] - plain).abs() <= 1e-9 * plain.abs().max(1.0));
            }
        }
    }
}
