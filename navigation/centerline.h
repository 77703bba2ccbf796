// The colon's centreline, extracted from the volume itself.
//
// Method. segmentLumen (lumen.h) gives the lumen and its distance from the wall, dfb (mm). The
// two ends of the colon are found without help: A is the lumen voxel farthest from the seed
// along the lumen (Dijkstra over the 26-neighbourhood, step cost = step length in mm), B the one
// farthest from A. The path from A to B minimises the sum over steps of
//     length_mm * (c(u) + c(v)) / 2,   c = (1 / (dfb + costEpsilonMm))^costPower,
// which keeps it on the ridge of the distance field, away from the wall. The path starts at
// the wall of each blind end; trimEnds drops the end caps: the path then ends at the point
// with the largest inscribed ball (radius dfb) that still reaches the end voxel, the centre of
// the cap, where the synthetic colon's truth centreline ends too. A Gaussian moving average
// over arc length (sigma = smoothingMm / 2, window +-smoothingMm, shrunk symmetrically at the
// ends so they stay put) removes the voxel staircase; a smoothed point whose clearance would
// fall below min(its path voxel's dfb, one work voxel) is moved back toward the path voxel, so
// the curve never leaves the lumen. Last, the curve is resampled at equal arc length close to
// sampleSpacingMm.
//
// Cost. The automatic work grid (factor 2 for the default colon, 512 x 512 x 361 at 0.7 mm: a
// 1.4 mm grid) is there because it costs a small fraction of the full grid's time and memory
// (downsample = 1) for nearly the same accuracy: for seed 1 the centreline deviates from the
// truth by 0.79 mm on average and 2.8 mm at most, against 0.71 mm and 2.7 mm at full
// resolution. docs/performance.md has the measured times and memory.
#pragma once

#include "navigation/lumen.h"
#include "renderer/util/progress.h"
#include "renderer/volume.h"

#include <glm/vec3.hpp>

#include <filesystem>
#include <vector>

namespace leapscope {

struct CenterlineSettings {
    LumenSettings lumen;
    double costPower = 2.0;      // k in the step cost; larger hugs the ridge harder
    double costEpsilonMm = 0.1;  // keeps the cost finite; small against a voxel
    bool trimEnds = true;
    double smoothingMm = 6.0;      // 0: no smoothing
    double sampleSpacingMm = 1.0;  // output spacing along the curve
};

// The centreline in world mm, from end A to end B (which end is which depends on the volume;
// for the synthetic colon A is usually the caecum or the rectum), at least 2 points. Throws
// std::invalid_argument for bad settings and for the cases of segmentLumen.
std::vector<glm::dvec3> extractCenterline(const Volume& volume,
                                          const CenterlineSettings& settings = {},
                                          const ProgressCallback& progress = {});

// The same on a lumen already segmented (settings.lumen is not used).
std::vector<glm::dvec3> extractCenterline(const Lumen& lumen,
                                          const CenterlineSettings& settings = {},
                                          const ProgressCallback& progress = {});

// Distances from each point of `points` to the polyline `polyline` (mm): their mean and
// maximum. Both need at least one point; a one-point polyline is that point.
struct PolylineDeviation {
    double meanMm = 0.0;
    double maxMm = 0.0;
};
PolylineDeviation deviationFromPolyline(const std::vector<glm::dvec3>& points,
                                        const std::vector<glm::dvec3>& polyline);

// Arc length of a polyline in mm.
double polylineLengthMm(const std::vector<glm::dvec3>& points);

// {"points_mm": [[x, y, z], ...]} with at least 2 points. Writing is atomic (temporary file,
// then rename) and refuses non-finite points; reading validates every number. Both throw
// FileError naming the file and the problem.
void writeCenterlineJson(const std::vector<glm::dvec3>& pointsMm,
                         const std::filesystem::path& file);
std::vector<glm::dvec3> readCenterlineJson(const std::filesystem::path& file);

}  // namespace leapscope
