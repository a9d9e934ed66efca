//! Deterministic data parallelism: work is cut into fixed chunks, run on several threads natively (the chunked
//! primitives on the spinning helpers of `team`, sorting and the rest on rayon's pool), the same on rayon's pool of
//! Web Workers in the threaded browser build (`cfg(threads)` on wasm32: built with `+atomics`, see `build.rs`), and
//! one after another in the one-thread browser build; partial results are combined in chunk order — so results are
//! bit-identical whatever the number of threads, natively and in the browser.

#[cfg(threads)]
mod team;

#[cfg(all(threads, target_arch = "wasm32"))]
pub use team::set_browser_threads;

/// The threads the chunked primitives run on (1 in the one-thread browser build).
pub fn threads() -> usize {
    #[cfg(threads)]
    {
        team::threads()
    }
    #[cfg(not(threads))]
    {
        1
    }
}

/// Nodes per chunk.
pub const CHUNK: usize = 2048;

/// Runs `f` on a thread of rayon's pool (natively; directly on wasm32), so that the rayon regions inside it (sorting,
/// [`filter_map_range`], a chunked primitive while another thread's region holds the team) start from a worker
/// instead of being handed over from the calling thread and waited for. The chunked primitives' regions do not
/// depend on it (measured: the same times on sphere_19k and fandisk without it).
#[cfg(not(target_arch = "wasm32"))]
pub fn run_on_worker<R: Send>(f: impl FnOnce() -> R + Send) -> R {
    rayon::scope(|_| f())
}

/// On wasm32 `f` runs directly (in the threaded build the caller is the solver's Web Worker, which may block while
/// rayon's workers run a region).
#[cfg(target_arch = "wasm32")]
pub fn run_on_worker<R>(f: impl FnOnce() -> R) -> R {
    f()
}

/// `(a(), b())`, side by side on rayon's pool where there are threads, one after the other otherwise.
#[cfg(threads)]
pub(crate) fn join<A: Send, B: Send>(a: impl FnOnce() -> A + Send, b: impl FnOnce() -> B + Send) -> (A, B) {
    rayon::join(a, b)
}

/// Without threads, `a` then `b`.
#[cfg(not(threads))]
pub(crate) fn join<A, B>(a: impl FnOnce() -> A, b: impl FnOnce() -> B) -> (A, B) {
    (a(), b())
}

/// `Send` where there are threads, where work moves between them; nothing in the one-thread browser build (whose
/// browser handles are not `Send`).
#[cfg(threads)]
pub trait MaybeSend: Send {}
#[cfg(threads)]
impl<T: Send> MaybeSend for T {}
#[cfg(not(threads))]
pub trait MaybeSend {}
#[cfg(not(threads))]
impl<T> MaybeSend for T {}

/// Runs `f(c, parts[c])` for every part, in parallel on the `team` module's threads (whose idle helpers spin before
/// they park; natively and in the threaded browser build), one after another otherwise; the results in part order.
pub(crate) fn map_parts<P: Send, R: Send>(parts: Vec<P>, f: impl Fn(usize, P) -> R + Sync) -> Vec<R> {
    #[cfg(threads)]
    {
        use std::sync::Mutex;
        if parts.len() > 1 {
            let cells: Vec<Mutex<(Option<P>, Option<R>)>> =
                parts.into_iter().map(|p| Mutex::new((Some(p), None))).collect();
            team::run(cells.len(), &|c| {
                let mut cell = cells[c].lock().unwrap_or_else(|e| e.into_inner());
                if let Some(part) = cell.0.take() {
                    cell.1 = Some(f(c, part));
                }
            });
            // `team::run` returns once every index ran (a panic in one is resumed there), so every cell has its result.
            return cells
                .into_iter()
                .map(|cell| cell.into_inner().unwrap_or_else(|e| e.into_inner()).1.expect("every part ran"))
                .collect();
        }
    }
    parts.into_iter().enumerate().map(|(c, p)| f(c, p)).collect()
}

/// Calls `f(first_index, chunk)` for consecutive chunks of `data` of `chunk * stride` elements (`stride` elements per
/// item), in parallel where available.
pub fn for_each_chunk<T: Send>(data: &mut [T], stride: usize, f: impl Fn(usize, &mut [T]) + Sync + Send) {
    map_chunks(data, stride, f);
}

/// Calls `f(first_index, block)` for consecutive blocks of `block_len` elements of `data`, in parallel where
/// available (a block size of the caller's choosing, fixed by it so that results do not depend on the threads).
pub(crate) fn for_each_block<T: Send>(data: &mut [T], block_len: usize, f: impl Fn(usize, &mut [T]) + Sync + Send) {
    let size = block_len.max(1);
    map_parts(data.chunks_mut(size).collect(), |c, part| f(c * size, part));
}

