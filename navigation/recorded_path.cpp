#include "navigation/recorded_path.h"

#include "navigation/camera_path.h"
#include "renderer/util/atomic_file.h"
#include "renderer/util/catmull_rom.h"
#include "renderer/util/json_reader.h"

#include <glm/geometric.hpp>

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <optional>
#include <stdexcept>
#include <string>

namespace leapscope {

namespace {

// A quaternion this close to unit length is taken as a rounded unit quaternion.
constexpr double kUnitTolerance = 1e-3;

// Bounds that keep interpolation's differences and products finite: 30 years, 1000 km.
constexpr double kMaxPathSeconds = 1e9;
constexpr double kMaxPathMm = 1e9;

std::string poseKey(size_t i, const std::string& key) {
    return "poses[" + std::to_string(i) + "]." + key;
}

}  // namespace

// The validation shared by the readers, the writers and appendPose.
std::optional<PoseProblem> checkPose(const PathPose& p, const PathPose* previous) {
    if (!(std::abs(p.t) <= kMaxPathSeconds)) {
        return PoseProblem{"t", "must be a number within +-1e9 s"};
    }
    if (previous && !(p.t > previous->t)) return PoseProblem{"t", "times must increase"};
    for (int a = 0; a < 3; ++a) {
        if (!(std::abs(p.position[a]) <= kMaxPathMm)) {
            return PoseProblem{"position", "must be numbers within +-1e9 mm"};
        }
    }
    const glm::dquat& q = p.orientation;
    if (!(std::isfinite(q.w) && std::isfinite(q.x) && std::isfinite(q.y) && std::isfinite(q.z))) {
        return PoseProblem{"orientation", "must be finite"};
    }
    const double norm = std::sqrt(q.w * q.w + q.x * q.x + q.y * q.y + q.z * q.z);
    if (!(std::abs(norm - 1.0) <= kUnitTolerance)) {
        return PoseProblem{"orientation",
                           "must be a unit quaternion (its norm is " + std::to_string(norm) + ")"};
    }
    if (!(p.fovDeg > 0.0 && p.fovDeg < 180.0)) return PoseProblem{"fov_deg", "must be in (0, 180)"};
    return std::nullopt;
}

PathPose readPoseJson(const JsonValue& j, bool withTime) {
    if (withTime) {
        j.expectKeys({"t", "position", "orientation", "fov_deg"});
    } else {
        j.expectKeys({"position", "orientation", "fov_deg"});
    }
    PathPose p;
    p.t = withTime ? j["t"].number() : 0.0;
    p.position = j["position"].vec3();
    double q[4];
    j["orientation"].numbers(q, 4);
    p.orientation = glm::dquat(q[0], q[1], q[2], q[3]);
    p.fovDeg = j["fov_deg"].number();
    if (const auto problem = checkPose(p)) j[problem->key.c_str()].fail(problem->message);
    p.orientation = glm::normalize(p.orientation);
    return p;
}

std::string poseJsonText(const PathPose& p, bool withTime) {
    const glm::dquat& q = p.orientation;
    return std::string("{") + (withTime ? "\"t\": " + jsonNumber(p.t) + ", " : "") +
           "\"position\": [" + jsonNumber(p.position.x) + ", " + jsonNumber(p.position.y) + ", " +
           jsonNumber(p.position.z) + "], \"orientation\": [" + jsonNumber(q.w) + ", " +
           jsonNumber(q.x) + ", " + jsonNumber(q.y) + ", " + jsonNumber(q.z) +
           "], \"fov_deg\": " + jsonNumber(p.fovDeg) + "}";
}

PathPose poseFromCamera(double t, const Camera& camera) {
    const glm::dvec3 view = camera.lookAt - camera.eye;
    if (!(glm::length(view) > 0.0) || !(glm::length(glm::cross(glm::normalize(view), camera.up)) >
                                        1e-9 * glm::length(camera.up))) {
        throw std::invalid_argument(
            "poseFromCamera: degenerate camera (look_at == eye or up "
            "parallel to the view)");
    }
    PathPose p;
    p.t = t;
    p.position = camera.eye;
    p.orientation = orientationFromAxes(view, camera.up);
    p.fovDeg = camera.fovYDeg;
    return p;
}

namespace {

// The point `ahead` mm along the polyline from vertex k (its last vertex when it is shorter).
glm::dvec3 pointAhead(const std::vector<PathPose>& poses, size_t k, double ahead) {
    for (size_t i = k; i + 1 < poses.size(); ++i) {
        const glm::dvec3 a = poses[i].position, b = poses[i + 1].position;
        const double len = glm::length(b - a);
        if (len >= ahead) return a + (b - a) * (ahead / len);
        ahead -= len;
    }
    return poses.back().position;
}

}  // namespace

RecordedPath reversedPath(const RecordedPath& path, double lookAheadMm) {
    RecordedPath r;
    if (path.poses.empty()) return r;
    const double t0 = path.poses.front().t, t1 = path.poses.back().t;
    for (auto it = path.poses.rbegin(); it != path.poses.rend(); ++it) {
        PathPose p = *it;
        p.t = t0 + (t1 - it->t);
        r.poses.push_back(p);
    }
    const glm::dquat halfTurn = glm::angleAxis(M_PI, glm::dvec3(0.0, 1.0, 0.0));  // camera's up
    for (size_t k = 0; k < r.poses.size(); ++k) {
        PathPose& p = r.poses[k];
        const glm::dvec3 view = pointAhead(r.poses, k, lookAheadMm) - p.position;
        const glm::dvec3 up = upOf(p.orientation);
        const bool aimed =
            glm::length(view) > 1e-6 && glm::length(glm::cross(glm::normalize(view), up)) > 1e-6;
        p.orientation =
            aimed ? orientationFromAxes(view, up) : glm::normalize(p.orientation * halfTurn);
    }
    return r;
}

Camera cameraFromPose(const PathPose& pose) {
    Camera c;
    c.projection = Projection::Perspective;
    c.eye = pose.position;
    c.lookAt = pose.position + 10.0 * forwardOf(pose.orientation);
    c.up = upOf(pose.orientation);
    c.fovYDeg = pose.fovDeg;
    return c;
}

void appendPose(RecordedPath& path, const PathPose& pose) {
    const std::optional<PoseProblem> problem =
        checkPose(pose, path.poses.empty() ? nullptr : &path.poses.back());
    if (problem)
        throw std::invalid_argument("appendPose: " + problem->key + ": " + problem->message);
    path.poses.push_back(pose);
    path.poses.back().orientation = glm::normalize(pose.orientation);
}

PathPose samplePath(const RecordedPath& path, double t, PathInterpolation interpolation) {
    const std::vector<PathPose>& k = path.poses;
    if (k.empty()) throw std::invalid_argument("samplePath: the path has no poses");
    if (!std::isfinite(t)) throw std::invalid_argument("samplePath: t must be finite");
    if (t <= k.front().t) return k.front();
    if (t >= k.back().t) return k.back();
    const size_t i = size_t(std::upper_bound(k.begin(), k.end(), t,
                                             [](double a, const PathPose& p) { return a < p.t; }) -
                            k.begin()) -
                     1;
    const PathPose &a = k[i], &b = k[i + 1];
    if (t == a.t) return a;  // exactly the key, without the spline's roundings
    const double u = (t - a.t) / (b.t - a.t);
    PathPose out;
    out.t = t;
    if (interpolation == PathInterpolation::Linear) {
        out.position = a.position + u * (b.position - a.position);
    } else {
        // A missing neighbour at either end is extrapolated along the end chord, so a path
        // of two poses plays back at constant velocity.
        const PathPose* before = i > 0 ? &k[i - 1] : nullptr;
        const PathPose* after = i + 2 < k.size() ? &k[i + 2] : nullptr;
        const glm::dvec3 p0 = before ? before->position : 2.0 * a.position - b.position;
        const double t0 = before ? before->t : 2.0 * a.t - b.t;
        const glm::dvec3 p3 = after ? after->position : 2.0 * b.position - a.position;
        const double t3 = after ? after->t : 2.0 * b.t - a.t;
        out.position = catmullRom(p0, a.position, b.position, p3, t0, a.t, b.t, t3, t);
    }
    glm::dquat qb = b.orientation;
    if (glm::dot(a.orientation, qb) < 0.0) qb = -qb;  // the shorter arc
    out.orientation = glm::normalize(glm::slerp(a.orientation, qb, u));
    out.fovDeg = a.fovDeg + u * (b.fovDeg - a.fovDeg);
    return out;
}

void writeRecordedPath(const RecordedPath& path, const std::filesystem::path& file) {
    if (path.poses.empty()) throw FileError(file, "poses: a path needs at least one pose");
    std::string text = "{\n  \"format\": \"leapscope-path\",\n  \"version\": " +
                       std::to_string(kRecordedPathVersion) + ",\n  \"poses\": [\n";
    for (size_t i = 0; i < path.poses.size(); ++i) {
        const PathPose& p = path.poses[i];
        if (const auto problem = checkPose(p, i > 0 ? &path.poses[i - 1] : nullptr)) {
            throw FileError(file, poseKey(i, problem->key) + ": cannot write: " + problem->message);
        }
        text += "    " + poseJsonText(p, true) + (i + 1 < path.poses.size() ? ",\n" : "\n");
    }
    text += "  ]\n}\n";
    writeFileAtomic(file, text);
}

RecordedPath readRecordedPath(const std::filesystem::path& file) {
    const JsonFile json(file);
    const JsonValue root = json.root();
    root.expectKeys({"format", "version", "poses"});
    expectFormat(root, "leapscope-path", kRecordedPathVersion);
    const JsonValue poses = root["poses"];
    if (poses.size() == 0) poses.fail("a path needs at least one pose");

    RecordedPath path;
    path.poses.reserve(poses.size());
    for (size_t i = 0; i < poses.size(); ++i) {
        const PathPose p = readPoseJson(poses[i], true);
        if (i > 0 && !(p.t > path.poses[i - 1].t)) poses[i]["t"].fail("times must increase");
        path.poses.push_back(p);
    }
    return path;
}

}  // namespace leapscope
