#include "renderer/gradient_volume.h"

#include <tbb/blocked_range.h>
#include <tbb/parallel_for.h>

#include <algorithm>
#include <atomic>
#include <mutex>
#include <type_traits>
#include <vector>

namespace leapscope {

namespace {

// The cubic B-spline's weights at a voxel and its neighbours, and its derivative's: the
// gradient at voxel i is sum over the 3 x 3 x 3 neighbours of w (or d along the axis) times v.
constexpr float kSide = 1.0f / 6.0f, kCentre = 4.0f / 6.0f;

// One slice k of the gradient volume, separably: the z pass (a smoothed and a differenced slab)
// from the three slices around k, then x and y passes over those slabs. Indices clamp to the
// volume, as the B-spline filter clamps them.
template <typename T>
void gradientSlice(const T* v, const glm::i64vec3& n, int64_t k, std::vector<float>& sz,
                   std::vector<float>& dz, std::vector<float>& szx, std::vector<float>& dzx,
                   float* out) {
    const int64_t nx = n.x, ny = n.y, slab = nx * ny;
    const T* below = v + slab * std::max<int64_t>(k - 1, 0);
    const T* here = v + slab * k;
    const T* above = v + slab * std::min<int64_t>(k + 1, n.z - 1);
    for (int64_t m = 0; m < slab; ++m) {
        const float a = float(below[m]), b = float(here[m]), c = float(above[m]);
        sz[m] = kSide * a + kCentre * b + kSide * c;
        dz[m] = 0.5f * (c - a);
    }
    auto x = [nx](int64_t i) { return std::clamp<int64_t>(i, 0, nx - 1); };
    auto y = [ny](int64_t j) { return std::clamp<int64_t>(j, 0, ny - 1); };
    for (int64_t j = 0; j < ny; ++j) {  // x pass: smoothed along x, of both slabs
        const float* s = sz.data() + j * nx;
        const float* d = dz.data() + j * nx;
        for (int64_t i = 0; i < nx; ++i) {
            szx[j * nx + i] = kSide * s[x(i - 1)] + kCentre * s[i] + kSide * s[x(i + 1)];
            dzx[j * nx + i] = kSide * d[x(i - 1)] + kCentre * d[i] + kSide * d[x(i + 1)];
        }
    }
    for (int64_t j = 0; j < ny; ++j) {
        const int64_t jm = y(j - 1) * nx, j0 = j * nx, jp = y(j + 1) * nx;
        float* row = out + 3 * j0;
        for (int64_t i = 0; i < nx; ++i) {
            const int64_t im = x(i - 1), ip = x(i + 1);
            // x: the z and y smoothed slab, differenced along x.
            const float yp = kSide * sz[jm + ip] + kCentre * sz[j0 + ip] + kSide * sz[jp + ip];
            const float ym = kSide * sz[jm + im] + kCentre * sz[j0 + im] + kSide * sz[jp + im];
            row[3 * i] = 0.5f * (yp - ym);
            // y: the z and x smoothed slab, differenced along y.
            row[3 * i + 1] = 0.5f * (szx[jp + i] - szx[jm + i]);
            // z: the z difference, smoothed along x and y.
            row[3 * i + 2] = kSide * dzx[jm + i] + kCentre * dzx[j0 + i] + kSide * dzx[jp + i];
        }
    }
}

}  // namespace

std::shared_ptr<const GradientVolume> GradientVolume::build(const Volume& volume,
                                                            const ProgressCallback& progress) {
    std::shared_ptr<GradientVolume> out(new GradientVolume);
    out->dims_ = volume.dims();
    out->bytes_ = size_t(bytesFor(volume.dims()));
    out->g_ = {static_cast<float*>(VoxelAllocator<float>::allocateVoxels(out->bytes_)),
               GradientVolume::Free{out->bytes_}};
    const glm::i64vec3 n = volume.dims();
    float* g = out->g_.get();
    std::mutex reportMutex;
    std::atomic<int64_t> done{0};
    int64_t reported = 0;  // under reportMutex: keeps the fractions non-decreasing
    dispatchVoxelType(volume.type(), [&](auto* tag) {
        using T = std::remove_pointer_t<decltype(tag)>;
        const T* v = volume.data<T>();
        tbb::parallel_for(tbb::blocked_range<int64_t>(0, n.z), [&](const auto& r) {
            const size_t slab = size_t(n.x * n.y);
            std::vector<float> sz(slab), dz(slab), szx(slab), dzx(slab);
            for (int64_t k = r.begin(); k != r.end(); ++k) {
                gradientSlice(v, n, k, sz, dz, szx, dzx, g + 3 * slab * size_t(k));
                const int64_t d = ++done;
                if (progress && d < n.z) {
                    std::lock_guard<std::mutex> lock(reportMutex);
                    if (d > reported) progress(double(d) / double(n.z));
                    reported = std::max(reported, d);
                }
            }
        });
    });
    if (progress) progress(1.0);
    return out;
}

}  // namespace leapscope