/// Like [`for_each_chunk`], with a result per chunk, returned in chunk order.
pub(crate) fn map_chunks<T: Send, R: Send>(
    data: &mut [T],
    stride: usize,
    f: impl Fn(usize, &mut [T]) -> R + Sync + Send,
) -> Vec<R> {
    map_parts(data.chunks_mut(CHUNK * stride).collect(), |c, part| f(c * CHUNK, part))
}

/// Sorts `v` (unstably: callers sort keys without equal elements, so the order is the same on any number of
/// threads), in parallel where available.
pub fn sort_unstable<T: Ord + Send>(v: &mut [T]) {
    #[cfg(threads)]
    {
        use rayon::prelude::*;
        v.par_sort_unstable();
    }
    #[cfg(not(threads))]
    v.sort_unstable();
}

/// The `Some` results of `f(i)` for `i in 0..n`, in index order (in parallel where available).
pub(crate) fn filter_map_range<T: Send>(n: usize, f: impl Fn(usize) -> Option<T> + Sync + Send) -> Vec<T> {
    #[cfg(threads)]
    {
        use rayon::prelude::*;
        (0..n).into_par_iter().with_min_len(CHUNK).filter_map(f).collect()
    }
    #[cfg(not(threads))]
    {
        (0..n).filter_map(f).collect()
    }
}

/// `Σ_i f(i)` for `i in 0..n`, summed per chunk and then in chunk order.
pub(crate) fn sum_range(n: usize, f: impl Fn(usize) -> f64 + Sync + Send) -> f64 {
    let ranges: Vec<_> = (0..n.div_ceil(CHUNK)).map(|c| c * CHUNK..((c + 1) * CHUNK).min(n)).collect();
    map_parts(ranges, |_, range| range.map(&f).sum::<f64>()).iter().sum()
}

/// Like [`for_each_chunk_pair`] for two arrays of the same `stride`, with a result per chunk, in chunk order.
pub(crate) fn map_chunks_pair<A: Send, B: Send, R: Send>(
    a: &mut [A],
    b: &mut [B],
    stride: usize,
    f: impl Fn(usize, &mut [A], &mut [B]) -> R + Sync + Send,
) -> Vec<R> {
    let size = CHUNK * stride;
    map_parts(a.chunks_mut(size).zip(b.chunks_mut(size)).collect(), |c, (pa, pb)| f(c * CHUNK, pa, pb))
}

/// Like [`map_chunks_pair`] for three arrays of the same `stride`.
pub(crate) fn map_chunks_triple<A: Send, B: Send, C: Send, R: Send>(
    a: &mut [A],
    b: &mut [B],
    c: &mut [C],
    stride: usize,
    f: impl Fn(usize, &mut [A], &mut [B], &mut [C]) -> R + Sync + Send,
) -> Vec<R> {
    let size = CHUNK * stride;
    let parts = a.chunks_mut(size).zip(b.chunks_mut(size)).zip(c.chunks_mut(size)).map(|((pa, pb), pc)| (pa, pb, pc));
    map_parts(parts.collect(), |k, (pa, pb, pc)| f(k * CHUNK, pa, pb, pc))
}

/// Calls `f(first_index, a_chunk, b_chunk)` on matching chunks of `a` (`CHUNK` items) and `b` (`CHUNK * stride_b`
/// elements), in parallel where available.
pub(crate) fn for_each_chunk_pair<A: Send, B: Send>(
    a: &mut [A],
    b: &mut [B],
    stride_b: usize,
    f: impl Fn(usize, &mut [A], &mut [B]) + Sync + Send,
) {
    map_parts(a.chunks_mut(CHUNK).zip(b.chunks_mut(CHUNK * stride_b)).collect(), |c, (pa, pb)| f(c * CHUNK, pa, pb));
}

/// Elements of the flat vectors the vector kernels below work on at once.
const FLAT: usize = 3 * CHUNK;

/// `a·b` in one thread, with four interleaved partial sums (a fixed order: deterministic).
#[inline]
pub(crate) fn dot_serial(a: &[f64], b: &[f64]) -> f64 {
    let mut acc = [0.0; 4];
    let (ca, cb) = (a.chunks_exact(4), b.chunks_exact(4));
    let tail: f64 = ca.remainder().iter().zip(cb.remainder()).map(|(x, y)| x * y).sum();
    for (x, y) in ca.zip(cb) {
        for l in 0..4 {
            acc[l] += x[l] * y[l];
        }
    }
    (acc[0] + acc[1]) + (acc[2] + acc[3]) + tail
}

/// `a·b`, chunked and summed in order.
pub fn dot(a: &[f64], b: &[f64]) -> f64 {
    map_parts(a.chunks(FLAT).zip(b.chunks(FLAT)).collect(), |_, (pa, pb)| dot_serial(pa, pb)).iter().sum()
}
