#include "renderer/camera.h"
#include "renderer/raycaster.h"
#include "tests/test_util.h"

#include <glm/geometric.hpp>
#include <gtest/gtest.h>
#include <tbb/global_control.h>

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

TEST(Raycaster, ImageDoesNotDependOnThreadCountOrTiles) {
    Volume v(VoxelType::I16, {20, 18, 16}, {0.8, 0.9, 1.1});
    test::Rng rng(3);
    for (int64_t k = 0; k < 16; ++k)
        for (int64_t j = 0; j < 18; ++j)
            for (int64_t i = 0; i < 20; ++i) v.setValue(i, j, k, rng.chance(0.05) ? 500 : -1000);
    const TransferFunction tf(
        {{-1000, {0, 0, 0, 0}}, {0, {0, 0, 0, 0}}, {500, {1, 0.6f, 0.4f, 0.7f}}});
    Camera c;
    c.eye = {8, 7, -15};
    c.lookAt = {8, 8, 8};
    for (LeapMode mode : {LeapMode::None, LeapMode::Buffer, LeapMode::Oracle}) {
        RenderSettings s;
        s.leap = mode;
        Image one, many;
        RenderStats a, b;
        {
            tbb::global_control single(tbb::global_control::max_allowed_parallelism, 1);
            s.tileSize = 7;
            a = render(v, tf, c, 64, 48, s, one);
        }
        s.tileSize = 16;
        b = render(v, tf, c, 64, 48, s, many);
        ASSERT_EQ(0, std::memcmp(one.pixels.data(), many.pixels.data(),
                                 one.pixels.size() * sizeof(glm::vec4)))
            << leapModeName(mode);
        EXPECT_EQ(a.samplesInterpolated, b.samplesInterpolated);
        EXPECT_EQ(a.emptyCellTests, b.emptyCellTests);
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

}  // namespace
}  // namespace leapscope
