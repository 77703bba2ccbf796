// Internal to leapscope_datasets: the noise-free synthetic colon, built once from the
// parameters, that generateColon samples into voxels and ColonField (fields.h) exposes.
#pragma once

#include "datasets/synthetic.h"

#include <glm/vec3.hpp>

#include <cstdint>
#include <memory>

namespace leapscope::detail {

struct ColonModel;

// The course, folds, polyps and nearest-axis search grid for these parameters: everything but
// the voxels. Throws std::invalid_argument for an extent generateColon rejects or a spacing that
// is not positive.
std::shared_ptr<const ColonModel> buildColonModel(const ColonParams& params);

// The noise-free value (HU) at a world point (mm), anywhere in space.
double colonHu(const ColonModel& model, const glm::dvec3& p);
// An upper bound on |grad colonHu| wherever it is differentiable (colon.cpp derives it).
double colonLipschitz(const ColonModel& model);
const ColonTruth& colonTruth(const ColonModel& model);
// The seed of generateColon's voxel noise: the generator's draw after the polyps.
uint64_t colonNoiseSeed(const ColonModel& model);

}  // namespace leapscope::detail
