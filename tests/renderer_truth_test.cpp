// The truth renderer (renderer/truth.h) against closed forms, and against render() where the
// reconstruction is exact.
#include "app/scene.h"
#include "datasets/fields.h"
#include "datasets/synthetic.h"
#include "renderer/truth.h"
#include "tests/test_util.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <vector>

namespace leapscope {
namespace {

// 1 in the slab |z - z0| < h, 0 outside: homogeneous, with no bound on its gradient.
class Slab : public ScalarField {
  public:
    Slab(double z0, double h) : z0_(z0), h_(h) {}
    double value(const glm::dvec3& p) const override { return std::abs(p.z - z0_) < h_ ? 1 : 0; }
    glm::dvec3 gradient(const glm::dvec3&) const override { return glm::dvec3(0.0); }

  private:
    double z0_, h_;
};

// `field` without its Lipschitz bound: the truth renderer then takes every sample.
class WithoutBound : public ScalarField {
  public:
    explicit WithoutBound(const ScalarField& f) : f_(f) {}
    double value(const glm::dvec3& p) const override { return f_.value(p); }
    glm::dvec3 gradient(const glm::dvec3& p) const override { return f_.gradient(p); }

  private:
    const ScalarField& f_;
};

Camera orthoCamera(glm::dvec3 eye, glm::dvec3 lookAt, double heightMm) {
    Camera c;
    c.projection = Projection::Orthographic;
    c.eye = eye;
    c.lookAt = lookAt;
    c.up = {0, 1, 0};
    c.orthoHeightMm = heightMm;
    return c;
}

TEST(Truth, HomogeneousSlabComposesToTheBeerLambertOpacityOfItsSamples) {
    // Opacity alpha per reference step: n lattice samples in the slab composite to exactly
    // 1 - (1 - alpha)^(n dt / ref), and n dt is the thickness to within one step.
    const Volume geometry(VoxelType::F32, {40, 40, 40});
    const TransferFunction tf({{0, {0, 0, 0, 0}}, {1, {0.2f, 0.6f, 1.0f, 0.3f}}});
    RenderSettings s;
    s.shading = false;
    s.stepMm = 0.01;
    s.referenceStepMm = 1.0;
    s.earlyTermination = 1.0f;
    const double z0 = 20.3, h = 2.5;
    Image img;
    renderTruth(Slab(z0, h), geometry, tf, orthoCamera({20, 20, -10}, {20, 20, 20}, 10), 8, 8, s,
                img);
    // The lattice t_j = j dt from the eye at z = -10: samples with |z - z0| < h.
    int n = 0;
    for (int j = 0; j * s.stepMm < 60.0; ++j) n += std::abs(-10.0 + j * s.stepMm - z0) < h;
    const double want = 1.0 - std::pow(1.0 - 0.3, n * s.stepMm / s.referenceStepMm);
    for (const glm::vec4& p : img.pixels) {
        EXPECT_NEAR(p.a, want, 1e-4);  // the per-step opacity is a float table entry
        EXPECT_NEAR(p.b, want, 1e-4);  // colour 1 in blue, premultiplied
        EXPECT_NEAR(p.r, 0.2 * want, 1e-4);
    }
    EXPECT_NEAR(want, 1.0 - std::pow(0.7, 2 * h), 0.005);  // and that is the slab's opacity
}

TEST(Truth, SphereSilhouetteAndDepthAreTheClosedForm) {
    // Opacity rises above 0 where the smoothstep does: within r + 0.5 of the centre. A pixel's
    // ray at distance d from the centre hits iff d < r + 0.5, first at t_c - sqrt(R^2 - d^2).
    const glm::dvec3 c(20.0, 21.0, 19.5);
    const double r = 8.0, R = r + 0.5;
    const Volume geometry(VoxelType::F32, {40, 40, 40});
    const TransferFunction tf({{0, {1, 1, 1, 0}}, {1, {1, 1, 1, 1}}});
    RenderSettings s;
    s.stepMm = 0.02;
    const Camera cam = orthoCamera({20, 20, -5}, {20, 20, 30}, 24);
    const int n = 48;
    Image img;
    DepthImage depth;
    renderTruth(SphereField(c, r), geometry, tf, cam, n, n, s, img, &depth);
    const CameraFrame frame(cam, n, n);
    int hits = 0;
    for (int y = 0; y < n; ++y) {
        for (int x = 0; x < n; ++x) {
            glm::dvec3 o, d;
            frame.ray(x, y, o, d);
            const double tc = glm::dot(c - o, d);
            const double dist = glm::length(o + tc * d - c);
            const float t = depth.at(x, y);
            if (std::abs(dist - R) < 0.01) continue;  // chords shorter than a step
            ASSERT_EQ(std::isfinite(t), dist < R) << x << " " << y << " at " << dist;
            if (dist >= R) continue;
            ++hits;
            // Bisection to a millionth of the step, a float depth near 20 mm (ulp 2e-6), and
            // the table's threshold: opacity starts a few 1e-12 above 0 in value (float
            // rounding of the table position), 2e-6 mm inside R, which grazing rays see
            // magnified by dist / sqrt(R^2 - dist^2).
            const double chord = std::sqrt(R * R - dist * dist);
            EXPECT_NEAR(t, tc - chord, 1e-5 + 3e-6 * dist / chord) << x << " " << y;
        }
    }
    EXPECT_GT(hits, 400);
}

TEST(Truth, SkippingByTheLipschitzBoundChangesNoPixel) {
    const glm::dvec3 c(20.0, 18.0, 21.0);
    const Volume geometry(VoxelType::F32, {40, 40, 40});
    const TransferFunction tf({{0, {0, 0, 0, 0}},
                               {0.3, {0.9f, 0.5f, 0.4f, 0}},
                               {0.6, {0.9f, 0.5f, 0.4f, 0.8f}},
                               {1, {1, 1, 1, 1}}});
    RenderSettings s;
    s.stepMm = 0.05;
    Camera cam;
    cam.eye = {4, 6, 3};
    cam.lookAt = c;
    cam.fovYDeg = 50;
    Image skipping, plain;
    DepthImage dSkip, dPlain;
    const TruthStats a =
        renderTruth(SphereField(c, 9.0), geometry, tf, cam, 40, 30, s, skipping, &dSkip);
    const TruthStats b = renderTruth(WithoutBound(SphereField(c, 9.0)), geometry, tf, cam, 40, 30,
                                     s, plain, &dPlain);
    // The ball's value is 0 outside, 0.3 below the first visible value, and its slope up to
    // 1.5: each value taken outside skips about 0.2 mm, four samples.
    EXPECT_GT(a.skipped, 2 * a.samples);
    EXPECT_EQ(b.skipped, 0);
    ASSERT_EQ(skipping.pixels.size(), plain.pixels.size());
    for (size_t i = 0; i < plain.pixels.size(); ++i) {
        ASSERT_EQ(skipping.pixels[i], plain.pixels[i]) << "pixel " << i;
        ASSERT_EQ(dSkip.t[i], dPlain.t[i]) << "pixel " << i;
    }
}

TEST(Truth, AConstantFieldIsSkippedToTheRaysEnd) {
    // A Lipschitz bound of 0: the value never changes along the ray, so one sample decides it.
    const Volume geometry(VoxelType::F32, {20, 20, 20});
    const TransferFunction tf({{0, {0, 0, 0, 0}}, {0.5, {0, 0, 0, 0}}, {1, {1, 1, 1, 1}}});
    RenderSettings s;
    s.stepMm = 0.05;
    Image img;
    const TruthStats st = renderTruth(LinearRampField(glm::dvec3(0.0)), geometry, tf,
                                      orthoCamera({10, 10, -5}, {10, 10, 10}, 10), 4, 4, s, img);
    EXPECT_EQ(st.samples, 16) << "one value per ray";
    EXPECT_GT(st.skipped, 16 * 300);
    EXPECT_LT(st.skipped, 16 * 420) << "no more than the rays' lattice samples in the volume";
    for (const glm::vec4& p : img.pixels) EXPECT_EQ(p, glm::vec4(0.0f));
}

TEST(Truth, EqualsTheRendererWhereTrilinearReconstructionIsExact) {
    // A linear ramp is reproduced exactly by trilinear interpolation and by both gradient
    // filters, so render() and the truth differ by float against double arithmetic only.
    const glm::dvec3 g(0.02, 0.01, 0.03);
    const Volume ramp = makeLinearRamp({32, 32, 32}, g);
    const TransferFunction tf({{0, {0, 0, 0, 0}},
                               {0.8, {0.8f, 0.6f, 0.5f, 0}},
                               {1.2, {0.8f, 0.6f, 0.5f, 0.6f}},
                               {3, {1, 1, 1, 1}}});
    RenderSettings s;
    s.stepMm = 0.25;
    s.leap = LeapMode::None;
    Camera cam;
    cam.eye = {2, 3, 1};
    cam.lookAt = {25, 24, 28};
    cam.fovYDeg = 40;
    for (GradientFilter filter : {GradientFilter::Central, GradientFilter::BSpline}) {
        s.gradient = filter;
        Image truth, img;
        renderTruth(LinearRampField(g), ramp, tf, cam, 32, 32, s, truth);
        render(ramp, tf, cam, 32, 32, s, img);
        float worst = 0.0f;
        for (size_t i = 0; i < img.pixels.size(); ++i) {
            for (int ch = 0; ch < 4; ++ch) {
                worst = std::max(worst, std::abs(img.pixels[i][ch] - truth.pixels[i][ch]));
            }
        }
        // Float positions (1e-7 relative of ~50 voxels) move a sample's value by ~1e-7 and its
        // table position by ~1e-5 of an entry: differences stay far below 1e-3.
        EXPECT_LT(worst, 1e-3f) << gradientFilterName(filter);
    }
}

// The angle (degrees) between the shading gradient at each pixel's first hit and the field's
// gradient there, as lines, over the pixels that hit; sorted.
std::vector<double> normalErrors(const Volume& v, const ScalarField& field,
                                 const TransferFunction& tf, const Camera& cam, int n,
                                 RenderSettings s) {
    Image img;
    DepthImage depth;
    render(v, tf, cam, n, n, s, img, &depth);
    const CameraFrame frame(cam, n, n);
    std::vector<double> out;
    for (int y = 0; y < n; ++y) {
        for (int x = 0; x < n; ++x) {
            if (!std::isfinite(depth.at(x, y))) continue;
            const glm::dvec3 p = frame.pointOnRay(x, y, depth.at(x, y));
            const glm::dvec3 g = shadingGradient(v, s.gradient, v.placement().worldToIndex(p));
            const glm::dvec3 t = field.gradient(p);
            if (!(glm::length(g) > 0.0 && glm::length(t) > 0.0)) continue;
            const double c = std::abs(glm::dot(glm::normalize(g), glm::normalize(t)));
            out.push_back(std::acos(std::min(1.0, c)) * 180.0 / 3.14159265358979323846);
        }
    }
    std::sort(out.begin(), out.end());
    return out;
}

double quantile(const std::vector<double>& sorted, double q) {
    return sorted[std::min(sorted.size() - 1, size_t(q * double(sorted.size())))];
}

// A ball of radius 10 voxels at `c` whose edge is a smoothstep `edge` voxels wide.
class WideBall : public ScalarField {
  public:
    WideBall(glm::dvec3 c, double edge) : c_(c), edge_(edge) {}
    double value(const glm::dvec3& p) const override {
        const double t = std::clamp(0.5 - (glm::length(p - c_) - 10.0) / edge_, 0.0, 1.0);
        return t * t * (3.0 - 2.0 * t);
    }
    glm::dvec3 gradient(const glm::dvec3& p) const override {
        const double d = glm::length(p - c_);
        const double t = std::clamp(0.5 - (d - 10.0) / edge_, 0.0, 1.0);
        return -6.0 * t * (1.0 - t) / edge_ * (p - c_) / d;
    }

