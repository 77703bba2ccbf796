#include "renderer/detail/classified_table.h"

#include <algorithm>
#include <cmath>

namespace leapscope::detail {

ClassifiedTable::ClassifiedTable(const TransferFunction& tf, double dtOverRef, float relError)
    : relError_(relError) {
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

}  // namespace leapscope::detail
