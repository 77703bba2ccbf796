#include "app/fly/slice_views.h"

#include <glm/geometric.hpp>
#include <tbb/blocked_range.h>
#include <tbb/parallel_for.h>

#include <algorithm>
#include <cmath>
#include <limits>

namespace leapscope {

FlyLayout flyLayout(int fbWidth, int fbHeight, bool showSlices, double sliceShare) {
    FlyLayout l;
    l.view3d = {0, 0, std::max(fbWidth, 0), std::max(fbHeight, 0)};
    if (!showSlices || fbWidth <= 0 || fbHeight <= 0) return l;
    const double share = std::clamp(sliceShare, 0.2, 0.6);
    const int side = std::min(int(fbWidth * share) / 2, fbHeight / 2);  // one view's side
    if (side < 16) return l;  // too small to read: the 3-D view alone
    l.view3d.width = fbWidth - 2 * side;
    for (int i = 0; i < kSliceViews; ++i) {
        l.slices[i] = {l.view3d.width + (i % 2) * side, (i / 2) * side, side, side};
    }
    return l;
}

SlicePlane slicePlaneFor(SliceOrientation orientation, const Volume& volume,
                         const glm::dvec3& focus, const Camera& camera, int width, int height,
                         double zoom) {
    SlicePlane p = standardPlane(orientation, focus, 1.0, camera.lookAt - camera.eye, camera.up);
    // The volume's extent across the plane, from its world box.
    const glm::dvec3 lo = volume.boundsMinMm(), hi = volume.boundsMaxMm(), size = hi - lo;
    const auto across = [&](const glm::dvec3& a) { return glm::dot(glm::abs(a), size); };
    const double fit =
        std::max(across(p.right) / std::max(width, 1), across(p.down) / std::max(height, 1));
    const double z = std::max(zoom, 1.0);
    p.pixelMm = glm::dvec2(std::max(fit, 1e-6) / z);
    // The volume's centre, moved into the plane, at the view's centre (half a pixel from the
    // centre pixel's centre in an even size); zooming scales about the focus.
    const glm::dvec3 c = 0.5 * (lo + hi), n = p.normal();
    const glm::dvec2 half(double(width / 2) + 0.5 - 0.5 * width,
                          double(height / 2) + 0.5 - 0.5 * height);
    const glm::dvec3 fixed =
        c + glm::dot(focus - c, n) * n + fit * (half.x * p.right + half.y * p.down);
    p.center = fixed + (focus - fixed) * (1.0 - 1.0 / z);
    return p;
}

glm::dvec2 viewToImage(const ViewRect& view, int imageWidth, int imageHeight,
                       const glm::dvec2& mouse) {
    return {(mouse.x - view.x) * imageWidth / std::max(view.width, 1),
            (mouse.y - view.y) * imageHeight / std::max(view.height, 1)};
}

glm::dvec2 imageToView(const ViewRect& view, int imageWidth, int imageHeight,
                       const glm::dvec2& image) {
    return {view.x + image.x * view.width / std::max(imageWidth, 1),
            view.y + image.y * view.height / std::max(imageHeight, 1)};
}

std::optional<glm::ivec2> pixelUnder(const ViewRect& view, int width, int height,
                                     const glm::dvec2& mouse) {
    if (!view.contains(mouse.x, mouse.y) || width <= 0 || height <= 0) return std::nullopt;
    const glm::dvec2 p = viewToImage(view, width, height, mouse);
    return glm::ivec2(std::clamp(int(std::floor(p.x)), 0, width - 1),
                      std::clamp(int(std::floor(p.y)), 0, height - 1));
}

std::optional<glm::dvec3> surfacePointAt(const Camera& camera, const DepthImage& depth,
                                         const glm::ivec2& pixel) {
    if (pixel.x < 0 || pixel.y < 0 || pixel.x >= depth.width || pixel.y >= depth.height) {
        return std::nullopt;
    }
    const float t = depth.at(pixel.x, pixel.y);
    if (!std::isfinite(t)) return std::nullopt;
    return CameraFrame(camera, depth.width, depth.height).pointOnRay(pixel.x, pixel.y, t);
}

std::optional<glm::dvec3> refinedSurfacePointAt(const Volume& volume, const TransferFunction& tf,
                                                const RenderSettings& settings,
                                                const Camera& camera, const DepthImage& depth,
                                                const glm::ivec2& pixel) {
    if (!surfacePointAt(camera, depth, pixel)) return std::nullopt;
    const float t = refineFirstHit(volume, tf, camera, depth.width, depth.height, settings, pixel.x,
                                   pixel.y, depth.at(pixel.x, pixel.y));
    return CameraFrame(camera, depth.width, depth.height).pointOnRay(pixel.x, pixel.y, t);
}

double pageStepMm(const Volume& volume, const glm::dvec3& normal) {
    const GridPlacement& g = volume.placement();
    const glm::dvec3 n = glm::abs(g.toGridAxes(glm::normalize(normal)));
    return 1.0 / glm::dot(n, 1.0 / g.spacing);
}

WindowLevel dragWindow(const WindowLevel& w, double dx, double dy) {
    return {std::max(1.0, w.width + 4.0 * dx), w.level + 2.0 * dy};
}

const char* patientSide(const glm::dvec3& d) {
    const glm::dvec3 a = glm::abs(d);
    if (a.x >= a.y && a.x >= a.z) return d.x >= 0 ? "L" : "R";
    if (a.y >= a.z) return d.y >= 0 ? "P" : "A";
    return d.z >= 0 ? "S" : "I";
}

std::array<uint8_t, 3> sliceColour(SliceOrientation orientation) {
    switch (orientation) {
        case SliceOrientation::Axial:
            return {230, 60, 50};
        case SliceOrientation::Coronal:
            return {80, 200, 80};
        case SliceOrientation::Sagittal:
            return {235, 210, 60};
        case SliceOrientation::Oblique:
            break;
    }
    return {80, 150, 255};
}

std::vector<uint8_t> planeLinesOverlay(const Camera& camera, const DepthImage& depth,
                                       const std::vector<PlaneLine>& planes) {
    const int w = depth.width, h = depth.height;
    const size_t n = size_t(w) * size_t(h);
    std::vector<uint8_t> rgba(4 * n, 0);
    if (n == 0 || planes.empty()) return rgba;
    const CameraFrame frame(camera, w, h);
    const auto forRows = [h](auto&& row) {
        tbb::parallel_for(tbb::blocked_range<int>(0, h), [&](const tbb::blocked_range<int>& r) {
            for (int y = r.begin(); y != r.end(); ++y) row(y);
        });
    };
    // Each pixel's surface point; NaN where the ray hit nothing.
    std::vector<glm::vec3> points(n, glm::vec3(std::numeric_limits<float>::quiet_NaN()));
    forRows([&](int y) {
        for (int x = 0; x < w; ++x) {
            const float t = depth.at(x, y);
            if (std::isfinite(t)) points[size_t(y) * w + x] = glm::vec3(frame.pointOnRay(x, y, t));
        }
    });
    // Neighbours lie on one stretch of surface when their points are within a few pixel
    // footprints (a pixel at depth t spans t / f mm) plus a tenth of the depth (a wall seen at a
    // grazing angle spreads neighbouring rays far along it); across a fold's silhouette the
    // depth jumps by more, and no plane is crossed there.
    const bool persp = frame.projection() == Projection::Perspective;
    const auto crosses = [&](size_t a, size_t b, const PlaneLine& pl) {
        const glm::vec3 &pa = points[a], &pb = points[b];
        if (std::isnan(pa.x) || std::isnan(pb.x)) return false;
        const double ta = depth.t[a];
        const double near = 4.0 * (persp ? ta / frame.focalPixels() : frame.pixelMm()) + 0.1 * ta;
        if (glm::length(glm::dvec3(pa - pb)) > near) return false;
        return (glm::dot(glm::dvec3(pa) - pl.point, pl.normal) < 0) !=
               (glm::dot(glm::dvec3(pb) - pl.point, pl.normal) < 0);
    };
    forRows([&](int y) {
        for (int x = 0; x < w; ++x) {
            const size_t i = size_t(y) * size_t(w) + size_t(x);
            for (const PlaneLine& pl : planes) {
                if ((x + 1 < w && crosses(i, i + 1, pl)) ||
                    (y + 1 < h && crosses(i, i + size_t(w), pl))) {
                    std::copy(pl.rgb.begin(), pl.rgb.end(), &rgba[4 * i]);
                    rgba[4 * i + 3] = 255;
                }
            }
        }
    });
    return rgba;
}

void SliceClicks::press(const Click& c, double now, bool isDouble) {
    if (isDouble) {
        double_ = c;
        single_.reset();  // the first click of the pair does not move the camera
        return;
    }
    single_ = c;
    singleAt_ = now;
}

std::optional<SliceClicks::Click> SliceClicks::takeSingle(double now, double doubleClickTime) {
    if (!single_ || now - singleAt_ < doubleClickTime) return std::nullopt;
    std::optional<Click> c = single_;
    single_.reset();
    return c;
}

std::optional<SliceClicks::Click> SliceClicks::takeDouble() {
    std::optional<Click> c = double_;
    double_.reset();
    return c;
}

}  // namespace leapscope
