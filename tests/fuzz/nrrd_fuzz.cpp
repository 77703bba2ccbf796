// NRRD headers and data (datasets/nrrd.cpp): attached .nrrd, or a detached .nhdr with its data
// file(s) after the first blank line of the input.
#include "tests/fuzz/volume_fuzz.h"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
    using namespace leapscope;
    fuzz::readVolumeInput({data, size}, "v.nrrd", "v.nhdr",
                          {"data.raw", "data.raw.gz", "s0.raw", "s1.raw", "s2.raw"},
                          [](const fuzz::fs::path& p) { return readNrrd(p); });
    return 0;
}
