#include "navigation/coverage.h"

#include <glm/geometric.hpp>
#include <tbb/blocked_range.h>
#include <tbb/parallel_for.h>
#include <tbb/parallel_reduce.h>

#include <algorithm>
#include <cmath>
#include <limits>
#include <numeric>
#include <stdexcept>
#include <unordered_map>

namespace leapscope {

namespace {

constexpr double kPi = 3.14159265358979323846;

// Union-find over element indices, with path halving.
struct Components {
    std::vector<uint32_t> parent;
    explicit Components(size_t n) : parent(n) { std::iota(parent.begin(), parent.end(), 0u); }
    uint32_t root(uint32_t a) {
        while (parent[a] != a) a = parent[a] = parent[parent[a]];
        return a;
    }
    void join(uint32_t a, uint32_t b) {
        a = root(a), b = root(b);
        if (a != b) parent[std::max(a, b)] = std::min(a, b);  // the smaller index is the root
    }
};

// A face's centre in half-voxel units: 2 * voxel + the face's step. Faces sharing an edge are
// 2 apart on one axis (side by side in one plane) or 1 apart on two axes (meeting at an angle).
glm::i64vec3 halfUnits(const WallSurface& s, size_t e) {
    glm::i64vec3 c = int64_t(2) * s.voxel(e);
    c[s.face(e) / 2] += s.face(e) % 2 ? 1 : -1;
    return c;
}

// A region's centre and normal from their area-weighted sums, and its anchor: the centre of its
// element nearest to the centre.
void finishRegion(const WallSurface& s, MissedRegion& m) {
    m.centerMm /= m.areaMm2;
    if (glm::length(m.normal) > 0.0) m.normal = glm::normalize(m.normal);
    double best = std::numeric_limits<double>::infinity();
    for (uint32_t e : m.elements) {
        const double d = glm::length(s.centerMm(e) - m.centerMm);
        if (d < best) best = d, m.anchorMm = s.centerMm(e);
    }
}

uint64_t keyOf(const glm::i64vec3& c) {  // half-voxel coordinates are below 2^21 per axis
    return uint64_t(c.x + 1) | uint64_t(c.y + 1) << 21 | uint64_t(c.z + 1) << 42;
}

}  // namespace

CoverageMap::CoverageMap(std::shared_ptr<const WallSurface> surface,
                         const CoverageSettings& settings)
    : surface_(std::move(surface)), settings_(settings) {
    if (!surface_) throw std::invalid_argument("coverage: no wall surface");
    if (!(settings.viewDistanceMm > 0.0) || !(settings.maxGrazingDeg > 0.0) ||
        !(settings.maxGrazingDeg <= 90.0) || !(settings.depthToleranceMm >= 0.0)) {
        throw std::invalid_argument(
            "coverage: the viewing distance must be positive, the grazing limit in (0, 90] "
            "degrees and the depth tolerance >= 0");
    }
    const glm::dvec3 s = surface_->grid().spacing;
    tolerance_ = settings.depthToleranceMm > 0.0 ? settings.depthToleranceMm
                                                 : 1.5 * std::max({s.x, s.y, s.z});
    cosGrazing_ = settings.maxGrazingDeg >= 90.0 ? 0.0 : std::cos(settings.maxGrazingDeg * kPi / 180.0);
    bits_.assign(surface_->size(), 0);
}

int64_t CoverageMap::markFrame(const Camera& camera, const DepthImage& depth, int pass) {
    if (pass < 0 || pass > 7) throw std::invalid_argument("coverage: pass must be 0 to 7");
    if (depth.width <= 0 || depth.height <= 0) {
        throw std::invalid_argument("coverage: the frame has no first-hit depth");
    }
    const CameraFrame cam(camera, depth.width, depth.height);
    const WallSurface& s = *surface_;
    const uint8_t bit = uint8_t(1u << pass);
    const bool persp = cam.projection() == Projection::Perspective;
    const double reach = settings_.viewDistanceMm;
    const glm::dvec3 eye = cam.eye(), fwd = cam.forward(), right = cam.right(), up = cam.up();
    const double scale = persp ? cam.focalPixels() : 1.0 / cam.pixelMm();
    const double w = depth.width, h = depth.height;
    return tbb::parallel_reduce(
        tbb::blocked_range<int64_t>(0, s.brickCount(), 16), int64_t(0),
        [&](const tbb::blocked_range<int64_t>& r, int64_t fresh) {
            for (int64_t b = r.begin(); b != r.end(); ++b) {
                const size_t e0 = s.brickBegin(b), e1 = s.brickBegin(b + 1);
                if (e0 == e1) continue;
                const glm::dvec3 c = s.brickCenterMm(b) - eye;
                if (glm::length(c) > reach + s.brickRadiusMm()) continue;  // too far
                if (glm::dot(c, fwd) < -s.brickRadiusMm()) continue;       // behind
                for (size_t e = e0; e < e1; ++e) {
                    if (bits_[e] & bit) continue;
                    const glm::dvec3 v = s.centerMm(e) - eye;
                    const double z = glm::dot(v, fwd), dist = glm::length(v);
                    if (!(z > 0.0) || dist > reach) continue;
                    // Facing: the ray goes into the wall, within the grazing limit.
                    const glm::dvec3 ray = persp ? v / dist : fwd;
                    const double cosine = glm::dot(ray, s.normal(e));
                    if (!(cosine > cosGrazing_)) continue;
                    const double k = persp ? scale / z : scale;
                    const double px = 0.5 * w + glm::dot(v, right) * k;
                    const double py = 0.5 * h - glm::dot(v, up) * k;
                    if (!(px >= 0.0 && py >= 0.0 && px < w && py < h)) continue;
                    const float hit = depth.at(int(px), int(py));
                    const double t = persp ? dist : z;
                    if (!(std::abs(double(hit) - t) <= tolerance_)) continue;  // inf: no hit
                    bits_[e] |= bit;
                    ++fresh;
                }
            }
            return fresh;
        },
        [](int64_t a, int64_t b) { return a + b; });
}

double CoverageMap::seenAreaMm2(uint8_t passes) const {
    double a = 0.0;
    for (size_t e = 0; e < bits_.size(); ++e) {
        if (bits_[e] & passes) a += surface_->areaMm2(e);
    }
    return a;
}

double CoverageMap::coverage(uint8_t passes) const {
    const double total = surface_->totalAreaMm2();
    return total > 0.0 ? seenAreaMm2(passes) / total : 0.0;
}

std::vector<MissedRegion> CoverageMap::missedRegions(double minAreaMm2, uint8_t passes) const {
    const WallSurface& s = *surface_;
    if (glm::any(glm::greaterThanEqual(s.dims(), glm::i64vec3(1 << 19)))) {  // keyOf's 21 bits
        throw std::invalid_argument("coverage: the lumen grid is too large for missed regions");
    }
    std::unordered_map<uint64_t, uint32_t> unseen;  // half-voxel centre -> element
    for (size_t e = 0; e < s.size(); ++e) {
        if (!(bits_[e] & passes)) unseen.emplace(keyOf(halfUnits(s, e)), uint32_t(e));
    }
    Components comp(s.size());
    for (const auto& [key, e] : unseen) {
        const glm::i64vec3 c = halfUnits(s, e);
        for (int64_t dz = -2; dz <= 2; ++dz)
            for (int64_t dy = -2; dy <= 2; ++dy)
                for (int64_t dx = -2; dx <= 2; ++dx) {
                    const int64_t d2 = dx * dx + dy * dy + dz * dz;
                    const int64_t big = std::max({std::abs(dx), std::abs(dy), std::abs(dz)});
                    // Edge neighbours: (2, 0, 0) in the face's plane, (1, 1, 0) at an angle;
                    // not (2, 0, 0) along its normal, the face across a one-voxel gap.
                    const bool inPlane = d2 == 4 && big == 2 && (c.x % 2 == 0 || dx == 0) &&
                                         (c.y % 2 == 0 || dy == 0) && (c.z % 2 == 0 || dz == 0);
                    if (!(inPlane || (d2 == 2 && big == 1))) continue;
                    const auto it = unseen.find(keyOf(c + glm::i64vec3(dx, dy, dz)));
                    if (it != unseen.end()) comp.join(e, it->second);
                }
    }
    std::unordered_map<uint32_t, size_t> regionOf;  // root -> index into regions
    std::vector<MissedRegion> regions;
    std::vector<uint32_t> order;
    for (const auto& kv : unseen) order.push_back(kv.second);
    std::sort(order.begin(), order.end());  // regions and their elements in element order
    for (uint32_t e : order) {
        const uint32_t r = comp.root(e);
        auto [it, added] = regionOf.emplace(r, regions.size());
        if (added) regions.emplace_back();
        MissedRegion& m = regions[it->second];
        const double a = s.areaMm2(e);
        m.areaMm2 += a;
        m.centerMm += a * s.centerMm(e);
        m.normal += a * s.normal(e);
        m.elements.push_back(e);
    }
    std::vector<MissedRegion> kept;
    for (MissedRegion& m : regions) {
        if (m.areaMm2 < minAreaMm2) continue;
        finishRegion(s, m);
        kept.push_back(std::move(m));
    }
    std::stable_sort(kept.begin(), kept.end(), [](const MissedRegion& a, const MissedRegion& b) {
        return a.areaMm2 > b.areaMm2;
    });
    return kept;
}

MissedRegion CoverageMap::unseenPart(const MissedRegion& region, uint8_t passes) const {
    const WallSurface& s = *surface_;
    MissedRegion m;
    for (uint32_t e : region.elements) {
        if (bits_[e] & passes) continue;
        m.elements.push_back(e);
        m.areaMm2 += s.areaMm2(e);
        m.centerMm += s.areaMm2(e) * s.centerMm(e);
        m.normal += s.areaMm2(e) * s.normal(e);
    }
    if (m.areaMm2 > 0.0) finishRegion(s, m);
    return m;
}

double CoverageMap::seenShare(const MissedRegion& region, uint8_t passes) const {
    double all = 0.0, seenArea = 0.0;
    for (uint32_t e : region.elements) {
        all += surface_->areaMm2(e);
        if (bits_[e] & passes) seenArea += surface_->areaMm2(e);
    }
    return all > 0.0 ? seenArea / all : 0.0;
}

double CoverageMap::seenShareWithin(const glm::dvec3& center, double radius,
                                    uint8_t passes) const {
    const WallSurface& s = *surface_;
    double all = 0.0, seenArea = 0.0;
    for (int64_t b = 0; b < s.brickCount(); ++b) {
        if (glm::length(s.brickCenterMm(b) - center) > radius + s.brickRadiusMm()) continue;
        for (size_t e = s.brickBegin(b); e < s.brickBegin(b + 1); ++e) {
            if (glm::length(s.centerMm(e) - center) > radius) continue;
            all += s.areaMm2(e);
            if (bits_[e] & passes) seenArea += s.areaMm2(e);
        }
    }
    return all > 0.0 ? seenArea / all : std::numeric_limits<double>::quiet_NaN();
}

namespace {

// Whether the segment a-b runs through the lumen of `field` (sampled every half work voxel).
bool lineOfSight(const DistanceField& field, const glm::dvec3& a, const glm::dvec3& b) {
    const glm::dvec3 sp = field.grid.spacing;
    const double step = 0.5 * std::min({sp.x, sp.y, sp.z});
    const double len = glm::length(b - a);
    const int n = std::max(1, int(std::ceil(len / step)));
    for (int i = 0; i < n; ++i) {  // the end itself lies on the wall
        glm::i64vec3 v;
        if (!field.nearestVoxel(a + (b - a) * (double(i) / n), v) || !(field.at(v.x, v.y, v.z) > 0))
            return false;
    }
    return true;
}

}  // namespace

std::optional<Camera> viewpointFor(const MissedRegion& region,
                                   const std::vector<glm::dvec3>& centerline,
                                   const DistanceField& field, double viewDistanceMm,
                                   double fovDeg) {
    // The anchor lies on the wall face; the line of sight ends half a voxel into the lumen.
    const glm::dvec3 sp = field.grid.spacing;
    const glm::dvec3 target = region.anchorMm - region.normal * 0.6 * std::min({sp.x, sp.y, sp.z});
    std::vector<size_t> order(centerline.size());
    std::iota(order.begin(), order.end(), size_t(0));
    std::vector<double> dist(centerline.size());
    for (size_t i = 0; i < centerline.size(); ++i) dist[i] = glm::length(centerline[i] - target);
    std::stable_sort(order.begin(), order.end(), [&](size_t a, size_t b) { return dist[a] < dist[b]; });
    for (size_t i : order) {
        if (dist[i] > viewDistanceMm) break;
        if (dist[i] < 1e-6) continue;
        // Facing the patch, at most 75 degrees off its normal, and in the line of sight.
        if (glm::dot((region.anchorMm - centerline[i]) / glm::length(region.anchorMm - centerline[i]),
                     region.normal) < std::cos(75.0 * kPi / 180.0)) {
            continue;
        }
        if (!lineOfSight(field, centerline[i], target)) continue;
        Camera c;
        c.eye = centerline[i];
        c.lookAt = region.anchorMm;
        const glm::dvec3 f = glm::normalize(c.lookAt - c.eye);
        // Any up not along the view.
        c.up = std::abs(f.z) < 0.9 ? glm::dvec3(0, 0, 1) : glm::dvec3(0, 1, 0);
        c.fovYDeg = fovDeg;
        return c;
    }
    return std::nullopt;
}

}  // namespace leapscope
