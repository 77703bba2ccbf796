// Reslice time (renderer/reslice.h) of the slices a reader looks at: axial, coronal, sagittal and
// an oblique plane through the centre of the built-in synthetic colon (i16, from the colon cache,
// generated on first use) and of a CT-sized 512 x 512 x 500 volume (a smooth synthetic pattern,
// i16 and an f32 copy), at 512 x 512 and at 256 x 256 pixels. Axis-aligned planes use the
// volume's native spacing along their two axes, the oblique one the finest spacing. Each case is
// timed 30 times after 3 warm-ups with TBB's default thread count and with one thread; the table
// gives the median and the fastest time and the median's pixel rate. Then the frame budget: how
// many 256 x 256 views fit into 1/60 s.
//
// A benchmark, run by hand (not by CTest). It checks its own output before timing: through voxel
// centres the pixels must be the voxels, elsewhere an independent trilinear reference, outside
// the volume NaN, and one thread must give the same bits as several; a failure prints FAIL and
// exits 1.
//   leapscope_reslice_bench [--reps N]
#include "datasets/colon_cache.h"
#include "datasets/synthetic.h"
#include "renderer/reslice.h"

#include <glm/geometric.hpp>
#include <tbb/blocked_range.h>
#include <tbb/global_control.h>
#include <tbb/info.h>
#include <tbb/parallel_for.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <fstream>
#include <string>
#include <thread>
#include <vector>

using namespace leapscope;

