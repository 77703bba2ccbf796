// The synthetic colon's ground truth (datasets/synthetic.cpp: readColonTruthJson), which the
// colon cache reads back: the input as colon.truth.json, read.
#include "datasets/synthetic.h"
#include "tests/fuzz/fuzz_target.h"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
    using namespace leapscope;
    fuzz::clearScratch();
    const fuzz::fs::path file = fuzz::writeScratch("colon.truth.json", {data, size});
    fuzz::readsOrRefuses([&] { readColonTruthJson(file); });
    return 0;
}
