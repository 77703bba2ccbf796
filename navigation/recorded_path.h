// A recorded flight: camera poses at increasing times, saved as versioned JSON and played back
// with interpolation.
//
//   {"format": "leapscope-path", "version": 1,
//    "poses": [{"t": 0.0, "position": [x, y, z], "orientation": [w, x, y, z], "fov_deg": 70},
//              ...]}
//
// t in seconds, position in world mm, orientation a unit quaternion mapping camera axes to world
// axes (camera_path.h: +x right, +y up, -z the view direction), fov_deg the vertical field of
// view. Poses: at least one, times finite and strictly increasing.
//
// Playback. Between two poses the position follows a Catmull-Rom spline parameterised by time
// (Barry-Goldman form with the poses' times as knots: it passes through every pose and moves at
// constant velocity where the poses do), the orientation the shorter slerp arc, the field of
// view linearly. Before the first pose and after the last the path holds still.
#pragma once

#include "renderer/camera.h"
#include "renderer/util/file_error.h"
#include "renderer/util/json_reader.h"

#include <glm/gtc/quaternion.hpp>
#include <glm/vec3.hpp>

#include <filesystem>
#include <optional>
#include <string>
#include <vector>

namespace leapscope {

constexpr int kRecordedPathVersion = 1;

struct PathPose {
    double t = 0.0;  // s
    glm::dvec3 position{0.0};
    glm::dquat orientation{1.0, 0.0, 0.0, 0.0};  // w, x, y, z
    double fovDeg = 70.0;
};

struct RecordedPath {
    std::vector<PathPose> poses;
    double durationSeconds() const {
        return poses.empty() ? 0.0 : poses.back().t - poses.front().t;
    }
};

enum class PathInterpolation { CatmullRom, Linear };

// Pose <-> perspective camera. The camera's up need only not be parallel to its view (it is
// made orthogonal, as CameraFrame does); fromCamera throws std::invalid_argument otherwise.
// toCamera looks at the point 10 mm ahead.
PathPose poseFromCamera(double t, const Camera& camera);
Camera cameraFromPose(const PathPose& pose);

// Appends a pose; its time must exceed the last pose's and every value must be valid as for a
// file (std::invalid_argument otherwise). The orientation is normalised.
void appendPose(RecordedPath& path, const PathPose& pose);

// The pose at time t (header comment). Throws std::invalid_argument for an empty path or a
// non-finite t.
PathPose samplePath(const RecordedPath& path, double t,
                    PathInterpolation interpolation = PathInterpolation::CatmullRom);

// The retrograde flight of `path`: the same positions in the opposite order and time (starting
// at the first pose's time), each camera looking at the point lookAheadMm ahead along the
// reversed path (as the default flight looks ahead along the centreline; in a bend a half turn of
// the old view would look at the outer wall), its up as near the old one as possible. At the
// end of the path, and where the view would be along the old up, the old view turned half round.
RecordedPath reversedPath(const RecordedPath& path, double lookAheadMm = 20.0);

// One pose as the files hold it, for every file that keeps camera poses (recorded paths here,
// the findings' views in app/findings.h), so that all of them spell and check a pose alike.
// withTime: the object has "t" (a path's pose); without, its keys are position, orientation and
// fov_deg, and t is 0.
//
// checkPose: what is wrong with a pose (its key, e.g. "orientation", and the problem), or
// nothing; `previous`, when given, is the pose before it in a path (times must increase).
// readPoseJson: the pose in `v`, every value checked (FileError with the key path), the
// orientation normalised. poseJsonText: the object on one line, numbers by jsonNumber; it does
// not check (writers call checkPose first).
struct PoseProblem {
    std::string key, message;
};
std::optional<PoseProblem> checkPose(const PathPose& pose, const PathPose* previous = nullptr);
PathPose readPoseJson(const JsonValue& v, bool withTime);
std::string poseJsonText(const PathPose& pose, bool withTime);

// Writing validates like reading, so a written file always reads back; it is atomic
// (temporary file, then rename). Reading (renderer/util/json_reader.h) checks every value: the
// format string, a known version, keys (no unknown key, none given twice), finite numbers,
// increasing times, unit quaternions (norm within 1e-3 of 1, then normalised), fov_deg in
// (0, 180). Both throw FileError naming the file and the problem, e.g.
// "path.json: poses[3].t: times must increase".
void writeRecordedPath(const RecordedPath& path, const std::filesystem::path& file);
RecordedPath readRecordedPath(const std::filesystem::path& file);

}  // namespace leapscope
