#!/usr/bin/env bash
# Every test: formatting, clippy (native, wasm32 and its threaded build), native tests, the wasm tests in headless Chromium, and the
# browser smoke test of the demo page.
set -euo pipefail
cd "$(dirname "$0")/.."
bash scripts/ensure-tools.sh

step() { echo; echo "==== $* ===="; }

step "cargo fmt --check"
cargo fmt --check

step "clippy (native)"
cargo clippy --all-targets -- -D warnings

step "clippy (wasm32)"
cargo clippy --all-targets --target wasm32-unknown-unknown -- -D warnings

step "clippy (wasm32, threaded build)"
RUSTC_BOOTSTRAP=1 RUSTFLAGS="-C target-feature=+atomics,+bulk-memory" \
  cargo clippy --lib --target wasm32-unknown-unknown -Z build-std=panic_abort,std --target-dir target/wasm-threads-check \
  -- -D warnings

step "native tests"
cargo test --release

step "wasm tests in headless Chromium (wasm-bindgen-test)"
CARGO_TARGET_WASM32_UNKNOWN_UNKNOWN_RUNNER=wasm-bindgen-test-runner \
CHROMEDRIVER="$(command -v chromedriver)" \
WASM_BINDGEN_TEST_TIMEOUT=600 \
  cargo test --release --target wasm32-unknown-unknown \
    --test sh_properties --test frame_properties --test energy_properties --test analysis_properties \
    --test tetrahedralize_properties --test share_links --test solver_stepping --test multigrid_properties --test field_structure \
    --test parameterization_properties --test hexdom_properties --test view_properties

step "demo page in headless Chromium (WebGL2)"
bash scripts/build-web.sh
node --test tests/e2e/

step "demo page in headless Chromium (WebGPU on SwiftShader)"
CROSSFRAME_BACKEND=webgpu node --test tests/e2e/
