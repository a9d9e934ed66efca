#!/usr/bin/env bash
# Builds the page's WebAssembly (release): the one-thread build (renderer and solver) into www/pkg, and the threaded
# solver (shared memory, rayon on Web Workers; no renderer) into www/pkg-threads, which the solver worker loads where
# the page is cross-origin isolated. The threaded build needs the standard library rebuilt with atomics
# (`-Z build-std`, on the stable toolchain through RUSTC_BOOTSTRAP) and its own target directory (other RUSTFLAGS).
# With --dist DIR, also copies the static site to DIR.
set -euo pipefail
cd "$(dirname "$0")/.."
bash scripts/ensure-tools.sh
cargo build --release --lib --target wasm32-unknown-unknown
wasm-bindgen --target web --no-typescript --out-dir www/pkg target/wasm32-unknown-unknown/release/crossframe.wasm
# The linker makes the memory shared and imported (its maximum 4 GiB, wasm32's whole address space, which the mesh
# caps assume) and exports the thread-local storage hooks wasm-bindgen's thread support calls.
link="--shared-memory --import-memory --max-memory=4294967296 --export=__wasm_init_tls --export=__tls_size"
link="${link} --export=__tls_align --export=__tls_base"
RUSTC_BOOTSTRAP=1 RUSTFLAGS="-C target-feature=+atomics,+bulk-memory $(printf -- ' -C link-arg=%s' ${link})" \
  cargo build --release --lib --target wasm32-unknown-unknown -Z build-std=panic_abort,std --target-dir target/wasm-threads
rm -rf www/pkg-threads
wasm-bindgen --target web --no-typescript --out-dir www/pkg-threads \
  target/wasm-threads/wasm32-unknown-unknown/release/crossframe.wasm
if [ "${1:-}" = "--dist" ]; then
  out="${2:-dist}"
  rm -rf "${out}"
  mkdir -p "${out}"
  cp -r www/. "${out}/"
  echo "static site in ${out}/ (serve it with any static file server)"
fi
