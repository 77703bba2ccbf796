// The gradient filters' names and the shading gradient at a point (raycaster.h).
#include "renderer/detail/sampler.h"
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
    }
    return "?";
}

GradientFilter parseGradientFilter(const std::string& name) {
    if (name == "central") return GradientFilter::Central;
    if (name == "bspline") return GradientFilter::BSpline;
    throw std::invalid_argument("unknown gradient filter '" + name +
                                "' (choose central or bspline)");
}

glm::dvec3 shadingGradient(const Volume& volume, GradientFilter filter, const glm::dvec3& p) {
    return dispatchVoxelType(volume.type(), [&](auto* tag) {
        using T = std::remove_pointer_t<decltype(tag)>;
        const detail::VolumeView<T> view(volume);
        const glm::vec3 q(p);
        // Index units to value per mm: central differences span two voxels.
        const glm::dvec3 g = filter == GradientFilter::BSpline
                                 ? glm::dvec3(view.bsplineGradient(q))
                                 : 0.5 * glm::dvec3(view.centralDifference(q));
        return g / volume.spacing();
    });
}

}  // namespace leapscope
