// `leapscope coverage`: how much of the colon wall flights show (navigation/coverage.h). Plays
// recorded paths (each a pass), prints the coverage after each, the missed regions, with
// --review the coverage after visiting each missed region, and for the synthetic colon the
// polyps seen; --json and --map write the report and a picture of the unseen wall.
#pragma once

#include "app/command_line.h"
#include "navigation/coverage.h"
#include "navigation/recorded_path.h"
#include "renderer/raycaster.h"

#include <glm/vec3.hpp>

#include <iosfwd>
#include <memory>
#include <string>
#include <vector>

namespace leapscope {

struct Scene;

struct CoverageRunOptions {
    std::vector<std::string> pathNames;  // for the report, one per path
    std::vector<RecordedPath> paths;     // the passes, in order (at most 7)
    double posesPerSecond = 10.0;        // frames taken along each path
    int width = 256, height = 256;
    CoverageSettings coverage;
    double minRegionMm2 = 100.0;
    bool review = false;
    double reviewFovDeg = 70.0;  // the review's looks
    bool map = false;            // draw CoverageReport::map
};

struct CoverageReport {
    double totalAreaMm2 = 0.0;
    size_t elements = 0;
    struct Pass {
        std::string path;
        int frames = 0;
        double coverage = 0.0;  // cumulative over the passes so far
    };
    std::vector<Pass> passes;
    bool reviewed = false;
    double coverageAfterReview = 0.0;
    int regionsVisited = 0;            // regions a viewpoint was found for
    std::vector<MissedRegion> missed;  // after the passes (before review), largest first
    struct Polyp {
        glm::dvec3 centerMm{0.0};
        double radiusMm = 0.0;
        std::vector<double> seenShare;  // after each pass, then after review
    };
    std::vector<Polyp> polyps;
    double renderMsPerFrame = 0.0, markMsPerFrame = 0.0, surfaceMs = 0.0, regionsMs = 0.0;
    // With CoverageRunOptions::map: the wall seen from the front (a coronal projection, pixels
    // of 1.5 work voxels drawn 3 x 3, the patient's right on the left, the head at the top):
    // grey where all the wall behind a pixel was seen, red as the share of it unseen after the
    // passes grows, and a ring of 5 mm radius around each missed region.
    Image map;
};

// Plays the passes over the scene's volume (its transfer function, step and leap mode; shading
// off, which changes no depth). Progress on `err`.
CoverageReport runCoverage(const Scene& scene, const CoverageRunOptions& options,
                           std::ostream& err);

std::unique_ptr<Command> makeCoverageCommand();

}  // namespace leapscope
