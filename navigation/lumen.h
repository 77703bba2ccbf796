// The lumen of a CT colon: the connected air region containing a seed, and its distance from
// the wall. Centreline extraction and the flight controller both work on this field.
//
// Work grid. Full-size scans are segmented on a grid downsampled by an integer factor f (each
// work voxel is the mean of an f x f x f block, then thresholded): for a 512 x 512 x 361 CT a
// factor of 2 costs a small fraction of the full grid's time and memory and hardly any accuracy
// (centerline.h has the accuracy, docs/performance.md the times). Work voxel (I, J, K) covers
// voxels f*I .. f*I + f - 1 on each axis; its centre is at origin + (f*I + (f - 1)/2) * spacing,
// and the work spacing is f * spacing. The last dims % f voxels of each axis are dropped: they
// lie on the volume's faces, which count as wall anyway.
//
// Faces are wall. Voxels on the work grid's outer faces never belong to the lumen, so every
// lumen voxel has all 26 neighbours inside the grid and a camera kept at positive distance
// never leaves the volume.
#pragma once

#include "navigation/distance_field.h"
#include "renderer/util/progress.h"
#include "renderer/volume.h"

#include <glm/ext/vector_int3_sized.hpp>
#include <glm/vec3.hpp>

#include <cstdint>
#include <optional>

namespace leapscope {

enum class Connectivity { Six = 6, TwentySix = 26 };

struct LumenSettings {
    double airThresholdHu = -600.0;  // lumen voxels have value < threshold (after downsampling)
    // Connectivity of the lumen component. Six is the safe default: a 26-connected component can
    // leak through a wall that is thin enough to be only diagonally closed.
    Connectivity connectivity = Connectivity::Six;
    // A point in the lumen (world mm). Without it the seed is the air voxel farthest from any
    // non-air voxel, after discarding air connected to the volume's faces (the air around a
    // patient; a lumen cut open by the scan's field of view then needs an explicit seed).
    std::optional<glm::dvec3> seedMm;
    // Work-grid factor; 0 picks the smallest factor whose grid has at most maxWorkVoxels.
    int downsample = 0;
    int64_t maxWorkVoxels = 16'000'000;
};

struct Lumen {
    // On the work grid: distance in mm from each lumen voxel's centre to the nearest non-lumen
    // voxel's centre (euclideanDistanceMm), exactly 0 outside the lumen. So "inside the lumen"
    // is distance > 0, and the wall surface (half-way between the last lumen voxel and the
    // first wall voxel) lies where the trilinear distance is about half a work voxel.
    DistanceField distance;
    glm::i64vec3 seedVoxel{0, 0, 0};  // work-grid index of the seed
    int downsample = 1;               // the factor f used
    int64_t voxelCount = 0;           // lumen voxels on the work grid
};

// Segments the lumen. Throws std::invalid_argument when the volume is too small for the work
// grid (fewer than 3 work voxels on an axis), when a given seed is outside the lumen, or when
// there is no air inside the volume. Progress as for generateColon (serialised,
// non-decreasing, ending with 1.0; calls come from the calling thread).
Lumen segmentLumen(const Volume& volume, const LumenSettings& settings = {},
                   const ProgressCallback& progress = {});

// The work-grid factor segmentLumen uses for these dims and settings.
int workGridFactor(glm::i64vec3 dims, const LumenSettings& settings);

}  // namespace leapscope
