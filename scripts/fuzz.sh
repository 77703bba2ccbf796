#!/usr/bin/env bash
# Fuzzes every reader of user files (tests/fuzz/): builds the libFuzzer targets with clang, ASan
# and UBSan in build-fuzz/, then runs each on a working copy of its kept inputs.
#   scripts/fuzz.sh [--time SECONDS] [--runs N] [TARGET...]
# --time: seconds per target (default 60); --runs: executions per target instead (a campaign:
# --runs 1000000). TARGETs: nrrd metaimage nifti dicom scene recorded_path centerline
# colon_truth findings imgui_ini (default: all). Limits: inputs up to 64 KB, 2 GB of resident
# memory (6 GB for dicom), no single allocation over 256 MB (the inputs cannot honestly need one:
# deflate expands at most 1032:1, and a header's sizes must match the data it brings), 10 s per
# input. An input that breaks a promise is kept in build-fuzz/artifacts/TARGET/; the script says
# how to keep it as a regression test, goes on with the other targets and exits with code 1.
set -euo pipefail
root=$(cd "$(dirname "$0")/.." && pwd)
build="$root/build-fuzz"
time=60
runs=""
targets=()
while [ $# -gt 0 ]; do
  case "$1" in
    --time) time="$2"; shift 2 ;;
    --runs) runs="$2"; shift 2 ;;
    -h|--help) sed -n '2,11p' "$0" | sed 's/^# \{0,1\}//'; exit 0 ;;
    -*) echo "scripts/fuzz.sh: unknown option '$1' (see --help)" >&2; exit 2 ;;
    *) targets+=("$1"); shift ;;
  esac
done
if [ ${#targets[@]} -eq 0 ]; then
  targets=(nrrd metaimage nifti dicom scene recorded_path centerline colon_truth findings imgui_ini)
fi
for t in "${targets[@]}"; do
  if [ ! -d "$root/tests/fuzz/corpus/$t" ]; then
    echo "scripts/fuzz.sh: no fuzz target '$t' (no folder tests/fuzz/corpus/$t)" >&2
    exit 2
  fi
done

"$root/scripts/install-deps.sh" --fuzz
# Line tables only: what the sanitizers' reports need (scripts/test.sh).
CC=clang CXX=clang++ cmake -S "$root" -B "$build" -DCMAKE_BUILD_TYPE=RelWithDebInfo \
  -DCMAKE_CXX_FLAGS_RELWITHDEBINFO="-O2 -gline-tables-only -DNDEBUG" \
  -DLEAPSCOPE_FUZZ=ON -DLEAPSCOPE_BUILD_TESTS=OFF >/dev/null
cmake --build "$build" -j "$(nproc)" --target leapscope_fuzz_targets

export ASAN_OPTIONS=detect_leaks=1:abort_on_error=1 UBSAN_OPTIONS=print_stacktrace=1:halt_on_error=1
status=0
for t in "${targets[@]}"; do
  work="$build/corpus/$t"
  artifacts="$build/artifacts/$t"
  mkdir -p "$work" "$artifacts"
  cp -n "$root/tests/fuzz/corpus/$t"/* "$work"/ 2>/dev/null || true
  limit=(-max_total_time="$time")
  if [ -n "$runs" ]; then limit=(-runs="$runs"); fi
  dict=()
  if [ -f "$root/tests/fuzz/$t.dict" ]; then dict=(-dict="$root/tests/fuzz/$t.dict"); fi
  # The DICOM target forks for every input (datasets/detail/child_process.h), and each fork of an
  # ASan and libFuzzer process costs tens of milliseconds and grows the parent's resident memory
  # (not the Release build's: 300 broken files load in 2.2 s at a flat 17 MB); its limit is
  # raised so that only a real allocation stops it. Its children inherit libFuzzer's handlers:
  # one that runs out may leave an oom- or crash- file in the artifacts folder although the
  # target itself went on; only the exit code says that a promise was broken.
  rss=2048
  if [ "$t" = dicom ]; then rss=6144; fi
  if [ -n "$runs" ]; then budget="$runs runs"; else budget="$time s"; fi
  echo "== fuzz_$t ($budget)" >&2
  log="$build/fuzz_$t.log"
  if "$build/tests/fuzz/fuzz_$t" "${limit[@]}" "${dict[@]}" -max_len=65536 -rss_limit_mb="$rss" \
       -malloc_limit_mb=256 -timeout=10 -seed=1 -print_final_stats=1 -artifact_prefix="$artifacts/" \
       "$work" >"$log" 2>&1; then
    grep -E "^stat::number_of_executed_units|^stat::peak_rss_mb|^#[0-9]+.*DONE" "$log" | tr '\n' ' ' >&2
    echo >&2
  else
    status=1
    tail -n 60 "$log" >&2
    echo "fuzz_$t broke a promise; the input is in $artifacts/ (log: $log)." >&2
    echo "Fix it, then keep the input as a regression test:" \
         "cp $artifacts/<file> tests/fuzz/corpus/$t/crash-<what it broke>" >&2
  fi
done
exit $status
