#!/bin/sh
# CTest peer_bench_vtk: the VTK peer benchmark with --check, under Xvfb (VTK's render window needs
# an X display): two views of the built-in colon at 256 x 256, where leaping must be exact and the
# two renderers' images must show the same folds in the same places; then Neghip unshaded, where
# without the lighting models' difference the images must agree in luminance too (the opacity's
# unit and the transfer function). Exit 77 (skip) only when xvfb-run is not installed.
#   peer_bench_test.sh BENCH OUTDIR CACHEDIR SCENES
#   (CACHEDIR: the colon cache the fly tests share; SCENES: datasets/scenes)
set -eu
bench=$1
outdir=$2
cache=$3
scenes=$4
mkdir -p "$outdir" "$cache"
if ! command -v xvfb-run >/dev/null 2>&1; then
    echo "xvfb-run is not installed (apt-get install xvfb xauth): skipping"
    exit 77
fi
LEAPSCOPE_CACHE_DIR="$cache" LIBGL_ALWAYS_SOFTWARE=1 xvfb-run -a -s "-screen 0 1280x800x24" \
    "$bench" --frames 2 --repeat 1 --size 256x256 --check --out "$outdir/side-by-side.png"
LIBGL_ALWAYS_SOFTWARE=1 xvfb-run -a -s "-screen 0 1280x800x24" \
    "$bench" --scene "$scenes/neghip.json" --shading off --frames 2 --repeat 1 --size 256x256 \
    --check --out "$outdir/side-by-side-neghip.png"
