#!/usr/bin/env bash
# Opens an aris report in headless Chromium (Debian's `chromium` package) and fails if the
# page logs any console error or fails to load a resource; writes a full-page screenshot.
#   scripts/check-report-in-browser.sh DIR/index.html [shot.png]
# Not part of CI (it needs Chromium: `apt-get install chromium`).
set -euo pipefail
page=$(realpath "$1")
shot=${2:-report-screenshot.png}
profile=$(mktemp -d)
trap 'rm -rf "$profile"' EXIT
log=$(mktemp)
chromium --headless --no-sandbox --disable-gpu --disable-quic --no-first-run \
  --disable-background-networking --disable-component-update --disable-sync \
  --user-data-dir="$profile" --window-size=1200,5200 --enable-logging=stderr --v=0 \
  --screenshot="$shot" "file://$page" 2>"$log" || { cat "$log"; exit 1; }
# Console messages from the page are logged as CONSOLE(...); resource failures as net::ERR.
if grep -E 'CONSOLE|net::ERR|Uncaught' "$log"; then
  echo "the page logged errors (above)"; exit 1
fi
echo "loaded without console errors; screenshot: $shot"
