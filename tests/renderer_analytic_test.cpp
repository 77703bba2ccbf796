// Analytic checks: renders whose answer is known in closed form.
#include "renderer/raycaster.h"
#include "renderer/verify.h"

#include <glm/geometric.hpp>
#include <glm/gtc/matrix_transform.hpp>
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <limits>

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

// First-hit depth against closed forms: volumes holding the distance (mm) to a centre or to an
// axis, and a transfer function stepping from opacity 0 to a faint 0.2 at R, so that the lumen
// is a ball or a tube of radius R (and rays composite on past the wall: only the first visible
// sample's depth is near it).
//
// Where a depth can lie. A sample is visible when its interpolated value exceeds a threshold
// within one table entry below R (the table spans the step's 1 mm in 4095 entries). A distance
// is convex, so its trilinear interpolant lies above it (Jensen: the weights are a convex
// combination that reproduces the sample's position) and exceeds it by at most half the largest
// curvature in the cell, 1 / r, times sum_a h_a^2 u_a (1 - u_a) <= sum_a h_a^2 / 4 (Taylor about
// the sample; h the spacing, u the sample's fractions in its cell). So a sample with distance R
// or more is visible and one below R - margin is not: the first visible sample of a ray leaving
// the lumen lies between where the ray crosses R - margin and one step past where it crosses R.
double depthMargin(glm::dvec3 spacing, double radius) {
    const double h2 = glm::dot(spacing, spacing);
    // The cells of the samples that matter (distance R - margin - |h| or more) lie at r >= rMin.
    const double rMin = radius - 3.0 * std::sqrt(h2);
    return h2 / (8.0 * rMin) + 1.0 / 4095.0 + 1e-4;  // + float rounding of values and positions
}
constexpr double kRounding = 1e-4;  // mm: float sample positions against the double ray

// A float volume whose voxels hold `distance` of their world position.
template <typename F>
Volume distanceVolume(glm::i64vec3 dims, glm::dvec3 spacing, glm::dvec3 origin,
                      const glm::dmat3& direction, F distance) {
    Volume v(VoxelType::F32, dims, spacing, origin, direction);
    for (int64_t k = 0; k < dims.z; ++k)
        for (int64_t j = 0; j < dims.y; ++j)
            for (int64_t i = 0; i < dims.x; ++i) {
                v.setValue(i, j, k, distance(v.placement().indexToWorld(glm::dvec3(i, j, k))));
            }
    return v;
}

// Opacity 0 below `radius`, 0.2 from it on.
TransferFunction lumenOfRadius(double radius) {
    return TransferFunction({{radius, {1, 0.8f, 0.6f, 0}}, {radius, {1, 0.8f, 0.6f, 0.2f}}});
}

// Where the ray o + t d, starting inside the ball of radius r about c, leaves it.
double leaveBall(glm::dvec3 o, glm::dvec3 d, glm::dvec3 c, double r) {
    const glm::dvec3 q = o - c;
    const double b = glm::dot(q, d);
    return -b + std::sqrt(b * b - (glm::dot(q, q) - r * r));
}

// Where the ray o + t d, starting inside the tube of radius r about the line through c along the
// unit vector a, leaves it; +infinity for a ray parallel to the line.
double leaveTube(glm::dvec3 o, glm::dvec3 d, glm::dvec3 c, glm::dvec3 a, double r) {
    const glm::dvec3 q = (o - c) - glm::dot(o - c, a) * a, e = d - glm::dot(d, a) * a;
    const double ee = glm::dot(e, e), b = glm::dot(q, e);
    if (ee == 0.0) return std::numeric_limits<double>::infinity();
    return (-b + std::sqrt(b * b - ee * (glm::dot(q, q) - r * r))) / ee;
}

// Where the ray o + t d (o inside) leaves the box [lo, hi].
double leaveBox(glm::dvec3 o, glm::dvec3 d, glm::dvec3 lo, glm::dvec3 hi) {
    double t = std::numeric_limits<double>::infinity();
    for (int a = 0; a < 3; ++a) {
        if (d[a] != 0.0) t = std::min(t, ((d[a] > 0.0 ? hi[a] : lo[a]) - o[a]) / d[a]);
    }
    return t;
}

