// refineFirstHits() (raycaster.h): the first-hit depth between lattice samples.
#include "renderer/detail/classified_table.h"
#include "renderer/detail/ray_setup.h"
#include "renderer/detail/sampler.h"
#include "renderer/raycaster.h"

#include <tbb/blocked_range.h>
#include <tbb/parallel_for.h>

#include <cmath>
#include <stdexcept>
#include <type_traits>

namespace leapscope {

void refineFirstHits(const Volume& volume, const TransferFunction& tf, const Camera& camera,
                     int width, int height, const RenderSettings& settings, DepthImage& depth) {
    detail::checkRenderSettings(settings, width, height);
    if (volume.voxelCount() <= 0) throw std::invalid_argument("volume is empty");
    if (depth.width != width || depth.height != height) {
        throw std::invalid_argument("the depth image is not the frame's size");
    }
    const detail::Frame f(camera, width, height, volume, settings);
    const detail::ClassifiedTable table(tf, settings.stepMm / settings.referenceStepMm);
    dispatchVoxelType(volume.type(), [&](auto* tag) {
        using T = std::remove_pointer_t<decltype(tag)>;
        const detail::VolumeView<T> vol(volume);
        const bool bspline = settings.sampling == SampleFilter::BSpline;
        // Whether the sample at ray parameter s (mm) of r is visible, as march() classifies.
        auto visible = [&](const detail::Ray& r, float s) {
            const glm::vec3 p = r.o + s * r.d;
            return table.alpha(bspline ? vol.bsplineSample(p) : vol.sample(p)) > 0.0f;
        };
        tbb::parallel_for(
            tbb::blocked_range<int>(0, height), [&](const tbb::blocked_range<int>& b) {
                for (int y = b.begin(); y < b.end(); ++y) {
                    for (int x = 0; x < width; ++x) {
                        float& t = depth.t[size_t(y) * width + x];
                        if (!std::isfinite(t)) continue;
                        const detail::Ray r = f.makeRay(x, y);
                        // t is the float product j * dt (DepthImage), so j comes back exactly.
                        const auto j = static_cast<int32_t>(std::lround(double(t) / double(f.dt)));
                        if (j <= r.jBegin) continue;  // no sample before it inside the volume
                        // Sample j - 1 is invisible (j is the first visible one), j is visible.
                        float lo = static_cast<float>(j - 1) * f.dt, hi = t;
                        for (int i = 0; i < 20; ++i) {
                            const float mid = 0.5f * (lo + hi);
                            (visible(r, mid) ? hi : lo) = mid;
                        }
                        t = hi;
                    }
                }
            });
    });
}

}  // namespace leapscope
