// Findings files (app/findings.cpp: readFindings, leapscope-findings version 1): the input
// as findings.json, read.
#include "app/findings.h"
#include "tests/fuzz/fuzz_target.h"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
    using namespace leapscope;
    fuzz::clearScratch();
    const fuzz::fs::path file = fuzz::writeScratch("findings.json", {data, size});
    fuzz::readsOrRefuses([&] { readFindings(file); });
    return 0;
}
