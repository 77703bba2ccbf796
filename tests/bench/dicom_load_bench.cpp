// Loading time of a CT-sized DICOM series: writes 512 x 512 x 500 slices of a synthetic CT
// (i16 HU, uncompressed, shuffled names, unsigned pixels with intercept -1024, 256 MB of
// pixels) into a folder with the tests' GDCM writer, then times readVolume() on it three times.
// A benchmark, not a test: it prints figures and asserts nothing.
//   leapscope_dicom_bench [FOLDER] [--threads N]
#include "datasets/dicom.h"
#include "datasets/volume_io.h"
#include "tests/dicom_writer.h"

#include <tbb/global_control.h>
#include <tbb/info.h>

#include <chrono>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <string>

using namespace leapscope;

namespace {

Volume syntheticCt() {
    Volume v(VoxelType::I16, {512, 512, 500}, {0.7, 0.7, 0.8}, {-179.0, -179.0, -400.0});
    int16_t* d = v.data<int16_t>();
    for (int64_t k = 0; k < 500; ++k)
        for (int64_t j = 0; j < 512; ++j)
            for (int64_t i = 0; i < 512; ++i) {
                const double r = std::hypot(double(i) - 256.0, double(j) - 256.0);
                const double hu = r > 240   ? -1024
                                  : r > 200 ? 40
                                            : std::sin(0.05 * i + 0.07 * k) * 900;
                d[v.index(i, j, k)] = int16_t(hu + double((i * 7 + j * 13 + k) % 9));
            }
    return v;
}

}  // namespace

int main(int argc, char** argv) {
    std::filesystem::path dir = std::filesystem::temp_directory_path() / "leapscope_dicom_bench";
    int threads = tbb::info::default_concurrency();
    for (int a = 1; a < argc; ++a) {
        const std::string arg = argv[a];
        if (arg == "--threads" && a + 1 < argc) {
            threads = std::stoi(argv[++a]);
        } else {
            dir = arg;
        }
    }
    tbb::global_control limit(tbb::global_control::max_allowed_parallelism, size_t(threads));
    if (!std::filesystem::exists(dir / "IM1499")) {
        std::fprintf(stderr, "writing 500 slices to %s ...\n", dir.string().c_str());
        test::DicomWriteOptions o;
        o.unsignedPixels = true;
        o.intercept = -1024.0;
        test::writeDicomSeries(syntheticCt(), dir, o);
    }
    for (int run = 0; run < 3; ++run) {
        const auto s0 = std::chrono::steady_clock::now();
        scanDicom(dir);
        const double scan =
            std::chrono::duration<double>(std::chrono::steady_clock::now() - s0).count();
        const auto t0 = std::chrono::steady_clock::now();
        const LoadedVolume v = readVolume(dir);
        const double s =
            std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
        std::printf(
            "run %d: %lld x %lld x %lld %s, %.0f MB, %.2f s (the tag scan alone %.2f s), %d "
            "threads\n",
            run + 1, (long long)v.volume.dims().x, (long long)v.volume.dims().y,
            (long long)v.volume.dims().z, voxelTypeName(v.volume.type()),
            double(v.volume.byteCount()) / 1e6, s, scan, threads);
    }
    return 0;
}
