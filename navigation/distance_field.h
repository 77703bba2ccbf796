// Exact Euclidean distance transform of a binary mask, and a distance field sampled in world mm.
//
// Definition. For every voxel p of the grid, D(p) = min over background voxels q (mask value 0)
// of |(p - q) * spacing|, the distance in mm between voxel centres, honouring anisotropic
// spacing. Background voxels get 0; a foreground voxel next to background gets the spacing along
// that axis. Voxels outside the grid are not background: a mask with no background voxel at all
// gives +infinity everywhere. (Callers who want the grid's faces to act as a wall clear them in
// the mask, as the lumen segmentation does.)
//
// Method. Felzenszwalb and Huttenlocher (2012), "Distance Transforms of Sampled Functions": the
// squared distance is separable, so one exact 1-D lower envelope of parabolas per axis gives the
// exact 3-D result. Lines are independent, so each is computed by one task (tbb::parallel_for)
// and the output does not depend on the thread count. x and y run per z slice in double; the
// slice result is stored as float squared mm, then the z pass runs in double and stores the
// square root as float. The two float roundings are the only difference from a brute-force
// evaluation in double (relative error below 2^-23).
#pragma once

#include "renderer/grid_placement.h"

#include <glm/ext/vector_int3_sized.hpp>
#include <glm/vec3.hpp>

#include <cstdint>
#include <vector>

namespace leapscope {

// Distances in mm, one per voxel, x fastest (the Volume layout). `mask` holds dims.x * dims.y *
// dims.z bytes, nonzero for foreground. Throws std::invalid_argument for a size mismatch,
// non-positive dims or non-finite or non-positive spacing.
std::vector<float> euclideanDistanceMm(const std::vector<uint8_t>& mask, glm::i64vec3 dims,
                                       glm::dvec3 spacingMm);

// A distance grid placed in the world like a Volume (renderer/grid_placement.h), x fastest.
struct DistanceField {
    glm::i64vec3 dims{0, 0, 0};
    GridPlacement grid;
    std::vector<float> distanceMm;

    int64_t index(int64_t i, int64_t j, int64_t k) const { return i + dims.x * (j + dims.y * k); }
    float at(int64_t i, int64_t j, int64_t k) const { return distanceMm[size_t(index(i, j, k))]; }
    bool empty() const { return distanceMm.empty(); }

    // The voxel whose centre is nearest to pMm, or false when pMm is outside the grid's box
    // [-0.5, n - 0.5] (index space) on some axis.
    bool nearestVoxel(const glm::dvec3& pMm, glm::i64vec3& voxel) const;

    // Trilinear sample at a world point with the Volume border policy: inside the box the index
    // position is clamped to [0, n - 1]; outside the box the field is 0 (outside is wall).
    double sample(const glm::dvec3& pMm) const;

    // Gradient (mm per mm) of the trilinear field by central differences over one voxel
    // (+-half a voxel on each axis): smooth enough to steer with, and defined on the medial
    // surface where the distance itself has a kink.
    glm::dvec3 gradient(const glm::dvec3& pMm) const;
};

// The distance field of a mask (euclideanDistanceMm placed as `grid` says).
DistanceField makeDistanceField(const std::vector<uint8_t>& mask, glm::i64vec3 dims,
                                const GridPlacement& grid);

}  // namespace leapscope