// The first-hit depths in a leap mode. A leaped mode's depths and image must equal plain ray
// casting's bit for bit (so the analytic bounds below hold for all modes because they hold for
// one, not within a tolerance of each other).
DepthImage depthOf(const Volume& v, const TransferFunction& tf, const Camera& c, int w, int h,
                   LeapMode mode) {
    RenderSettings s;
    s.leap = mode;
    Image img;
    DepthImage depth;
    render(v, tf, c, w, h, s, img, &depth);
    if (mode != LeapMode::None) {
        s.leap = LeapMode::None;
        Image plainImage;
        DepthImage plain;
        render(v, tf, c, w, h, s, plainImage, &plain);
        EXPECT_EQ(depth.t, plain.t) << leapModeName(mode) << " depths differ from plain";
        EXPECT_TRUE(compareImages(img, plainImage).pass()) << leapModeName(mode);
    }
    return depth;
}

constexpr LeapMode kModes[] = {LeapMode::None, LeapMode::Buffer, LeapMode::Oracle};

TEST(RaycasterAnalyticDepth, FromTheCentreOfABallEveryDepthIsItsRadius) {
    const glm::dvec3 c(19.5, 19.5, 19.5);
    const double radius = 14.0;
    const Volume v = distanceVolume({40, 40, 40}, glm::dvec3(1.0), glm::dvec3(0.0), glm::dmat3(1.0),
                                    [&](glm::dvec3 p) { return glm::length(p - c); });
    Camera cam;
    cam.eye = c;
    cam.lookAt = c + glm::dvec3(0.3, 0.2, 1.0);
    cam.fovYDeg = 90.0;
    const double margin = depthMargin(v.spacing(), radius), dt = RenderSettings{}.stepMm;
    for (LeapMode mode : kModes) {
        const DepthImage depth = depthOf(v, lumenOfRadius(radius), cam, 32, 24, mode);
        ASSERT_EQ(depth.width, 32);
        ASSERT_EQ(depth.height, 24);
        for (int y = 0; y < 24; ++y)
            for (int x = 0; x < 32; ++x) {
                EXPECT_GE(depth.at(x, y), radius - margin) << x << ", " << y;
                EXPECT_LE(depth.at(x, y), radius + dt + kRounding) << x << ", " << y;
            }
    }
}

// refineFirstHits() moves a depth from its lattice sample to where the reconstruction crosses
// the threshold: from the ball's centre, between R - margin and R itself (both filters lie above
// a convex distance, Jensen again), where the lattice's depth may be a whole step past R. The
// B-spline's excess is half the curvature times its weights' variance, 1/3 voxel^2 per axis
// (where trilinear's is at most 1/4 of a cell squared per axis): h^2 / (2 r) instead of
// h^2 / (8 r). The refinement is the same in every leap mode, and never later than the sample.
TEST(RaycasterAnalyticDepth, RefinedDepthsFromTheCentreOfABallAreItsRadiusToTheReconstruction) {
    const glm::dvec3 c(19.5, 19.5, 19.5);
    const double radius = 14.15;  // 0.35 mm before the lattice sample at 14.5
    const Volume v = distanceVolume({40, 40, 40}, glm::dvec3(1.0), glm::dvec3(0.0), glm::dmat3(1.0),
                                    [&](glm::dvec3 p) { return glm::length(p - c); });
    Camera cam;
    cam.eye = c;
    cam.lookAt = c + glm::dvec3(0.3, 0.2, 1.0);
    cam.fovYDeg = 90.0;
    const int w = 32, h = 24;
    for (const SampleFilter sampling : {SampleFilter::Trilinear, SampleFilter::BSpline}) {
        RenderSettings s;
        s.sampling = sampling;
        const double h2 = glm::dot(v.spacing(), v.spacing()), rMin = radius - 3.0 * std::sqrt(h2);
        const double margin =
            (sampling == SampleFilter::BSpline ? h2 / (2.0 * rMin) : h2 / (8.0 * rMin)) +
            1.0 / 4095.0 + 1e-4;
        DepthImage first;
        double lattice = 0.0, refined = 0.0;  // the largest distance from R of each
        for (LeapMode mode : kModes) {
            s.leap = mode;
            Image img;
            DepthImage depth;
            render(v, lumenOfRadius(radius), cam, w, h, s, img, &depth);
            const DepthImage before = depth;
            refineFirstHits(v, lumenOfRadius(radius), cam, w, h, s, depth);
            for (int y = 0; y < h; ++y)
                for (int x = 0; x < w; ++x) {
                    const float t = depth.at(x, y), t0 = before.at(x, y);
                    EXPECT_GE(t, radius - margin)
                        << sampleFilterName(sampling) << " " << x << ", " << y;
                    EXPECT_LE(t, radius + kRounding)
                        << sampleFilterName(sampling) << " " << x << ", " << y;
                    EXPECT_LE(t, t0);
                    EXPECT_GT(t, t0 - s.stepMm);
                    lattice = std::max(lattice, std::abs(t0 - radius));
                    refined = std::max(refined, std::abs(t - radius));
                }
            if (mode == LeapMode::None) {
                first = depth;
                // One pixel at a time (a click) gives the same.
                for (int y = 0; y < h; y += 5)
                    for (int x = 0; x < w; x += 7) {
                        EXPECT_EQ(refineFirstHit(v, lumenOfRadius(radius), cam, w, h, s, x, y,
                                                 before.at(x, y)),
                                  depth.at(x, y));
                    }
            } else {
                EXPECT_EQ(depth.t, first.t) << leapModeName(mode);
            }
        }
        EXPECT_GT(lattice, 0.3) << "the lattice alone should miss by most of a step somewhere";
        EXPECT_LT(refined, margin + kRounding);
    }
    DepthImage wrong;
    wrong.resize(3, 3);
    EXPECT_THROW(refineFirstHits(v, lumenOfRadius(radius), cam, w, h, RenderSettings{}, wrong),
                 std::invalid_argument);
    EXPECT_THROW(refineFirstHit(v, lumenOfRadius(radius), cam, w, h, RenderSettings{}, w, 0, 1.0f),
                 std::invalid_argument);
}

