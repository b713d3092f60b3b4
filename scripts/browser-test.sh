#!/usr/bin/env bash
# Browser test of the web studio: `aris serve examples/braun1980-hydraulic.toml --port 0` driven
# by headless Chromium (Debian's `chromium`, installed with apt-get when missing) through
# playwright-core (npm ci from crates/aris-serve/browser-test/; no browser download). Saves
# target/serve-screenshot.png. Runs in well under 2 minutes once chromium and the debug binary
# are there.
set -euo pipefail
cd "$(dirname "$0")/.."
root=$PWD

if ! command -v chromium >/dev/null 2>&1; then
  echo "browser-test: installing Debian's chromium"
  apt-get update -qq
  DEBIAN_FRONTEND=noninteractive apt-get install -y -qq chromium >/dev/null
fi
(cd crates/aris-serve/browser-test && npm ci --no-audit --no-fund --loglevel=error)

cargo build -q -p aris-cli --bin aris
aris="$root/target/debug/aris"
model=examples/braun1980-hydraulic.toml
before=$(sha256sum "$model")

out=$(mktemp)
"$aris" serve "$model" --port 0 >"$out" 2>&1 &
pid=$!
cleanup() { kill "$pid" 2>/dev/null || true; wait "$pid" 2>/dev/null || true; rm -f "$out"; }
trap cleanup EXIT

port=
for _ in $(seq 1 100); do
  port=$(sed -n 's/.*(port \([0-9]*\)).*/\1/p' "$out" | head -n 1)
  [ -n "$port" ] && break
  if ! kill -0 "$pid" 2>/dev/null; then cat "$out"; echo "browser-test: aris serve exited"; exit 1; fi
  sleep 0.1
done
[ -n "$port" ] || { cat "$out"; echo "browser-test: no port printed"; exit 1; }
echo "browser-test: aris serve on port $port"

node crates/aris-serve/browser-test/test.mjs "http://127.0.0.1:$port/" "$aris" "$model" "$root/target/serve-screenshot.png"
kill -0 "$pid" || { echo "browser-test: the server died"; exit 1; }
[ "$(sha256sum "$model")" = "$before" ] || { echo "browser-test: the model file changed"; exit 1; }
