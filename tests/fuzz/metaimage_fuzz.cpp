// MetaImage headers and data (datasets/metaimage.cpp): attached .mha, or a detached .mhd with its
// data file(s) after the first blank line of the input.
#include "tests/fuzz/volume_fuzz.h"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
    using namespace leapscope;
    fuzz::readVolumeInput({data, size}, "v.mha", "v.mhd",
                          {"data.raw", "data.zraw", "s0.raw", "s1.raw", "s2.raw"},
                          [](const fuzz::fs::path& p) { return readMetaImage(p); });
    return 0;
}
