//! What a parallel region costs (`crossframe::parallel`, natively): `cargo run --release --example parallel_bench`.
//!
//! Each round is a stretch of serial work and then one region of `CHUNKS` chunks of busy work, as the solver's
//! iterations are. Printed: the time a round takes beyond its serial part and its ideal parallel part (`work / T`
//! for `T` threads), in µs, for `crossframe::parallel::for_each_chunk` and, for comparison, the same chunks through
//! rayon (whose idle workers park within ~20 µs, so a short region after a serial stretch mostly runs on the
//! calling thread alone).
use std::time::Instant;

const CHUNKS: usize = 8;

fn busy(microseconds: f64) -> f64 {
    let t = Instant::now();
    let mut x = 0.0;
    while t.elapsed().as_secs_f64() * 1e6 < microseconds {
        x += 1.0;
    }
    x
}

#[cfg(not(target_arch = "wasm32"))]
fn rayon_chunks(data: &mut [f64], microseconds: f64) {
    use rayon::prelude::*;
    data.par_chunks_mut(crossframe::parallel::CHUNK).for_each(|part| part[0] += busy(microseconds));
}

#[cfg(target_arch = "wasm32")]
fn rayon_chunks(data: &mut [f64], microseconds: f64) {
    data.chunks_mut(crossframe::parallel::CHUNK).for_each(|part| part[0] += busy(microseconds));
}

fn main() {
    let threads = threads();
    println!("{threads} threads; region = {CHUNKS} chunks");
    println!("| serial µs | region work µs | crossframe::parallel overhead µs | rayon overhead µs |");
    println!("|---|---|---|---|");
    for &serial in &[5.0, 50.0, 300.0] {
        for &work in &[100.0, 1000.0] {
            let rounds = 500;
            let mut data = vec![0.0f64; CHUNKS * crossframe::parallel::CHUNK];
            let t = Instant::now();
            crossframe::parallel::run_on_worker(|| {
                for _ in 0..rounds {
                    busy(serial);
                    crossframe::parallel::for_each_chunk(&mut data, 1, |_, part| {
                        part[0] += busy(work / CHUNKS as f64);
                    });
                }
            });
            let ours = t.elapsed().as_secs_f64() * 1e6 / rounds as f64 - serial - work / threads;
            let t = Instant::now();
            crossframe::parallel::run_on_worker(|| {
                for _ in 0..rounds {
                    busy(serial);
                    rayon_chunks(&mut data, work / CHUNKS as f64);
                }
            });
            let theirs = t.elapsed().as_secs_f64() * 1e6 / rounds as f64 - serial - work / threads;
            println!("| {serial} | {work} | {ours:.1} | {theirs:.1} |");
        }
    }
}

#[cfg(not(target_arch = "wasm32"))]
fn threads() -> f64 {
    rayon::current_num_threads() as f64
}

#[cfg(target_arch = "wasm32")]
fn threads() -> f64 {
    1.0
}
