// Compiled only into binaries that link leapscope_navigation, which defines this macro.

#include "datasets/synthetic.h"
#include "navigation/camera_path.h"
#include "navigation/default_path.h"
#include "navigation/recorded_path.h"

#include <glm/geometric.hpp>
#include <glm/vec4.hpp>
#include <gtest/gtest.h>

#include <unistd.h>

#include <cmath>
#include <filesystem>
#include <fstream>
#include <string>
#include <vector>

namespace leapscope {
namespace {

namespace fs = std::filesystem;
constexpr double kPi = 3.14159265358979323846;

class NavigationRecordedPath : public ::testing::Test {
  protected:
    void SetUp() override {
        dir_ = fs::temp_directory_path() /
               ("leapscope_nav_path_" + std::to_string(::getpid()) + "_" +
                ::testing::UnitTest::GetInstance()->current_test_info()->name());
        fs::create_directories(dir_);
    }
    void TearDown() override { fs::remove_all(dir_); }

    fs::path write(const std::string& text) {
        const fs::path p = dir_ / "path.json";
        std::ofstream(p) << text;
        return p;
    }
    // A valid file with `poses` as its pose list (JSON text).
    static std::string file(const std::string& poses, const std::string& head =
                                                          "\"format\": \"leapscope-path\", "
                                                          "\"version\": 1") {
        return "{" + head + ", \"poses\": [" + poses + "]}";
    }
    static std::string pose(const std::string& t, const std::string& position = "[0, 0, 0]",
                            const std::string& orientation = "[1, 0, 0, 0]",
                            const std::string& fov = "70") {
        return "{\"t\": " + t + ", \"position\": " + position +
               ", \"orientation\": " + orientation + ", \"fov_deg\": " + fov + "}";
    }
    // Rejected with a message that names the file and contains `what`.
    void expectRejected(const std::string& text, const std::string& what) {
        const fs::path p = write(text);
        try {
            readRecordedPath(p);
            ADD_FAILURE() << "accepted: " << text;
        } catch (const FileError& e) {
            const std::string m = e.what();
            EXPECT_EQ(m.rfind(p.string() + ": ", 0), 0u) << m;
            EXPECT_NE(m.find(what), std::string::npos) << "wanted \"" << what << "\" in: " << m;
        }
    }

