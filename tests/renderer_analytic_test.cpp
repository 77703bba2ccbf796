// Analytic checks: renders whose answer is known in closed form.
#include "renderer/raycaster.h"
#include "renderer/verify.h"

#include <gtest/gtest.h>

#include <cmath>

namespace leapscope {
namespace {

Volume constantVolume(glm::i64vec3 dims, double value, VoxelType type = VoxelType::U8) {
    Volume v(type, dims);
    for (int64_t k = 0; k < dims.z; ++k)
        for (int64_t j = 0; j < dims.y; ++j)
            for (int64_t i = 0; i < dims.x; ++i) v.setValue(i, j, k, value);
    return v;
}

Image renderWith(const Volume& v, const TransferFunction& tf, const Camera& c, int w, int h,
                 RenderSettings s, LeapMode mode, RenderStats* stats = nullptr) {
    s.leap = mode;
    Image img;
    const RenderStats st = render(v, tf, c, w, h, s, img);
    if (stats) *stats = st;
    return img;
}

TEST(RaycasterAnalytic, EmptyVolumeGivesExactlyTheBackground) {
    const Volume v = constantVolume({12, 10, 9}, 0.0);
    const TransferFunction tf({{0, {1, 1, 1, 0}}, {50, {1, 1, 1, 0}}, {100, {1, 1, 1, 1}}});
    Camera c;
    c.eye = {5, 4, -3};  // near enough for leaping to reach through (not depth-limited)
    c.lookAt = {5, 4, 4};
    for (LeapMode mode : {LeapMode::None, LeapMode::Buffer, LeapMode::Oracle}) {
        RenderStats st;
        const Image img = renderWith(v, tf, c, 33, 31, RenderSettings{}, mode, &st);
        for (const glm::vec4& p : img.pixels) {
            ASSERT_EQ(p, glm::vec4(0.0f)) << leapModeName(mode);
        }
        if (mode != LeapMode::None) {
            // Nothing to see: leaping skips every sample of every ray.
            EXPECT_EQ(st.samplesInterpolated, 0) << leapModeName(mode);
        }
    }
}

TEST(RaycasterAnalytic, HomogeneousSlabHasClosedFormOpacity) {
    // A 40 mm deep block of constant value seen head-on by an orthographic camera: n samples
    // of step-corrected opacity a' = 1 - (1 - a)^(dt/dtRef) give 1 - (1 - a')^n, colour times
    // that (premultiplied), with no shading and no early termination.
    const Volume v = constantVolume({8, 8, 40}, 100.0);
    const float a = 0.1f;
    const glm::vec3 rgb(1.0f, 0.5f, 0.25f);
    const TransferFunction tf({{0, glm::vec4(rgb, a)}, {255, glm::vec4(rgb, a)}});
    Camera c;
    c.projection = Projection::Orthographic;
    c.eye = {3.5, 3.5, -10.0};
    c.lookAt = {3.5, 3.5, 0.0};
    c.orthoHeightMm = 4.0;
    RenderSettings s;
    s.stepMm = 0.25;
    s.referenceStepMm = 1.0;
    s.shading = false;
    s.earlyTermination = 1.0f;
    // The voxels span z in [-0.5, 39.5]; from the eye plane at -10 that is t in [9.5, 49.5]:
    // samples j = 38 .. 198, 161 of them.
    const int n = 161;
    const double expected = 1.0 - std::pow(1.0 - a, n * s.stepMm / s.referenceStepMm);
    const Image plain = renderWith(v, tf, c, 8, 8, s, LeapMode::None);
    EXPECT_TRUE(compareImages(renderWith(v, tf, c, 8, 8, s, LeapMode::Buffer), plain).pass());
    for (LeapMode mode : {LeapMode::None, LeapMode::Buffer}) {
        const Image img = renderWith(v, tf, c, 8, 8, s, mode);
        const glm::vec4 p = img.at(4, 4);
        // 161 float compositing steps, each exact to half an ulp: relative error ~1e-5 at most.
        EXPECT_NEAR(p.a, expected, 2e-5) << leapModeName(mode);
        EXPECT_NEAR(p.r, rgb.r * expected, 2e-5);
        EXPECT_NEAR(p.g, rgb.g * expected, 2e-5);
        EXPECT_NEAR(p.b, rgb.b * expected, 2e-5);
    }
}

// A soft ball: value falls off linearly with the distance from the centre.
Volume softBall() {
    const int n = 24;
    Volume v(VoxelType::F32, {n, n, n});
    for (int k = 0; k < n; ++k)
        for (int j = 0; j < n; ++j)
            for (int i = 0; i < n; ++i) {
                const double d = std::sqrt((i - 11.5) * (i - 11.5) + (j - 11.5) * (j - 11.5) +
                                           (k - 11.5) * (k - 11.5));
                v.setValue(i, j, k, std::max(0.0, 1.0 - d / 10.0));
            }
    return v;
}

double rms(const Image& a, const Image& b) { return compareImages(a, b).rmsError; }

TEST(RaycasterAnalytic, HalvingTheStepConvergesOnceOpacityIsCorrected) {
    const Volume v = softBall();
    const TransferFunction tf(
        {{0.0, {1, 1, 1, 0}}, {0.3, {1, 0.8f, 0.6f, 0.05f}}, {1.0, {1, 1, 1, 0.3f}}});
    Camera c;
    c.eye = {11.5, 11.5, -25};
    c.lookAt = {11.5, 11.5, 11.5};
    c.fovYDeg = 40;
    RenderSettings s;
    s.shading = false;
    s.earlyTermination = 1.0f;
    s.referenceStepMm = 1.0;
    auto at = [&](double step, bool corrected) {
        RenderSettings t = s;
        t.stepMm = step;
        if (!corrected) t.referenceStepMm = step;  // opacity per sample, whatever the step
        return renderWith(v, tf, c, 48, 48, t, LeapMode::Buffer);
    };
    const Image ref = at(1.0 / 64, true);
    const double e1 = rms(at(1.0, true), ref), e2 = rms(at(0.5, true), ref),
                 e4 = rms(at(0.25, true), ref), e8 = rms(at(0.125, true), ref);
    // Riemann-sum error is first order in the step: each halving should roughly halve it.
    EXPECT_LT(e2, 0.75 * e1) << e1 << " " << e2;
    EXPECT_LT(e4, 0.75 * e2) << e2 << " " << e4;
    EXPECT_LT(e8, 0.75 * e4) << e4 << " " << e8;
    // Without the correction the image does not converge: it gets ever more opaque.
    const double u2 = rms(at(0.5, false), ref), u8 = rms(at(0.125, false), ref);
    EXPECT_GT(u8, u2);
    EXPECT_GT(u8, 10 * e8);
}

TEST(RaycasterAnalytic, OpacityOneStopsAtTheFirstOpaqueSample) {
    const Volume v = constantVolume({6, 6, 6}, 200.0);
    const TransferFunction tf({{0, {0.2f, 0.4f, 0.6f, 1.0f}}, {255, {0.2f, 0.4f, 0.6f, 1.0f}}});
    Camera c;
    c.projection = Projection::Orthographic;
    c.orthoHeightMm = 4.0;
    c.eye = {2.5, 2.5, -10};
    c.lookAt = {2.5, 2.5, 0};
    RenderSettings s;
    s.shading = false;
    RenderStats st;
    const Image img = renderWith(v, tf, c, 4, 4, s, LeapMode::None, &st);
    EXPECT_EQ(img.at(2, 2), glm::vec4(0.2f, 0.4f, 0.6f, 1.0f));
    EXPECT_EQ(st.samplesInterpolated, 16);  // one sample per ray
}

}  // namespace
}  // namespace leapscope
