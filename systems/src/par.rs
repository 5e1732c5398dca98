//! Deterministic data parallelism: how the systems split their per-step loops over rayon's
//! threads (the element loop, whose outputs one thread sums, and the capture count, uneven and
//! read once per sample, steal work instead).
//!
//! Work is cut into chunks of a fixed length (never by the thread count); each chunk is written
//! by one task into its own part of the output, and partial results (sums) are combined in
//! chunk order on the calling thread. So a result has the same bits whatever the thread count
//! (tested in `tests/embed.rs`, `tests/dem.rs` and below).
//!
//! The chunks are handed out in one contiguous block per thread, not stolen one by one: rayon
//! splits the blocks in halves, runs the first on the calling thread and the other on the
//! worker that steals it, so the same block of spheres or DOFs lands on the same core loop after
//! loop and a core reads what it wrote (not always: when the worker is asleep the caller runs
//! both halves, see `docs/performance.md`). Measured on the 2-core
//! machine of `docs/performance.md`, a loop reading data another core had just written ran 3×
//! slower than the same loop on the core that wrote it, and work-stealing's scattered chunks
//! made a parallel step slower than a serial one; this is why *every* loop over the cloud's
//! arrays runs here, streaming ones included, not only the costly ones. A loop of one chunk, or
//! a pool of one thread, runs in place.

use rayon::prelude::*;
use snare_engine::Real;

/// Items per chunk of a loop over spheres, pairs or slots.
pub const CHUNK: usize = 1024;

/// DOFs per chunk of a streaming loop over DOFs: a chunk of spheres' three coordinates, so in a
/// cloud without threads the blocks of sphere loops and of DOF loops cover the same spheres.
pub const STREAM: usize = 3 * CHUNK;

/// Whether rayon has more than one thread to give.
pub fn threads() -> bool {
    rayon::current_num_threads() > 1
}

/// `f()` on a rayon pool of its own with `threads` threads (to compare thread counts in one
/// process, as the determinism tests do).
pub fn with_threads<R: Send>(threads: usize, f: impl FnOnce() -> R + Send) -> R {
    rayon::ThreadPoolBuilder::new()
        .num_threads(threads)
        .build()
        .expect("a thread pool")
        .install(f)
}

/// The smallest block, in chunks, rayon may split off: one contiguous block per thread. Rayon
/// splits a range while half of it is at least this long, so it is the floor of the share (a
/// ceiling kept an odd number of chunks, 13 say, from splitting at all on two threads).
fn block(chunks: usize) -> usize {
    (chunks / rayon::current_num_threads()).max(1)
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
        let block = block(parts.len());
        out.par_chunks_mut(chunk)
            .zip(parts.par_iter_mut())
            .enumerate()
            .with_min_len(block)
            .for_each(|(i, (o, p))| f(i, o, p));
    } else {
        for (i, (o, p)) in out.chunks_mut(chunk).zip(parts).enumerate() {
            f(i, o, p);
        }
    }
}

/// `f(chunk of a, chunk of b, chunk of c)` over the chunks of length `chunk` of three slices of
/// one length (the elementwise vector updates of a stepper).
pub fn zip3<A: Send, B: Send, C: Sync>(
    a: &mut [A],
    b: &mut [B],
    c: &[C],
    chunk: usize,
    f: impl Fn(&mut [A], &mut [B], &[C]) + Sync + Send,
) {
    if threads() && a.len() > chunk {
        let block = block(a.len().div_ceil(chunk));
        a.par_chunks_mut(chunk)
            .zip(b.par_chunks_mut(chunk))
            .zip(c.par_chunks(chunk))
            .with_min_len(block)
            .for_each(|((a, b), c)| f(a, b, c));
    } else {
        f(a, b, c);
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
        let chunks = n.div_ceil(chunk);
        (0..chunks)
            .into_par_iter()
            .with_min_len(block(chunks))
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
    /// item once (a chunk dropped or visited twice would change the sum and the copy).
    #[test]
    fn same_bits_on_any_pool() {
        let x: Vec<Real> = (0..10_000)
            .map(|i| (i as Real * 0.37).sin() * 1e3)
            .collect();
        let run = |threads: usize| {
            with_threads(threads, || {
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
