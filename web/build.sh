#!/usr/bin/env bash
# The web build: the sandbox for wasm32 with every play scene bundled, into a static folder
# ready to host (web/dist: index.html, webgl2/, webgpu/). The page loads the WebGPU build where
# the browser has WebGPU and the WebGL2 one otherwise.
#
#   web/build.sh                 both renderers
#   web/build.sh --webgl2-only   the WebGL2 build alone (half the build time; every browser)
#   web/build.sh --no-wasm-opt   skip wasm-opt (5 minutes on 2 cores; the tests do not need it)
#
# Installs the tools it needs from the crate registry: wasm-bindgen-cli (the version in
# Cargo.lock) and, unless --no-wasm-opt, wasm-opt (binaryen 116 built from source by
# `cargo install wasm-opt`, about 10 minutes once; Debian's binaryen 108 writes wasm that
# browsers refuse). Writes a gzip (-9) and, where the `brotli` tool is on PATH, a brotli (-q 11)
# copy of the wasm and its JavaScript beside them, which web/serve.py sends to browsers that
# accept them. Prints each wasm's size: raw, gzip and brotli.
set -euo pipefail
cd "$(dirname "$0")/.."

renderers=(webgl2 webgpu)
wasm_opt=1
for arg in "$@"; do
    case "$arg" in
        --webgl2-only) renderers=(webgl2) ;;
        --no-wasm-opt) wasm_opt=0 ;;
        -h | --help) sed -n '2,15p' "$0"; exit 0 ;;
        *) echo "web/build.sh: unknown argument $arg (see --help)" >&2; exit 2 ;;
    esac
done

want=$(grep -A1 '^name = "wasm-bindgen"$' Cargo.lock | sed -n 's/^version = "\(.*\)"$/\1/p')
have=$(wasm-bindgen --version 2>/dev/null | awk '{print $2}' || true)
if [ "$have" != "$want" ]; then
    echo "web: installing wasm-bindgen-cli $want (have: ${have:-none})" >&2
    # --locked first; a registry without one of its locked dependencies gets a fresh resolve.
    cargo install wasm-bindgen-cli --version "=$want" --locked ||
        cargo install wasm-bindgen-cli --version "=$want"
fi
opt=$(wasm-opt --version 2>/dev/null | sed -n 's/^wasm-opt version \([0-9]*\).*/\1/p' || true)
if [ "$wasm_opt" = 1 ] && [ "${opt:-0}" -lt 116 ]; then
    echo "web: installing wasm-opt 0.116.1 (binaryen 116, built from source; have: ${opt:-none})" >&2
    cargo install wasm-opt --version "=0.116.1" --locked ||
        cargo install wasm-opt --version "=0.116.1"
fi
rustup target list --installed | grep -qx wasm32-unknown-unknown ||
    rustup target add wasm32-unknown-unknown

target="${CARGO_TARGET_DIR:-target}"
out=web/dist
rm -rf "$out"
mkdir -p "$out"
for r in "${renderers[@]}"; do
    echo "web: building the $r sandbox (profile web)" >&2
    cargo build --profile web --target wasm32-unknown-unknown --no-default-features \
        --features "$r" --bin tidepool
    wasm-bindgen --target web --no-typescript --remove-name-section --remove-producers-section \
        --out-dir "$out/$r" --out-name tidepool \
        "$target/wasm32-unknown-unknown/web/tidepool.wasm"
    wasm="$out/$r/tidepool_bg.wasm"
    opt=$(wasm-opt --version 2>/dev/null | sed -n 's/^wasm-opt version \([0-9]*\).*/\1/p' || true)
    if [ "$wasm_opt" = 1 ] && [ "${opt:-0}" -ge 116 ]; then
        echo "web: wasm-opt -Oz (binaryen $opt)" >&2
        # The wasm features Rust's wasm32-unknown-unknown emits, no more (--all-features would
        # let binaryen use ones browsers lack).
        wasm-opt -Oz --enable-bulk-memory --enable-mutable-globals --enable-nontrapping-float-to-int \
            --enable-sign-ext --enable-reference-types --enable-multivalue \
            "$wasm" -o "$wasm.opt" && mv "$wasm.opt" "$wasm"
    elif [ "$wasm_opt" = 1 ]; then
        echo "web: no wasm-opt 116 or later on PATH (have: ${opt:-none}); the wasm is not post-optimised" >&2
    fi
    br=0
    for f in "$wasm" "$out/$r/tidepool.js"; do
        gzip -9 -k -f "$f"
        if command -v brotli >/dev/null; then
            brotli -q 11 -f -o "$f.br" "$f"
        fi
    done
    [ -f "$wasm.br" ] && br=$(stat -c %s "$wasm.br")
    raw=$(stat -c %s "$wasm")
    gz=$(stat -c %s "$wasm.gz")
    awk -v r="$r" -v raw="$raw" -v gz="$gz" -v br="$br" \
        'BEGIN { printf "web: %s/tidepool_bg.wasm %.1f MB, gzip %.1f MB, brotli %s\n", r, raw / 1e6, gz / 1e6, (br > 0 ? sprintf("%.1f MB", br / 1e6) : "(no brotli tool)") }'
done
cp web/index.html "$out/"
echo "web: $out is ready to host (web/serve.sh serves it on http://127.0.0.1:8080)" >&2
