#!/bin/sh
# CTest driver for the fly-through window without a screen (tests/CMakeLists.txt).
#   fly_headless_test.sh shot LEAPSCOPE CHECKER OUTDIR NAME [fly options...]
#       leapscope fly under Xvfb for a few frames, then the screenshot rule; exit 77 (skip)
#       only when xvfb-run is not installed.
#   fly_headless_test.sh click LEAPSCOPE CHECKER OUTDIR NAME
#       at 1280 x 800 with the slice views, a scripted click in the middle of the 3-D view: the
#       slices must move to the surface point under it, and the screenshot show the slice views.
#   fly_headless_test.sh coverage LEAPSCOPE OUTDIR
#       a short batch flight along the colon: the wall surface is found and the coverage line at
#       the end reports part of the wall seen, all of it going forward.
#   fly_headless_test.sh findings LEAPSCOPE OUTDIR
#       F and three scripted clicks in the 3-D view mark a finding and measure it; it is saved
#       with its key image, and a second start reads it back without rewriting the file.
#   fly_headless_test.sh movie LEAPSCOPE CHECKER OUTDIR
#       a batch flight of 12 frames with --movie, in OUTDIR/movie: it writes the next numbered
#       leapscope-movie-NNN.mp4 there, which must decode (CHECKER) to 12 frames, and leave no
#       temporary file; a second run takes the next number, the first movie untouched.
#   fly_headless_test.sh soak LEAPSCOPE OUTDIR FRAMES [fly options...]
#       a soak of the built-in colon (fly --soak): FRAMES frames of autopilot there and back,
#       every 100th verified (no pixel may differ), coverage marked; the report and its JSON and
#       chart in OUTDIR/soak-window.*. The times are printed, not judged (a shared machine); the
#       resident memory after warm-up must stay within the soak's bound (1%).
#   fly_headless_test.sh nodisplay LEAPSCOPE
#       with DISPLAY and WAYLAND_DISPLAY unset: exit 2 and a message naming the headless commands.
set -u
mode=$1
leapscope=$2

# leapscope fly under Xvfb with the options given, the colon's cache in OUTDIR (inside the
# build folder, so a clean build starts clean); its output in $out, and echoed. Exits 77 (skip)
# when xvfb-run is not installed, 1 when fly fails.
#   fly_under_xvfb OUTDIR [fly options...]
fly_under_xvfb() {
    dir=$1
    shift
    if ! command -v xvfb-run >/dev/null 2>&1; then
        echo "xvfb-run is not installed (apt-get install xvfb xauth): skipping"
        exit 77
    fi
    mkdir -p "$dir"
    out=$(LEAPSCOPE_CACHE_DIR="$dir/cache" LIBGL_ALWAYS_SOFTWARE=1 \
        xvfb-run -a -s "-screen 0 1280x800x24" "$leapscope" fly "$@" 2>&1)
    rc=$?
    echo "$out"
    if [ $rc -ne 0 ]; then
        echo "FAIL: leapscope fly exited with $rc"
        exit 1
    fi
}

# A small generated colon (128 x 128 x 96 at 2.8 mm) as a scene file in OUTDIR: it loads in a
# second even under the sanitizers, where the built-in colon takes most of a minute.
#   small_colon_scene OUTDIR   (prints the scene's path)
small_colon_scene() {
    mkdir -p "$1"
    printf '%s\n' '{"volume": {"generator": "colon", "seed": 1, "dims": [128, 128, 96],' \
        '"spacing": [2.8, 2.8, 2.8]}, "transfer_function": {"preset": "colon"},' \
        '"camera": {"eye": [180, 180, 130], "look_at": [181, 180, 130], "up": [0, 0, 1]},' \
        '"render": {"step_mm": 1.0, "shading": true}}' > "$1/small-colon.json"
    echo "$1/small-colon.json"
}

case "$mode" in
shot)
    checker=$3 outdir=$4 name=$5
    shift 5
    shot="$outdir/$name.png"
    rm -f "$shot"
    scene=$(small_colon_scene "$outdir/$name-scene")
    fly_under_xvfb "$outdir" --scene "$scene" --size 256x256 --frames 10 --screenshot "$shot" "$@"
    exec "$checker" "$shot"
    ;;
click)
    checker=$3 outdir=$4 name=$5
    shot="$outdir/$name.png"
    rm -f "$shot"
    scene=$(small_colon_scene "$outdir/$name-scene")
    fly_under_xvfb "$outdir" --scene "$scene" --size 1280x800 --frames 8 --click 384,400 \
        --screenshot "$shot"
    if ! printf '%s' "$out" | grep -q "slices at the surface point"; then
        echo "FAIL: the click did not move the slices to a surface point"
        exit 1
    fi
    # The surface point lies ahead of the camera, at the wall, not at the eye.
    away=$(printf '%s' "$out" | sed -n 's/.*surface point .* mm, \([0-9.]*\) mm from the camera.*/\1/p')
    if ! awk -v d="${away:-0}" 'BEGIN { exit !(d > 1.0) }'; then
        echo "FAIL: the surface point is ${away:-?} mm from the camera, not on a wall ahead"
        exit 1
    fi
    if printf '%s' "$out" | grep -q "slice focus .*(the camera)"; then
        echo "FAIL: the slices still follow the camera after the click"
        exit 1
    fi
    exec "$checker" "$shot" --slices
    ;;
