//! Deterministic data parallelism: work is cut into fixed chunks, run on rayon's threads natively and one after
//! another on wasm32, and partial results are combined in chunk order — so results are bit-identical whatever the
//! number of threads, natively and in the browser.

/// Nodes per chunk.
pub const CHUNK: usize = 2048;

/// Runs `f` on a thread of rayon's pool (natively; directly on wasm32), so that the parallel regions inside it start
/// from a worker instead of being handed over from the calling thread and waited for: each region of the solver
/// (~25 per L-BFGS iteration, many small) then costs no cross-thread wake-up.
#[cfg(not(target_arch = "wasm32"))]
pub fn run_on_worker<R: Send>(f: impl FnOnce() -> R + Send) -> R {
    rayon::scope(|_| f())
}

/// On wasm32 (one thread) `f` runs directly.
#[cfg(target_arch = "wasm32")]
pub fn run_on_worker<R>(f: impl FnOnce() -> R) -> R {
    f()
}

/// `Send` natively, where work moves between threads; nothing on wasm32 (one thread, and the browser's handles are
/// not `Send`).
#[cfg(not(target_arch = "wasm32"))]
pub trait MaybeSend: Send {}
#[cfg(not(target_arch = "wasm32"))]
impl<T: Send> MaybeSend for T {}
#[cfg(target_arch = "wasm32")]
pub trait MaybeSend {}
#[cfg(target_arch = "wasm32")]
impl<T> MaybeSend for T {}

/// Calls `f(first_index, chunk)` for consecutive chunks of `data` of `chunk * stride` elements (`stride` elements per
/// item), in parallel where available.
pub fn for_each_chunk<T: Send>(data: &mut [T], stride: usize, f: impl Fn(usize, &mut [T]) + Sync + Send) {
    let size = CHUNK * stride;
    #[cfg(not(target_arch = "wasm32"))]
    {
        use rayon::prelude::*;
        data.par_chunks_mut(size).enumerate().for_each(|(c, part)| f(c * CHUNK, part));
    }
    #[cfg(target_arch = "wasm32")]
    {
        for (c, part) in data.chunks_mut(size).enumerate() {
            f(c * CHUNK, part);
        }
    }
}

/// Calls `f(first_index, block)` for consecutive blocks of `block_len` elements of `data`, in parallel where
/// available (a block size of the caller's choosing, fixed by it so that results do not depend on the threads).
pub fn for_each_block<T: Send>(data: &mut [T], block_len: usize, f: impl Fn(usize, &mut [T]) + Sync + Send) {
    let size = block_len.max(1);
    #[cfg(not(target_arch = "wasm32"))]
    {
        use rayon::prelude::*;
        data.par_chunks_mut(size).enumerate().for_each(|(c, part)| f(c * size, part));
    }
    #[cfg(target_arch = "wasm32")]
    {
        for (c, part) in data.chunks_mut(size).enumerate() {
            f(c * size, part);
        }
    }
}

/// Like [`for_each_chunk`], with a result per chunk, returned in chunk order.
pub fn map_chunks<T: Send, R: Send>(
    data: &mut [T],
    stride: usize,
    f: impl Fn(usize, &mut [T]) -> R + Sync + Send,
) -> Vec<R> {
    let size = CHUNK * stride;
    #[cfg(not(target_arch = "wasm32"))]
    {
        use rayon::prelude::*;
        data.par_chunks_mut(size).enumerate().map(|(c, part)| f(c * CHUNK, part)).collect()
    }
    #[cfg(target_arch = "wasm32")]
    {
        data.chunks_mut(size).enumerate().map(|(c, part)| f(c * CHUNK, part)).collect()
    }
}

/// Sorts `v` (unstably: callers sort keys without equal elements, so the order is the same on any number of
/// threads), in parallel where available.
pub fn sort_unstable<T: Ord + Send>(v: &mut [T]) {
    #[cfg(not(target_arch = "wasm32"))]
    {
        use rayon::prelude::*;
        v.par_sort_unstable();
    }
    #[cfg(target_arch = "wasm32")]
    v.sort_unstable();
}

/// The `Some` results of `f(i)` for `i in 0..n`, in index order (in parallel where available).
pub fn filter_map_range<T: Send>(n: usize, f: impl Fn(usize) -> Option<T> + Sync + Send) -> Vec<T> {
    #[cfg(not(target_arch = "wasm32"))]
    {
        use rayon::prelude::*;
        (0..n).into_par_iter().with_min_len(CHUNK).filter_map(f).collect()
    }
    #[cfg(target_arch = "wasm32")]
    {
        (0..n).filter_map(f).collect()
    }
}

