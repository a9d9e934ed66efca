//! Defines `cfg(threads)`: the build runs work on several threads — every native build, and the WebAssembly build
//! made with `+atomics` (shared memory, Web Workers through wasm-bindgen-rayon; `scripts/build-web.sh`).

fn main() {
    println!("cargo::rustc-check-cfg=cfg(threads)");
    let wasm = std::env::var("CARGO_CFG_TARGET_ARCH").is_ok_and(|a| a == "wasm32");
    let atomics = std::env::var("CARGO_CFG_TARGET_FEATURE").is_ok_and(|f| f.split(',').any(|x| x == "atomics"));
    if !wasm || atomics {
        println!("cargo::rustc-cfg=threads");
    }
    println!("cargo::rerun-if-changed=build.rs");
}
