// refineFirstHits() and refineFirstHit() (raycaster.h): the first-hit depth between lattice
// samples.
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

namespace {

// The frame render() would set up, after render()'s checks.
detail::Frame checkedFrame(const Volume& volume, const Camera& camera, int width, int height,
                           const RenderSettings& settings) {
    detail::checkRenderSettings(settings, width, height);
    if (volume.voxelCount() <= 0) throw std::invalid_argument("volume is empty");
    return detail::Frame(camera, width, height, volume, settings);
}

// One frame's rays, table and reconstruction, for refining its depths.
class Refiner {
  public:
    Refiner(const Volume& volume, const TransferFunction& tf, const Camera& camera, int width,
            int height, const RenderSettings& settings)
        : volume_(volume),
          f_(checkedFrame(volume, camera, width, height, settings)),
          table_(tf, settings.stepMm / settings.referenceStepMm),
          bspline_(settings.sampling == SampleFilter::BSpline) {}

    // f(refine) with refine(x, y, t) giving pixel (x, y)'s depth t refined, for the volume's
    // voxel type.
    template <typename F>
    void run(F&& f) const {
        dispatchVoxelType(volume_.type(), [&](auto* tag) {
            using T = std::remove_pointer_t<decltype(tag)>;
            const detail::VolumeView<T> vol(volume_);
            f([&](int x, int y, float t) { return refine(vol, x, y, t); });
        });
    }

  private:
    template <typename T>
    float refine(const detail::VolumeView<T>& vol, int x, int y, float t) const {
        if (!std::isfinite(t)) return t;
        const detail::Ray r = f_.makeRay(x, y);
        // t is the float product j * dt (DepthImage), so j comes back exactly.
        const auto j = static_cast<int32_t>(std::lround(double(t) / double(f_.dt)));
        if (j <= r.jBegin) return t;  // no sample before it inside the volume
        // Sample j - 1 is invisible (j is the first visible one), j is visible: bisect, with
        // march()'s classification of the renderer's own reconstruction.
        auto visible = [&](float s) {
            const glm::vec3 p = r.o + s * r.d;
            return table_.alpha(bspline_ ? vol.bsplineSample(p) : vol.sample(p)) > 0.0f;
        };
        float lo = static_cast<float>(j - 1) * f_.dt, hi = t;
        for (int i = 0; i < 20; ++i) {
            const float mid = 0.5f * (lo + hi);
            (visible(mid) ? hi : lo) = mid;
        }
        return hi;
    }

    const Volume& volume_;
    const detail::Frame f_;
    const detail::ClassifiedTable table_;
    const bool bspline_;
};

}  // namespace

void refineFirstHits(const Volume& volume, const TransferFunction& tf, const Camera& camera,
                     int width, int height, const RenderSettings& settings, DepthImage& depth) {
    if (depth.width != width || depth.height != height) {
        throw std::invalid_argument("the depth image is not the frame's size");
    }
    Refiner(volume, tf, camera, width, height, settings).run([&](auto&& refine) {
        tbb::parallel_for(tbb::blocked_range<int>(0, height),
                          [&](const tbb::blocked_range<int>& b) {
                              for (int y = b.begin(); y < b.end(); ++y) {
                                  for (int x = 0; x < width; ++x) {
                                      float& t = depth.t[size_t(y) * width + x];
                                      t = refine(x, y, t);
                                  }
                              }
                          });
    });
}

float refineFirstHit(const Volume& volume, const TransferFunction& tf, const Camera& camera,
                     int width, int height, const RenderSettings& settings, int x, int y, float t) {
    if (x < 0 || y < 0 || x >= width || y >= height) {
        throw std::invalid_argument("the pixel is outside the frame");
    }
    float out = t;
    Refiner(volume, tf, camera, width, height, settings).run([&](auto&& refine) {
        out = refine(x, y, t);
    });
    return out;
}

}  // namespace leapscope
