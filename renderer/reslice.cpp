#include "renderer/reslice.h"

#include <glm/geometric.hpp>
#include <tbb/blocked_range.h>
#include <tbb/parallel_for.h>

#include <algorithm>
#include <cmath>
#include <limits>
#include <stdexcept>
#include <type_traits>

namespace leapscope {

const char* sliceOrientationName(SliceOrientation o) {
    switch (o) {
        case SliceOrientation::Axial:
            return "axial";
        case SliceOrientation::Coronal:
            return "coronal";
        case SliceOrientation::Sagittal:
            return "sagittal";
        case SliceOrientation::Oblique:
            break;
    }
    return "oblique";
}

SliceOrientation parseSliceOrientation(const std::string& name) {
    for (SliceOrientation o : {SliceOrientation::Axial, SliceOrientation::Coronal,
                               SliceOrientation::Sagittal, SliceOrientation::Oblique}) {
        if (name == sliceOrientationName(o)) return o;
    }
    throw std::invalid_argument("unknown slice plane '" + name +
                                "' (axial, coronal, sagittal or oblique)");
}

glm::dvec3 SlicePlane::normal() const { return glm::cross(right, down); }

SlicePlane standardPlane(SliceOrientation orientation, const glm::dvec3& centerMm, double pixelMm,
                         const glm::dvec3& viewDirection, const glm::dvec3& up) {
    if (!(pixelMm > 0.0 && std::isfinite(pixelMm))) {
        throw std::invalid_argument("slice pixel size must be positive");
    }
    SlicePlane p;
    p.center = centerMm;
    p.pixelMm = glm::dvec2(pixelMm);
    switch (orientation) {
        case SliceOrientation::Axial:
            p.right = {1.0, 0.0, 0.0};
            p.down = {0.0, 1.0, 0.0};
            return p;
        case SliceOrientation::Coronal:
            p.right = {1.0, 0.0, 0.0};
            p.down = {0.0, 0.0, -1.0};
            return p;
        case SliceOrientation::Sagittal:
            p.right = {0.0, 1.0, 0.0};
            p.down = {0.0, 0.0, -1.0};
            return p;
        case SliceOrientation::Oblique:
            break;
    }
    // As the camera sees it (camera.h): right = forward x up, down = -(right x forward).
    const double len = glm::length(viewDirection);
    const glm::dvec3 r = len > 0.0 ? glm::cross(viewDirection / len, up) : glm::dvec3(0.0);
    if (!(glm::length(r) > 1e-9 * glm::length(up))) {
        throw std::invalid_argument(
            "oblique slice: the view direction and up must not be parallel");
    }
    p.right = glm::normalize(r);
    p.down = -glm::cross(p.right, viewDirection / len);
    return p;
}

// The centre pixel (width / 2, height / 2), integer division, lies at the plane's centre.
glm::dvec3 slicePointMm(const SlicePlane& plane, int width, int height, const glm::dvec2& xy) {
    const double u = (xy.x - 0.5 - double(width / 2)) * plane.pixelMm.x;
    const double v = (xy.y - 0.5 - double(height / 2)) * plane.pixelMm.y;
    return plane.center + u * plane.right + v * plane.down;
}

glm::dvec2 sliceImagePosition(const SlicePlane& plane, int width, int height, const glm::dvec3& p,
                              double* offPlaneMm) {
    const glm::dvec3 d = p - plane.center;
    if (offPlaneMm) *offPlaneMm = glm::dot(d, plane.normal());
    return {glm::dot(d, plane.right) / plane.pixelMm.x + 0.5 + double(width / 2),
            glm::dot(d, plane.down) / plane.pixelMm.y + 0.5 + double(height / 2)};
}

namespace {

// An index coordinate within 1e-6 of a voxel centre is that centre: a slice through voxel
// centres gives the voxels themselves, not a value a rounding error away.
double snapped(double u) {
    const double r = std::round(u);
    return std::abs(u - r) < 1e-6 ? r : u;
}

// Trilinear sample at index position p (border policy of volume.h), NaN outside the volume.
template <typename T>
float sampleAt(const T* v, const glm::i64vec3& n, glm::dvec3 p) {
    int64_t i0[3], i1[3];
    double t[3];
    for (int a = 0; a < 3; ++a) {
        const double u = snapped(p[a]);
        if (!(u >= -0.5 && u <= double(n[a]) - 0.5)) return std::numeric_limits<float>::quiet_NaN();
        const double c = std::clamp(u, 0.0, double(n[a] - 1));
        i0[a] = std::min<int64_t>(int64_t(c), std::max<int64_t>(n[a] - 2, 0));
        i1[a] = std::min<int64_t>(i0[a] + 1, n[a] - 1);
        t[a] = c - double(i0[a]);
    }
    const auto at = [&](int dx, int dy, int dz) {
        const int64_t x = dx ? i1[0] : i0[0], y = dy ? i1[1] : i0[1], z = dz ? i1[2] : i0[2];
        return double(v[x + n.x * (y + n.y * z)]);
    };
    // Weights of exactly 0 take the voxel itself: no rounding where nothing is interpolated.
    const auto lerp = [](double a, double b, double w) { return w == 0.0 ? a : a + w * (b - a); };
    const double c00 = lerp(at(0, 0, 0), at(1, 0, 0), t[0]),
                 c10 = lerp(at(0, 1, 0), at(1, 1, 0), t[0]);
    const double c01 = lerp(at(0, 0, 1), at(1, 0, 1), t[0]),
                 c11 = lerp(at(0, 1, 1), at(1, 1, 1), t[0]);
    return float(lerp(lerp(c00, c10, t[1]), lerp(c01, c11, t[1]), t[2]));
}

}  // namespace

std::vector<float> reslice(const Volume& volume, const SlicePlane& plane, int width, int height) {
    if (width <= 0 || height <= 0) throw std::invalid_argument("slice size must be positive");
    std::vector<float> out(size_t(width) * size_t(height));
    const GridPlacement& g = volume.placement();
    // Index-space steps per pixel, and the index position of pixel (0, 0).
    const glm::dvec3 dx = g.toGridAxes(plane.right * plane.pixelMm.x) / g.spacing;
    const glm::dvec3 dy = g.toGridAxes(plane.down * plane.pixelMm.y) / g.spacing;
    const glm::dvec3 c = g.worldToIndex(plane.center);
    dispatchVoxelType(volume.type(), [&](auto* tag) {
        using T = std::remove_pointer_t<decltype(tag)>;
        const T* v = volume.data<T>();
        tbb::parallel_for(tbb::blocked_range<int>(0, height), [&](const auto& rows) {
            for (int y = rows.begin(); y != rows.end(); ++y) {
                const glm::dvec3 rowStart = c + double(y - height / 2) * dy;
                for (int x = 0; x < width; ++x) {
                    out[size_t(y) * size_t(width) + size_t(x)] =
                        sampleAt(v, volume.dims(), rowStart + double(x - width / 2) * dx);
                }
            }
        });
    });
    return out;
}

WindowLevel windowPreset(const std::string& name) {
    if (name == "lung") return {1500.0, -200.0};
    if (name == "soft-tissue") return {400.0, 40.0};
    if (name == "bone") return {2000.0, 500.0};
    throw std::invalid_argument("unknown window preset '" + name + "' (lung, soft-tissue or bone)");
}

Image windowed(const std::vector<float>& values, int width, int height, const WindowLevel& w) {
    if (values.size() != size_t(width) * size_t(height)) {
        throw std::invalid_argument("windowed: the values are not width x height");
    }
    if (!(w.width > 0.0)) throw std::invalid_argument("window width must be positive");
    Image out;
    out.resize(width, height);
    const double lo = w.level - 0.5 * w.width;
    for (size_t i = 0; i < values.size(); ++i) {
        const float v = values[i];
        if (std::isnan(v)) continue;  // outside the volume: transparent
        const float g = float(std::clamp((double(v) - lo) / w.width, 0.0, 1.0));
        out.pixels[i] = glm::vec4(g, g, g, 1.0f);
    }
    return out;
}

}  // namespace leapscope
