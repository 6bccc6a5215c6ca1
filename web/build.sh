#!/usr/bin/env bash
# The web build: the sandbox for wasm32 (WebGL2) with the dam break bundled, into web/pkg.
# Needs wasm-bindgen-cli of the version in Cargo.lock:
#   cargo install wasm-bindgen-cli --version =$(grep -A1 'name = "wasm-bindgen"' Cargo.lock | sed -n 's/version = "\(.*\)"/\1/p')
# Then serve the folder: python3 -m http.server 8080 --bind 127.0.0.1 --directory web
set -euo pipefail
cd "$(dirname "$0")/.."
want=$(grep -A1 '^name = "wasm-bindgen"$' Cargo.lock | sed -n 's/^version = "\(.*\)"$/\1/p')
have=$(wasm-bindgen --version 2>/dev/null | awk '{print $2}' || true)
if [ "$have" != "$want" ]; then
    echo "web: wasm-bindgen $want needed (have: ${have:-none}): cargo install wasm-bindgen-cli --version =$want" >&2
    exit 1
fi
cargo build --release --target wasm32-unknown-unknown --bin tidepool
wasm-bindgen --target web --no-typescript --remove-name-section --out-dir web/pkg --out-name tidepool \
    "${CARGO_TARGET_DIR:-target}/wasm32-unknown-unknown/release/tidepool.wasm"
ls -l web/pkg
