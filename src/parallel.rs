//! Deterministic data parallelism: work is cut into fixed chunks, run on rayon's threads natively and one after
//! another on wasm32, and partial results are combined in chunk order — so results are bit-identical whatever the
//! number of threads, natively and in the browser.

/// Nodes per chunk.
pub const CHUNK: usize = 2048;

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
