//! Results that do not depend on the number of threads.
//!
//! A model, a detector or a design must be the same file on a laptop and on a 64-core
//! server. faer's own parallel kernels split some reductions by the number of threads (the
//! realization of the same Hankel matrix then differs in its last digits with one thread
//! and with two, and a design's search can pick another order), so fdi runs them on one
//! thread and parallelises itself over independent pieces whose sums keep their order:
//! design candidates, OKID's Gram matrix over a fixed number of record segments, the sweep's
//! orders, actuators, records. One of faer's parallel kernels splits only its outputs and
//! runs on rayon's threads: OKID's Cholesky factorization (`okid::solve`, tested to give the
//! same bits on 1 to 4 threads). On two cores this costs identification at its defaults about
//! 6% (18.7 s against 17.7 s on a 50,000-sample truss record) and the guide's `fdi design`
//! about 23% (30.8 s against 25.0 s: the Hankel factorizations of its observer orders run on
//! one core each; factoring them in parallel instead was slower still, 36.7 s).

/// Switches faer's own parallelism off for the whole process: call it once, first, in
/// every front end (the `fdi` binary and the Python module do).
pub fn deterministic() {
    faer::set_global_parallelism(faer::Par::Seq);
}
