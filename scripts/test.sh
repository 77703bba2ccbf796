#!/usr/bin/env bash
# Installs what is missing, builds, and runs the whole test suite under CTest.
#   scripts/test.sh             Release build in build/, with VTK 9 installed for the peer
#                               benchmark's check (tests/bench/peer_bench_test.sh)
#   scripts/test.sh --sanitize  Debug build (asserts and debug checks on, optimised with -O1, as
#                               ASan's authors advise: several times faster than -O0) with
#                               AddressSanitizer + UBSan in build-asan/
set -euo pipefail
root=$(cd "$(dirname "$0")/.." && pwd)
if [ "${1:-}" = "--sanitize" ]; then
  "$root/scripts/install-deps.sh"
else
  "$root/scripts/install-deps.sh" --vtk
fi
if [ "${1:-}" = "--sanitize" ]; then
  # -g1: the line tables the sanitizers' stack traces need, without the rest of the debug
  # information (the renderer's largest file compiles in 68 s instead of 97).
  BUILD_TYPE=Debug "$root/scripts/build.sh" "$root/build-asan" -DLEAPSCOPE_SANITIZE=ON \
    -DCMAKE_CXX_FLAGS_DEBUG="-g1 -O1"
  export ASAN_OPTIONS=detect_leaks=0:abort_on_error=1 UBSAN_OPTIONS=print_stacktrace=1:halt_on_error=1
  # The soaks (label soak) measure memory and time: meaningless under the sanitizers.
  ctest --test-dir "$root/build-asan" --output-on-failure -j 2 -LE soak
else
  "$root/scripts/build.sh" "$root/build"
  ctest --test-dir "$root/build" --output-on-failure -j 2
fi
