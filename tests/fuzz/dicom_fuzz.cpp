// DICOM input (datasets/dicom.cpp, dicom_series.cpp, with GDCM in the loop). Variant 0: the
// content as one file, read as a file. Variant 1: two files in a folder, listed (scanDicom) and
// read as a series: the first two bytes of the content (little-endian) are the first file's
// length, the rest the second file.
#include "datasets/dicom.h"
#include "tests/fuzz/fuzz_target.h"

#include <algorithm>

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
    using namespace leapscope;
    fuzz::clearScratch();
    const fuzz::Variant v = fuzz::takeVariant({data, size}, 2);
    if (v.choice == 0) {
        const fuzz::fs::path file = fuzz::writeScratch("a.dcm", v.rest);
        fuzz::readsOrRefuses([&] { fuzz::checkVolume(readDicom(file).volume); });
        return 0;
    }
    fuzz::Bytes rest = v.rest;
    size_t first = 0;
    if (rest.size() >= 2) {
        first = std::min<size_t>(rest[0] | size_t(rest[1]) << 8, rest.size() - 2);
        rest = rest.subspan(2);
    }
    fuzz::writeScratch("s/a.dcm", rest.first(first));
    fuzz::writeScratch("s/b.dcm", rest.subspan(first));
    const fuzz::fs::path dir = fuzz::scratchDir() / "s";
    fuzz::readsOrRefuses([&] { scanDicom(dir); });
    fuzz::readsOrRefuses([&] { fuzz::checkVolume(readDicom(dir).volume); });
    return 0;
}
