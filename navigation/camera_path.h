// Camera frames along a polyline (a centreline) that neither flip nor roll suddenly.
//
// Frames. Each point carries a rotation-minimising frame (Wang, Juettler, Zheng, Liu 2008,
// "Computation of rotation minimizing frames", the double reflection method): the normal is
// transported from point to point with no twist about the tangent, unlike the Frenet frame,
// which spins at inflections and is undefined on straight runs. The first normal is the up hint
// made perpendicular to the first tangent.
//
// Cameras. The eye sits on the curve at arc length s; it looks at the curve point lookAheadMm
// further in the direction of travel, so the view leads into bends. The camera's up is the frame
// normal at s carried to the view direction by the smallest rotation taking the travel tangent
// there: continuous in s, exactly perpendicular to the view, and the same for both directions of
// travel.
#pragma once

#include "renderer/camera.h"

#include <glm/gtc/quaternion.hpp>
#include <glm/vec3.hpp>

#include <vector>

namespace leapscope {

// Along the polyline's point order (Forward: toward its last point) or against it. Which of
// these is antegrade (rectum to caecum, the way a colonoscope is pushed in) depends on the
// polyline: the synthetic colon's truth centreline runs from the caecum to the rectum, so there
// antegrade is Backward.
enum class TravelDirection { Forward, Backward };

// One point of a polyline with its frame: tangent, normal and binormal = tangent x normal are
// orthonormal and right-handed. arcMm is the arc length from the first point.
struct PathFrame {
    glm::dvec3 position{0.0};
    glm::dvec3 tangent{0.0, 0.0, 1.0};
    glm::dvec3 normal{1.0, 0.0, 0.0};
    glm::dvec3 binormal{0.0, 1.0, 0.0};
    double arcMm = 0.0;
};

// Frames at every point (tangents by central differences, second-order one-sided differences
// at the ends). Needs at least 2 points and no two consecutive points equal
// (std::invalid_argument).
std::vector<PathFrame> rotationMinimizingFrames(const std::vector<glm::dvec3>& points,
                                                glm::dvec3 upHint = glm::dvec3(0.0, 0.0, 1.0));

struct CameraPathSettings {
    double lookAheadMm = 20.0;
    double fovDeg = 70.0;
};

// The smallest rotation taking unit vector `from` to unit vector `to` applied to v (for
// opposite vectors, a half turn about an axis perpendicular to `from`).
glm::dvec3 rotateLike(const glm::dvec3& from, const glm::dvec3& to, const glm::dvec3& v);

// Camera orientation as a unit quaternion mapping camera axes to world axes: +x to right, +y
// to up and -z to the view direction (the OpenGL convention). right = forward x up, as in
// CameraFrame.
glm::dquat orientationFromAxes(const glm::dvec3& forward, const glm::dvec3& up);
glm::dvec3 forwardOf(const glm::dquat& orientation);
glm::dvec3 upOf(const glm::dquat& orientation);

class CameraPath {
  public:
    // Consecutive duplicate points (closer than 1e-9 mm) are dropped first; then at least 2
    // points must remain (std::invalid_argument). Coordinates must be finite.
    explicit CameraPath(const std::vector<glm::dvec3>& pointsMm,
                        glm::dvec3 upHint = glm::dvec3(0.0, 0.0, 1.0));

    double lengthMm() const { return frames_.back().arcMm; }
    const std::vector<PathFrame>& frames() const { return frames_; }

    // Position and frame at arc length s, clamped to [0, lengthMm()]; the frame between two
    // points is the first one turned part-way (by the same smallest-rotation rule) toward the
    // second, so it stays orthonormal.
    glm::dvec3 positionAt(double arcMm) const;
    PathFrame frameAt(double arcMm) const;

    // The arc length of the curve point nearest to p, searching only within windowMm of
    // nearArcMm: a colon folds back on itself, and the nearest point of a different loop lies
    // behind the wall.
    double nearestArc(const glm::dvec3& p, double nearArcMm, double windowMm) const;

    // The camera at arc length s for travel in `direction` (header comment).
    Camera cameraAt(double arcMm, TravelDirection direction,
                    const CameraPathSettings& settings = {}) const;

  private:
    std::vector<PathFrame> frames_;
    size_t segmentAt(double arcMm) const;  // i with frames_[i].arcMm <= s <= frames_[i+1].arcMm
};

}  // namespace leapscope
