// The default flight through a colon: a RecordedPath along a centreline at constant speed, the
// camera on the line looking ahead along it (CameraPath), one pose per interval.
#pragma once

#include "navigation/camera_path.h"
#include "navigation/recorded_path.h"

#include <glm/vec3.hpp>

#include <vector>

namespace leapscope {

struct DefaultPathSettings {
    double speedMmPerS = 10.0;
    double intervalS = 0.5;  // between poses; the last pose is at the end of the line
    double lookAheadMm = 20.0;
    double fovDeg = 70.0;
    TravelDirection direction = TravelDirection::Forward;
    // The camera's initial up, made perpendicular to the first view. A supine patient's
    // anterior (-y in the synthetic colon's layout) faces the ceiling, so that is "up".
    glm::dvec3 upHint{0.0, -1.0, 0.0};
};

// Poses at t = 0, intervalS, 2 intervalS, ... from the start of the line in `direction` to its
// end. The frames are built in travel order, so the up hint applies where the
// flight starts. Throws std::invalid_argument for a bad centreline or settings.
RecordedPath defaultFlightPath(const std::vector<glm::dvec3>& centerlineMm,
                               const DefaultPathSettings& settings = {});

// The synthetic colon's default flight: antegrade (rectum to caecum, the way a colonoscope is
// pushed in), that is Backward along the generator's centreline (ColonTruth::centerlineMm),
// which runs from the caecum.
RecordedPath defaultColonFlightPath(const std::vector<glm::dvec3>& truthCenterlineMm,
                                    DefaultPathSettings settings = DefaultPathSettings());

// The recorded path shipped for the built-in colon, paths/colon-default.path.json in the source
// tree's data folder (LEAPSCOPE_DATA_DIR; made by `leapscope make-path`), or, when that file is
// not there, the same path made again from the built-in colon's truth centreline.
RecordedPath shippedColonPath(const std::vector<glm::dvec3>& truthCenterlineMm);

}  // namespace leapscope
