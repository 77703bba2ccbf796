#include "renderer/camera.h"
#include "renderer/gradient_volume.h"
#include "renderer/raycaster.h"
#include "tests/test_util.h"

#include <glm/geometric.hpp>
#include <gtest/gtest.h>

#include <cmath>
#include <cstring>

namespace leapscope {
namespace {

TEST(CameraFrame, AdjacentPerspectiveRaysAreWithinOneOverFocalLength) {
    // The bound the leap guarantee is built on (raycaster.cpp, point 2).
    Camera c;
    c.eye = {1, 2, 3};
    c.lookAt = {4, -1, 7};
    for (double fov : {1.0, 30.0, 90.0, 170.0}) {
        c.fovYDeg = fov;
        const CameraFrame f(c, 37, 23);
        for (int y = 0; y < 23; ++y)
            for (int x = 0; x + 1 < 37; ++x) {
                glm::dvec3 o, d0, d1, d2;
                f.ray(x, y, o, d0);
                f.ray(x + 1, y, o, d1);
                EXPECT_LE(glm::length(d1 - d0), 1.0 / f.focalPixels() * (1 + 1e-12));
                if (y + 1 < 23) {
                    f.ray(x, y + 1, o, d2);
                    EXPECT_LE(glm::length(d2 - d0), 1.0 / f.focalPixels() * (1 + 1e-12));
                }
            }
    }
}

TEST(CameraFrame, RejectsDegenerateCameras) {
    Camera c;
    c.lookAt = c.eye;
    EXPECT_THROW(CameraFrame(c, 8, 8), std::invalid_argument);
    c = Camera{};
    c.up = c.lookAt - c.eye;
    EXPECT_THROW(CameraFrame(c, 8, 8), std::invalid_argument);
    c = Camera{};
    c.fovYDeg = 180;
    EXPECT_THROW(CameraFrame(c, 8, 8), std::invalid_argument);
    c = Camera{};
    EXPECT_THROW(CameraFrame(c, 0, 8), std::invalid_argument);
}

// Image, depth and every count are bit-identical for 1, 2 and 7 threads and any tile size, in
// every leap mode, both projections, with shading by every gradient filter.
TEST(Raycaster, ImageDoesNotDependOnThreadCountOrTiles) {
    Volume v(VoxelType::I16, {20, 18, 16}, {0.8, 0.9, 1.1});
    test::Rng rng(3);
    for (int64_t k = 0; k < 16; ++k)
        for (int64_t j = 0; j < 18; ++j)
            for (int64_t i = 0; i < 20; ++i) v.setValue(i, j, k, rng.chance(0.05) ? 500 : -1000);
    const TransferFunction tf(
        {{-1000, {0, 0, 0, 0}}, {0, {0, 0, 0, 0}}, {500, {1, 0.6f, 0.4f, 0.7f}}});
    struct Frame {
        Image image;
        DepthImage depth;
        RenderStats stats;
    };
    const std::shared_ptr<const GradientVolume> gradients = GradientVolume::build(v);
    for (Projection projection : {Projection::Perspective, Projection::Orthographic}) {
        Camera c;
        c.projection = projection;
        c.eye = {8, 7, -15};
        c.lookAt = {8, 8, 8};
        c.orthoHeightMm = 20.0;
        for (LeapMode mode : {LeapMode::None, LeapMode::Buffer, LeapMode::Oracle}) {
            for (GradientFilter gradient :
                 {GradientFilter::Central, GradientFilter::BSpline, GradientFilter::Precomputed}) {
                std::vector<Frame> frames;
                for (int threads : test::kThreadCounts) {
                    RenderSettings s;
                    s.leap = mode;
                    s.shading = true;
                    s.gradient = gradient;
                    s.gradientVolume = gradients;
                    s.tileSize = threads == 1 ? 7 : 16;
                    Frame f;
                    f.stats = test::withThreads(
                        threads, [&] { return render(v, tf, c, 64, 48, s, f.image, &f.depth); });
                    frames.push_back(std::move(f));
                }
                for (size_t r = 1; r < frames.size(); ++r) {
                    const Frame &a = frames[0], &b = frames[r];
                    const std::string what = std::string(leapModeName(mode)) + ", " +
                                             std::to_string(test::kThreadCounts[r]) + " threads";
                    ASSERT_EQ(0, std::memcmp(a.image.pixels.data(), b.image.pixels.data(),
                                             a.image.pixels.size() * sizeof(glm::vec4)))
                        << what;
                    ASSERT_EQ(0, std::memcmp(a.depth.t.data(), b.depth.t.data(),
                                             a.depth.t.size() * sizeof(float)))
                        << what;
                    EXPECT_EQ(a.stats.samplesInterpolated, b.stats.samplesInterpolated) << what;
                    EXPECT_EQ(a.stats.shadedSamples, b.stats.shadedSamples) << what;
                    EXPECT_EQ(a.stats.emptyCellTests, b.stats.emptyCellTests) << what;
                    EXPECT_EQ(a.stats.samplesLeaped, b.stats.samplesLeaped) << what;
                    EXPECT_EQ(a.stats.samplesSkippedByDetectors, b.stats.samplesSkippedByDetectors)
                        << what;
                    EXPECT_EQ(a.stats.raysLimited, b.stats.raysLimited) << what;
                    EXPECT_EQ(a.stats.raysInVolume, b.stats.raysInVolume) << what;
                    EXPECT_EQ(a.stats.leapNote, b.stats.leapNote) << what;
                }
            }
        }
    }
}

TEST(Raycaster, RejectsBadSettingsWithAMessage) {
    Volume v(VoxelType::U8, {2, 2, 2});
    Image img;
    RenderSettings s;
    s.stepMm = 0.0;
    EXPECT_THROW(render(v, TransferFunction(), Camera(), 4, 4, s, img), std::invalid_argument);
    s = RenderSettings{};
    s.earlyTermination = 1.5f;
    EXPECT_THROW(render(v, TransferFunction(), Camera(), 4, 4, s, img), std::invalid_argument);
    EXPECT_THROW(parseLeapMode("fast"), std::invalid_argument);
    EXPECT_EQ(parseLeapMode("oracle"), LeapMode::Oracle);
}

// imagePosition inverts rayThrough: a random image position's ray, followed a random distance,
// projects back to that position. Tolerance: 1e-9 pixels, rounding of a few dot products of
// values up to a few hundred (about 1e-13 relative).
TEST(CameraFrame, ImagePositionInvertsRayThrough) {
    test::Rng rng(19);
    for (Projection projection : {Projection::Perspective, Projection::Orthographic}) {
        for (int trial = 0; trial < 200; ++trial) {
            Camera c;
            c.projection = projection;
            c.eye = {rng.uniform(-100, 100), rng.uniform(-100, 100), rng.uniform(-100, 100)};
            c.lookAt = c.eye + glm::dvec3(rng.uniform(-1, 1), rng.uniform(-1, 1), 0.5);
            c.up = {rng.uniform(-1, 1), 1.0, rng.uniform(-1, 1)};
            c.fovYDeg = rng.uniform(10.0, 150.0);
            c.orthoHeightMm = rng.uniform(10.0, 300.0);
            const int w = rng.integer(1, 640), h = rng.integer(1, 480);
            const CameraFrame f(c, w, h);
            const glm::dvec2 xy(rng.uniform(-0.5 * w, 1.5 * w), rng.uniform(-0.5 * h, 1.5 * h));
            glm::dvec3 origin, direction;
            f.rayThrough(xy.x, xy.y, origin, direction);
            const glm::dvec3 p = origin + rng.uniform(0.01, 500.0) * direction;
            const std::optional<glm::dvec2> back = f.imagePosition(p);
            ASSERT_TRUE(back) << projectionName(projection) << " trial " << trial;
            EXPECT_NEAR(back->x, xy.x, 1e-9) << projectionName(projection) << " trial " << trial;
            EXPECT_NEAR(back->y, xy.y, 1e-9) << projectionName(projection) << " trial " << trial;
        }
    }
}

TEST(CameraFrame, ImagePositionOfAPixelsRayIsItsCentre) {
    Camera c;
    c.eye = {1, 2, 3};
    c.lookAt = {4, -1, 7};
    const CameraFrame f(c, 37, 23);
    const std::optional<glm::dvec2> xy = f.imagePosition(f.pointOnRay(5, 17, 42.0));
    ASSERT_TRUE(xy);
    EXPECT_NEAR(xy->x, 5.5, 1e-9);
    EXPECT_NEAR(xy->y, 17.5, 1e-9);
}

TEST(CameraFrame, PointsBehindAPerspectiveEyeHaveNoImagePosition) {
    Camera c;  // at z = -100 looking to +z
    const CameraFrame f(c, 64, 48);
    EXPECT_FALSE(f.imagePosition({0.0, 0.0, -101.0}));
    EXPECT_FALSE(f.imagePosition({5.0, 3.0, -100.0})) << "on the eye's plane";
    EXPECT_TRUE(f.imagePosition({5.0, 3.0, -99.999}));
    c.projection = Projection::Orthographic;
    const CameraFrame ortho(c, 64, 48);
    const std::optional<glm::dvec2> behind = ortho.imagePosition({0.0, 0.0, -150.0});
    ASSERT_TRUE(behind) << "an orthographic camera projects every point";
    EXPECT_NEAR(behind->x, 32.0, 1e-12);
    EXPECT_NEAR(behind->y, 24.0, 1e-12);
}

}  // namespace
}  // namespace leapscope
