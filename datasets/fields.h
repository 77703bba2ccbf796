// The continuous functions the synthetic scenes sample (synthetic.h), as ScalarFields
// (renderer/field.h): the truth renderer casts rays through these instead of the voxels, so that
// the difference measures reconstruction error. Each is the one implementation its generator
// samples, in the generator's world coordinates.
#pragma once

#include "datasets/synthetic.h"
#include "renderer/field.h"

#include <memory>

namespace leapscope {

namespace detail {
struct ColonModel;  // colon.cpp
}

// The noise-free Hounsfield units that generateColon(params) samples: its voxel (i, j, k) is
// round(value((i, j, k) * spacing) + noise) with noise in [-4, 4] HU (the volume's origin is 0
// and its direction the identity). Defined over all of space: away from the volume it is the
// same function, fat far from the colon. Construction rebuilds the course and the nearest-axis
// search grid but samples no voxels. Throws std::invalid_argument as generateColon does for an
// extent it rejects or a spacing that is not positive.
class ColonField : public ScalarField {
  public:
    explicit ColonField(const ColonParams& params);

    double value(const glm::dvec3& worldMm) const override;
    // Central differences (the field is built from nearest-point searches and clamped B-spline
    // edges, whose derivatives are not worth writing out).
    glm::dvec3 gradient(const glm::dvec3& worldMm) const override;
    // Derived from the model's own radii, fold weights, axis curve and frames (colon.cpp);
    // +infinity where the derivation fails (voxels about as wide as the lumen). It bounds the
    // gradient wherever the field is differentiable, but for the inner walls of the tightest
    // bends, beyond half their curvature radius from the axis, where the field can also step,
    // and where two parts of the course far apart along it are equally near (colon.cpp says
    // where); no Lipschitz bound covers a step.
    double lipschitz() const override;
    // The centreline and polyps, identical to generateColon(params).truth.
    const ColonTruth& truth() const;

  private:
    std::shared_ptr<const detail::ColonModel> model_;
};

// makeSphere's ball: value * smoothstep(0.5 - (|p - centre| - radius)), clamped to [0, 1], in
// voxel units (spacing 1, origin 0: world = index).
class SphereField : public ScalarField {
  public:
    SphereField(glm::dvec3 centerVoxels, double radiusVoxels, double value = 1.0)
        : center_(centerVoxels), radius_(radiusVoxels), value_(value) {}

    double value(const glm::dvec3& p) const override;
    glm::dvec3 gradient(const glm::dvec3& p) const override;
    // |value| * 1.5, the smoothstep's steepest slope (at the surface), attained.
    double lipschitz() const override;

  private:
    glm::dvec3 center_;
    double radius_, value_;
};

// makeLinearRamp's offset + dot(gradient, p) (world = index).
class LinearRampField : public ScalarField {
  public:
    LinearRampField(glm::dvec3 gradient, double offset = 0.0)
        : gradient_(gradient), offset_(offset) {}

    double value(const glm::dvec3& p) const override;
    glm::dvec3 gradient(const glm::dvec3&) const override { return gradient_; }
    double lipschitz() const override;

  private:
    glm::dvec3 gradient_;
    double offset_;
};

// marschnerLobb(p, fM, alpha) in the signal's coordinates, which makeMarschnerLobb's volume
// uses as world coordinates (origin -1, spacing 2 / (n - 1)).
class MarschnerLobbField : public ScalarField {
  public:
    explicit MarschnerLobbField(const MarschnerLobbParams& params = MarschnerLobbParams())
        : fM_(params.fM), alpha_(params.alpha) {}

    double value(const glm::dvec3& p) const override;
    glm::dvec3 gradient(const glm::dvec3& p) const override;
    double lipschitz() const override;

  private:
    double fM_, alpha_;
};

}  // namespace leapscope
