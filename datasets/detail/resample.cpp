#include "datasets/detail/resample.h"

#include <glm/geometric.hpp>
#include <glm/mat3x3.hpp>
#include <tbb/blocked_range.h>
#include <tbb/parallel_for.h>

#include <algorithm>
#include <atomic>
#include <cmath>
#include <limits>
#include <mutex>
#include <sstream>
#include <stdexcept>
#include <type_traits>

namespace leapscope::detail {

glm::dvec3 SliceStack::normal() const { return glm::cross(row, col); }

namespace {

// Slice k's place in the stack's frame: its in-plane offset from slice 0 (u along row, v along
// col, mm) and its position s along the normal (mm).
struct SlicePlace {
    double u, v, s;
};

std::vector<SlicePlace> places(const SliceStack& st) {
    const glm::dvec3 n = st.normal();
    std::vector<SlicePlace> p;
    p.reserve(st.corner.size());
    for (const glm::dvec3& c : st.corner) {
        const glm::dvec3 d = c - st.corner.front();
        p.push_back({glm::dot(d, st.row), glm::dot(d, st.col), glm::dot(c, n)});
    }
    return p;
}

double median(std::vector<double> v) {
    if (v.empty()) return 0.0;
    const size_t m = v.size() / 2;
    std::nth_element(v.begin(), v.begin() + std::ptrdiff_t(m), v.end());
    return v[m];
}

}  // namespace

StackRegularity regularity(const SliceStack& st) {
    StackRegularity r;
    const std::vector<SlicePlace> p = places(st);
    std::vector<double> steps;
    for (size_t k = 1; k < p.size(); ++k) steps.push_back(p[k].s - p[k - 1].s);
    r.typicalStepMm = median(steps);
    for (size_t k = 0; k < p.size(); ++k) {
        r.maxTiltMm = std::max(r.maxTiltMm, std::hypot(p[k].u, p[k].v));
        if (k > 0)
            r.maxStepErrorMm = std::max(r.maxStepErrorMm, std::abs(steps[k - 1] - r.typicalStepMm));
    }
    const double pixel = std::min(st.pixelMm.x, st.pixelMm.y);
    r.regular = r.maxTiltMm <= 1e-3 * pixel && r.maxStepErrorMm <= 1e-3 * r.typicalStepMm;
    return r;
}

namespace {

// The output grid: in-plane the union of the slices' rectangles, along the normal from the
// first slice to the last.
struct OutputGrid {
    glm::i64vec3 dims;
    double u0, v0, s0;  // position of voxel (0, 0, 0) in the stack's frame
    glm::dvec3 origin;  // the same in the world
};

OutputGrid outputGrid(const Volume& slices, const SliceStack& st, const std::vector<SlicePlace>& p,
                      double stepMm) {
    const glm::i64vec3 n = slices.dims();
    double uMin = std::numeric_limits<double>::infinity(), uMax = -uMin, vMin = uMin, vMax = -uMin;
    for (const SlicePlace& q : p) {
        uMin = std::min(uMin, q.u);
        uMax = std::max(uMax, q.u + double(n.x - 1) * st.pixelMm.x);
        vMin = std::min(vMin, q.v);
        vMax = std::max(vMax, q.v + double(n.y - 1) * st.pixelMm.y);
    }
    OutputGrid g;
    // Enough voxels to reach the far edge (voxels past it get the fill); the 1e-6 keeps an
    // extent that is a whole number of steps from gaining a voxel by rounding.
    const auto count = [](double extent, double step) {
        return int64_t(std::ceil(extent / step - 1e-6)) + 1;
    };
    g.dims = {count(uMax - uMin, st.pixelMm.x), count(vMax - vMin, st.pixelMm.y),
              count(p.back().s - p.front().s, stepMm)};
    if (g.dims.x > kMaxAxisVoxels || g.dims.y > kMaxAxisVoxels || g.dims.z > kMaxAxisVoxels) {
        throw std::invalid_argument("the resampled grid would be too large");
    }
    // A scanner's tilt (up to 30 degrees) or uneven steps grow the grid by a small factor; a
    // header whose shear grows it 64 times (a fuzzed NIfTI of a few hundred bytes asked for
    // 121 GB) describes no scan, and must not make leapscope allocate what its file cannot hold.
    const double voxels = double(g.dims.x) * double(g.dims.y) * double(g.dims.z);
    const double limit = 64.0 * double(slices.voxelCount()) + double(1 << 20);
    if (voxels > limit) {
        throw std::invalid_argument(
            "the resampled grid (" + std::to_string(g.dims.x) + " x " + std::to_string(g.dims.y) +
            " x " + std::to_string(g.dims.z) + ") would be over 64 times the " +
            std::to_string(slices.voxelCount()) + " voxels of the slices: a shear this strong "
            "is not a scan");
    }
    g.u0 = uMin;
    g.v0 = vMin;
    g.s0 = p.front().s;
    g.origin = st.corner.front() + uMin * st.row + vMin * st.col;
    return g;
}

// Bilinear sample of slice k at in-plane index position (x, y) with the Volume border policy,
// or false outside the slice's extent.
template <typename T>
bool slicePixel(const T* data, glm::i64vec3 n, int64_t k, double x, double y, double& out) {
    if (!(x >= -0.5 && x <= double(n.x) - 0.5 && y >= -0.5 && y <= double(n.y) - 0.5)) {
        return false;
    }
    x = std::clamp(x, 0.0, double(n.x - 1));
    y = std::clamp(y, 0.0, double(n.y - 1));
    const int64_t x0 = std::min<int64_t>(int64_t(x), std::max<int64_t>(n.x - 2, 0));
    const int64_t y0 = std::min<int64_t>(int64_t(y), std::max<int64_t>(n.y - 2, 0));
    const int64_t x1 = std::min(x0 + 1, n.x - 1), y1 = std::min(y0 + 1, n.y - 1);
    const double tx = x - double(x0), ty = y - double(y0);
    const T* s = data + n.x * n.y * k;
    const double a = s[x0 + n.x * y0], b = s[x1 + n.x * y0];
    const double c = s[x0 + n.x * y1], d = s[x1 + n.x * y1];
    const double top = a + tx * (b - a), bottom = c + tx * (d - c);
    out = top + ty * (bottom - top);
    return true;
}

template <typename T>
T toVoxel(double v) {
    if constexpr (std::is_floating_point_v<T>) {
        return static_cast<T>(v);
    } else {
        const double lo = std::numeric_limits<T>::lowest(), hi = std::numeric_limits<T>::max();
        return static_cast<T>(std::lround(std::clamp(v, lo, hi)));
    }
}

// Output voxel (i, j, m) at s = s0 + m * step: bilinear in the slices k and k + 1 that bracket s.
template <typename T>
void resampleLayer(const Volume& slices, const SliceStack& st, const std::vector<SlicePlace>& p,
                   const OutputGrid& g, double stepMm, double fill, int64_t m, T* out) {
    const double s = g.s0 + double(m) * stepMm;
    const auto above = std::upper_bound(p.begin(), p.end(), s,
                                        [](double v, const SlicePlace& q) { return v < q.s; });
    const int64_t k1 = std::clamp<int64_t>(above - p.begin(), 1, int64_t(p.size()) - 1),
                  k0 = k1 - 1;
    const double raw = (s - p[size_t(k0)].s) / (p[size_t(k1)].s - p[size_t(k0)].s);
    // Past the last slice (the grid's far end) no slice brackets the voxel: fill.
    const bool bracketed = raw >= 0.0 && raw <= 1.0 + 1e-9;
    const double w = std::clamp(raw, 0.0, 1.0);
    const T* data = slices.data<T>();
    const glm::i64vec3 n = slices.dims();
    for (int64_t j = 0; j < g.dims.y; ++j) {
        const double v = g.v0 + double(j) * st.pixelMm.y;
        for (int64_t i = 0; i < g.dims.x; ++i) {
            const double u = g.u0 + double(i) * st.pixelMm.x;
            double a = fill, b = fill;
            const bool inA = slicePixel(data, n, k0, (u - p[size_t(k0)].u) / st.pixelMm.x,
                                        (v - p[size_t(k0)].v) / st.pixelMm.y, a);
            const bool inB = slicePixel(data, n, k1, (u - p[size_t(k1)].u) / st.pixelMm.x,
                                        (v - p[size_t(k1)].v) / st.pixelMm.y, b);
            // On a slice itself only that slice matters (exact values where no resampling is
            // needed, and no fill where the neighbour does not reach).
            double value = fill;
            if (!bracketed) {
                // fill
            } else if (w == 0.0 && inA) {
                value = a;
            } else if (w == 1.0 && inB) {
                value = b;
            } else if (inA && inB) {
                value = a + w * (b - a);
            }
            out[i + g.dims.x * (j + g.dims.y * m)] = toVoxel<T>(value);
        }
    }
}

std::string describe(const StackRegularity& r, const OutputGrid& g, double stepMm) {
    std::ostringstream s;
    s.precision(3);
    s << "resampled onto a regular grid of " << g.dims.x << " x " << g.dims.y << " x " << g.dims.z
      << " voxels, " << stepMm << " mm between slices (trilinear): ";
    if (r.maxTiltMm > 0.0)
        s << "the slices are shifted in-plane by up to " << r.maxTiltMm
          << " mm (gantry tilt or shear)";
    if (r.maxTiltMm > 0.0 && r.maxStepErrorMm > 0.0) s << " and ";
    if (r.maxStepErrorMm > 0.0)
        s << "the steps between slices differ by up to " << r.maxStepErrorMm << " mm";
    return s.str();
}

}  // namespace

Volume resampleSliceStack(const Volume& slices, const SliceStack& st, double stepMm, double fill,
                          const ProgressCallback& progress, std::string& note) {
    if (st.corner.size() != size_t(slices.dims().z) || st.corner.size() < 2) {
        throw std::invalid_argument("resampling needs one corner per slice and two slices");
    }
    const std::vector<SlicePlace> p = places(st);
    for (size_t k = 1; k < p.size(); ++k) {
        if (!(p[k].s > p[k - 1].s)) throw std::invalid_argument("slices are not in order");
    }
    const OutputGrid g = outputGrid(slices, st, p, stepMm);
    Volume out(slices.type(), g.dims, glm::dvec3(st.pixelMm, stepMm), g.origin,
               glm::dmat3(st.row, st.col, st.normal()));
    std::mutex reportMutex;
    std::atomic<int64_t> done{0};
    int64_t reported = 0;  // under reportMutex: keeps the fractions non-decreasing
    dispatchVoxelType(slices.type(), [&](auto* tag) {
        using T = std::remove_pointer_t<decltype(tag)>;
        T* dst = out.data<T>();
        tbb::parallel_for(tbb::blocked_range<int64_t>(0, g.dims.z), [&](const auto& r) {
            for (int64_t m = r.begin(); m != r.end(); ++m) {
                resampleLayer<T>(slices, st, p, g, stepMm, fill, m, dst);
                const int64_t d = ++done;
                if (progress && d < g.dims.z) {
                    std::lock_guard<std::mutex> lock(reportMutex);
                    if (d > reported) progress(double(d) / double(g.dims.z));
                    reported = std::max(reported, d);
                }
            }
        });
    });
    if (progress) progress(1.0);
    note = describe(regularity(st), g, stepMm);
    return out;
}

}  // namespace leapscope::detail
