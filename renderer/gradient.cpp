// The gradient and sample filters' names and the shading gradient at a point (raycaster.h).
#include "renderer/detail/sampler.h"
#include "renderer/gradient_volume.h"
#include "renderer/raycaster.h"

#include <stdexcept>
#include <type_traits>

namespace leapscope {

const char* gradientFilterName(GradientFilter filter) {
    switch (filter) {
        case GradientFilter::Central:
            return "central";
        case GradientFilter::BSpline:
            return "bspline";
        case GradientFilter::Precomputed:
            return "precomputed";
    }
    return "?";
}

GradientFilter parseGradientFilter(const std::string& name) {
    if (name == "central") return GradientFilter::Central;
    if (name == "bspline") return GradientFilter::BSpline;
    if (name == "precomputed") return GradientFilter::Precomputed;
    throw std::invalid_argument("unknown gradient filter '" + name +
                                "' (choose central, bspline or precomputed)");
}

const char* sampleFilterName(SampleFilter filter) {
    switch (filter) {
        case SampleFilter::Trilinear:
            return "trilinear";
        case SampleFilter::BSpline:
            return "bspline";
    }
    return "?";
}

SampleFilter parseSampleFilter(const std::string& name) {
    if (name == "trilinear") return SampleFilter::Trilinear;
    if (name == "bspline") return SampleFilter::BSpline;
    throw std::invalid_argument("unknown sample filter '" + name +
                                "' (choose trilinear or bspline)");
}

glm::dvec3 shadingGradient(const Volume& volume, GradientFilter filter, const glm::dvec3& p,
                           const GradientVolume* gradients) {
    if (filter == GradientFilter::Precomputed && !(gradients && gradients->fits(volume))) {
        throw std::invalid_argument(
            "the precomputed gradient filter needs a gradient volume "
            "built from this volume");
    }
    return dispatchVoxelType(volume.type(), [&](auto* tag) {
        using T = std::remove_pointer_t<decltype(tag)>;
        detail::VolumeView<T> view(volume);
        const glm::vec3 q(p);
        // Index units to value per mm: central differences span two voxels.
        glm::dvec3 g;
        switch (filter) {
            case GradientFilter::Central:
                g = 0.5 * glm::dvec3(view.centralDifference(q));
                break;
            case GradientFilter::BSpline:
                g = glm::dvec3(view.bsplineGradient(q));
                break;
            case GradientFilter::Precomputed:
                view.useGradients(gradients->data());
                g = glm::dvec3(view.precomputedGradient(q));
                break;
        }
        return g / volume.spacing();
    });
}

}  // namespace leapscope