/// `Σ_i f(i)` for `i in 0..n`, summed per chunk and then in chunk order.
pub fn sum_range(n: usize, f: impl Fn(usize) -> f64 + Sync + Send) -> f64 {
    let chunks = n.div_ceil(CHUNK);
    let partial = |c: usize| (c * CHUNK..((c + 1) * CHUNK).min(n)).map(&f).sum::<f64>();
    #[cfg(not(target_arch = "wasm32"))]
    let parts: Vec<f64> = {
        use rayon::prelude::*;
        (0..chunks).into_par_iter().map(partial).collect()
    };
    #[cfg(target_arch = "wasm32")]
    let parts: Vec<f64> = (0..chunks).map(partial).collect();
    parts.iter().sum()
}

/// Like [`for_each_chunk_pair`] for two arrays of the same `stride`, with a result per chunk, in chunk order.
pub fn map_chunks_pair<A: Send, B: Send, R: Send>(
    a: &mut [A],
    b: &mut [B],
    stride: usize,
    f: impl Fn(usize, &mut [A], &mut [B]) -> R + Sync + Send,
) -> Vec<R> {
    let size = CHUNK * stride;
    #[cfg(not(target_arch = "wasm32"))]
    {
        use rayon::prelude::*;
        a.par_chunks_mut(size)
            .zip(b.par_chunks_mut(size))
            .enumerate()
            .map(|(c, (pa, pb))| f(c * CHUNK, pa, pb))
            .collect()
    }
    #[cfg(target_arch = "wasm32")]
    {
        a.chunks_mut(size).zip(b.chunks_mut(size)).enumerate().map(|(c, (pa, pb))| f(c * CHUNK, pa, pb)).collect()
    }
}

/// Like [`map_chunks_pair`] for three arrays of the same `stride`.
pub fn map_chunks_triple<A: Send, B: Send, C: Send, R: Send>(
    a: &mut [A],
    b: &mut [B],
    c: &mut [C],
    stride: usize,
    f: impl Fn(usize, &mut [A], &mut [B], &mut [C]) -> R + Sync + Send,
) -> Vec<R> {
    let size = CHUNK * stride;
    #[cfg(not(target_arch = "wasm32"))]
    {
        use rayon::prelude::*;
        a.par_chunks_mut(size)
            .zip(b.par_chunks_mut(size))
            .zip(c.par_chunks_mut(size))
            .enumerate()
            .map(|(k, ((pa, pb), pc))| f(k * CHUNK, pa, pb, pc))
            .collect()
    }
    #[cfg(target_arch = "wasm32")]
    {
        a.chunks_mut(size)
            .zip(b.chunks_mut(size))
            .zip(c.chunks_mut(size))
            .enumerate()
            .map(|(k, ((pa, pb), pc))| f(k * CHUNK, pa, pb, pc))
            .collect()
    }
}

/// Calls `f(first_index, a_chunk, b_chunk)` on matching chunks of `a` (`CHUNK` items) and `b` (`CHUNK * stride_b`
/// elements), in parallel where available.
pub fn for_each_chunk_pair<A: Send, B: Send>(
    a: &mut [A],
    b: &mut [B],
    stride_b: usize,
    f: impl Fn(usize, &mut [A], &mut [B]) + Sync + Send,
) {
    #[cfg(not(target_arch = "wasm32"))]
    {
        use rayon::prelude::*;
        a.par_chunks_mut(CHUNK)
            .zip(b.par_chunks_mut(CHUNK * stride_b))
            .enumerate()
            .for_each(|(c, (pa, pb))| f(c * CHUNK, pa, pb));
    }
    #[cfg(target_arch = "wasm32")]
    {
        for (c, (pa, pb)) in a.chunks_mut(CHUNK).zip(b.chunks_mut(CHUNK * stride_b)).enumerate() {
            f(c * CHUNK, pa, pb);
        }
    }
}

/// Elements of the flat vectors the vector kernels below work on at once.
const FLAT: usize = 3 * CHUNK;

/// `a·b` in one thread, with four interleaved partial sums (a fixed order: deterministic).
#[inline]
pub fn dot_serial(a: &[f64], b: &[f64]) -> f64 {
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
    let n = a.len().div_ceil(FLAT);
    let partial = |c: usize| {
        let (s, e) = (c * FLAT, ((c + 1) * FLAT).min(a.len()));
        dot_serial(&a[s..e], &b[s..e])
    };
    #[cfg(not(target_arch = "wasm32"))]
    let parts: Vec<f64> = {
        use rayon::prelude::*;
        (0..n).into_par_iter().map(partial).collect()
    };
    #[cfg(target_arch = "wasm32")]
    let parts: Vec<f64> = (0..n).map(partial).collect();
    parts.iter().sum()
}
