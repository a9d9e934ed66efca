#!/usr/bin/env bash
# Builds the wasm solver (release) into www/pkg. With --dist DIR, also copies the static site to DIR.
set -euo pipefail
cd "$(dirname "$0")/.."
bash scripts/ensure-tools.sh
cargo build --release --lib --target wasm32-unknown-unknown
wasm-bindgen --target web --no-typescript --out-dir www/pkg target/wasm32-unknown-unknown/release/crossframe.wasm
if [ "${1:-}" = "--dist" ]; then
  out="${2:-dist}"
  rm -rf "${out}"
  mkdir -p "${out}"
  cp -r www/. "${out}/"
  echo "static site in ${out}/ (serve it with any static file server)"
fi