// A ray whose first sample in the volume is already visible has no invisible sample before its
// hit to bisect from: the refinement leaves it where it is (the volume's face).
TEST(RaycasterAnalyticDepth, AHitOnTheRaysFirstSampleInTheVolumeStaysWhereItIs) {
    const Volume v = constantVolume({10, 10, 10}, 200.0);
    const TransferFunction tf({{0, {1, 1, 1, 0}}, {100, {1, 1, 1, 0}}, {101, {1, 1, 1, 0.5f}}});
    Camera c;
    c.eye = {4.5, 4.3, -20.0};
    c.lookAt = {4.5, 4.5, 4.5};
    c.fovYDeg = 20.0;
    RenderSettings s;
    Image img;
    DepthImage depth;
    render(v, tf, c, 16, 16, s, img, &depth);
    const DepthImage before = depth;
    refineFirstHits(v, tf, c, 16, 16, s, depth);
    const auto hits =
        std::count_if(before.t.begin(), before.t.end(), [](float t) { return std::isfinite(t); });
    EXPECT_GT(hits, 100) << "most rays meet the volume's face";
    EXPECT_EQ(depth.t, before.t);
}

TEST(RaycasterAnalyticDepth, OffCentreDepthsAreTheRaysDistancesToTheBallsWall) {
    const glm::dvec3 c(19.5, 19.5, 19.5);
    const double radius = 15.0;
    const Volume v = distanceVolume({40, 40, 40}, glm::dvec3(1.0), glm::dvec3(0.0), glm::dmat3(1.0),
                                    [&](glm::dvec3 p) { return glm::length(p - c); });
    const double margin = depthMargin(v.spacing(), radius), dt = RenderSettings{}.stepMm;
    Camera cam;
    cam.eye = c + glm::dvec3(4.0, -3.0, 2.0);
    cam.lookAt = c + glm::dvec3(-2.0, 1.0, 6.0);
    cam.fovYDeg = 80.0;
    cam.orthoHeightMm = 8.0;  // every ray starts well inside the ball
    for (Projection p : {Projection::Perspective, Projection::Orthographic}) {
        cam.projection = p;
        const CameraFrame frame(cam, 32, 24);
        for (LeapMode mode : kModes) {
            const DepthImage depth = depthOf(v, lumenOfRadius(radius), cam, 32, 24, mode);
            for (int y = 0; y < 24; ++y)
                for (int x = 0; x < 32; ++x) {
                    glm::dvec3 o, d;
                    frame.ray(x, y, o, d);
                    const double wall = leaveBall(o, d, c, radius);
                    EXPECT_GE(depth.at(x, y), leaveBall(o, d, c, radius - margin))
                        << projectionName(p) << " " << leapModeName(mode) << " " << x << ", " << y;
                    EXPECT_LE(depth.at(x, y), wall + dt + kRounding)
                        << projectionName(p) << " " << leapModeName(mode) << " " << x << ", " << y;
                }
        }
    }
}

