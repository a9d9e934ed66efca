#!/usr/bin/env bash
# Installs what the build and the tests need, only where it is missing (safe to run again):
# the wasm32 target, rustfmt, clippy and the standard library's source, wasm-bindgen-cli at the version in Cargo.lock, Debian's Chromium and
# ChromeDriver, and the npm packages.
set -euo pipefail
cd "$(dirname "$0")/.."
say() { echo "[setup] $*"; }

if ! rustup target list --installed | grep -qx wasm32-unknown-unknown; then
  say "adding the wasm32-unknown-unknown target"
  rustup target add wasm32-unknown-unknown
fi
# rust-src: the threaded WebAssembly build rebuilds the standard library with atomics (scripts/build-web.sh).
for component in rustfmt clippy rust-src; do
  if ! rustup component list --installed | grep -q "^${component}"; then
    say "adding ${component}"
    rustup component add "${component}"
  fi
done

if [ ! -f Cargo.lock ]; then cargo generate-lockfile; fi
want=$(awk '/^name = "wasm-bindgen"$/ { getline; gsub(/version = |"/, ""); print; exit }' Cargo.lock)
have=$( (wasm-bindgen --version 2>/dev/null || true) | awk '{ print $2 }')
if [ -z "${want}" ]; then echo "[setup] no wasm-bindgen in Cargo.lock" >&2; exit 1; fi
if [ "${have}" != "${want}" ] || ! command -v wasm-bindgen-test-runner >/dev/null; then
  say "installing wasm-bindgen-cli ${want} (takes a few minutes once)"
  cargo install wasm-bindgen-cli --version "${want}" --force
fi

if ! command -v chromium >/dev/null || ! command -v chromedriver >/dev/null; then
  say "installing chromium and chromium-driver"
  sudo=""
  if [ "$(id -u)" -ne 0 ]; then sudo="sudo"; fi
  ${sudo} apt-get update -qq
  DEBIAN_FRONTEND=noninteractive ${sudo} apt-get install -y -qq chromium chromium-driver >/dev/null
fi

if [ ! -d node_modules ] || [ package.json -nt node_modules ] || { [ -f package-lock.json ] && [ package-lock.json -nt node_modules ]; }; then
  say "installing npm packages"
  npm install --no-audit --no-fund --loglevel=error
  touch node_modules
fi
