// Wall surface and coverage (navigation/wall_surface.h, coverage.h) on tubes whose seen and
// hidden parts are known in closed form, rendered by the real ray caster.
#include "navigation/coverage.h"
#include "navigation/lumen.h"
#include "navigation/wall_surface.h"
#include "datasets/synthetic.h"
#include "renderer/raycaster.h"
#include "tests/test_util.h"

#include <glm/geometric.hpp>
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <memory>

namespace leapscope {
namespace {

constexpr double kPi = 3.14159265358979323846;

// A capsule of air along x (axis y = z = 25 mm, radius r, round ends centred at x = 15 and 85,
// or at 25 and 75 when r = 20, so that it stays inside the volume) in +40 HU over 100 x 50 x 50
// mm, at voxels of h mm (with a half-voxel origin below 1 mm, so that the fold's faces stay at
// whole millimetres); with a fold, a ring of wall from radius foldInner to r between its faces
// at x = 47.5 and 52.5. The fold tests use a colon-like 20 mm radius, an 8 mm deep fold and
// 0.5 mm voxels (the faces' staircase at the fold's sharp edges is then small beside its area);
// the others 10 mm, none and 1 mm.
constexpr double kAxis = 25.0, kFoldFront = 47.5, kFoldBack = 52.5;
Volume makeTube(double r, double foldInner, bool sector, double h) {
    const glm::i64vec3 n(int64_t(std::lround(100.0 / h)) + 1, int64_t(std::lround(50.0 / h)) + 1,
                         int64_t(std::lround(50.0 / h)) + 1);
    const glm::dvec3 origin(h < 1.0 ? 0.5 * h : 0.0);
    Volume v(VoxelType::I16, n, glm::dvec3(h), origin);
    for (int64_t k = 0; k < n.z; ++k)
        for (int64_t j = 0; j < n.y; ++j)
            for (int64_t i = 0; i < n.x; ++i) {
                const glm::dvec3 p = origin + h * glm::dvec3(i, j, k);
                const double x = std::clamp(p.x, r > 10.0 ? 25.0 : 15.0, r > 10.0 ? 75.0 : 85.0);
                const double d = glm::length(p - glm::dvec3(x, kAxis, kAxis));
                // A sector fold covers only the quarter of the ring around +y.
                const bool inSector = !sector || (p.y - kAxis) >= std::abs(p.z - kAxis);
                const bool inFold =
                    p.x > kFoldFront && p.x < kFoldBack && d >= foldInner && inSector;
                v.setValue(i, j, k, d < r && !inFold ? kAirHu : kWallHu);
            }
    return v;
}

// Air clear, the wall opaque.
TransferFunction wallOpaque() {
    return TransferFunction({{-1000.0, glm::vec4(0.0f)},
                             {-500.0, glm::vec4(0.0f)},
                             {-400.0, glm::vec4(0.8f, 0.5f, 0.4f, 1.0f)},
                             {200.0, glm::vec4(0.8f, 0.5f, 0.4f, 1.0f)}});
}

struct Tube {
    double radius;
    Volume volume;
    Lumen lumen;
    std::shared_ptr<const WallSurface> surface;
    // A straight 10 mm tube, or a 20 mm one with a fold to radius 12 (all round, or a quarter).
    explicit Tube(bool fold, bool sector = false)
        : radius(fold ? 20.0 : 10.0),
          volume(makeTube(radius, fold ? 12.0 : 1e9, sector, fold ? 0.5 : 1.0)),
          lumen(segmentLumen(volume)),
          surface(std::make_shared<WallSurface>(lumen.distance)) {}
};

Camera onAxis(double x, double lookSign, double fovDeg) {
    Camera c;
    c.eye = {x, kAxis, kAxis};
    c.lookAt = c.eye + glm::dvec3(lookSign, 0.0, 0.0);
    c.up = {0.0, 0.0, 1.0};
    c.fovYDeg = fovDeg;
    return c;
}

// Flies the axis from x0 to x1 (either way) in steps of `step`, marking `pass`.
void fly(CoverageMap& map, const Volume& v, double x0, double x1, double step, double fovDeg,
         int pass, LeapMode leap = LeapMode::Buffer) {
    RenderSettings s;
    s.stepMm = 0.25;
    s.shading = false;
    s.leap = leap;
    const double sign = x1 > x0 ? 1.0 : -1.0;
    const int n = int(std::floor(std::abs(x1 - x0) / step + 1e-9));
    Image img;
    DepthImage depth;
    for (int i = 0; i <= n; ++i) {
        const Camera c = onAxis(x0 + sign * step * i, sign, fovDeg);
        render(v, wallOpaque(), c, 96, 96, s, img, &depth);
        map.markFrame(c, depth, pass);
    }
}

TEST(WallSurface, ItsAreaIsTheCapsulesAndItsElementsLieOnTheWall) {
    const Tube t(false);
    const WallSurface& s = *t.surface;
    ASSERT_GT(s.size(), 1000u);
    // Faces weighted by their cosine to the wall add up to the smooth area (a plain count of
    // faces overstates a curved wall by up to half); the staircase of 1 mm voxels leaves a few
    // percent.
    const double R = t.radius, capsule = 2.0 * kPi * R * 70.0 + 4.0 * kPi * R * R;
    EXPECT_NEAR(s.totalAreaMm2(), capsule, 0.04 * capsule);
    for (size_t e = 0; e < s.size(); e += 37) {
        const glm::dvec3 c = s.centerMm(e);
        const double x = std::clamp(c.x, 15.0, 85.0);  // the 10 mm tube's ends
        EXPECT_NEAR(glm::length(c - glm::dvec3(x, kAxis, kAxis)), R, 1.0) << e;
        EXPECT_EQ(s.find(s.voxel(e), s.face(e)), int64_t(e));
        EXPECT_EQ(s.nearestElement(c + 0.1 * s.normal(e)), int64_t(e));
    }
    EXPECT_EQ(s.find({50, 25, 25}, 0), -1) << "a face inside the lumen is no element";
}

// Both ways along a straight tube with a wide view, everything but a little of the round ends'
// tips is seen: the hemispheres' poles are met at the far end of each pass, where the camera
// stops 10 mm short of them (within the viewing distance and field of view, so they count too)
// and only faces at a grazing angle to the rays (their cosine near 0, so little area) can fail
// the depth test.
TEST(Coverage, AStraightTubeFlownBothWaysIsSeenAlmostWhole) {
    const Tube t(false);
    CoverageMap map(t.surface);
    fly(map, t.volume, 16.0, 84.0, 2.0, 120.0, 0);
    const double forward = map.coverage(1);
    fly(map, t.volume, 84.0, 16.0, 2.0, 120.0, 1);
    const double both = map.coverage(3);
    EXPECT_LT(forward, 0.95) << "the wall beside and behind the start is not seen going forward";
    EXPECT_GT(forward, 0.75);
    EXPECT_GT(both, 0.99);
    EXPECT_NEAR(map.coverage(), both, 1e-15);
}

// Going forward past a ring fold, the fold's back face and a band of wall right behind it stay
// hidden: from the axis at x = c, the wall (radius 20) at x behind the fold shows through its
// opening (radius 12) only when 20 (kFoldBack - c) / (x - c) < 12, and lies in the field of
// view only when atan(20 / (x - c)) < 85 degrees (fov 170). The first bound falls and the
// second grows with c; with frames every 0.5 mm from x = 16.25 their best is x = 53.33 at
// c = 51.25. So the hidden area is the annulus pi (20^2 - 12^2) plus the band
// 2 pi 20 (53.33 - 52.5), 804 + 105 = 909 mm^2. (The field's diagonal is wider, which narrows
// the band there; the voxel faces behind the fold step every 0.5 mm.)
TEST(Coverage, TheBandBehindARingFoldIsTheMissedRegion) {
    const Tube t(true);
    CoverageMap map(t.surface);
    fly(map, t.volume, 16.25, 84.0, 0.5, 170.0, 0);
    const std::vector<MissedRegion> missed = map.missedRegions(20.0);
    ASSERT_GE(missed.size(), 2u) << "behind the fold, and behind the start";
    const MissedRegion* fold = nullptr;
    for (const MissedRegion& m : missed) {
        if (std::abs(m.centerMm.x - 52.5) < 3.0) fold = &m;
        EXPECT_TRUE(std::abs(m.centerMm.x - 52.5) < 3.0 || m.centerMm.x < 30.0)
            << "an unexpected region at x = " << m.centerMm.x << ", " << m.areaMm2 << " mm^2";
    }
    ASSERT_NE(fold, nullptr);
    const double analytic = kPi * (20.0 * 20.0 - 12.0 * 12.0) + 2.0 * kPi * 20.0 * (53.0 + 1.0 / 3.0 - kFoldBack);
    EXPECT_NEAR(fold->areaMm2, analytic, 0.1 * analytic);
    EXPECT_NEAR(glm::length(glm::dvec2(fold->centerMm.y, fold->centerMm.z) - glm::dvec2(kAxis)),
                0.0, 1.0)
        << "a ring: its centre is on the axis";

    // The way back sees it.
    fly(map, t.volume, 84.0, 16.0, 0.5, 170.0, 1);
    for (const MissedRegion& m : map.missedRegions(20.0)) {
        EXPECT_GT(std::abs(m.centerMm.x - 52.5), 3.0) << "the fold's band is seen going back";
    }
}

TEST(Coverage, OccludedAndDistantElementsAreNotSeen) {
    const Tube t(true);
    CoverageSettings near;
    near.viewDistanceMm = 20.0;
    CoverageMap map(t.surface, near);
    fly(map, t.volume, 20.0, 20.5, 1.0, 90.0, 0);  // one frame at x = 20 looking +x
    const WallSurface& s = *t.surface;
    int64_t beyondFold = 0, far = 0;
    for (size_t e = 0; e < s.size(); ++e) {
        const glm::dvec3 c = s.centerMm(e);
        const double d = glm::length(c - glm::dvec3(20.0, kAxis, kAxis));
        if (d > 20.0 + 1e-9) {
            far += map.seen(e);
            EXPECT_FALSE(map.seen(e)) << "beyond the viewing distance: " << d << " mm";
        }
    }
    // With the distance lifted, the wall behind the fold, outside what its opening lets
    // through, stays hidden.
    CoverageSettings wide;
    wide.viewDistanceMm = 200.0;
    CoverageMap all(t.surface, wide);
    fly(all, t.volume, 20.0, 20.5, 1.0, 90.0, 0);
    for (size_t e = 0; e < s.size(); ++e) {
        const glm::dvec3 c = s.centerMm(e);
        const double r = glm::length(glm::dvec2(c.y, c.z) - glm::dvec2(kAxis));
        // Behind the ring, outside the cone the opening lets through from x = 20.
        const double throughOpening = 12.0 * (c.x - 20.0) / (kFoldBack - 20.0);
        if (c.x > 54.0 && c.x < 84.0 && r > throughOpening + 1.5) {
            beyondFold += all.seen(e);
        }
    }
    EXPECT_EQ(far, 0);
    EXPECT_EQ(beyondFold, 0) << "elements behind the fold were counted as seen";
    EXPECT_GT(all.coverage(), map.coverage()) << "more is seen with a longer reach";
}

// The masks are bit-identical whatever the leap mode and the thread count.
TEST(Coverage, DoesNotDependOnTheLeapModeOrTheThreads) {
    const Tube t(true);
    std::vector<std::vector<bool>> masks;
    for (LeapMode leap : {LeapMode::None, LeapMode::Buffer, LeapMode::Oracle}) {
        for (int threads : test::kThreadCounts) {
            masks.push_back(test::withThreads(threads, [&] {
                CoverageMap map(t.surface);
                fly(map, t.volume, 16.0, 84.0, 4.0, 120.0, 0, leap);
                std::vector<bool> m(t.surface->size());
                for (size_t e = 0; e < m.size(); ++e) m[e] = map.seen(e);
                return m;
            }));
        }
    }
    for (size_t i = 1; i < masks.size(); ++i) EXPECT_EQ(masks[i], masks[0]) << "run " << i;
}

// Visiting the region hidden behind a fold from the viewpoints found for it, as `coverage
// --review` does (up to four looks, each at the part still unseen), sees it: at least half of
// its area, the rule a polyp counts as seen by too. The fold covers a quarter of the ring.
TEST(Coverage, VisitingAMissedRegionSeesIt) {
    const Tube t(true, true);
    CoverageMap map(t.surface);
    fly(map, t.volume, 16.0, 84.0, 1.0, 120.0, 0);
    std::vector<glm::dvec3> axis;
    for (double x = 16.0; x <= 84.0; x += 1.0) axis.push_back({x, kAxis, kAxis});
    const MissedRegion* fold = nullptr;
    const std::vector<MissedRegion> before = map.missedRegions(20.0);
    for (const MissedRegion& m : before) {
        if (std::abs(m.centerMm.x - 53.0) < 3.0) fold = &m;
    }
    ASSERT_NE(fold, nullptr);
    EXPECT_GT(fold->centerMm.y, kAxis + 10.0) << "behind the quarter fold, at +y";
    EXPECT_LT(map.seenShare(*fold), 0.01);
    RenderSettings s;
    s.stepMm = 0.25;
    s.shading = false;
    int looks = 0;
    for (; looks < 4 && map.seenShare(*fold) < 0.9; ++looks) {
        const std::optional<Camera> view =
            viewpointFor(map.unseenPart(*fold), axis, t.lumen.distance, 50.0, 100.0);
        ASSERT_TRUE(view.has_value()) << "look " << looks;
        EXPECT_GT(view->eye.x, kFoldBack) << "it is seen from behind the fold";
        Image img;
        DepthImage depth;
        render(t.volume, wallOpaque(), *view, 128, 128, s, img, &depth);
        if (map.markFrame(*view, depth, 2) == 0) break;
    }
    EXPECT_GE(map.seenShare(*fold, 4), 0.5) << "after " << looks << " looks";
    EXPECT_LT(map.unseenPart(*fold).areaMm2, 0.5 * fold->areaMm2);
}

}  // namespace
}  // namespace leapscope