  private:
    glm::dvec3 c_;
    double edge_;
};

struct NormalErrors {
    double median, p99;
};
NormalErrors summary(const std::vector<double>& sorted) {
    return {quantile(sorted, 0.5), quantile(sorted, 0.99)};
}
void print(const char* what, const NormalErrors& central, const NormalErrors& bspline) {
    std::printf(
        "normal error, %s: central median %.2f p99 %.2f, B-spline median %.2f p99 %.2f "
        "degrees\n",
        what, central.median, central.p99, bspline.median, bspline.p99);
}
NormalErrors sphereNormalErrors(double edge, GradientFilter filter) {
    const glm::dvec3 c(20.3, 19.6, 20.1);
    const WideBall field(c, edge);
    Volume v(VoxelType::F32, {42, 42, 42});
    for (int64_t k = 0; k < 42; ++k)
        for (int64_t j = 0; j < 42; ++j)
            for (int64_t i = 0; i < 42; ++i) v.setValue(i, j, k, field.value(glm::dvec3(i, j, k)));
    const TransferFunction tf({{0, {0, 0, 0, 0}}, {0.3, {1, 1, 1, 0}}, {0.7, {1, 1, 1, 1}}});
    Camera cam;
    cam.eye = {-8, 6, 2};
    cam.lookAt = c;
    cam.fovYDeg = 45;
    RenderSettings s;
    s.stepMm = 0.25;
    s.gradient = filter;
    const std::vector<double> e = normalErrors(v, field, tf, cam, 96, s);
    EXPECT_GT(e.size(), 2000u);
    return summary(e);
}

TEST(Truth, DefaultGradientHalvesTheNormalErrorOnAWellSampledSphere) {
    // The edge over 2.5 voxels, as CT blurs a wall over 1.5 to 2 mm at 0.7 mm voxels: the
    // voxels resolve the surface, and what is left of the error is the reconstruction's.
    // Central differences of the trilinear field wobble with the grid; the B-spline's gradient
    // is smooth. (Measured: central median 2.1 degrees, p99 3.6; B-spline 0.19 and 0.51.)
    ASSERT_EQ(RenderSettings{}.gradient, GradientFilter::BSpline) << "the default tested here";
    const NormalErrors central = sphereNormalErrors(2.5, GradientFilter::Central);
    const NormalErrors bspline = sphereNormalErrors(2.5, GradientFilter::BSpline);
    print("2.5-voxel edge", central, bspline);
    EXPECT_LE(bspline.median, 0.5 * central.median);
    EXPECT_LE(bspline.p99, 0.5 * central.p99);
    EXPECT_LT(bspline.p99, 2.0);
}

TEST(Truth, DefaultGradientImprovesTheNormalsOfAnAliasedSphere) {
    // makeSphere's edge of one voxel is not band-limited: the voxels themselves alias, which
    // no reconstruction undoes. The B-spline still does better, by less.
    const NormalErrors central = sphereNormalErrors(1.0, GradientFilter::Central);
    const NormalErrors bspline = sphereNormalErrors(1.0, GradientFilter::BSpline);
    print("1-voxel edge", central, bspline);
    EXPECT_LE(bspline.median, 0.85 * central.median);
    EXPECT_LE(bspline.p99, 0.85 * central.p99);
}

TEST(Truth, DefaultGradientHalvesTheNormalErrorOnTheColonWall) {
    // A colon at the default 0.7 mm voxels (so its walls blend over 2.8 mm, four voxels), in
    // the smallest box the generator allows, looking along the lumen. On the wall (the median
    // pixel) the B-spline's error must be at most half of central differences', and in the tail
    // (99th percentile, silhouettes among it, where one image sees a fold's edge and the other
    // what lies behind it) at most 0.6 of it. (Measured: central median 3.14 p99 6.54, B-spline
    // 0.95 and 3.50 degrees. On generator version 3, whose field stepped where its axis bent,
    // the steps held the tail: central 19.2, B-spline 20.3.)
    const ColonParams p{1, {144, 144, 144}, glm::dvec3(0.7)};
    const SyntheticColon colon = generateColon(p);
    const ColonField field(p);
    const TransferFunction tf = transferFunctionPreset("colon");
    const Camera cam = cameraOnCenterline(colon.truth.centerlineMm, 0.2, 20.0, 70.0);
    RenderSettings s;
    s.stepMm = 0.35;  // the default scene's
    const std::vector<double> b = normalErrors(colon.volume, field, tf, cam, 128, s);
    s.gradient = GradientFilter::Central;
    const std::vector<double> c = normalErrors(colon.volume, field, tf, cam, 128, s);
    ASSERT_GT(b.size(), 10000u) << "the view must see the wall";
    const NormalErrors bspline = summary(b), central = summary(c);
    print("colon wall", central, bspline);
    EXPECT_LE(bspline.median, 0.5 * central.median);
    EXPECT_LE(bspline.p99, 0.6 * central.p99);
}

}  // namespace
}  // namespace leapscope