coverage)
    outdir=$3
    scene=$(small_colon_scene "$outdir/coverage-scene")
    fly_under_xvfb "$outdir" --scene "$scene" --size 640x400 --frames 20
    if ! printf '%s' "$out" | grep -q "wall surface\.\.\. [0-9]* elements"; then
        echo "FAIL: no wall surface was found"
        exit 1
    fi
    line=$(printf '%s' "$out" | grep "^coverage ")
    seen=$(printf '%s' "$line" | sed -n 's/^coverage \([0-9.]*\)% of [0-9]* cm^2 (forward \([0-9.]*\)%, backward 0.0%, review 0.0%)$/\1 \2/p')
    if [ -z "$seen" ]; then
        echo "FAIL: no coverage line of the expected form: '$line'"
        exit 1
    fi
    # The autopilot flew forward only: everything seen was seen in the forward pass.
    if ! echo "$seen" | awk '{ exit !($1 > 0 && $1 == $2) }'; then
        echo "FAIL: expected a coverage above 0, all of it forward: '$line'"
        exit 1
    fi
    echo "PASS"
    ;;
findings)
    outdir=$3
    fdir="$outdir/findings"
    rm -rf "$fdir"
    mkdir -p "$fdir"
    file="$fdir/colon.findings.json"
    scene=$(small_colon_scene "$fdir")
    fly_under_xvfb "$outdir" --scene "$scene" --size 1280x800 --frames 12 --findings "$file" \
        --mark 384,400,360,400,408,400
    if ! printf '%s' "$out" | grep -q "finding 1: [0-9.]* mm (.*), saved in colon.findings.json"; then
        echo "FAIL: the scripted clicks did not mark and measure a finding"
        exit 1
    fi
    for f in "$file" "$fdir/colon.findings-001.png"; do
        if [ ! -s "$f" ]; then
            echo "FAIL: $f was not written"
            exit 1
        fi
    done
    if ! grep -q '"size_mm"' "$file" || ! grep -q '"key_image": "colon.findings-001.png"' "$file"; then
        echo "FAIL: the finding in $file has no size or no key image:"
        cat "$file"
        exit 1
    fi
    before=$(cksum < "$file")
    fly_under_xvfb "$outdir" --scene "$scene" --size 640x400 --frames 3 --findings "$file"
    if ! printf '%s' "$out" | grep -q "1 findings read from"; then
        echo "FAIL: the second start did not read the finding back"
        exit 1
    fi
    if [ "$(cksum < "$file")" != "$before" ]; then
        echo "FAIL: the second start rewrote $file without a change"
        exit 1
    fi
    echo "PASS"
    ;;
soak)
    outdir=$3 frames=$4
    shift 4
    rm -f "$outdir/soak-window.json" "$outdir/soak-window.png"
    fly_under_xvfb "$outdir" --frames "$frames" --soak --soak-json "$outdir/soak-window.json" \
        --soak-plot "$outdir/soak-window.png" "$@"
    if ! printf '%s' "$out" | grep -q "verification: [1-9][0-9]* frames (every 100), 0 pixels differ"; then
        echo "FAIL: no verification line with 0 differing pixels"
        exit 1
    fi
    if ! printf '%s' "$out" | grep -q "resident memory: .*\[bound 1%: within\]"; then
        echo "FAIL: the resident memory grew more than 1% after warm-up"
        exit 1
    fi
    for f in "$outdir/soak-window.json" "$outdir/soak-window.png"; do
        if [ ! -s "$f" ]; then
            echo "FAIL: $f was not written"
            exit 1
        fi
    done
    echo "PASS"
    ;;
movie)
    checker=$3 outdir=$4
    dir="$outdir/movie"
    rm -rf "$dir"
    mkdir -p "$dir"
    # --movie writes to the current folder; the cache stays in OUTDIR for the other modes.
    scene=$(small_colon_scene "$outdir/movie-scene")
    first=""
    for run in 1 2; do
        (cd "$dir" && fly_under_xvfb "$outdir" --scene "$scene" --size 320x240 --frames 12 \
            --no-slices --movie)
        rc=$?
        [ $rc -eq 0 ] || exit $rc  # 77: skipped
        [ -n "$first" ] || first=$(cksum < "$dir/leapscope-movie-001.mp4")
    done
    if [ "$(cksum < "$dir/leapscope-movie-001.mp4")" != "$first" ]; then
        echo "FAIL: the second run changed leapscope-movie-001.mp4"
        exit 1
    fi
    for n in 001 002; do
        if ! "$checker" "$dir/leapscope-movie-$n.mp4" 12; then
            echo "FAIL: leapscope-movie-$n.mp4 is not a movie of 12 frames"
            exit 1
        fi
    done
    left=$(ls -A "$dir" | grep -v '^leapscope-movie-00[12]\.mp4$')
    if [ -n "$left" ]; then
        echo "FAIL: files left beside the movies: $left"
        exit 1
    fi
    echo "PASS"
    ;;
nodisplay)
    out=$(env -u DISPLAY -u WAYLAND_DISPLAY "$leapscope" fly 2>&1)
    rc=$?
    echo "$out"
    if [ $rc -ne 2 ]; then
        echo "FAIL: expected exit 2 without a display, got $rc"
        exit 1
    fi
    for word in "cannot open a window" "render" "verify" "bench"; do
        if ! printf '%s' "$out" | grep -q "$word"; then
            echo "FAIL: the message does not mention '$word'"
            exit 1
        fi
    done
    echo "PASS"
    ;;
*)
    echo "usage: $0 shot|click|coverage|findings|movie|nodisplay ..." >&2
    exit 2
    ;;
esac
