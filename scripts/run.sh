#!/usr/bin/env bash
# The main job: install what is missing, build, and fly through the built-in synthetic colon
# (generated and cached on first use) in the window. Without a display, render it headless and
# verify that leaping changed no pixel instead. Arguments go to `leapscope fly`.
set -euo pipefail
root=$(cd "$(dirname "$0")/.." && pwd)
"$root/scripts/install-deps.sh"
"$root/scripts/build.sh" "$root/build"
exe="$root/build/app/leapscope"
if [ -n "${DISPLAY:-}${WAYLAND_DISPLAY:-}" ]; then
  exec "$exe" fly "$@"
fi
echo "no display: rendering the colon headless instead (see README.md for xvfb-run)" >&2
"$exe" render --out "$root/leapscope-colon.png" --stats "$root/leapscope-colon.stats.json"
"$exe" verify
echo "image: $root/leapscope-colon.png"
