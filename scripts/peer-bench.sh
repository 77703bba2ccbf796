#!/usr/bin/env bash
# The peer benchmark: leapscope against VTK 9's vtkFixedPointVolumeRayCastMapper on the same
# volume, views, transfer function, step, image size, shading and threads (README, "Speed").
# Installs VTK (and what else is missing), builds the Release build with it, and runs the
# benchmark, under Xvfb when there is no display. Arguments go to the benchmark, e.g.
#   scripts/peer-bench.sh                          8 views of the built-in colon at 512 x 512
#   scripts/peer-bench.sh --out docs/peer-vtk.jpg  and the middle view side by side
#   scripts/peer-bench.sh --help                   every option
set -euo pipefail
root=$(cd "$(dirname "$0")/.." && pwd)
"$root/scripts/install-deps.sh" --vtk
"$root/scripts/build.sh" "$root/build"
bench="$root/build/tests/leapscope_vtk_peer_bench"
if [ ! -x "$bench" ]; then
  echo "peer-bench.sh: $bench was not built: CMake did not find VTK 9 (see build/CMakeCache.txt)" >&2
  exit 1
fi
if [ -n "${DISPLAY:-}" ]; then
  exec "$bench" "$@"
fi
exec xvfb-run -a -s "-screen 0 1280x800x24" "$bench" "$@"
