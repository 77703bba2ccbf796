#include "renderer/gradient_volume.h"

#include "renderer/detail/sampler.h"

#include <tbb/blocked_range.h>
#include <tbb/parallel_for.h>

#include <algorithm>
#include <atomic>
#include <mutex>
#include <type_traits>

namespace leapscope {

std::shared_ptr<const GradientVolume> GradientVolume::build(const Volume& volume,
                                                            const ProgressCallback& progress) {
    std::shared_ptr<GradientVolume> out(new GradientVolume);
    out->dims_ = volume.dims();
    out->g_.resize(size_t(volume.voxelCount()) * 3);
    const glm::i64vec3 n = volume.dims();
    float* g = out->g_.data();
    std::mutex reportMutex;
    std::atomic<int64_t> done{0};
    int64_t reported = 0;  // under reportMutex: keeps the fractions non-decreasing
    dispatchVoxelType(volume.type(), [&](auto* tag) {
        using T = std::remove_pointer_t<decltype(tag)>;
        const detail::VolumeView<T> view(volume);
        tbb::parallel_for(tbb::blocked_range<int64_t>(0, n.z), [&](const auto& r) {
            for (int64_t k = r.begin(); k != r.end(); ++k) {
                for (int64_t j = 0; j < n.y; ++j) {
                    float* row = g + 3 * size_t(volume.index(0, j, k));
                    for (int64_t i = 0; i < n.x; ++i) {
                        // At a voxel the spline's weights are (1/6, 4/6, 1/6) and its
                        // derivative's (1/2, 0, -1/2): a 3 x 3 x 3 kernel, evaluated by the
                        // filter itself so the two agree at every voxel.
                        const glm::vec3 d =
                            view.bsplineGradient(glm::vec3(float(i), float(j), float(k)));
                        row[3 * i] = d.x;
                        row[3 * i + 1] = d.y;
                        row[3 * i + 2] = d.z;
                    }
                }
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
