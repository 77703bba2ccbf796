// Transfer functions: piecewise-linear RGBA over the scalar value, post-classified.
//
// Post-classification: the renderer interpolates the scalar value first and classifies the
// interpolated value (not the classified voxels). Colour and opacity are in 0..1; opacity is
// "per reference step": a sample at step dt gets alpha' = 1 - (1 - alpha)^(dt / dtRef), so
// the image converges as the step shrinks.
//
// For speed the renderer tabulates the function once per frame (detail/classified_table.h:
// microseconds, so the transfer function may change every frame).
#pragma once

#include <glm/vec4.hpp>

#include <cstdint>
#include <string>
#include <vector>

namespace leapscope {

struct TfPoint {
    double value = 0.0;    // scalar value, in the volume's units (HU for CT)
    glm::vec4 rgba{0.0f};  // colour and opacity, each 0..1
};

class TransferFunction {
  public:
    TransferFunction() = default;
    // Throws std::invalid_argument when there is no point, values are not finite or not
    // non-decreasing, or a component is outside 0..1.
    explicit TransferFunction(std::vector<TfPoint> points);

    const std::vector<TfPoint>& points() const { return points_; }
    // The exact piecewise-linear function (constant beyond the first and last points).
    glm::vec4 evaluate(double value) const;

  private:
    std::vector<TfPoint> points_{{0.0, glm::vec4(0.0f)}};
};

// The presets a scene or the window may name: "colon" (CT colonography: air clear, the mucosa
// opaque and flesh-coloured) and "bone". Throws std::invalid_argument naming the choices.
TransferFunction transferFunctionPreset(const std::string& name);

}  // namespace leapscope
