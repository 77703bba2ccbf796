// Centreline files (navigation/centerline.cpp: readCenterlineJson): the input as
// centerline.json, read.
#include "navigation/centerline.h"
#include "tests/fuzz/fuzz_target.h"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
    using namespace leapscope;
    fuzz::clearScratch();
    const fuzz::fs::path file = fuzz::writeScratch("centerline.json", {data, size});
    fuzz::readsOrRefuses([&] { readCenterlineJson(file); });
    return 0;
}
