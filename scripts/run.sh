#!/usr/bin/env bash
# The main job: install what is missing, build, and render the built-in synthetic colon
# (generated and cached on first use), then verify that leaping changed no pixel.
set -euo pipefail
root=$(cd "$(dirname "$0")/.." && pwd)
"$root/scripts/install-deps.sh"
"$root/scripts/build.sh" "$root/build"
exe="$root/build/app/leapscope"
"$exe" render --out "$root/leapscope-colon.png" --stats "$root/leapscope-colon.stats.json" "$@"
"$exe" verify
echo "image: $root/leapscope-colon.png"
