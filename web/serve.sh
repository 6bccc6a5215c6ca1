#!/usr/bin/env bash
# Builds the web sandbox (web/build.sh, same arguments) and serves it on
# http://127.0.0.1:${PORT:-8080} until Ctrl-C. Open ?scene=NAME for another play scene,
# ?set=PATH=VALUE to override a field (as `tidepool run --set`).
set -euo pipefail
cd "$(dirname "$0")/.."
web/build.sh "$@"
port="${PORT:-8080}"
echo "web: http://127.0.0.1:$port/" >&2
exec python3 web/serve.py web/dist "$port"
