// Small summaries of measured values, shared by the benchmark and the error reports.
#pragma once

#include <algorithm>
#include <limits>
#include <vector>

namespace leapscope {

// The arithmetic mean; NaN for no values.
inline double mean(const std::vector<double>& v) {
    if (v.empty()) return std::numeric_limits<double>::quiet_NaN();
    double sum = 0.0;
    for (double x : v) sum += x;
    return sum / double(v.size());
}

// The q-quantile (q in [0, 1]) with linear interpolation between order statistics; NaN for no
// values.
inline double percentile(std::vector<double> v, double q) {
    if (v.empty()) return std::numeric_limits<double>::quiet_NaN();
    std::sort(v.begin(), v.end());
    const double pos = q * double(v.size() - 1);
    const size_t i = static_cast<size_t>(pos);
    const double f = pos - double(i);
    return i + 1 < v.size() ? v[i] + f * (v[i + 1] - v[i]) : v[i];
}

}  // namespace leapscope
