#include "app/fly/navigation_setup.h"

#include "navigation/centerline.h"
#include "navigation/lumen.h"
#include "navigation/recorded_path.h"

#include <chrono>
#include <cmath>
#include <cstdio>
#include <exception>
#include <ostream>

namespace leapscope {

namespace {

// A field with no walls: large distances over a box ten times the volume's extent, so the
// controller's rules never bite (outside the box the field is 0, a far-away wall).
std::shared_ptr<const DistanceField> openSpace(const Volume& v) {
    auto f = std::make_shared<DistanceField>();
    const glm::dvec3 lo = v.boundsMinMm(), hi = v.boundsMaxMm(), size = hi - lo;
    f->dims = {8, 8, 8};
    f->grid.spacing = glm::max(size * (10.0 / 7.0), glm::dvec3(1.0));
    f->grid.origin = lo - 4.5 * size;
    f->distanceMm.assign(8 * 8 * 8, 1.0e6f);
    return f;
}

std::vector<glm::dvec3> stubLine(const Camera& c) {
    glm::dvec3 d = c.lookAt - c.eye;
    const double len = std::sqrt(d.x * d.x + d.y * d.y + d.z * d.z);
    d = len > 0 ? d / len : glm::dvec3(0, 0, 1);
    return {c.eye, c.eye + 10.0 * d};
}

void startAtSceneCamera(FlightController& f, const Camera& c) {
    const PathPose pose = poseFromCamera(0.0, c);
    f.setPose(pose.position, pose.orientation);
}

std::shared_ptr<const WallSurface> wallSurface(const DistanceField& lumen, std::ostream& err) {
    err << "finding the wall surface..." << std::flush;
    const auto t0 = std::chrono::steady_clock::now();
    auto wall = std::make_shared<const WallSurface>(lumen);
    char line[96];
    std::snprintf(line, sizeof line, " %zu elements, %.0f cm^2 (%.0f ms)\n", wall->size(),
                  wall->totalAreaMm2() / 100.0,
                  std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t0)
                      .count());
    err << line;
    return wall;
}

}  // namespace

FlyNavigation setUpNavigation(const Scene& scene, std::ostream& err) {
    FlyNavigation nav;
    FlightSettings fs;
    fs.fovDeg = scene.camera.fovYDeg;
    std::shared_ptr<const DistanceField> wall;
    Lumen lumen;
    try {
        err << "segmenting the lumen..." << std::flush;
        lumen = segmentLumen(scene.volume);
        err << " " << lumen.voxelCount << " voxels\n";
    } catch (const std::exception& e) {
        err << "\nno lumen (" << e.what() << "): manual flight without walls\n";
        nav.note = std::string("no lumen found: manual flight, no walls (") + e.what() + ")";
        nav.flight =
            std::make_unique<FlightController>(openSpace(scene.volume), stubLine(scene.camera), fs);
        startAtSceneCamera(*nav.flight, scene.camera);
        return nav;
    }
    std::vector<glm::dvec3> line;
    if (scene.truth && scene.truth->centerlineMm.size() >= 2) {
        line = scene.truth->centerlineMm;
    } else {
        try {
            err << "extracting the centreline..." << std::flush;
            line = extractCenterline(lumen);
            err << " " << line.size() << " points\n";
        } catch (const std::exception& e) {
            err << "\nno centreline (" << e.what() << "): manual flight\n";
            nav.note = std::string("no centreline: manual flight only (") + e.what() + ")";
        }
    }
    wall = std::make_shared<const DistanceField>(std::move(lumen.distance));
    nav.lumen = wall;
    nav.wall = wallSurface(*wall, err);
    if (line.size() >= 2) {
        nav.flight = std::make_unique<FlightController>(wall, line, fs);
        nav.autopilotAvailable = true;
        // A little way in from the end cap, where the lumen is open ahead.
        nav.flight->placeOnCenterline(0.05 * polylineLengthMm(line));
        nav.centerline = std::move(line);
    } else {
        nav.flight = std::make_unique<FlightController>(wall, stubLine(scene.camera), fs);
        startAtSceneCamera(*nav.flight, scene.camera);
    }
    return nav;
}

}  // namespace leapscope
