#include "renderer/raycaster.h"
#include "renderer/verify.h"

#include <gtest/gtest.h>

#include <cmath>

namespace leapscope {
namespace {

TEST(Raycaster, SphereRendersAndLeapsExactly) {
    Volume v(VoxelType::U8, {32, 32, 32});
    for (int k = 0; k < 32; ++k)
        for (int j = 0; j < 32; ++j)
            for (int i = 0; i < 32; ++i) {
                const double r = std::sqrt((i - 15.5) * (i - 15.5) + (j - 15.5) * (j - 15.5) +
                                           (k - 15.5) * (k - 15.5));
                v.setValue(i, j, k, r < 10 ? 200 : 0);
            }
    TransferFunction tf({{0, {0, 0, 0, 0}},
                         {100, {0, 0, 0, 0}},
                         {150, {1, 0.8f, 0.6f, 0.8f}},
                         {255, {1, 1, 1, 1}}});
    Camera cam;
    cam.eye = {15.5, 15.5, -40};
    cam.lookAt = {15.5, 15.5, 15.5};
    RenderSettings s;
    s.stepMm = 0.5;
    Image none, buf, orc;
    s.leap = LeapMode::None;
    RenderStats a = render(v, tf, cam, 64, 64, s, none);
    s.leap = LeapMode::Buffer;
    RenderStats b = render(v, tf, cam, 64, 64, s, buf);
    s.leap = LeapMode::Oracle;
    RenderStats c = render(v, tf, cam, 64, 64, s, orc);
    EXPECT_TRUE(compareImages(buf, none).pass());
    EXPECT_TRUE(compareImages(orc, none).pass());
    EXPECT_GT(a.samplesInterpolated, b.samplesInterpolated);
    EXPECT_GE(b.samplesInterpolated, c.samplesInterpolated);  // no leap passes the oracle's start
    EXPECT_GT(none.at(32, 32).a, 0.5f);
    EXPECT_EQ(none.at(0, 0).a, 0.0f);
    writeImage(none, ::testing::TempDir() + "/sphere.png");
}

}  // namespace
}  // namespace leapscope