namespace {

constexpr int kWarmups = 3;
constexpr double kFrameMs = 1000.0 / 60.0;

[[noreturn]] void fail(const std::string& what) {
    std::printf("FAIL: %s\n", what.c_str());
    std::fflush(stdout);
    std::exit(1);
}

std::string cpuModel() {
    std::ifstream in("/proc/cpuinfo");
    std::string line;
    while (std::getline(in, line)) {
        if (line.rfind("model name", 0) == 0) {
            const size_t colon = line.find(':');
            if (colon != std::string::npos)
                return line.substr(line.find_first_not_of(" \t", colon + 1));
        }
    }
    return "unknown CPU";
}

// The DICOM benchmark's synthetic CT (tests/bench/dicom_load_bench.cpp): air outside a disc,
// a 40 HU rim, a smooth +-900 HU pattern inside, and a little deterministic texture.
Volume syntheticCt() {
    Volume v(VoxelType::I16, {512, 512, 500}, {0.7, 0.7, 0.8}, {-179.0, -179.0, -400.0});
    int16_t* d = v.data<int16_t>();
    tbb::parallel_for(tbb::blocked_range<int64_t>(0, 500), [&](const auto& ks) {
        for (int64_t k = ks.begin(); k != ks.end(); ++k)
            for (int64_t j = 0; j < 512; ++j)
                for (int64_t i = 0; i < 512; ++i) {
                    const double r = std::hypot(double(i) - 256.0, double(j) - 256.0);
                    const double hu = r > 240   ? -1024
                                      : r > 200 ? 40
                                                : std::sin(0.05 * i + 0.07 * k) * 900;
                    d[v.index(i, j, k)] = int16_t(hu + double((i * 7 + j * 13 + k) % 9));
                }
    });
    return v;
}

Volume floatCopy(const Volume& src) {
    Volume v(VoxelType::F32, src.dims(), src.spacing(), src.origin(), src.direction());
    const int16_t* s = src.data<int16_t>();
    float* d = v.data<float>();
    for (int64_t i = 0; i < src.voxelCount(); ++i) d[i] = float(s[i]);
    return v;
}

struct NamedVolume {
    std::string name;
    Volume volume;
};

struct NamedPlane {
    SliceOrientation orientation;
    SlicePlane plane;
};

// Through the voxel centre at dims / 2 (the centre pixel lands on it): axis-aligned planes at the
// native spacing of their two axes, so all their pixels are voxel centres; the oblique plane
// faces (1, 1, 1) with z up, at the finest spacing.
std::vector<NamedPlane> centralPlanes(const Volume& v) {
    const glm::dvec3 c = v.placement().indexToWorld(glm::dvec3(v.dims() / int64_t(2)));
    const glm::dvec3 s = v.spacing();
    std::vector<NamedPlane> planes;
    SlicePlane axial = standardPlane(SliceOrientation::Axial, c, s.x);
    axial.pixelMm = {s.x, s.y};
    SlicePlane coronal = standardPlane(SliceOrientation::Coronal, c, s.x);
    coronal.pixelMm = {s.x, s.z};
    SlicePlane sagittal = standardPlane(SliceOrientation::Sagittal, c, s.y);
    sagittal.pixelMm = {s.y, s.z};
    const SlicePlane oblique =
        standardPlane(SliceOrientation::Oblique, c, std::min({s.x, s.y, s.z}),
                      glm::dvec3(1.0, 1.0, 1.0), glm::dvec3(0.0, 0.0, 1.0));
    planes.push_back({SliceOrientation::Axial, axial});
    planes.push_back({SliceOrientation::Coronal, coronal});
    planes.push_back({SliceOrientation::Sagittal, sagittal});
    planes.push_back({SliceOrientation::Oblique, oblique});
    return planes;
}

// Trilinear with the border policy of renderer/volume.h, written out through Volume::value().
double reference(const Volume& v, const glm::dvec3& u, bool& inside) {
    glm::dvec3 c;
    inside = true;
    for (int a = 0; a < 3; ++a) {
        if (!(u[a] >= -0.5 && u[a] <= double(v.dims()[a]) - 0.5)) inside = false;
        c[a] = std::clamp(u[a], 0.0, double(v.dims()[a] - 1));
    }
    if (!inside) return 0.0;
    const glm::dvec3 f = glm::floor(c);
    const glm::dvec3 t = c - f;
    double sum = 0.0;
    for (int dz = 0; dz < 2; ++dz)
        for (int dy = 0; dy < 2; ++dy)
            for (int dx = 0; dx < 2; ++dx) {
                const double w =
                    (dx ? t.x : 1.0 - t.x) * (dy ? t.y : 1.0 - t.y) * (dz ? t.z : 1.0 - t.z);
                if (w == 0.0) continue;
                const int64_t i = std::min<int64_t>(int64_t(f.x) + dx, v.dims().x - 1);
                const int64_t j = std::min<int64_t>(int64_t(f.y) + dy, v.dims().y - 1);
                const int64_t k = std::min<int64_t>(int64_t(f.z) + dz, v.dims().z - 1);
                sum += w * v.value(i, j, k);
            }
    return sum;
}

// The slice is what reslice.h promises: voxel values at voxel centres, the trilinear reference
// elsewhere (every 7th pixel), NaN outside; and it is not empty (a quarter of it inside, not
// constant).
void checkSlice(const Volume& v, const NamedPlane& np, int w, int h, const std::vector<float>& s,
                const std::string& label) {
    if (s.size() != size_t(w) * size_t(h)) fail(label + ": wrong pixel count");
    const SlicePlane& p = np.plane;
    int64_t inside = 0, exact = 0;
    float lo = INFINITY, hi = -INFINITY;
    for (int y = 0; y < h; ++y) {
        for (int x = 0; x < w; ++x) {
            const size_t i = size_t(y) * size_t(w) + size_t(x);
            const glm::dvec3 world = p.center + double(x - w / 2) * p.pixelMm.x * p.right +
                                     double(y - h / 2) * p.pixelMm.y * p.down;
            const glm::dvec3 u = v.placement().worldToIndex(world);
            const glm::dvec3 r = glm::round(u);
            const bool onCentre = glm::all(glm::lessThan(glm::abs(u - r), glm::dvec3(1e-6)));
            if (!onCentre && i % 7 != 0) continue;
            bool in = false;
            const double want = reference(v, onCentre ? r : u, in);
            const float got = s[i];
            if (!in) {
                if (!std::isnan(got)) {
                    fail(label + ": pixel " + std::to_string(x) + "," + std::to_string(y) +
                         " is outside the volume but not NaN");
                }
                continue;
            }
            ++inside;
            lo = std::min(lo, got);
            hi = std::max(hi, got);
            if (onCentre) {
                ++exact;
                if (got != float(want)) {
                    fail(label + ": pixel " + std::to_string(x) + "," + std::to_string(y) +
                         " on a voxel centre is " + std::to_string(got) + ", the voxel " +
                         std::to_string(want));
                }
            } else if (!(std::abs(double(got) - want) <= 1e-3 * (1.0 + std::abs(want)))) {
                fail(label + ": pixel " + std::to_string(x) + "," + std::to_string(y) + " is " +
                     std::to_string(got) + ", trilinear " + std::to_string(want));
            }
        }
    }
    const size_t checked = s.size() / 7;
    if (inside < int64_t(checked / 4) || !(hi > lo)) fail(label + ": empty or constant slice");
    if (np.orientation != SliceOrientation::Oblique && exact != inside) {
        fail(label + ": an axis-aligned slice at native spacing off the voxel centres");
    }
}

std::string loadAverage() {
    std::ifstream in("/proc/loadavg");
    double one = -1.0;
    in >> one;
    if (one < 0.0) return "unknown";
    char text[32];
    std::snprintf(text, sizeof text, "%.2f", one);
    return text;
}

struct Timing {
    double medianMs, minMs;
};

template <typename F>
Timing timeMedian(int reps, F&& f) {
    for (int i = 0; i < kWarmups; ++i) f();
    std::vector<double> ms;
    for (int i = 0; i < reps; ++i) {
        const auto t0 = std::chrono::steady_clock::now();
        f();
        ms.push_back(
            std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t0)
                .count());
    }
    std::sort(ms.begin(), ms.end());
    const size_t n = ms.size();
    return {n % 2 ? ms[n / 2] : 0.5 * (ms[n / 2 - 1] + ms[n / 2]), ms.front()};
}

