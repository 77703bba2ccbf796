#!/usr/bin/env bash
# ThreadSanitizer over the tests of the code that runs threads: the renderer's tiles and its
# statistics, the colon generator, the distance field and the lumen, coverage accounting, and
# the window's render worker with its hand-off (tests/CMakeLists.txt, LEAPSCOPE_TSAN).
#
#   scripts/tsan.sh           build in build-tsan/ and run them under CTest
#
# TBB must be instrumented too: Debian's libtbb is not, and ThreadSanitizer cannot see the
# synchronisation inside it, so every parallel_for would be reported as a race between the
# thread that starts it and the workers. The script builds libtbb once from Debian's own source
# of the installed version (fetched with apt-get source into build-tsan/tbb, not installed)
# with oneTBB's TBB_SANITIZE=thread; the system's TBB is not touched.
set -euo pipefail
root=$(cd "$(dirname "$0")/.." && pwd)
build=$root/build-tsan
tbb=$build/tbb
jobs=$(nproc)
"$root/scripts/install-deps.sh" --tsan

if [ ! -f "$tbb/install/lib/cmake/TBB/TBBConfig.cmake" ]; then
  version=$(dpkg-query -W -f='${Version}' libtbb-dev)
  echo "tsan.sh: building oneTBB $version with ThreadSanitizer in $tbb"
  rm -rf "$tbb"
  mkdir -p "$tbb/apt/lists/partial" "$tbb/apt/cache/archives/partial" "$tbb/apt/sources" \
    "$tbb/src"
  # A private deb-src list, package lists and cache: the machine's own apt stays as it is.
  uri=$(awk '/^URIs:/ { print $2; exit }' /etc/apt/sources.list.d/debian.sources 2>/dev/null || true)
  . /etc/os-release
  printf 'Types: deb-src\nURIs: %s\nSuites: %s\nComponents: main\nSigned-By: %s\n' \
    "${uri:-http://deb.debian.org/debian}" "$VERSION_CODENAME" \
    /usr/share/keyrings/debian-archive-keyring.gpg > "$tbb/apt/sources/debian-src.sources"
  apt=(-o Dir::Etc::SourceList=/dev/null -o "Dir::Etc::SourceParts=$tbb/apt/sources"
    -o "Dir::State::Lists=$tbb/apt/lists" -o "Dir::Cache=$tbb/apt/cache")
  apt-get "${apt[@]}" -qq update
  (cd "$tbb/src" && apt-get "${apt[@]}" -qq source --download-only "onetbb=$version")
  tar -C "$tbb/src" -xf "$tbb"/src/onetbb_*.orig.tar.*
  cmake -S "$(echo "$tbb"/src/oneTBB-*)" -B "$tbb/build" -DCMAKE_BUILD_TYPE=RelWithDebInfo \
    -DTBB_SANITIZE=thread -DTBB_TEST=OFF -DTBB_EXAMPLES=OFF -DTBBMALLOC_BUILD=OFF \
    -DTBB_STRICT=OFF -DCMAKE_INSTALL_PREFIX="$tbb/install" >/dev/null
  # Its compiler warnings go to the log; on a failure the log's end is shown.
  if ! cmake --build "$tbb/build" -j "$jobs" > "$tbb/build.log" 2>&1; then
    tail -n 40 "$tbb/build.log"
    exit 1
  fi
  cmake --install "$tbb/build" >/dev/null
fi

# -O1: ThreadSanitizer's advice (-O2 at most; -O0 several times slower); -g1: the line tables
# its reports need, and no more (scripts/test.sh).
cmake -S "$root" -B "$build" -DCMAKE_BUILD_TYPE=RelWithDebInfo \
  -DCMAKE_CXX_FLAGS_RELWITHDEBINFO="-O1 -g1" -DLEAPSCOPE_TSAN=ON \
  -DTBB_DIR="$tbb/install/lib/cmake/TBB" >/dev/null
cmake --build "$build" -j "$jobs" --target leapscope_thread_tests
export TSAN_OPTIONS="halt_on_error=1 second_deadlock_stack=1 suppressions=$root/tests/tsan.supp"
ctest --test-dir "$build" --output-on-failure -j 2
