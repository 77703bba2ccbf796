// Compiled only into binaries that link leapscope_navigation, which defines this macro.

#include "navigation/camera_path.h"
#include "renderer/camera.h"

#include <glm/geometric.hpp>
#include <gtest/gtest.h>

#include <cmath>
#include <vector>

namespace leapscope {
namespace {

constexpr double kPi = 3.14159265358979323846;

// Radius 20 mm, 30 mm rise per turn, five turns, a point every ~1 mm of arc.
struct Helix {
    double r = 20.0, c = 30.0 / (2.0 * kPi);
    double speed() const { return std::sqrt(r * r + c * c); }  // mm of arc per radian
    glm::dvec3 at(double phi) const { return {r * std::cos(phi), r * std::sin(phi), c * phi}; }
    std::vector<glm::dvec3> points() const {
        std::vector<glm::dvec3> p;
        const double dphi = 1.0 / speed();
        for (double phi = 0.0; phi <= 10.0 * kPi; phi += dphi) p.push_back(at(phi));
        return p;
    }
};

double angleBetween(const glm::dvec3& a, const glm::dvec3& b) {
    return std::atan2(glm::length(glm::cross(a, b)), glm::dot(a, b));
}

TEST(NavigationCameraPath, FramesAreOrthonormalAndRightHanded) {
    const std::vector<PathFrame> frames = rotationMinimizingFrames(Helix().points());
    for (const PathFrame& f : frames) {
        // Each frame is renormalised after its reflections: only rounding remains.
        EXPECT_NEAR(glm::length(f.tangent), 1.0, 1e-12);
        EXPECT_NEAR(glm::length(f.normal), 1.0, 1e-12);
        EXPECT_NEAR(glm::dot(f.tangent, f.normal), 0.0, 1e-12);
        EXPECT_NEAR(glm::length(glm::cross(f.tangent, f.normal) - f.binormal), 0.0, 1e-12);
    }
}

TEST(NavigationCameraPath, HelixFramesMatchTheExactRotationMinimizingFrame) {
    // On a helix the rotation-minimising normal turns against the Frenet normal at the torsion
    // rate tau = c / (r^2 + c^2) per mm of arc; no flip, no sudden roll, anywhere.
    const Helix h;
    const std::vector<glm::dvec3> pts = h.points();
    const glm::dvec3 frenetN0(-1.0, 0.0, 0.0);  // toward the axis at phi = 0
    const std::vector<PathFrame> frames = rotationMinimizingFrames(pts, frenetN0);
    const double tau = h.c / (h.r * h.r + h.c * h.c);
    double worst = 0.0, worstStep = 0.0;
    for (size_t i = 0; i < frames.size(); ++i) {
        const double phi = double(i) / h.speed();
        const glm::dvec3 t =
            glm::normalize(glm::dvec3(-h.r * std::sin(phi), h.r * std::cos(phi), h.c));
        const glm::dvec3 n(-std::cos(phi), -std::sin(phi), 0.0);  // Frenet normal
        const glm::dvec3 b = glm::cross(t, n);
        const double theta = -tau * frames[i].arcMm;  // d(theta)/ds = -tau for no twist
        const glm::dvec3 exact = std::cos(theta) * n + std::sin(theta) * b;
        worst = std::max(worst, angleBetween(frames[i].normal, exact));
        if (i > 0) {
            // Roll per step: the normal against its twist-free transport from the last point.
            const glm::dvec3 carried =
                rotateLike(frames[i - 1].tangent, frames[i].tangent, frames[i - 1].normal);
            worstStep = std::max(worstStep, angleBetween(carried, frames[i].normal));
        }
    }
    // Central-difference tangents are off by about (h kappa)^2 / 6 = 4e-4 rad; over 650 mm the
    // frame drifts from the exact one by less than 1e-3 rad (measured 2e-4), and one step
    // twists by far less than that.
    EXPECT_LT(worst, 1e-3);
    EXPECT_LT(worstStep, 1e-4);
}

TEST(NavigationCameraPath, PlanarCurveWithAnInflectionKeepsItsNormal) {
    // An S in the xy plane: the Frenet normal flips at the inflection; this frame must not.
    std::vector<glm::dvec3> s;
    for (int i = 0; i <= 200; ++i) {
        const double x = i * 0.5;
        s.push_back({x, 15.0 * std::sin(x / 16.0), 3.0});
    }
    for (const PathFrame& f : rotationMinimizingFrames(s, {0.0, 0.0, 1.0})) {
        EXPECT_NEAR(glm::length(f.normal - glm::dvec3(0, 0, 1)), 0.0, 1e-12);
    }
}

TEST(NavigationCameraPath, CameraRollsLittleFromStepToStepAndNeverFlips) {
    const CameraPath path(Helix().points());
    const CameraPathSettings view{20.0, 70.0};
    glm::dvec3 lastF, lastU;
    double worstRoll = 0.0;
    for (double s = 0.0; s <= path.lengthMm(); s += 1.0) {
        const Camera c = path.cameraAt(s, TravelDirection::Forward, view);
        ASSERT_NO_THROW(CameraFrame(c, 32, 32)) << "s " << s;
        const glm::dvec3 f = glm::normalize(c.lookAt - c.eye);
        EXPECT_NEAR(glm::dot(f, c.up), 0.0, 1e-12);
        EXPECT_NEAR(glm::length(c.up), 1.0, 1e-12);
        if (s > 0.0) {
            worstRoll = std::max(worstRoll, angleBetween(rotateLike(lastF, f, lastU), c.up));
            EXPECT_GT(glm::dot(lastU, c.up), 0.99) << "s " << s;  // no flip
        }
        lastF = f;
        lastU = c.up;
    }
    // The up is the frame normal carried from the tangent to the view (20 mm ahead, alpha =
    // 0.47 rad off the tangent here) by the smallest rotation. That rotation is fixed in the
    // helix's Frenet frame, against which the normal turns at tau, so the view picks up a roll
    // of order tau h (1 - cos alpha) = 1.2e-3 rad per 1 mm step. Measured 0.05 degrees;
    // bound 0.1 degrees, still invisible.
    EXPECT_LT(worstRoll, 0.1 * kPi / 180.0);
}

TEST(NavigationCameraPath, ReversingDirectionLooksTheOtherWayWithTheSameUp) {
    const CameraPath path(Helix().points());
    for (double s : {0.0, 100.0, 333.3, path.lengthMm()}) {
        // Without look-ahead the two views are exact opposites and share their up.
        const Camera f = path.cameraAt(s, TravelDirection::Forward, {0.0, 60.0});
        const Camera b = path.cameraAt(s, TravelDirection::Backward, {0.0, 60.0});
        EXPECT_EQ(f.eye, b.eye);
        EXPECT_NEAR(
            glm::length(glm::normalize(f.lookAt - f.eye) + glm::normalize(b.lookAt - b.eye)), 0.0,
            1e-12);
        EXPECT_NEAR(glm::length(f.up - b.up), 0.0, 1e-12);
        // Looking ahead, the backward view still points back along the curve.
        const Camera bl = path.cameraAt(s, TravelDirection::Backward, {20.0, 60.0});
        const PathFrame frame = path.frameAt(s);
        EXPECT_LT(glm::dot(glm::normalize(bl.lookAt - bl.eye), frame.tangent), 0.0) << "s " << s;
        EXPECT_NO_THROW(CameraFrame(bl, 16, 16));
    }
}

TEST(NavigationCameraPath, OrientationQuaternionMapsCameraAxes) {
    const glm::dvec3 f = glm::normalize(glm::dvec3(1.0, 2.0, -0.5));
    const glm::dvec3 upHint(0.0, 0.0, 1.0);
    const glm::dquat q = orientationFromAxes(f, upHint);
    EXPECT_NEAR(glm::length(forwardOf(q) - f), 0.0, 1e-12);
    const glm::dvec3 u = upOf(q);
    EXPECT_NEAR(glm::dot(u, f), 0.0, 1e-12);
    EXPECT_GT(glm::dot(u, upHint), 0.0);
    // The same basis as CameraFrame's.
    Camera c;
    c.eye = glm::dvec3(0.0);
    c.lookAt = f;
    c.up = upHint;
    const CameraFrame frame(c, 8, 8);
    EXPECT_NEAR(glm::length(frame.up() - u), 0.0, 1e-12);
    EXPECT_NEAR(glm::length(frame.right() - q * glm::dvec3(1, 0, 0)), 0.0, 1e-12);
}

TEST(NavigationCameraPath, NearestArcStaysOnTheLoopItWasOn) {
    // A hairpin: two parallel legs 10 mm apart, joined by a half circle.
    std::vector<glm::dvec3> u;
    for (int i = 0; i <= 100; ++i) u.push_back({double(i), 0.0, 0.0});
    for (int i = 1; i < 16; ++i) {
        const double a = kPi * i / 16.0;
        u.push_back({100.0 + 5.0 * std::sin(a), 5.0 - 5.0 * std::cos(a), 0.0});
    }
    for (int i = 100; i >= 0; --i) u.push_back({double(i), 10.0, 0.0});
    const CameraPath path(u);
    // A point nearer the second leg, but the camera was on the first one at x = 50.
    const glm::dvec3 p(51.0, 6.0, 0.0);
    EXPECT_NEAR(path.nearestArc(p, 50.0, 20.0), 51.0, 1e-9);
    const double global = path.nearestArc(p, 0.0, 1e9);
    EXPECT_NEAR(path.positionAt(global).y, 10.0, 1e-9);
}

TEST(NavigationCameraPath, RejectsDegenerateCurves) {
    EXPECT_THROW(CameraPath({{1, 2, 3}}), std::invalid_argument);
    EXPECT_THROW(CameraPath({{1, 2, 3}, {1, 2, 3}}), std::invalid_argument);
    EXPECT_THROW(CameraPath({{0, 0, 0}, {std::nan(""), 0, 0}}), std::invalid_argument);
    EXPECT_THROW(rotationMinimizingFrames({{0, 0, 0}, {0, 0, 0}, {1, 0, 0}}),
                 std::invalid_argument);
    // Duplicates are dropped before the frames are built.
    EXPECT_NO_THROW(CameraPath({{0, 0, 0}, {0, 0, 0}, {1, 0, 0}}));
    // A path that doubles straight back still has finite, unit frames.
    for (const PathFrame& f : rotationMinimizingFrames({{0, 0, 0}, {1, 0, 0}, {0, 0, 0}})) {
        EXPECT_NEAR(glm::length(f.tangent), 1.0, 1e-12);
        EXPECT_NEAR(glm::length(f.normal), 1.0, 1e-12);
    }
}

}  // namespace
}  // namespace leapscope
