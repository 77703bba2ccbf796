// Coverage in the fly-through window without a window (app/fly/coverage_view.h): the pass a
// frame counts for, the tint of the unseen wall, the missed regions' tour and their search off
// the window's thread, on a straight air tube.
#include "app/fly/coverage_view.h"
#include "datasets/synthetic.h"
#include "navigation/lumen.h"

#include <glm/geometric.hpp>
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <limits>

namespace leapscope {
namespace {

// A capsule of air along x (axis y = z = 25 mm, radius 10 mm, round ends centred at x = 15 and
// 85) in +40 HU at 1 mm voxels.
constexpr double kAxis = 25.0, kRadius = 10.0;
Volume makeTube() {
    Volume v(VoxelType::I16, {101, 51, 51}, glm::dvec3(1.0));
    for (int64_t k = 0; k < 51; ++k)
        for (int64_t j = 0; j < 51; ++j)
            for (int64_t i = 0; i < 101; ++i) {
                const double x = std::clamp(double(i), 15.0, 85.0);
                const double d = glm::length(glm::dvec3(i, j, k) - glm::dvec3(x, kAxis, kAxis));
                v.setValue(i, j, k, d < kRadius ? kAirHu : kWallHu);
            }
    return v;
}

struct Tube {
    Volume volume = makeTube();
    Lumen lumen = segmentLumen(volume);
    std::shared_ptr<const WallSurface> wall = std::make_shared<WallSurface>(lumen.distance);
};

const Tube& tube() {
    static const Tube t;
    return t;
}

Camera alongAxis(double x, double fovDeg = 90.0) {
    Camera c;
    c.eye = {x, kAxis, kAxis};
    c.lookAt = c.eye + glm::dvec3(1.0, 0.0, 0.0);
    c.up = {0.0, 0.0, 1.0};
    c.fovYDeg = fovDeg;
    return c;
}

// The depth of the tube's wall (the cylinder of radius 10) along each ray, infinite where a ray
// would meet it beyond x = 80 (the round end is left out).
DepthImage cylinderDepth(const Camera& camera, int size) {
    const CameraFrame f(camera, size, size);
    DepthImage d;
    d.resize(size, size);
    for (int y = 0; y < size; ++y) {
        for (int x = 0; x < size; ++x) {
            glm::dvec3 o, dir;
            f.ray(x, y, o, dir);
            const double across = glm::length(glm::dvec2(dir.y, dir.z));
            if (across < 1e-9) continue;
            const double t = kRadius / across;  // from the axis
            if (o.x + t * dir.x < 80.0) d.t[size_t(y) * size + x] = float(t);
        }
    }
    return d;
}

TEST(FlyCoverage, FramesCountForwardBackwardOrForReview) {
    PilotState p;
    EXPECT_EQ(coveragePass(p, false), kForwardPass);
    p.reverse = true;
    EXPECT_EQ(coveragePass(p, false), kBackwardPass);
    p.autopilot = false;
    EXPECT_EQ(coveragePass(p, false), kForwardPass) << "manual flight counts as forward";
    EXPECT_EQ(coveragePass(p, true), kReviewPass);
}

// From x = 20 with a 20 mm viewing distance, the wall within it is seen and untinted, the wall
// beyond it tinted; rays that hit nothing stay clear. (Pixels at the image's edge are left out:
// their nearest element may lie just outside the field of view.)
TEST(FlyCoverage, TheTintCoversTheWallNotSeenYet) {
    const Tube& t = tube();
    CoverageSettings near;
    near.viewDistanceMm = 20.0;
    CoverageMap map(t.wall, near);
    const Camera cam = alongAxis(20.0);
    const DepthImage depth = cylinderDepth(cam, 64);
    const std::array<uint8_t, 4> tint = {1, 2, 3, 4};
    const auto count = [&](const TintImage& image, auto&& where) {
        const std::vector<uint8_t>& rgba = image.rgba;
        const CameraFrame f(cam, 64, 64);
        int all = 0, tinted = 0;
        for (int y = 0; y < 64; ++y) {
            for (int x = 0; x < 64; ++x) {
                const float d = depth.at(x, y);
                const size_t i = (size_t(y) * 64 + x) * 4;
                if (!std::isfinite(d)) {
                    EXPECT_EQ(rgba[i + 3], 0) << "a ray that hit nothing is tinted";
                    continue;
                }
                const bool edge = std::min({x, y, 63 - x, 63 - y}) < 2;
                if (edge || !where(glm::length(f.pointOnRay(x, y, d) - cam.eye))) continue;
                ++all;
                tinted += rgba[i] == 1 && rgba[i + 1] == 2 && rgba[i + 2] == 3 && rgba[i + 3] == 4;
            }
        }
        return std::pair(all, tinted);
    };
    const auto any = [](double) { return true; };
    const auto [hits, before] = count(unseenTint(cam, depth, map, tint), any);
    ASSERT_GT(hits, 1000);
    EXPECT_EQ(before, hits) << "nothing seen yet: the whole wall is tinted";

    map.markFrame(cam, depth, 0);
    const TintImage after = unseenTint(cam, depth, map, tint);
    const auto [close, closeTinted] = count(after, [](double d) { return d < 16.0; });
    const auto [far, farTinted] = count(after, [](double d) { return d > 22.0; });
    ASSERT_GT(close, 100);
    ASSERT_GT(far, 100);
    EXPECT_LT(closeTinted, close / 20) << "the wall within the viewing distance was seen";
    EXPECT_EQ(farTinted, far) << "the wall beyond the viewing distance was not";

    // Every other pixel: each block takes its middle pixel's tint.
    const TintImage half = unseenTint(cam, depth, map, tint, 2);
    ASSERT_EQ(half.width, 32);
    ASSERT_EQ(half.height, 32);
    for (int j = 0; j < 32; ++j) {
        for (int i = 0; i < 32; ++i) {
            const size_t h = (size_t(j) * 32 + i) * 4, f = (size_t(2 * j + 1) * 64 + 2 * i + 1) * 4;
            EXPECT_EQ(half.rgba[h + 3], after.rgba[f + 3]) << i << ", " << j;
        }
    }
}

// Regions largest first, each once; a recomputed list's leftovers of a visited region count as
// visited.
TEST(FlyCoverage, TheTourVisitsEachRegionOnceAcrossRecomputedLists) {
    const auto region = [](double area, std::vector<uint32_t> elements) {
        MissedRegion m;
        m.areaMm2 = area;
        m.elements = std::move(elements);
        return m;
    };
    RegionTour tour(10);
    tour.setRegions({region(30, {0, 1, 2}), region(20, {3, 4}), region(10, {5})});
    EXPECT_EQ(tour.next(), std::optional<size_t>(0));
    // Part of the first was seen; what is left of it comes first in the new list.
    tour.setRegions({region(25, {1, 2}), region(20, {3, 4}), region(10, {5})});
    EXPECT_TRUE(tour.visited(0));
    EXPECT_EQ(tour.next(), std::optional<size_t>(1));
    EXPECT_EQ(tour.next(), std::optional<size_t>(2));
    EXPECT_EQ(tour.next(), std::nullopt);
}

// A region with no viewpoint within reach of the centreline is passed over; the next one is
// looked at from the centreline.
TEST(FlyCoverage, NextRegionStopSkipsRegionsWithoutAViewpoint) {
    const Tube& t = tube();
    const WallSurface& s = *t.wall;
    const auto regionAt = [&](const glm::dvec3& p, double area) {
        const int64_t e = s.nearestElement(p);
        EXPECT_GE(e, 0);
        MissedRegion m;
        m.areaMm2 = area;
        m.elements = {uint32_t(e)};
        m.centerMm = m.anchorMm = s.centerMm(size_t(e));
        m.normal = s.normal(size_t(e));
        return m;
    };
    std::vector<glm::dvec3> line;
    for (double x = 16.0; x <= 40.0; x += 1.0) line.push_back({x, kAxis, kAxis});
    RegionTour tour(s.size());
    tour.setRegions({regionAt({80.0, kAxis, kAxis + 9.6}, 200.0),  // 40 mm past the line's end
                     regionAt({30.0, kAxis, kAxis + 9.6}, 100.0)});
    const RegionStop stop = nextRegionStop(tour, line, t.lumen.distance, 20.0, 70.0);
    ASSERT_TRUE(stop.index.has_value());
    EXPECT_EQ(*stop.index, 1u);
    EXPECT_EQ(stop.skipped, 1);
    EXPECT_EQ(stop.camera.lookAt, tour.regions()[1].anchorMm);
    EXPECT_LT(glm::length(stop.camera.eye - tour.regions()[1].anchorMm), 20.0);
    const RegionStop none = nextRegionStop(tour, line, t.lumen.distance, 20.0, 70.0);
    EXPECT_FALSE(none.index.has_value());
    EXPECT_EQ(none.skipped, 0);
}

// A rendered frame marks the map and the figures; the regions come from another thread, and
// are fresh until the next frame sees something new.
TEST(FlyCoverage, MarksFramesAndFindsTheRegionsOffTheCallersThread) {
    const Tube& t = tube();
    FlyCoverage cov(t.wall);
    const TransferFunction wall({{-1000.0, glm::vec4(0.0f)},
                                 {-500.0, glm::vec4(0.0f)},
                                 {-400.0, glm::vec4(0.8f, 0.5f, 0.4f, 1.0f)},
                                 {200.0, glm::vec4(0.8f, 0.5f, 0.4f, 1.0f)}});
    RenderSettings rs;
    rs.stepMm = 0.25;
    rs.shading = false;
    Image img;
    DepthImage depth;
    const Camera cam = alongAxis(30.0);
    render(t.volume, wall, cam, 64, 64, rs, img, &depth);
    cov.mark(cam, depth, kBackwardPass);
    EXPECT_EQ(cov.generation(), 1u);
    EXPECT_GT(cov.figures().total, 0.05);
    EXPECT_DOUBLE_EQ(cov.figures().total, cov.map().coverage());
    EXPECT_DOUBLE_EQ(cov.figures().backward, cov.figures().total);
    EXPECT_EQ(cov.figures().forward, 0.0);
    cov.mark(cam, depth, kBackwardPass);
    EXPECT_EQ(cov.generation(), 1u) << "the same frame again sees nothing new";

    cov.computeRegions(20.0);
    ASSERT_TRUE(cov.takeRegions(std::chrono::seconds(60)));
    EXPECT_FALSE(cov.computing());
    EXPECT_TRUE(cov.regionsSince(1, 20.0));
    EXPECT_FALSE(cov.regionsSince(1, 30.0)) << "found for another threshold";
    const std::vector<MissedRegion> direct = cov.map().missedRegions(20.0);
    ASSERT_EQ(cov.tour().regions().size(), direct.size());
    ASSERT_FALSE(direct.empty()) << "behind the camera and beyond its reach";
    EXPECT_EQ(cov.tour().regions()[0].elements, direct[0].elements);
    render(t.volume, wall, alongAxis(60.0), 64, 64, rs, img, &depth);
    cov.mark(alongAxis(60.0), depth, kForwardPass);  // new wall
    EXPECT_EQ(cov.generation(), 2u);
    EXPECT_FALSE(cov.regionsSince(cov.generation(), 20.0));
}

}  // namespace
}  // namespace leapscope
