#!/usr/bin/env bash
# Builds the wasm solver and serves the demo on localhost.
set -euo pipefail
cd "$(dirname "$0")/.."
bash scripts/build-web.sh
exec node scripts/serve.mjs www