TEST(RaycasterAnalyticDepth, DepthsInATubeMeetItsWallOrAreInfiniteAlongIt) {
    // A tube of radius 12 along z through the whole volume, seen from inside along its axis:
    // the outer rays meet the wall, the central ones leave through the far end and see nothing.
    const glm::dvec3 c(19.5, 19.5, 0.0), axis(0.0, 0.0, 1.0);
    const double radius = 12.0;
    const Volume v = distanceVolume({40, 40, 60}, glm::dvec3(1.0), glm::dvec3(0.0), glm::dmat3(1.0),
                                    [&](glm::dvec3 p) { return std::hypot(p.x - c.x, p.y - c.y); });
    const double margin = depthMargin(v.spacing(), radius), dt = RenderSettings{}.stepMm;
    Camera cam;
    cam.eye = {21.5, 19.0, 4.0};
    cam.lookAt = cam.eye + axis;
    cam.fovYDeg = 60.0;
    const CameraFrame frame(cam, 41, 33);
    for (LeapMode mode : kModes) {
        const DepthImage depth = depthOf(v, lumenOfRadius(radius), cam, 41, 33, mode);
        int walls = 0, throughs = 0;
        for (int y = 0; y < 33; ++y)
            for (int x = 0; x < 41; ++x) {
                glm::dvec3 o, d;
                frame.ray(x, y, o, d);
                const double wall = leaveTube(o, d, c, axis, radius);
                const double end = leaveBox(o, d, v.boundsMinMm(), v.boundsMaxMm());
                const float t = depth.at(x, y);
                if (wall + dt + kRounding <= end) {  // a sample past the wall is in the volume
                    ++walls;
                    EXPECT_GE(t, leaveTube(o, d, c, axis, radius - margin)) << x << ", " << y;
                    EXPECT_LE(t, wall + dt + kRounding) << x << ", " << y;
                } else if (leaveTube(o, d, c, axis, radius - margin) > end + kRounding) {
                    ++throughs;
                    EXPECT_EQ(t, std::numeric_limits<float>::infinity()) << x << ", " << y;
                }
            }
        EXPECT_GT(walls, 500) << leapModeName(mode);
        EXPECT_GT(throughs, 100) << leapModeName(mode);
    }
}

TEST(RaycasterAnalyticDepth, PointsOnRaysAtTheDepthLieOnTheWallOfARotatedBall) {
    // A rotated, anisotropic grid away from the origin: pointOnRay() is in world coordinates,
    // where the ball is, not in the grid's axes the renderer works in.
    const glm::dmat3 turn(glm::rotate(glm::dmat4(1.0), 0.7, glm::normalize(glm::dvec3(1, 2, 3))));
    const glm::i64vec3 dims(40, 32, 26);
    const glm::dvec3 spacing(0.8, 1.0, 1.25), origin(10.0, -20.0, 30.0);
    const GridPlacement grid{origin, spacing, turn};
    const glm::dvec3 c = grid.indexToWorld(0.5 * glm::dvec3(dims - glm::i64vec3(1)));
    const double radius = 12.0;
    const Volume v = distanceVolume(dims, spacing, origin, turn,
                                    [&](glm::dvec3 p) { return glm::length(p - c); });
    ASSERT_FALSE(v.placement().axisAligned());
    const double margin = depthMargin(spacing, radius), dt = RenderSettings{}.stepMm;
    Camera cam;
    cam.eye = c + glm::dvec3(3.0, -2.0, 1.0);
    cam.lookAt = cam.eye + glm::dvec3(1.0, 0.5, -0.3);
    cam.up = {0.0, 0.0, 1.0};
    cam.fovYDeg = 75.0;
    const CameraFrame frame(cam, 40, 30);
    for (LeapMode mode : kModes) {
        const DepthImage depth = depthOf(v, lumenOfRadius(radius), cam, 40, 30, mode);
        for (int y = 0; y < 30; ++y)
            for (int x = 0; x < 40; ++x) {
                const double r = glm::length(frame.pointOnRay(x, y, depth.at(x, y)) - c);
                EXPECT_GE(r, radius - margin) << leapModeName(mode) << " " << x << ", " << y;
                EXPECT_LE(r, radius + dt + kRounding)
                    << leapModeName(mode) << " " << x << ", " << y;
            }
    }
}

}  // namespace
}  // namespace leapscope