    fs::path dir_;
};

PathPose makePose(double t, glm::dvec3 p, glm::dquat q, double fov = 70.0) {
    PathPose pose;
    pose.t = t;
    pose.position = p;
    pose.orientation = glm::normalize(q);
    pose.fovDeg = fov;
    return pose;
}

TEST_F(NavigationRecordedPath, RoundTripKeepsEveryValue) {
    SplitMix64 rng(99);
    RecordedPath path;
    double t = -1.0;
    for (int i = 0; i < 25; ++i) {
        t += rng.uniform(0.01, 1.0);
        const glm::dquat q(rng.uniform(-1, 1), rng.uniform(-1, 1), rng.uniform(-1, 1),
                           rng.uniform(-1, 1));
        appendPose(path, makePose(t, {rng.uniform(-500, 500), rng.uniform(-500, 500), 1.0 / 3.0}, q,
                                  rng.uniform(10, 120)));
    }
    const fs::path p = dir_ / "flight.json";
    writeRecordedPath(path, p);
    const RecordedPath back = readRecordedPath(p);
    ASSERT_EQ(back.poses.size(), path.poses.size());
    for (size_t i = 0; i < path.poses.size(); ++i) {
        const PathPose &a = path.poses[i], &b = back.poses[i];
        // Numbers are written in their shortest exact form; only the renormalisation on
        // reading may move a quaternion's last bit.
        EXPECT_EQ(a.t, b.t);
        EXPECT_EQ(a.position, b.position);
        EXPECT_EQ(a.fovDeg, b.fovDeg);
        EXPECT_NEAR(glm::length(glm::dvec4(
                        a.orientation.w - b.orientation.w, a.orientation.x - b.orientation.x,
                        a.orientation.y - b.orientation.y, a.orientation.z - b.orientation.z)),
                    0.0, 1e-15);
    }
    EXPECT_EQ(std::distance(fs::directory_iterator(dir_), fs::directory_iterator()), 1);
}

TEST_F(NavigationRecordedPath, PlaybackPassesThroughEveryKey) {
    RecordedPath path;
    appendPose(path, makePose(0.0, {0, 0, 0}, {1, 0, 0, 0}, 60));
    appendPose(path, makePose(0.7, {3, 1, 0}, glm::angleAxis(0.4, glm::dvec3(0, 0, 1)), 65));
    appendPose(path, makePose(1.1, {5, 4, 2}, glm::angleAxis(0.9, glm::dvec3(0, 1, 0)), 80));
    appendPose(path, makePose(2.5, {9, 4, 7}, glm::angleAxis(1.3, glm::dvec3(1, 0, 0)), 70));
    for (const PathPose& key : path.poses) {
        for (PathInterpolation mode : {PathInterpolation::CatmullRom, PathInterpolation::Linear}) {
            const PathPose s = samplePath(path, key.t, mode);
            EXPECT_EQ(s.position, key.position);
            EXPECT_EQ(s.orientation, key.orientation);
            EXPECT_EQ(s.fovDeg, key.fovDeg);
        }
    }
    // Held before the first pose and after the last.
    EXPECT_EQ(samplePath(path, -5.0).position, path.poses.front().position);
    EXPECT_EQ(samplePath(path, 9.0).position, path.poses.back().position);
    // Linear between keys: a third of the way, exactly as far (to rounding).
    const PathPose l = samplePath(path, 0.7 + 0.4 / 3.0, PathInterpolation::Linear);
    EXPECT_NEAR(glm::length(l.position - glm::dvec3(3.0 + 2.0 / 3.0, 2.0, 2.0 / 3.0)), 0.0, 1e-12);
    EXPECT_NEAR(l.fovDeg, 65.0 + 15.0 / 3.0, 1e-12);
    EXPECT_THROW(samplePath(RecordedPath(), 0.0), std::invalid_argument);
}

TEST_F(NavigationRecordedPath, CatmullRomKeepsConstantVelocityAndRoundsCurves) {
    // Uneven key times along a line at 4 mm/s: the time-knotted spline moves at 4 mm/s too.
    RecordedPath line;
    for (double t : {0.0, 0.3, 1.5, 1.7, 3.0}) {
        appendPose(line, makePose(t, glm::dvec3(4.0 * t, 1.0, -2.0), {1, 0, 0, 0}));
    }
    for (double t = 0.0; t <= 3.0; t += 0.05) {
        EXPECT_NEAR(samplePath(line, t).position.x, 4.0 * t, 1e-12) << "t " << t;
    }
    // Keys every 30 degrees on a circle of 10 mm: between keys the spline stays within 0.5%
    // of the radius where the chord cuts 3.4% inside.
    RecordedPath circle;
    for (int i = 0; i <= 12; ++i) {
        const double a = kPi * i / 6.0;
        appendPose(circle, makePose(i, {10 * std::cos(a), 10 * std::sin(a), 0}, {1, 0, 0, 0}));
    }
    for (double t = 1.0; t <= 11.0; t += 0.125) {
        const glm::dvec3 s = samplePath(circle, t).position;
        EXPECT_NEAR(glm::length(s), 10.0, 0.05) << "t " << t;
    }
}

TEST_F(NavigationRecordedPath, SlerpTakesTheShorterArc) {
    // The second key is the same rotation written with the opposite sign.
    RecordedPath path;
    appendPose(path, makePose(0.0, {0, 0, 0}, {1, 0, 0, 0}));
    const glm::dquat q = glm::angleAxis(40.0 * kPi / 180.0, glm::dvec3(0, 1, 0));
    appendPose(path, makePose(1.0, {0, 0, 0}, -q));
    const PathPose mid = samplePath(path, 0.5);
    // Halfway is 20 degrees about y, not 160 degrees the other way round.
    const glm::dvec3 f = forwardOf(mid.orientation);
    EXPECT_NEAR(std::acos(glm::dot(f, glm::dvec3(0, 0, -1))), 20.0 * kPi / 180.0, 1e-12);
    EXPECT_NEAR(glm::length(mid.orientation), 1.0, 1e-15);
}

TEST_F(NavigationRecordedPath, CameraAndPoseConvertBothWays) {
    Camera c;
    c.eye = {1, 2, 3};
    c.lookAt = {4, 6, 3};
    c.up = {0.3, 0.1, 2.0};  // not orthogonal to the view: made so, as CameraFrame does
    c.fovYDeg = 55.0;
    const PathPose p = poseFromCamera(1.5, c);
    const Camera back = cameraFromPose(p);
    const CameraFrame a(c, 16, 16), b(back, 16, 16);
    EXPECT_NEAR(glm::length(a.forward() - b.forward()), 0.0, 1e-12);
    EXPECT_NEAR(glm::length(a.up() - b.up()), 0.0, 1e-12);
    EXPECT_EQ(back.eye, c.eye);
    EXPECT_EQ(back.fovYDeg, 55.0);
    c.up = c.lookAt - c.eye;
    EXPECT_THROW(poseFromCamera(0.0, c), std::invalid_argument);
}

// The retrograde flight: the positions flown back, each camera looking 20 mm ahead along the
// way back; a straight path reversed twice looks as it did.
TEST_F(NavigationRecordedPath, ReversedFliesTheSamePositionsBackLookingAhead) {
    RecordedPath path;
    for (int i = 0; i < 12; ++i) {  // a quarter circle of radius 40 mm, 5 mm apart
        const double a = i * 5.0 / 40.0;
        Camera c;
        c.eye = {40.0 * std::cos(a), 40.0 * std::sin(a), 2.0};
        c.lookAt = c.eye + glm::dvec3(-std::sin(a), std::cos(a), 0.0);
        c.up = {0.0, 0.0, 1.0};
        appendPose(path, poseFromCamera(2.0 + 0.5 * i, c));
    }
    const RecordedPath back = reversedPath(path);
    ASSERT_EQ(back.poses.size(), path.poses.size());
    EXPECT_EQ(back.poses.front().t, 2.0);
    EXPECT_EQ(back.durationSeconds(), path.durationSeconds());
    const size_t n = path.poses.size();
    for (size_t k = 0; k < n; ++k) {
        const PathPose& b = back.poses[k];
        EXPECT_EQ(b.position, path.poses[n - 1 - k].position);
        EXPECT_NEAR(glm::length(upOf(b.orientation) - glm::dvec3(0, 0, 1)), 0.0, 1e-9);
        if (k + 4 < n) {  // 20 mm ahead is (a hair past) the pose four steps on
            const glm::dvec3 want = glm::normalize(back.poses[k + 4].position - b.position);
            EXPECT_NEAR(glm::length(forwardOf(b.orientation) - want), 0.0, 1e-3) << k;  // 4 chords: 19.99 mm
        }
    }
    // The last pose has nothing ahead: the old view turned half round.
    EXPECT_NEAR(glm::length(forwardOf(back.poses.back().orientation) +
                            forwardOf(path.poses.front().orientation)),
                0.0, 1e-9);

    RecordedPath line;
    for (int i = 0; i < 10; ++i) {
        Camera c;
        c.eye = {3.0 * i, 1.0, 2.0};
        c.lookAt = c.eye + glm::dvec3(1.0, 0.0, 0.0);
        c.up = {0.0, 1.0, 1.0};
        appendPose(line, poseFromCamera(double(i), c));
    }
    const RecordedPath twice = reversedPath(reversedPath(line));
    for (size_t i = 0; i + 1 < line.poses.size(); ++i) {
        EXPECT_EQ(twice.poses[i].t, line.poses[i].t);
        EXPECT_NEAR(std::abs(glm::dot(twice.poses[i].orientation, line.poses[i].orientation)), 1.0,
                    1e-12);
    }
    EXPECT_TRUE(reversedPath(RecordedPath{}).poses.empty());
}

TEST_F(NavigationRecordedPath, RejectsEveryProblemWithItsPlace) {
    const std::string ok = pose("0");
    expectRejected("{\"format\": ", "not valid JSON");
    expectRejected("[1]", "must be an object");
    expectRejected(file(ok, "\"format\": \"other\", \"version\": 1"),
                   "format: must be \"leapscope-path\"");
    expectRejected(file(ok, "\"version\": 1"), "missing key \"format\"");
    expectRejected(file(ok, "\"format\": \"leapscope-path\""), "missing key \"version\"");
    expectRejected(file(ok, "\"format\": \"leapscope-path\", \"version\": 2"),
                   "version: version 2 is not supported (this build reads version 1)");
    expectRejected(file(ok, "\"format\": \"leapscope-path\", \"version\": \"1\""),
                   "version: must be an integer");
    expectRejected(file(ok, "\"format\": \"leapscope-path\", \"version\": 1.5"),
                   "version: must be an integer");
    expectRejected(file(ok, "\"format\": \"leapscope-path\", \"version\": 1, \"speed\": 3"),
                   "unknown key \"speed\"");
    expectRejected("{\"format\": \"leapscope-path\", \"version\": 1}", "missing key \"poses\"");
    expectRejected(file(""), "poses: a path needs at least one pose");
    expectRejected("{\"format\": \"leapscope-path\", \"version\": 1, \"poses\": {}}",
                   "poses: must be an array");
    expectRejected(file("3"), "poses[0]: must be an object");
    expectRejected(file(ok + ", " + pose("1") + ", " + pose("2") + ", " + pose("2")),
                   "poses[3].t: times must increase");
    expectRejected(file(ok + ", " + pose("-1")), "poses[1].t: times must increase");
    expectRejected(file("{\"t\": 0, \"position\": [0, 0, 0], \"orientation\": [1, 0, 0, 0]}"),
                   "poses[0]: missing key \"fov_deg\"");
    expectRejected(file("{\"t\": 0, \"position\": [0, 0, 0], \"orientation\": [1, 0, 0, 0], "
                        "\"fov_deg\": 70, \"roll\": 0}"),
                   "poses[0]: unknown key \"roll\"");
    expectRejected(file(pose("\"0\"")), "poses[0].t: must be a number");
    expectRejected(file(pose("0", "[0, 0]")), "poses[0].position: must be an array of 3 numbers");
    expectRejected(file(pose("0", "[0, null, 0]")), "poses[0].position[1]: must be a number");
    expectRejected(file(pose("0", "[0, 0, 1e400]")), "not valid JSON");
    // Finite, but interpolating between them overflows (the camera came out non-finite).
    expectRejected(file(ok + ", " + pose("1.7e308")),
                   "poses[1].t: must be a number within +-1e9 s");
    expectRejected(file(pose("0", "[0, 1e308, 0]")),
                   "poses[0].position: must be numbers within +-1e9 mm");
    expectRejected(file(pose("0", "[0, 0, 0]", "[1, 0, 0]")),
                   "poses[0].orientation: must be an array of 4 numbers");
    expectRejected(file(pose("0", "[0, 0, 0]", "[0.5, 0, 0, 0]")),
                   "poses[0].orientation: must be a unit quaternion (its norm is 0.5");
    expectRejected(file(pose("0", "[0, 0, 0]", "[0, 0, 0, 0]")),
                   "poses[0].orientation: must be a unit quaternion");
    expectRejected(file(pose("0", "[0, 0, 0]", "[1, 0, 0, 0]", "0")),
                   "poses[0].fov_deg: must be in (0, 180)");
    expectRejected(file(pose("0", "[0, 0, 0]", "[1, 0, 0, 0]", "180")),
                   "poses[0].fov_deg: must be in (0, 180)");
    expectRejected(file(pose("0", "[0, 0, 0]", "[1, 0, 0, 0]", "-5")),
                   "poses[0].fov_deg: must be in (0, 180)");
    EXPECT_THROW(readRecordedPath(dir_ / "missing.json"), FileError);
}

TEST_F(NavigationRecordedPath, RefusesAKeyGivenTwice) {
    // JSON's last-wins would read these as valid files and hide the first value.
    expectRejected(file("{\"t\": 0, \"position\": [0, 0, 0], \"t\": 1, \"orientation\": "
                        "[1, 0, 0, 0], \"fov_deg\": 70}"),
                   "key \"t\" appears twice in one object");
    expectRejected(file(pose("0"),
                        "\"format\": \"leapscope-path\", \"version\": 2, "
                        "\"version\": 1"),
                   "key \"version\" appears twice in one object");
}

TEST_F(NavigationRecordedPath, AcceptsARoundedQuaternionAndNormalisesIt) {
    // Six significant digits, as a hand-written or spreadsheet file would have.
    const fs::path p = write(file(pose("0", "[0, 0, 0]", "[0.707107, 0, 0.707107, 0]")));
    const RecordedPath path = readRecordedPath(p);
    EXPECT_NEAR(glm::length(path.poses[0].orientation), 1.0, 1e-15);
}

TEST_F(NavigationRecordedPath, WriterAndAppendRefuseInvalidPaths) {
    RecordedPath path;
    appendPose(path, makePose(0.0, {0, 0, 0}, {1, 0, 0, 0}));
    EXPECT_THROW(appendPose(path, makePose(0.0, {1, 0, 0}, {1, 0, 0, 0})), std::invalid_argument);
    PathPose bad = makePose(1.0, {1, 0, 0}, {1, 0, 0, 0});
    bad.fovDeg = 200.0;
    EXPECT_THROW(appendPose(path, bad), std::invalid_argument);
    // A path edited by hand past appendPose still cannot reach the disk.
    path.poses.push_back(bad);
    const fs::path p = dir_ / "bad.json";
    EXPECT_THROW(writeRecordedPath(path, p), FileError);
    EXPECT_THROW(writeRecordedPath(RecordedPath(), p), FileError);
    EXPECT_FALSE(fs::exists(p));
    EXPECT_EQ(std::distance(fs::directory_iterator(dir_), fs::directory_iterator()), 0);
}

// ---- The default flight ----------------------------------------------------------------------

TEST(NavigationDefaultPath, FliesTheColonAntegradeAtTenMillimetresPerSecond) {
    const SyntheticColon colon = generateColon({1, {128, 128, 96}, glm::dvec3(2.8)});
    const std::vector<glm::dvec3>& line = colon.truth.centerlineMm;
    const RecordedPath path = defaultColonFlightPath(colon.truth.centerlineMm);
    ASSERT_GE(path.poses.size(), 2u);
    double length = 0.0;
    for (size_t i = 1; i < line.size(); ++i) length += glm::length(line[i] - line[i - 1]);
    EXPECT_NEAR(path.poses.back().t, length / 10.0, 1e-9);
    // From the rectum (the truth's last point) to the caecum (its first).
    EXPECT_NEAR(glm::length(path.poses.front().position - line.back()), 0.0, 1e-9);
    EXPECT_NEAR(glm::length(path.poses.back().position - line.front()), 0.0, 1e-9);
    // The anterior side (-y) is up at the start: the patient lies supine.
    EXPECT_GT(glm::dot(upOf(path.poses.front().orientation), glm::dvec3(0, -1, 0)), 0.0);
    for (size_t i = 1; i < path.poses.size(); ++i) {
        const PathPose &a = path.poses[i - 1], &b = path.poses[i];
        if (i + 1 < path.poses.size()) {
            EXPECT_DOUBLE_EQ(b.t - a.t, 0.5);
            // 5 mm of arc per pose; the chord is shorter in bends, by at most 1% here.
            EXPECT_NEAR(glm::length(b.position - a.position), 5.0, 0.05) << "pose " << i;
        }
        // No flips: the view and the up turn by less than 25 degrees per half second.
        EXPECT_GT(glm::dot(forwardOf(a.orientation), forwardOf(b.orientation)), 0.9) << i;
        EXPECT_GT(glm::dot(upOf(a.orientation), upOf(b.orientation)), 0.9) << i;
        const glm::i64vec3 v(glm::round(b.position / colon.volume.spacing()));
        EXPECT_LT(colon.volume.value(v.x, v.y, v.z), -600.0) << "pose " << i;
    }
    // What it makes is what the file format accepts.
    const fs::path file = fs::temp_directory_path() /
                          ("leapscope_nav_default_" + std::to_string(::getpid()) + ".json");
    writeRecordedPath(path, file);
    EXPECT_EQ(readRecordedPath(file).poses.size(), path.poses.size());
    fs::remove(file);
}

TEST(NavigationDefaultPath, RejectsBadSettings) {
    const std::vector<glm::dvec3> line = {{0, 0, 0}, {0, 0, 10}};
    DefaultPathSettings s;
    s.intervalS = 0.0;
    EXPECT_THROW(defaultFlightPath(line, s), std::invalid_argument);
    s = DefaultPathSettings();
    s.speedMmPerS = -1.0;
    EXPECT_THROW(defaultFlightPath(line, s), std::invalid_argument);
    EXPECT_THROW(defaultFlightPath({{0, 0, 0}}), std::invalid_argument);
    // 10 mm at 10 mm/s: poses at 0, 0.5 and 1 s.
    EXPECT_EQ(defaultFlightPath(line).poses.size(), 3u);
}

}  // namespace
}  // namespace leapscope
