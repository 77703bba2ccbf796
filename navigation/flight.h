// A flight controller for the camera inside the colon, independent of any window: the app maps
// keys, mouse or gamepad to a FlightInput and calls update() once per frame.
//
// Modes. Manual flight moves and turns the camera in its own frame, anywhere in the lumen.
// The autopilot follows the centreline at the set speed, toward its last point or, with
// `reverse`, toward its first, looking ahead along it (CameraPath); switching it on starts from
// the nearest centreline point and draws the camera onto the line smoothly.
//
// Collision avoidance, after the potential-field navigation of Hong et al. ("Virtual voyage",
// SIGGRAPH 1997) that the paper's Vikon system uses. Closer than minWallDistanceMm +
// wallInfluenceMm to the wall, two forces join the pilot's: a push along the gradient of the
// distance field (away from the nearest wall) and a pull toward the nearest centreline point,
// both growing linearly to full strength at the minimum distance. Under them a hard rule: a
// move is taken in sub-steps of at most a quarter voxel, and a sub-step that would end closer to
// the wall than min(minWallDistanceMm, the current distance) slides along the wall or is cut
// short. So, starting in the lumen at or beyond the minimum distance, the camera never comes
// closer than the minimum (and never leaves the lumen), whatever the input.
//
// Wall distance. The field (Lumen::distance) counts to the centres of wall voxels, and the wall
// surface lies between them and the last lumen voxels, so wallDistanceMm() subtracts half the
// largest spacing: exact for a wall facing an axis of that spacing, an estimate otherwise (on a
// wall at 45 degrees to the grid the surface can be up to about 0.4 voxel nearer still).
//
// Where the lumen is narrower than twice the minimum the autopilot keeps to the centreline,
// the best that can be done there; manual flight cannot enter such a narrowing.
#pragma once

#include "navigation/camera_path.h"
#include "navigation/distance_field.h"
#include "renderer/camera.h"

#include <glm/gtc/quaternion.hpp>
#include <glm/vec3.hpp>

#include <memory>
#include <vector>

namespace leapscope {

// One frame's controls. Axes are in [-1, 1] (clamped; non-finite values count as 0):
// forward/strafe/lift move along the camera's view, right and up; yaw > 0 turns left, pitch > 0
// looks up, roll > 0 tilts the camera's up toward its right (right-handed about the view).
// speedScale (>= 0, clamped to [0, 100]) multiplies the speed in both modes.
struct FlightInput {
    float forward = 0, strafe = 0, lift = 0, yaw = 0, pitch = 0, roll = 0;
    float speedScale = 1;
    bool autopilot = false;
    bool reverse = false;  // autopilot: travel toward the centreline's first point
};

struct FlightSettings {
    double speedMmPerS = 10.0;  // manual at full input, and the autopilot's speed
    double turnDegPerS = 60.0;  // yaw and pitch at full input
    double rollDegPerS = 60.0;
    double minWallDistanceMm = 2.0;      // the hard limit (header comment)
    double wallInfluenceMm = 5.0;        // the potential field acts within min + this of the wall
    double wallPushMmPerS = 20.0;        // push speed at the minimum distance
    double centerPullPerS = 1.0;         // pull rate toward the centreline at the minimum distance
    double autopilotPullPerS = 2.0;      // how fast the autopilot draws the camera onto the line
    double autopilotTurnDegPerS = 90.0;  // the autopilot turns the view at most this fast
    double lookAheadMm = 20.0;           // the autopilot looks at the centreline this far ahead
    double fovDeg = 70.0;
};

class FlightController {
  public:
    // `wall` is the lumen's distance field (Lumen::distance); `centerlineMm` the path the
    // autopilot follows (at least 2 distinct points). The camera starts at the centreline's
    // first point looking along it. Throws std::invalid_argument for an empty field, a bad
    // centreline or bad settings.
    FlightController(std::shared_ptr<const DistanceField> wall,
                     std::vector<glm::dvec3> centerlineMm, const FlightSettings& settings = {});

    // Advances by dtSeconds (finite, >= 0; 0 changes nothing; otherwise std::invalid_argument).
    // Long frames are split into sub-steps of at most 1/120 s, so the result hardly depends on
    // the frame rate.
    void update(const FlightInput& input, double dtSeconds);

    Camera camera() const;

    // Puts the camera on the centreline at arc length s (clamped), looking along it.
    void placeOnCenterline(double arcMm, TravelDirection direction = TravelDirection::Forward);
    // Puts the camera anywhere (for tools and tests); nothing is checked.
    void setPose(const glm::dvec3& positionMm, const glm::dquat& orientation);
    // Moves the camera to a point of the lumen (a click in a slice), keeping its orientation,
    // under the hard rule: a point closer to the wall than minWallDistanceMm is pushed up the
    // distance field's gradient until it is that far. False, and the camera stays, when p is not
    // in the lumen or no point at the minimum distance is found within a few millimetres (a
    // lumen narrower than twice the minimum).
    bool moveToLumenPoint(const glm::dvec3& pMm);
    // Turns the camera to look at p, its up kept as near the old up as possible. Nothing changes
    // when p is the camera's position; looking straight along the old up (or down), the old view
    // direction turns into -up (or +up), as a head tilts back (or forward).
    void lookToward(const glm::dvec3& pMm);

    const FlightSettings& settings() const { return settings_; }
    void setSettings(const FlightSettings& settings);  // validated like the constructor's

    glm::dvec3 position() const { return position_; }
    glm::dquat orientation() const { return orientation_; }  // camera_path.h convention
    double arcMm() const { return arc_; }  // the nearest centreline point's arc length
    const CameraPath& path() const { return path_; }
    bool autopilotEngaged() const { return autopilotWasOn_; }

    // Distance from p (or the camera) to the wall surface in mm (header comment); negative
    // outside the lumen.
    double wallDistanceMm(const glm::dvec3& pMm) const;
    double wallDistanceMm() const { return wallDistanceMm(position_); }
    // True when p's nearest voxel is a lumen voxel.
    bool insideLumen(const glm::dvec3& pMm) const;

  private:
    void stepManual(const FlightInput& in, double h);
    void stepAutopilot(const FlightInput& in, double h);
    // Moves the camera by `delta` under the hard rule; returns the distance moved.
    double move(const glm::dvec3& delta);
    bool allowed(const glm::dvec3& from, const glm::dvec3& to) const;

    std::shared_ptr<const DistanceField> wall_;
    CameraPath path_;
    FlightSettings settings_;
    double halfVoxelMm_ = 0.0, subStepMm_ = 0.0;
    glm::dvec3 position_{0.0};
    glm::dquat orientation_{1.0, 0.0, 0.0, 0.0};
    double arc_ = 0.0;
    bool autopilotWasOn_ = false;
};

}  // namespace leapscope
