// Recorded flight paths (navigation/recorded_path.cpp): the input as path.json, read.
#include "navigation/recorded_path.h"
#include "tests/fuzz/fuzz_target.h"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
    using namespace leapscope;
    fuzz::clearScratch();
    const fuzz::fs::path file = fuzz::writeScratch("path.json", {data, size});
    fuzz::readsOrRefuses([&] { readRecordedPath(file); });
    return 0;
}
