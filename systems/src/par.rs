//! Deterministic data parallelism: the one way the systems split a loop over rayon's threads.
//!
//! Work is cut into chunks of a fixed length (never by the thread count); each chunk is written
//! by one task into its own part of the output, and partial results (sums) are combined in
//! chunk order on the calling thread. So a result has the same bits whatever the thread count
//! (tested in `tests/embed.rs` and on the DEM lattice). A loop of one chunk, or a pool of one
//! thread, runs in place: waking a worker costs microseconds, more than a short loop.

use rayon::prelude::*;
use snare_engine::Real;

/// Items per chunk of a streaming loop (a few flops per item, bound by memory): below this
/// length such a loop costs less than a worker's wake-up on the 2-core machine of
/// `docs/performance.md` (~10 µs with the work of a step in between), so it runs in place.
pub const STREAM: usize = 32_768;

/// Whether rayon has more than one thread to give.
pub fn threads() -> bool {
    rayon::current_num_threads() > 1
}

/// `f(chunk index, chunk of out, that chunk's part)` for each chunk of `out` of length
/// `chunk` (the last may be shorter); `parts` has one entry per chunk.
pub fn for_chunks_with<T: Send, P: Send>(
    out: &mut [T],
    parts: &mut [P],
    chunk: usize,
    f: impl Fn(usize, &mut [T], &mut P) + Sync + Send,
) {
    debug_assert_eq!(parts.len(), out.len().div_ceil(chunk));
    if threads() && out.len() > chunk {
        out.par_chunks_mut(chunk)
            .zip(parts.par_iter_mut())
            .enumerate()
            .for_each(|(i, (o, p))| f(i, o, p));
    } else {
        for (i, (o, p)) in out.chunks_mut(chunk).zip(parts).enumerate() {
            f(i, o, p);
        }
    }
}

/// `f(chunk index, chunk of out)` for each chunk of `out` of length `chunk`.
pub fn for_chunks<T: Send>(out: &mut [T], chunk: usize, f: impl Fn(usize, &mut [T]) + Sync + Send) {
    // A vector of `()` allocates nothing.
    let mut none = vec![(); out.len().div_ceil(chunk)];
    for_chunks_with(out, &mut none, chunk, |i, o, _| f(i, o));
}

/// `Σ f(range)` over the ranges of `0..n` of length `chunk`, the partial sums kept in `parts`
/// (resized; kept by the caller so a warm loop allocates nothing) and added in order.
pub fn sum(
    n: usize,
    chunk: usize,
    parts: &mut Vec<Real>,
    f: impl Fn(std::ops::Range<usize>) -> Real + Sync + Send,
) -> Real {
    parts.resize(n.div_ceil(chunk), 0.0);
    for_chunks(parts, 1, |i, p| {
        p[0] = f(i * chunk..((i + 1) * chunk).min(n));
    });
    parts.iter().sum()
}

/// `f(range)` over the ranges of `0..n` of length `chunk`, combined by `combine`, which must
/// give the same bits in any order and grouping (a maximum with a tie rule, not a float sum:
/// for sums see [`sum`]).
pub fn reduce<T: Send + Sync + Copy>(
    n: usize,
    chunk: usize,
    identity: T,
    f: impl Fn(std::ops::Range<usize>) -> T + Sync + Send,
    combine: impl Fn(T, T) -> T + Sync + Send,
) -> T {
    let range = |i: usize| i * chunk..((i + 1) * chunk).min(n);
    if threads() && n > chunk {
        (0..n.div_ceil(chunk))
            .into_par_iter()
            .map(|i| f(range(i)))
            .reduce(|| identity, &combine)
    } else {
        (0..n.div_ceil(chunk))
            .map(|i| f(range(i)))
            .fold(identity, combine)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The sums and chunk writes are the same bits on one thread and on four, and cover every
    /// item once (a chunk dropped or visited twice would change the sum of distinct powers).
    #[test]
    fn same_bits_on_any_pool() {
        let x: Vec<Real> = (0..10_000)
            .map(|i| (i as Real * 0.37).sin() * 1e3)
            .collect();
        let run = |threads: usize| {
            let pool = rayon::ThreadPoolBuilder::new()
                .num_threads(threads)
                .build()
                .unwrap();
            pool.install(|| {
                let mut parts = vec![];
                let s = sum(x.len(), 333, &mut parts, |r| x[r].iter().sum());
                let mut y = vec![0.0; x.len()];
                for_chunks(&mut y, 333, |c, out| {
                    for (i, o) in out.iter_mut().enumerate() {
                        *o = 2.0 * x[c * 333 + i];
                    }
                });
                (s, y)
            })
        };
        let (s1, y1) = run(1);
        let (s4, y4) = run(4);
        assert_eq!(s1.to_bits(), s4.to_bits());
        assert_eq!(y1, y4);
        assert!(y1.iter().zip(&x).all(|(y, x)| *y == 2.0 * x));
        let serial: Real = x.chunks(333).map(|c| c.iter().sum::<Real>()).sum();
        assert_eq!(s1, serial);
    }
}
