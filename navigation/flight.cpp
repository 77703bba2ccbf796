#include "navigation/flight.h"

#include <glm/geometric.hpp>

#include <algorithm>
#include <cmath>
#include <stdexcept>
#include <string>

namespace leapscope {

namespace {

constexpr double kPi = 3.14159265358979323846;
constexpr double kDegToRad = kPi / 180.0;
constexpr double kMaxSubStepS = 1.0 / 120.0;
// A stalled frame (a debugger, a page fault storm) must not teleport the camera.
constexpr double kMaxFrameS = 0.5;
// How far along the centreline the nearest point may have moved since the last sub-step; the
// camera moves far less than this in 1/120 s.
constexpr double kTrackWindowMm = 20.0;
// Engaging the autopilot searches this far along the centreline from the last known point.
constexpr double kEngageWindowMm = 200.0;

double axis(float v) { return std::isfinite(v) ? std::clamp(double(v), -1.0, 1.0) : 0.0; }

void checkSettings(const FlightSettings& s) {
    const auto check = [](double v, bool ok, const char* name) {
        if (!(std::isfinite(v) && ok)) {
            throw std::invalid_argument(std::string("flight settings: ") + name +
                                        " is out of range");
        }
    };
    check(s.speedMmPerS, s.speedMmPerS >= 0.0, "speedMmPerS");
    check(s.turnDegPerS, s.turnDegPerS >= 0.0, "turnDegPerS");
    check(s.rollDegPerS, s.rollDegPerS >= 0.0, "rollDegPerS");
    check(s.minWallDistanceMm, s.minWallDistanceMm >= 0.0, "minWallDistanceMm");
    check(s.wallInfluenceMm, s.wallInfluenceMm > 0.0, "wallInfluenceMm");
    check(s.wallPushMmPerS, s.wallPushMmPerS >= 0.0, "wallPushMmPerS");
    check(s.centerPullPerS, s.centerPullPerS >= 0.0, "centerPullPerS");
    check(s.autopilotPullPerS, s.autopilotPullPerS >= 0.0, "autopilotPullPerS");
    check(s.autopilotTurnDegPerS, s.autopilotTurnDegPerS > 0.0, "autopilotTurnDegPerS");
    check(s.lookAheadMm, s.lookAheadMm >= 0.0, "lookAheadMm");
    check(s.fovDeg, s.fovDeg > 0.0 && s.fovDeg < 180.0, "fovDeg");
}

glm::dquat pathOrientation(const CameraPath& path, double arc, TravelDirection direction,
                           const FlightSettings& s) {
    const Camera c = path.cameraAt(arc, direction, {s.lookAheadMm, s.fovDeg});
    return orientationFromAxes(c.lookAt - c.eye, c.up);
}

// Turns q toward target by at most maxAngle radians, along the shorter way.
glm::dquat turnToward(const glm::dquat& q, glm::dquat target, double maxAngle) {
    double c = glm::dot(q, target);
    if (c < 0.0) {
        target = -target;
        c = -c;
    }
    const double angle = 2.0 * std::acos(std::min(c, 1.0));
    if (angle <= maxAngle) return target;
    return glm::normalize(glm::slerp(q, target, maxAngle / angle));
}

}  // namespace

FlightController::FlightController(std::shared_ptr<const DistanceField> wall,
                                   std::vector<glm::dvec3> centerlineMm,
                                   const FlightSettings& settings)
    : wall_(std::move(wall)), path_(centerlineMm) {
    if (!wall_ || wall_->empty()) throw std::invalid_argument("flight: no distance field");
    const glm::dvec3 sp = wall_->grid.spacing;
    halfVoxelMm_ = 0.5 * std::max({sp.x, sp.y, sp.z});
    subStepMm_ = 0.25 * std::min({sp.x, sp.y, sp.z});
    setSettings(settings);
    placeOnCenterline(0.0);
}

void FlightController::setSettings(const FlightSettings& settings) {
    checkSettings(settings);
    settings_ = settings;
}

void FlightController::placeOnCenterline(double arcMm, TravelDirection direction) {
    arc_ = std::clamp(std::isfinite(arcMm) ? arcMm : 0.0, 0.0, path_.lengthMm());
    position_ = path_.positionAt(arc_);
    orientation_ = pathOrientation(path_, arc_, direction, settings_);
}

void FlightController::setPose(const glm::dvec3& positionMm, const glm::dquat& orientation) {
    position_ = positionMm;
    orientation_ = glm::normalize(orientation);
    arc_ = path_.nearestArc(position_, 0.0, path_.lengthMm());
}

bool FlightController::moveToLumenPoint(const glm::dvec3& pMm) {
    if (!insideLumen(pMm)) return false;
    // Up the gradient in quarter-voxel steps, for at most about 2 * minWallDistanceMm + 2 voxels
    // (the farthest the nearest point at the minimum distance can be in a lumen wide enough).
    const double need = settings_.minWallDistanceMm;
    const int maxSteps = int(std::ceil((2.0 * need + 8.0 * subStepMm_) / subStepMm_));
    glm::dvec3 p = pMm;
    for (int i = 0; i < maxSteps && wallDistanceMm(p) < need; ++i) {
        const glm::dvec3 g = wall_->gradient(p);
        if (!(glm::length(g) > 1e-12)) return false;  // a flat field: nowhere to climb
        p += glm::normalize(g) * subStepMm_;
        if (!insideLumen(p)) return false;
    }
    if (wallDistanceMm(p) < need) return false;
    setPose(p, orientation_);
    return true;
}

void FlightController::lookToward(const glm::dvec3& pMm) {
    const glm::dvec3 f = pMm - position_;
    if (!(glm::length(f) > 1e-9)) return;
    const glm::dvec3 fn = glm::normalize(f), oldUp = upOf(orientation_);
    // Looking straight up, the old view turns into -up (the head tilts back); straight down, +up.
    const bool alongUp = glm::length(glm::cross(fn, oldUp)) < 1e-6;
    const glm::dvec3 up = alongUp ? -glm::dot(fn, oldUp) * forwardOf(orientation_) : oldUp;
    setPose(position_, orientationFromAxes(fn, up));
}

double FlightController::wallDistanceMm(const glm::dvec3& p) const {
    return wall_->sample(p) - halfVoxelMm_;
}

bool FlightController::insideLumen(const glm::dvec3& p) const {
    glm::i64vec3 v;
    return wall_->nearestVoxel(p, v) && wall_->at(v.x, v.y, v.z) > 0.0f;
}

Camera FlightController::camera() const {
    Camera c;
    c.projection = Projection::Perspective;
    c.eye = position_;
    c.lookAt = position_ + 10.0 * forwardOf(orientation_);
    c.up = upOf(orientation_);
    c.fovYDeg = settings_.fovDeg;
    return c;
}

void FlightController::update(const FlightInput& input, double dt) {
    if (!(std::isfinite(dt) && dt >= 0.0)) {
        throw std::invalid_argument("flight: dt must be finite and >= 0");
    }
    if (dt == 0.0) return;
    dt = std::min(dt, kMaxFrameS);
    if (input.autopilot && !autopilotWasOn_) {
        arc_ = path_.nearestArc(position_, arc_, kEngageWindowMm);
    }
    autopilotWasOn_ = input.autopilot;
    const int n = std::max(1, int(std::ceil(dt / kMaxSubStepS - 1e-9)));
    const double h = dt / n;
    for (int i = 0; i < n; ++i) {
        if (input.autopilot) {
            stepAutopilot(input, h);
        } else {
            stepManual(input, h);
        }
    }
}

void FlightController::stepManual(const FlightInput& in, double h) {
    const double scale =
        std::isfinite(in.speedScale) ? std::clamp(double(in.speedScale), 0.0, 100.0) : 1.0;
    // Turn in the camera's own axes: yaw about its up, pitch about its right, roll about -z.
    const double turn = settings_.turnDegPerS * kDegToRad * h;
    const glm::dquat yaw = glm::angleAxis(axis(in.yaw) * turn, glm::dvec3(0, 1, 0));
    const glm::dquat pitch = glm::angleAxis(axis(in.pitch) * turn, glm::dvec3(1, 0, 0));
    const glm::dquat roll =
        glm::angleAxis(axis(in.roll) * settings_.rollDegPerS * kDegToRad * h, glm::dvec3(0, 0, -1));
    orientation_ = glm::normalize(orientation_ * yaw * pitch * roll);

    const glm::dvec3 f = forwardOf(orientation_), u = upOf(orientation_);
    const glm::dvec3 r = glm::cross(f, u);
    glm::dvec3 v = (f * axis(in.forward) + r * axis(in.strafe) + u * axis(in.lift)) *
                   (settings_.speedMmPerS * scale);

    // The potential field, at full strength at the minimum distance and zero past the
    // influence zone.
    const double d = wallDistanceMm(position_);
    const double w = std::clamp(
        (settings_.minWallDistanceMm + settings_.wallInfluenceMm - d) / settings_.wallInfluenceMm,
        0.0, 1.0);
    if (w > 0.0) {
        const glm::dvec3 g = wall_->gradient(position_);
        if (glm::length(g) > 1e-12) v += glm::normalize(g) * (settings_.wallPushMmPerS * w);
        v += (path_.positionAt(arc_) - position_) * (settings_.centerPullPerS * w);
    }
    move(v * h);
    arc_ = path_.nearestArc(position_, arc_, kTrackWindowMm);
}

void FlightController::stepAutopilot(const FlightInput& in, double h) {
    const double scale =
        std::isfinite(in.speedScale) ? std::clamp(double(in.speedScale), 0.0, 100.0) : 1.0;
    const TravelDirection direction =
        in.reverse ? TravelDirection::Backward : TravelDirection::Forward;
    const double sign = in.reverse ? -1.0 : 1.0;

    // The camera's offset from its centreline point decays while the point moves on; it is cut
    // back further wherever it would bring the camera too close to the wall.
    glm::dvec3 offset = position_ - path_.positionAt(arc_);
    arc_ = std::clamp(arc_ + sign * settings_.speedMmPerS * scale * h, 0.0, path_.lengthMm());
    offset *= std::exp(-settings_.autopilotPullPerS * h);
    const glm::dvec3 c = path_.positionAt(arc_);
    const double need = std::min(settings_.minWallDistanceMm, wallDistanceMm(c));
    glm::dvec3 p = c + offset;
    for (int i = 0; i < 30 && !(insideLumen(p) && wallDistanceMm(p) >= need); ++i) {
        offset *= 0.5;
        p = c + offset;
    }
    position_ = insideLumen(p) && wallDistanceMm(p) >= need ? p : c;

    const double maxTurn = settings_.autopilotTurnDegPerS * kDegToRad * h;
    orientation_ =
        turnToward(orientation_, pathOrientation(path_, arc_, direction, settings_), maxTurn);
}

bool FlightController::allowed(const glm::dvec3& from, const glm::dvec3& to) const {
    return insideLumen(to) &&
           wallDistanceMm(to) >= std::min(settings_.minWallDistanceMm, wallDistanceMm(from));
}

double FlightController::move(const glm::dvec3& delta) {
    const double len = glm::length(delta);
    if (!(len > 0.0)) return 0.0;
    const int n = int(std::ceil(len / subStepMm_));
    const glm::dvec3 step = delta / double(n);
    double moved = 0.0;
    for (int i = 0; i < n; ++i) {
        glm::dvec3 s = step;
        if (!allowed(position_, position_ + s)) {
            // Slide: drop the part of the step that goes toward the wall, then shorten.
            const glm::dvec3 g = wall_->gradient(position_);
            if (glm::length(g) > 1e-12) {
                const glm::dvec3 nrm = glm::normalize(g);
                s -= std::min(0.0, glm::dot(s, nrm)) * nrm;
            }
            for (int tries = 0; tries < 6 && !allowed(position_, position_ + s); ++tries) {
                s *= 0.5;
            }
            if (!allowed(position_, position_ + s)) break;
        }
        position_ += s;
        moved += glm::length(s);
    }
    return moved;
}

}  // namespace leapscope
