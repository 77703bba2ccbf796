#include "renderer/transfer_function.h"

#include <algorithm>
#include <cmath>
#include <sstream>
#include <stdexcept>

namespace leapscope {

TransferFunction::TransferFunction(std::vector<TfPoint> points) : points_(std::move(points)) {
    if (points_.empty()) throw std::invalid_argument("transfer function needs at least one point");
    for (size_t i = 0; i < points_.size(); ++i) {
        const TfPoint& p = points_[i];
        std::ostringstream where;
        where << "transfer function point " << i << " (value " << p.value << ")";
        // The classified table holds its range in float: keep it, and its width, far inside.
        if (!(std::abs(p.value) <= 1e30)) {
            throw std::invalid_argument(where.str() + ": value must be a number within +-1e30");
        }
        if (i > 0 && p.value < points_[i - 1].value) {
            throw std::invalid_argument(where.str() + ": values must be non-decreasing");
        }
        for (int c = 0; c < 4; ++c) {
            if (!(p.rgba[c] >= 0.0f && p.rgba[c] <= 1.0f)) {
                throw std::invalid_argument(where.str() + ": colour and opacity must be in 0..1");
            }
        }
    }
}

glm::vec4 TransferFunction::evaluate(double v) const {
    if (v <= points_.front().value) return points_.front().rgba;
    if (v >= points_.back().value) return points_.back().rgba;
    // First point with value > v; the segment is [it-1, it].
    auto it = std::upper_bound(points_.begin(), points_.end(), v,
                               [](double x, const TfPoint& p) { return x < p.value; });
    const TfPoint& a = *(it - 1);
    const TfPoint& b = *it;
    const double t = (v - a.value) / (b.value - a.value);  // b.value > a.value here
    return glm::vec4(glm::dvec4(a.rgba) + t * (glm::dvec4(b.rgba) - glm::dvec4(a.rgba)));
}

TransferFunction transferFunctionPreset(const std::string& name) {
    if (name == "colon") {
        // Air (-1000 HU) clear; the air/mucosa boundary crosses -500..-200 HU and turns opaque
        // and flesh-coloured; everything denser stays opaque.
        return TransferFunction({{-1000, {0, 0, 0, 0}},
                                 {-500, {0.9f, 0.6f, 0.5f, 0}},
                                 {-200, {0.85f, 0.55f, 0.45f, 0.9f}},
                                 {3000, {1, 1, 1, 1}}});
    }
    if (name == "bone") {
        return TransferFunction({{-1000, {0, 0, 0, 0}},
                                 {150, {0.9f, 0.85f, 0.75f, 0}},
                                 {400, {0.95f, 0.9f, 0.8f, 0.8f}},
                                 {3000, {1, 1, 1, 1}}});
    }
    throw std::invalid_argument("unknown preset '" + name + "' (choose colon or bone)");
}

}  // namespace leapscope
