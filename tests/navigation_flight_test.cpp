// Compiled only into binaries that link leapscope_navigation, which defines this macro.

#include "datasets/synthetic.h"
#include "navigation/flight.h"
#include "navigation/lumen.h"

#include <glm/geometric.hpp>
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <iostream>
#include <memory>
#include <vector>

namespace leapscope {
namespace {

constexpr double kPi = 3.14159265358979323846;

// A capsule of air along x (radius 10 mm, axis y = z = 15 mm) in +40 HU, at 1 mm voxels.
constexpr double kTubeRadius = 10.0;
const glm::dvec3 kTubeA(15.0, 15.0, 15.0), kTubeB(85.0, 15.0, 15.0);

Volume makeTube() {
    Volume v(VoxelType::I16, {101, 31, 31}, glm::dvec3(1.0));
    for (int64_t k = 0; k < 31; ++k)
        for (int64_t j = 0; j < 31; ++j)
            for (int64_t i = 0; i < 101; ++i) {
                const double x = std::clamp(double(i), kTubeA.x, kTubeB.x);
                const double d = glm::length(glm::dvec3(i, j, k) - glm::dvec3(x, 15.0, 15.0));
                v.setValue(i, j, k, d < kTubeRadius ? kAirHu : kWallHu);
            }
    return v;
}

std::vector<glm::dvec3> tubeAxis() {
    std::vector<glm::dvec3> axis;
    for (double x = kTubeA.x; x <= kTubeB.x; x += 1.0) axis.push_back({x, 15.0, 15.0});
    return axis;
}

std::shared_ptr<const DistanceField> fieldOf(const Volume& v) {
    return std::make_shared<DistanceField>(segmentLumen(v).distance);
}

// Distance from p to the analytic tube wall (positive inside).
double tubeClearance(const glm::dvec3& p) {
    const double x = std::clamp(p.x, kTubeA.x, kTubeB.x);
    return kTubeRadius - glm::length(p - glm::dvec3(x, 15.0, 15.0));
}

glm::dvec3 forwardOf(const Camera& c) { return glm::normalize(c.lookAt - c.eye); }

// The small synthetic colon, its lumen field and truth centreline, built once for the suite.
struct SmallColon {
    SyntheticColon colon = generateColon({1, {128, 128, 96}, glm::dvec3(2.8)});
    std::shared_ptr<const DistanceField> field = fieldOf(colon.volume);
};
const SmallColon& smallColon() {
    static const SmallColon c;
    return c;
}

TEST(NavigationFlight, AutopilotAdvancesAlongTheCenterlineAtTheSetSpeed) {
    const SmallColon& c = smallColon();
    FlightController flight(c.field, c.colon.truth.centerlineMm);
    FlightInput in;
    in.autopilot = true;
    for (int i = 0; i < 100; ++i) flight.update(in, 0.1);  // 10 s at 10 mm/s
    // Arc length is a sum of 1200 sub-steps: rounding only.
    EXPECT_NEAR(flight.arcMm(), 100.0, 1e-9);
    // Started on the line, it stays exactly on it.
    EXPECT_NEAR(glm::length(flight.position() - flight.path().positionAt(100.0)), 0.0, 1e-9);
    const glm::dvec3 tangent = flight.path().frameAt(100.0).tangent;
    EXPECT_GT(glm::dot(forwardOf(flight.camera()), tangent), 0.5);

    in.speedScale = 2.0f;
    for (int i = 0; i < 50; ++i) flight.update(in, 0.1);  // 5 s at 20 mm/s
    EXPECT_NEAR(flight.arcMm(), 200.0, 1e-9);
}

TEST(NavigationFlight, AutopilotReversesAndTurnsAround) {
    const SmallColon& c = smallColon();
    FlightController flight(c.field, c.colon.truth.centerlineMm);
    flight.placeOnCenterline(300.0);
    FlightInput in;
    in.autopilot = true;
    in.reverse = true;
    for (int i = 0; i < 50; ++i) flight.update(in, 0.1);
    EXPECT_NEAR(flight.arcMm(), 250.0, 1e-9);
    // A half turn at 90 degrees/s takes 2 s; after 5 s it looks back along the line.
    EXPECT_LT(glm::dot(forwardOf(flight.camera()), flight.path().frameAt(250.0).tangent), -0.5);
    // The far end holds it.
    for (int i = 0; i < 400; ++i) flight.update(in, 0.1);
    EXPECT_EQ(flight.arcMm(), 0.0);
}

TEST(NavigationFlight, AutopilotDrawsAnOffsetCameraOntoTheLine) {
    const Volume tube = makeTube();
    FlightController flight(fieldOf(tube), tubeAxis());
    flight.setPose({30.0, 20.0, 15.0}, glm::dquat(1, 0, 0, 0));  // 5 mm off the axis
    FlightInput in;
    in.autopilot = true;
    for (int i = 0; i < 30; ++i) flight.update(in, 0.1);
    // The offset decays as exp(-2 t): 5 mm * exp(-6) = 0.012 mm after 3 s.
    EXPECT_NEAR(std::hypot(flight.position().y - 15.0, flight.position().z - 15.0), 0.0, 0.02);
    EXPECT_NEAR(flight.position().x, 60.0, 0.5);  // engaged at x = 30, then 30 mm
}

TEST(NavigationFlight, FlyingStraightIntoTheWallStopsAtTheMinimumDistance) {
    const Volume tube = makeTube();
    FlightSettings settings;
    settings.minWallDistanceMm = 3.0;
    FlightController flight(fieldOf(tube), tubeAxis(), settings);
    // On the axis, facing the wall at +y, at five times the normal speed.
    flight.setPose({50.0, 15.0, 15.0}, orientationFromAxes({0, 1, 0}, {0, 0, 1}));
    FlightInput in;
    in.forward = 1.0f;
    in.speedScale = 5.0f;
    glm::dvec3 before{};
    for (int i = 0; i < 100; ++i) {
        if (i == 90) before = flight.position();
        flight.update(in, 0.05);
        ASSERT_GE(flight.wallDistanceMm(), settings.minWallDistanceMm - 1e-12) << "update " << i;
    }
    // The voxel wall lies within half a voxel of the analytic one, and the field's wall
    // distance subtracts exactly that half voxel on an axis-facing wall: 0.5 mm of slack.
    EXPECT_GE(tubeClearance(flight.position()), settings.minWallDistanceMm - 0.5);
    EXPECT_LT(tubeClearance(flight.position()), settings.minWallDistanceMm + 1.0);  // it got there
    EXPECT_LT(glm::length(flight.position() - before), 0.05);  // and stays (last 0.5 s)
}

TEST(NavigationFlight, RandomFlightNeverLeavesTheLumenNorComesTooClose) {
    const SmallColon& c = smallColon();
    FlightSettings settings;
    settings.minWallDistanceMm = 2.0;
    const std::vector<glm::dvec3>& line = c.colon.truth.centerlineMm;
    FlightController flight(c.field, line, settings);
    // Precondition for the plain bound below: the truth centreline keeps the minimum itself,
    // so the autopilot never has to come closer.
    double lineClearance = 1e30;
    for (const glm::dvec3& p : line)
        lineClearance = std::min(lineClearance, flight.wallDistanceMm(p));
    ASSERT_GE(lineClearance, settings.minWallDistanceMm);

    SplitMix64 rng(424242);
    int updates = 0, nearWall = 0;
    double travelled = 0.0;
    glm::dvec3 last = flight.position();
    for (int run = 0; run < 12; ++run) {
        flight.placeOnCenterline(rng.uniform(0.0, flight.path().lengthMm()));
        last = flight.position();
        FlightInput in;
        for (int i = 0; i < 400; ++i) {
            // Hold each random input for a while, mostly manual, often at full tilt.
            if (i % 20 == 0) {
                const auto axis = [&] {
                    return float(rng.uniform() < 0.3 ? 1.0 : rng.uniform(-1.0, 1.0));
                };
                in.forward = axis();
                in.strafe = axis();
                in.lift = axis();
                in.yaw = axis();
                in.pitch = axis();
                in.roll = axis();
                in.speedScale = float(rng.uniform(0.0, 6.0));
                in.autopilot = rng.uniform() < 0.2;
                in.reverse = rng.uniform() < 0.5;
            }
            flight.update(in, rng.uniform(0.0, 0.06));
            ++updates;
            const glm::dvec3 p = flight.position();
            ASSERT_TRUE(flight.insideLumen(p)) << "run " << run << " update " << i;
            // The volume itself agrees: the nearest voxel is air.
            const glm::i64vec3 v(glm::round(p / c.colon.volume.spacing()));
            ASSERT_LT(c.colon.volume.value(v.x, v.y, v.z), -600.0) << "run " << run;
            // Exactly the rule of flight.h, up to rounding.
            ASSERT_GE(flight.wallDistanceMm(), settings.minWallDistanceMm - 1e-9)
                << "run " << run << " update " << i;
            ASSERT_NO_THROW(CameraFrame(flight.camera(), 8, 8));
            nearWall += flight.wallDistanceMm() < settings.minWallDistanceMm + 0.1;
            travelled += glm::length(p - last);
            last = p;
        }
    }
    EXPECT_EQ(updates, 12 * 400);
    // The flight must really press against the wall, or the bounds above prove nothing
    // (measured: 822 updates within 0.1 mm of the minimum, 3.5 m flown).
    EXPECT_GT(nearWall, 200);
    EXPECT_GT(travelled, 1000.0);
    std::cout << "[ figures  ] " << updates << " updates, " << nearWall
              << " within 0.1 mm of the minimum, " << travelled << " mm flown\n";
}

TEST(NavigationFlight, ZeroTimeStepChangesNothing) {
    const Volume tube = makeTube();
    FlightController flight(fieldOf(tube), tubeAxis());
    flight.setPose({40.0, 17.0, 13.0}, orientationFromAxes({1, 0.2, 0}, {0, 0, 1}));
    const Camera before = flight.camera();
    const double arc = flight.arcMm();
    FlightInput in{1, 1, 1, 1, 1, 1, 3, false, false};
    flight.update(in, 0.0);
    in.autopilot = true;
    flight.update(in, 0.0);
    const Camera after = flight.camera();
    EXPECT_EQ(before.eye, after.eye);
    EXPECT_EQ(before.lookAt, after.lookAt);
    EXPECT_EQ(before.up, after.up);
    EXPECT_EQ(arc, flight.arcMm());
    EXPECT_FALSE(flight.autopilotEngaged());
    EXPECT_THROW(flight.update(in, -0.1), std::invalid_argument);
    EXPECT_THROW(flight.update(in, std::nan("")), std::invalid_argument);
}

TEST(NavigationFlight, ManualControlsMoveAndTurnInTheCameraFrame) {
    const Volume tube = makeTube();
    FlightController flight(fieldOf(tube), tubeAxis());
    const glm::dvec3 start(30.0, 15.0, 15.0);
    flight.setPose(start, orientationFromAxes({1, 0, 0}, {0, 0, 1}));
    FlightInput in;
    in.forward = 1.0f;
    flight.update(in, 0.5);  // 5 mm along the axis, far from the wall's influence
    EXPECT_NEAR(glm::length(flight.position() - (start + glm::dvec3(5.0, 0.0, 0.0))), 0.0, 1e-9);

    const auto turned = [&](FlightInput turn) {
        flight.setPose(start, orientationFromAxes({1, 0, 0}, {0, 0, 1}));
        flight.update(turn, 0.5);  // 30 degrees at 60 degrees/s
        return flight.camera();
    };
    const double s30 = std::sin(kPi / 6.0), c30 = std::cos(kPi / 6.0);
    FlightInput yaw;
    yaw.yaw = 1.0f;  // left: the camera's right is -y here, so toward +y
    EXPECT_NEAR(glm::length(forwardOf(turned(yaw)) - glm::dvec3(c30, s30, 0.0)), 0.0, 1e-9);
    FlightInput pitch;
    pitch.pitch = 1.0f;  // up: toward +z
    EXPECT_NEAR(glm::length(forwardOf(turned(pitch)) - glm::dvec3(c30, 0.0, s30)), 0.0, 1e-9);
    FlightInput roll;
    roll.roll = 1.0f;  // up tilts toward the camera's right (-y)
    EXPECT_NEAR(glm::length(turned(roll).up - glm::dvec3(0.0, -s30, c30)), 0.0, 1e-9);
}

TEST(NavigationFlight, IgnoresNonFiniteInputAndRejectsBadSettings) {
    const Volume tube = makeTube();
    FlightController flight(fieldOf(tube), tubeAxis());
    flight.placeOnCenterline(20.0);
    const glm::dvec3 p = flight.position();
    FlightInput in;
    in.forward = std::nanf("");
    in.yaw = INFINITY;
    flight.update(in, 0.1);
    EXPECT_EQ(flight.position(), p);
    FlightSettings bad;
    bad.fovDeg = 180.0;
    EXPECT_THROW(flight.setSettings(bad), std::invalid_argument);
    bad = FlightSettings();
    bad.minWallDistanceMm = -1.0;
    EXPECT_THROW(FlightController(fieldOf(tube), tubeAxis(), bad), std::invalid_argument);
    EXPECT_THROW(FlightController(nullptr, tubeAxis()), std::invalid_argument);
}

// A click in a slice: a lumen point far from the wall is taken as it is, one near the wall is
// pushed to the minimum distance, a point in the wall is refused and the camera stays.
TEST(NavigationFlight, MovesToAClickedLumenPointUnderTheWallRule) {
    const Volume tube = makeTube();
    FlightSettings settings;
    settings.minWallDistanceMm = 3.0;
    FlightController flight(fieldOf(tube), tubeAxis(), settings);
    const glm::dquat facing = flight.orientation();

    const glm::dvec3 open(40.0, 16.0, 14.0);
    ASSERT_TRUE(flight.moveToLumenPoint(open));
    EXPECT_EQ(flight.position(), open);
    EXPECT_EQ(flight.orientation(), facing);

    const glm::dvec3 nearWall(60.0, 15.0 + kTubeRadius - 1.2, 15.0);
    ASSERT_TRUE(flight.moveToLumenPoint(nearWall));
    EXPECT_GE(flight.wallDistanceMm(), settings.minWallDistanceMm);
    EXPECT_GE(tubeClearance(flight.position()), settings.minWallDistanceMm - 0.5);  // see above
    EXPECT_LT(glm::length(flight.position() - nearWall), settings.minWallDistanceMm + 1.0);
    EXPECT_NEAR(flight.position().x, 60.0, 0.5);  // straight off the wall, not along the tube

    const glm::dvec3 before = flight.position();
    EXPECT_FALSE(flight.moveToLumenPoint({60.0, 15.0 + kTubeRadius + 2.0, 15.0}));  // the wall
    EXPECT_FALSE(flight.moveToLumenPoint({500.0, 15.0, 15.0}));                     // outside
    EXPECT_EQ(flight.position(), before);
}

TEST(NavigationFlight, NarrowerThanTwiceTheMinimumIsRefused) {
    const Volume tube = makeTube();
    FlightSettings settings;
    settings.minWallDistanceMm = kTubeRadius + 1.0;  // no point of the tube is that far in
    FlightController flight(fieldOf(tube), tubeAxis(), settings);
    const glm::dvec3 before = flight.position();
    EXPECT_FALSE(flight.moveToLumenPoint({50.0, 15.0, 15.0}));
    EXPECT_EQ(flight.position(), before);
}

TEST(NavigationFlight, LooksTowardAPointKeepingUp) {
    const Volume tube = makeTube();
    FlightController flight(fieldOf(tube), tubeAxis());
    flight.setPose({50.0, 15.0, 15.0}, orientationFromAxes({1, 0, 0}, {0, 0, 1}));
    flight.lookToward({50.0, 20.0, 15.0});
    const Camera c = flight.camera();
    EXPECT_NEAR(glm::length(forwardOf(c) - glm::dvec3(0, 1, 0)), 0.0, 1e-12);
    EXPECT_NEAR(glm::length(c.up - glm::dvec3(0, 0, 1)), 0.0, 1e-12);
    EXPECT_EQ(flight.position(), glm::dvec3(50.0, 15.0, 15.0));  // turns, does not move

    flight.lookToward({50.0, 20.0, 25.0 + 1e9});  // (almost) straight up: the head tilts back
    const Camera up = flight.camera();
    EXPECT_NEAR(forwardOf(up).z, 1.0, 1e-9);
    EXPECT_NEAR(glm::length(up.up - glm::dvec3(0, -1, 0)), 0.0, 1e-6);
    flight.lookToward(flight.position());  // nowhere to look: nothing changes
    EXPECT_EQ(flight.camera().lookAt, up.lookAt);
}

}  // namespace
}  // namespace leapscope
