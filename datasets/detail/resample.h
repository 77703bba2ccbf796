// Internal to leapscope_datasets: resampling a stack of slices that is not a regular grid (a
// tilted gantry, unequal slice spacing, a sheared direction matrix) onto one.
#pragma once

#include "renderer/util/progress.h"
#include "renderer/volume.h"

#include <glm/vec2.hpp>
#include <glm/vec3.hpp>

#include <string>
#include <vector>

namespace leapscope::detail {

// Parallel slices of one size: voxel (i, j) of slice k is at
// corner[k] + i * pixelMm.x * row + j * pixelMm.y * col (world, mm). row and col are unit and
// orthogonal; the slices are ordered along normal = cross(row, col) with strictly increasing
// dot(corner[k], normal). Steps need not be equal, nor along the normal.
struct SliceStack {
    glm::dvec3 row{1.0, 0.0, 0.0}, col{0.0, 1.0, 0.0};
    glm::dvec2 pixelMm{1.0};
    std::vector<glm::dvec3> corner;
    glm::dvec3 normal() const;
};

// How far the stack is from a regular grid, as the reader is told.
struct StackRegularity {
    double typicalStepMm = 0.0;   // median step along the normal
    double maxTiltMm = 0.0;       // largest in-plane offset of a corner from the straight stack
    double maxStepErrorMm = 0.0;  // largest |step - typicalStepMm| along the normal
    bool regular = false;         // both within 1e-3 of a pixel / of the step: load as is
};
StackRegularity regularity(const SliceStack& stack);

// Resamples `slices` (voxel (i, j, k) is pixel (i, j) of slice k, placement ignored) onto the
// regular grid with direction (row, col, normal), the slices' pixel spacing in-plane and
// `stepMm` along the normal, covering every slice's extent. Each output voxel is bilinear in
// the two slices that bracket it along the normal, at its own in-plane position in each, and
// linear between them; where a slice does not cover the position, or no slice brackets it, the
// voxel gets `fill`. Integer types are rounded. `note` says what was done, for the user.
Volume resampleSliceStack(const Volume& slices, const SliceStack& stack, double stepMm, double fill,
                          const ProgressCallback& progress, std::string& note);

}  // namespace leapscope::detail
