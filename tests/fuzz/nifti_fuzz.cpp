// NIfTI-1 and NIfTI-2 files (datasets/nifti.cpp, with libnifti2 in the loop). Variant 0: the
// content as v.nii; 1: the content gzip-compressed by the target as v.nii.gz, so mutations reach
// the header behind a valid stream; 2: the content as v.nii.gz as it is (a broken stream).
#include "datasets/nifti.h"
#include "tests/fuzz/fuzz_target.h"

#include <zlib.h>

#include <vector>

namespace {

std::vector<uint8_t> gzipped(leapscope::fuzz::Bytes bytes) {
    z_stream zs{};
    if (deflateInit2(&zs, 1, Z_DEFLATED, 15 + 16, 8, Z_DEFAULT_STRATEGY) != Z_OK) {
        leapscope::fuzz::brokenPromise("deflateInit2 failed");
    }
    std::vector<uint8_t> out(deflateBound(&zs, uLong(bytes.size())));
    zs.next_in = const_cast<Bytef*>(bytes.data());
    zs.avail_in = uInt(bytes.size());
    zs.next_out = out.data();
    zs.avail_out = uInt(out.size());
    if (deflate(&zs, Z_FINISH) != Z_STREAM_END) leapscope::fuzz::brokenPromise("deflate failed");
    out.resize(zs.total_out);
    deflateEnd(&zs);
    return out;
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
    using namespace leapscope;
    fuzz::clearScratch();
    const fuzz::Variant v = fuzz::takeVariant({data, size}, 3);
    fuzz::fs::path file;
    if (v.choice == 0) {
        file = fuzz::writeScratch("v.nii", v.rest);
    } else if (v.choice == 1) {
        file = fuzz::writeScratch("v.nii.gz", gzipped(v.rest));
    } else {
        file = fuzz::writeScratch("v.nii.gz", v.rest);
    }
    fuzz::readsOrRefuses([&] { fuzz::checkVolume(readNifti(file).volume); });
    return 0;
}
