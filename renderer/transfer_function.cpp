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

ClassifiedTable::ClassifiedTable(const TransferFunction& tf, double dtOverRef) {
    const auto& pts = tf.points();
    double lo = pts.front().value, hi = pts.back().value;
    // Table resolution: at least 4 entries across the narrowest non-degenerate segment, so
    // narrow opacity bands survive tabulation; 4096 to 65536 entries.
    double narrowest = hi - lo;
    for (size_t i = 1; i < pts.size(); ++i) {
        const double w = pts[i].value - pts[i - 1].value;
        if (w > 0.0) narrowest = std::min(narrowest, w);
    }
    if (!(hi > lo)) {  // a single value: a step function around it
        lo -= 0.5;
        hi += 0.5;
        narrowest = 1.0;
    }
    const double wanted = 4.0 * (hi - lo) / narrowest + 3.0;
    const int n = static_cast<int>(std::clamp(wanted, 4096.0, 65536.0));
    // One extra entry beyond each end point, where the function is constant: a value clamped
    // to the table's end then interpolates two equal entries, so the empty-range test (which
    // reads both entries of a segment) is exact there too.
    const double pad = (hi - lo) / (n - 3);
    lo -= pad;
    hi += pad;

    lo_ = static_cast<float>(lo);
    scale_ = static_cast<float>((n - 1) / (hi - lo));
    maxPos_ = static_cast<float>(n - 1);
    lastSegment_ = n - 2;
    rgba_.resize(n);
    for (int e = 0; e < n; ++e) {
        const double v = lo + (hi - lo) * e / (n - 1);
        glm::vec4 c = tf.evaluate(v);
        // Opacity correction in double; an opacity of exactly 0 stays exactly 0 and 1 stays 1.
        const double a = c.a;
        c.a = static_cast<float>(a >= 1.0 ? 1.0 : 1.0 - std::pow(1.0 - a, dtOverRef));
        rgba_[e] = c;
    }
    nextOpaque_.resize(n + 1);
    nextOpaque_[n] = n;
    for (int e = n - 1; e >= 0; --e) nextOpaque_[e] = rgba_[e].a > 0.0f ? e : nextOpaque_[e + 1];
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
        return TransferFunction({{-1000, {0, 0, 0, 0}}, {150, {0.9f, 0.85f, 0.75f, 0}},
                                 {400, {0.95f, 0.9f, 0.8f, 0.8f}}, {3000, {1, 1, 1, 1}}});
    }
    throw std::invalid_argument("unknown preset '" + name + "' (choose colon or bone)");
}

}  // namespace leapscope
