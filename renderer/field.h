// A continuous scalar field in world millimetres: the function a synthetic volume samples, which
// the truth renderer (truth.h) casts rays through instead of the voxels. The synthetic scenes
// provide theirs (datasets/fields.h).
#pragma once

#include <glm/vec3.hpp>

#include <limits>

namespace leapscope {

class ScalarField {
  public:
    virtual ~ScalarField() = default;

    // The field's value at a world position (mm).
    virtual double value(const glm::dvec3& worldMm) const = 0;
    // Its gradient there, in value per mm.
    virtual glm::dvec3 gradient(const glm::dvec3& worldMm) const = 0;
    // An upper bound on |gradient| over all of space (value per mm), or +infinity when none is
    // known. The truth renderer uses it to skip exactly the samples that cannot reach an
    // opaque value; a bound that is too small would make the truth wrong. A field with steps
    // (the synthetic colon's, datasets/fields.h) bounds its differentiable part: the truth may
    // then step over a visible sliver behind a step, for at most one skip (a fraction of a
    // millimetre), as any lattice of samples can.
    virtual double lipschitz() const { return std::numeric_limits<double>::infinity(); }
};

}  // namespace leapscope