Timing timeReslice(const Volume& v, const SlicePlane& p, int w, int h, int reps) {
    return timeMedian(reps, [&] {
        const std::vector<float> s = reslice(v, p, w, h);
        if (s.empty()) fail("empty slice");  // keeps the call observable
    });
}

}  // namespace

int main(int argc, char** argv) {
    int reps = 30;
    for (int a = 1; a < argc; ++a) {
        if (std::strcmp(argv[a], "--reps") == 0 && a + 1 < argc) {
            reps = std::max(1, std::atoi(argv[++a]));
        } else {
            std::fprintf(stderr, "usage: leapscope_reslice_bench [--reps N]\n");
            return 2;
        }
    }
    const int defaultThreads = tbb::info::default_concurrency();
    std::printf(
        "machine: %s, %u logical CPUs (load average %s at the start); TBB default %d "
        "threads; %s build%s\n",
        cpuModel().c_str(), std::thread::hardware_concurrency(), loadAverage().c_str(),
        defaultThreads,
#ifdef NDEBUG
        "Release",
#else
        "Debug (assertions on: not representative)",
#endif
#ifdef __AVX2__
        ", AVX2"
#else
        ""
#endif
    );
    std::printf("each case: %d warm-ups, then %d timed reslice() calls (output vector included)\n",
                kWarmups, reps);
    std::fflush(stdout);

    std::vector<NamedVolume> volumes;
    {
        std::fprintf(stderr, "loading the synthetic colon (cache: generated on first use) ...\n");
        SyntheticColon colon = loadCachedColon(ColonParams{});
        volumes.push_back({"colon i16 512x512x361", std::move(colon.volume)});
        std::fprintf(stderr, "making the 512x512x500 CT ...\n");
        Volume ct = syntheticCt();
        Volume ctFloat = floatCopy(ct);
        volumes.push_back({"CT i16 512x512x500", std::move(ct)});
        volumes.push_back({"CT f32 512x512x500", std::move(ctFloat)});
    }

    const int sizes[] = {512, 256};
    std::printf(
        "\n| volume | plane | pixels | pixel mm | threads | median ms | min ms | Mpixel/s |\n");
    std::printf("|---|---|---|---|---|---|---|---|\n");
    struct Budget {
        std::string volume;
        double ms[2] = {0.0, 0.0};  // the four 256 x 256 views, default threads and one
        double worst[2] = {0.0, 0.0};
    };
    std::vector<Budget> budgets;
    for (const NamedVolume& nv : volumes) {
        Budget b{nv.name};
        for (int size : sizes) {
            for (const NamedPlane& np : centralPlanes(nv.volume)) {
                const std::string label = nv.name + " " + sliceOrientationName(np.orientation) +
                                          " " + std::to_string(size) + "x" + std::to_string(size);
                const std::vector<float> many = reslice(nv.volume, np.plane, size, size);
                checkSlice(nv.volume, np, size, size, many, label);
                {
                    tbb::global_control one(tbb::global_control::max_allowed_parallelism, 1);
                    const std::vector<float> single = reslice(nv.volume, np.plane, size, size);
                    // Bits, not ==: NaN is not equal to itself.
                    if (std::memcmp(single.data(), many.data(), many.size() * sizeof(float)))
                        fail(label + ": one thread gives other values than several");
                }
                for (int pass = 0; pass < 2; ++pass) {
                    const int threads = pass == 0 ? defaultThreads : 1;
                    tbb::global_control limit(tbb::global_control::max_allowed_parallelism,
                                              size_t(threads));
                    const Timing t = timeReslice(nv.volume, np.plane, size, size, reps);
                    const double mpix = double(size) * size / (t.medianMs * 1e3);
                    char mm[32];
                    std::snprintf(mm, sizeof mm,
                                  np.plane.pixelMm.x == np.plane.pixelMm.y ? "%.1f" : "%.1f x %.1f",
                                  np.plane.pixelMm.x, np.plane.pixelMm.y);
                    std::printf("| %s | %s | %dx%d | %s | %d | %.2f | %.2f | %.0f |\n",
                                nv.name.c_str(), sliceOrientationName(np.orientation), size, size,
                                mm, threads, t.medianMs, t.minMs, mpix);
                    std::fflush(stdout);
                    if (size == 256) {
                        b.ms[pass] += t.medianMs;
                        b.worst[pass] = std::max(b.worst[pass], t.medianMs);
                    }
                }
            }
        }
        budgets.push_back(b);
    }

    std::printf(
        "\nframe budget at 60 Hz (%.1f ms), four 256x256 views (axial, coronal, sagittal, "
        "oblique; medians):\n",
        kFrameMs);
    for (const Budget& b : budgets) {
        for (int pass = 0; pass < 2; ++pass) {
            const int threads = pass == 0 ? defaultThreads : 1;
            std::printf(
                "  %s, %d thread%s: %.2f ms for the four (%s), %d views fit (at the "
                "slowest plane's %.2f ms)\n",
                b.volume.c_str(), threads, threads == 1 ? "" : "s", b.ms[pass],
                b.ms[pass] <= kFrameMs ? "fits" : "does NOT fit", int(kFrameMs / b.worst[pass]),
                b.worst[pass]);
        }
    }
    {
        // What a redraw costs besides the reslice: the output vector (reslice() allocates it)
        // and the window (windowed()), one thread.
        tbb::global_control one(tbb::global_control::max_allowed_parallelism, 1);
        for (int size : sizes) {
            const Timing alloc = timeMedian(reps, [&] {
                std::vector<float> s(size_t(size) * size_t(size));
                if (s.empty()) fail("empty vector");
            });
            const NamedPlane axial = centralPlanes(volumes[0].volume)[0];
            const std::vector<float> values = reslice(volumes[0].volume, axial.plane, size, size);
            const Timing win = timeMedian(reps, [&] {
                const Image grey = windowed(values, size, size, windowPreset("soft-tissue"));
                if (grey.pixels.empty()) fail("empty image");
            });
            std::printf(
                "  %dx%d, 1 thread: allocating the slice's vector %.3f ms (median), "
                "windowed() to grey %.2f ms\n",
                size, size, alloc.medianMs, win.medianMs);
        }
    }
    std::printf("load average at the end: %s\n", loadAverage().c_str());
    std::printf(
        "checks: passed (voxel centres exact, trilinear elsewhere, NaN outside, one thread "
        "= several)\n");
    return 0;
}
