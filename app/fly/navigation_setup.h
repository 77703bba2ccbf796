// The flight for the fly-through window: a FlightController over the lumen's distance field,
// following the colon's truth centreline or one extracted from the volume, and the lumen's wall
// surface that coverage is counted on.
#pragma once

#include "app/scene.h"
#include "navigation/flight.h"
#include "navigation/wall_surface.h"

#include <iosfwd>
#include <memory>
#include <string>

namespace leapscope {

struct FlyNavigation {
    std::unique_ptr<FlightController> flight;
    bool autopilotAvailable = false;
    std::string note;  // shown in the overlay when something is missing (why: manual flight)
    // What coverage needs: null / empty without a lumen (or without a centreline).
    std::shared_ptr<const DistanceField> lumen;  // the field the flight keeps off the wall
    std::shared_ptr<const WallSurface> wall;
    std::vector<glm::dvec3> centerline;
};

// Segments the lumen and uses the scene's truth centreline when there is one, else extracts a
// centreline. When that fails the flight is manual along the scene camera (no autopilot);
// when even the lumen fails, manual flight without walls inside a box around the volume (and no
// wall surface). Progress and notes go to `err`.
FlyNavigation setUpNavigation(const Scene& scene, std::ostream& err);

}  // namespace leapscope
