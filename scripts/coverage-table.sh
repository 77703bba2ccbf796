#!/bin/sh
# The coverage table of the README: `leapscope coverage --reverse --review` on the built-in colon
# (seed 1) and two other seeds, at three fields of view, one flight pose every 0.2 s of the
# default path. Prints one Markdown row per run: one direction, both, both plus review, the
# polyps seen after each, the marking time per frame. Takes a few minutes per run on 2 cores.
#   scripts/coverage-table.sh [build/app/leapscope]
set -eu
leapscope=${1:-build/app/leapscope}
tmp=$(mktemp -d)
trap 'rm -rf "$tmp"' EXIT
echo "| colon | fov | one direction | both | both + review | polyps seen (one / both / review) | marking ms/frame |"
echo "|---|---|---|---|---|---|---|"
for seed in 1 2 3; do
    scene=""
    if [ "$seed" != 1 ]; then
        scene="$tmp/colon$seed.json"
        cat >"$scene" <<SCENE
{"volume": {"generator": "colon", "seed": $seed, "dims": [512, 512, 361], "spacing": [0.7, 0.7, 0.7]},
 "transfer_function": {"preset": "colon"}, "image": {"width": 256, "height": 256},
 "camera": {"eye": [180, 180, 120], "look_at": [181, 180, 120], "up": [0, 0, 1], "fov_deg": 70},
 "render": {"step_mm": 0.35, "shading": false, "leap": "buffer"}}
SCENE
    fi
    for fov in 70 90 120; do
        json="$tmp/c.json"
        "$leapscope" coverage ${scene:+--scene "$scene"} --reverse --review --rate 5 --fov "$fov" \
            --json "$json" >/dev/null 2>"$tmp/err" || { cat "$tmp/err" >&2; exit 1; }
        python3 - "$json" "$seed" "$fov" <<'PY'
import json, sys
j = json.load(open(sys.argv[1]))
p = j["passes"]
def seen(k):
    return sum(1 for x in j["polyps"] if x["seen_shares"][k] >= 0.5)
n = len(j["polyps"])
print("| seed %s | %s | %.1f%% | %.1f%% | %.1f%% | %d / %d / %d of %d | %.2f |" % (
    sys.argv[2], sys.argv[3], 100 * p[0]["coverage"], 100 * p[1]["coverage"],
    100 * j["after_review"]["coverage"], seen(0), seen(1), seen(2), n,
    j["times_ms"]["marking_per_frame"]))
PY
    done
done
