// The synthetic colon (see synthetic.h).
//
// Construction. A centripetal Catmull-Rom spline through hand-placed control points (normalised
// to the volume's inner box, jittered by the seed) is resampled every ~1 mm of arc length; that
// polyline is the truth centreline. Each sample carries a lumen radius, a haustra weight and a
// rotation-minimising frame, whose angle around the axis places the haustral folds between the
// three taeniae. Each voxel then needs its nearest point on the axis: a grid of 4 mm cells lists,
// per cell, the only axis segments that can be nearest to a point of the cell, so a voxel tests a
// handful of segments instead of the whole course, and cells far from the colon are plain fat.
#include "datasets/synthetic.h"
#include "renderer/util/catmull_rom.h"

#include <glm/common.hpp>
#include <oneapi/tbb/blocked_range.h>
#include <oneapi/tbb/parallel_for.h>

#include <algorithm>
#include <atomic>
#include <bit>
#include <cmath>
#include <limits>
#include <mutex>
#include <numbers>
#include <stdexcept>

namespace leapscope {

namespace {

constexpr double kPi = std::numbers::pi;
constexpr double kSampleMm = 1.0;      // truth centreline spacing
constexpr int kSegmentSamples = 4;     // axis segments for the distance search span 4 samples
constexpr double kCellMm = 4.0;        // candidate grid cell size
constexpr double kMinRadiusMm = 10.0;  // lumen radius bounds before scaling
constexpr double kMaxRadiusMm = 30.0;
constexpr double kPadMm = 3.0;      // fat kept between the wall and the box or another part
constexpr double kFoldDepth = 0.3;  // fold height as a fraction of the local radius
constexpr double kFoldHalfWidthMm = 3.5;
constexpr double kFoldSpacingMm[2] = {15.0, 25.0};
constexpr double kPolypRadiusMm[2] = {3.0, 10.0};
constexpr double kNoiseHu = 4.0;  // noise is triangular in [-kNoiseHu, kNoiseHu]

// The course in the inner box, [0, 1]^3 with x patient right to left, y anterior to posterior,
// z inferior to superior; radius in mm; haustra weight (folds are strongest in the ascending and
// transverse colon, fade in the sigmoid and are absent in the rectum).
struct ControlPoint {
    glm::dvec3 p;
    double radiusMm;
    double haustra;
};
// clang-format off
const ControlPoint kCourse[] = {
    {{0.10, 0.45, 0.04}, 27, 0.3},  // caecum, blind end
    {{0.08, 0.52, 0.18}, 30, 0.8},  // caecum
    {{0.07, 0.62, 0.42}, 26, 1.0},  // ascending colon
    {{0.09, 0.66, 0.68}, 24, 1.0},
    {{0.17, 0.52, 0.90}, 23, 1.0},  // hepatic flexure
    {{0.32, 0.28, 0.86}, 22, 1.0},  // transverse colon, sagging anteriorly
    {{0.52, 0.08, 0.74}, 21, 1.0},
    {{0.72, 0.22, 0.86}, 20, 1.0},
    {{0.88, 0.50, 0.98}, 18, 1.0},  // splenic flexure
    {{0.93, 0.72, 0.72}, 16, 0.9},  // descending colon
    {{0.91, 0.70, 0.42}, 15, 0.8},
    {{0.83, 0.52, 0.18}, 13, 0.6},  // sigmoid colon
    {{0.64, 0.26, 0.12}, 12, 0.5},
    {{0.50, 0.28, 0.38}, 12, 0.5},
    {{0.40, 0.46, 0.34}, 12, 0.4},
    {{0.44, 0.64, 0.10}, 14, 0.2},
    {{0.52, 0.82, 0.04}, 18, 0.0},  // rectum
    {{0.54, 0.92, 0.00}, 16, 0.0},
};
// clang-format on
constexpr int kControlCount = int(sizeof(kCourse) / sizeof(kCourse[0]));

double dot(const glm::dvec3& a, const glm::dvec3& b) { return a.x * b.x + a.y * b.y + a.z * b.z; }
double length(const glm::dvec3& a) { return std::sqrt(dot(a, a)); }
glm::dvec3 normalize(const glm::dvec3& a) { return a / length(a); }
glm::dvec3 cross(const glm::dvec3& a, const glm::dvec3& b) {
    return {a.y * b.z - a.z * b.y, a.z * b.x - a.x * b.z, a.x * b.y - a.y * b.x};
}
double smoothstep01(double t) {
    t = std::clamp(t, 0.0, 1.0);
    return t * t * (3.0 - 2.0 * t);
}

// The lumen axis with everything the voxel pass needs per ~1 mm sample.
struct Course {
    std::vector<glm::dvec3> point, normal, binormal;
    std::vector<double> radius;   // lumen radius without folds, mm (scaled)
    std::vector<double> haustra;  // fold weight in [0, 1]
    double step = kSampleMm;      // arc length between samples
    double scale = 1.0;           // radius scale chosen to fit the box
};

struct Folds {
    std::vector<double> at[3];  // fold positions (arc length, mm) per sector between taeniae
};

// The control points placed in the volume's inner box, jittered by the seed.
struct Controls {
    glm::dvec3 lo;  // the inner box's corner (mm); the same margin at the far side
    std::vector<glm::dvec3> point;
    std::vector<double> radiusMm, haustra;
};

Controls placeControls(const ColonParams& params, SplitMix64& rng) {
    const glm::dvec3 extent = (glm::dvec3(params.dims) - 1.0) * params.spacing;
    Controls c;
    glm::dvec3 size;
    for (int a = 0; a < 3; ++a) {
        c.lo[a] = std::min(kMaxRadiusMm + kColonWallMm + kPadMm, 0.22 * extent[a]);
        size[a] = extent[a] - 2.0 * c.lo[a];
    }
    for (const ControlPoint& cp : kCourse) {
        glm::dvec3 p = cp.p;
        for (int a = 0; a < 3; ++a) p[a] = std::clamp(p[a] + rng.uniform(-0.02, 0.02), 0.0, 1.0);
        c.point.push_back(c.lo + p * size);
        c.radiusMm.push_back(cp.radiusMm * rng.uniform(0.92, 1.08));
        c.haustra.push_back(cp.haustra);
    }
    return c;
}

// Samples every ~kSampleMm of arc length along the spline through the control points, with
// their radius (unscaled) and haustra weight.
Course sampleCourse(const Controls& controls, SplitMix64& rng) {
    const std::vector<glm::dvec3>& cp = controls.point;
    const auto controlAt = [&](int i) {
        if (i < 0) return 2.0 * cp[0] - cp[1];
        if (i >= kControlCount) return 2.0 * cp[kControlCount - 1] - cp[kControlCount - 2];
        return cp[size_t(i)];
    };
    const auto evalAt = [&](double u) {  // u in [0, kControlCount - 1]
        const int s = std::min(int(u), kControlCount - 2);
        return centripetalCatmullRom(controlAt(s - 1), controlAt(s), controlAt(s + 1),
                                     controlAt(s + 2), u - s);
    };

    // Arc length table over the spline parameter, then samples at equal arc length.
    constexpr int kDense = 256;
    const int denseCount = (kControlCount - 1) * kDense + 1;
    std::vector<double> arc(size_t(denseCount), 0.0);
    glm::dvec3 prev = evalAt(0.0);
    for (int d = 1; d < denseCount; ++d) {
        const glm::dvec3 q = evalAt(double(d) / kDense);
        arc[size_t(d)] = arc[size_t(d - 1)] + length(q - prev);
        prev = q;
    }
    const double total = arc.back();
    const int n = std::max(2, int(std::lround(total / kSampleMm)) + 1);
    Course course;
    course.step = total / (n - 1);
    const std::vector<double>& cr = controls.radiusMm;
    const std::vector<double>& ch = controls.haustra;
    const double phase1 = rng.uniform(0.0, 2.0 * kPi), phase2 = rng.uniform(0.0, 2.0 * kPi);
    for (int i = 0; i < n; ++i) {
        const double s = i * course.step;
        const size_t d = std::min<size_t>(
            size_t(std::upper_bound(arc.begin(), arc.end(), s) - arc.begin()), arc.size() - 1);
        const double a0 = arc[d - 1], a1 = arc[d];
        const double u = (double(d - 1) + (a1 > a0 ? (s - a0) / (a1 - a0) : 0.0)) / kDense;
        course.point.push_back(evalAt(u));
        const int c = std::min(int(u), kControlCount - 2);
        const double w = smoothstep01(u - c);
        // Slow variation of the radius along the course, bounded to the stated range.
        const double wobble = 1.0 + 0.08 * std::sin(2.0 * kPi * s / 90.0 + phase1) +
                              0.05 * std::sin(2.0 * kPi * s / 37.0 + phase2);
        course.radius.push_back(
            std::clamp((cr[size_t(c)] * (1 - w) + cr[size_t(c + 1)] * w) * wobble, kMinRadiusMm,
                       kMaxRadiusMm));
        course.haustra.push_back(ch[size_t(c)] * (1 - w) + ch[size_t(c + 1)] * w);
    }
    return course;
}

// Rotation-minimising frames (normal, binormal) along the samples, by double reflection (Wang
// et al. 2008).
void addFrames(Course& course) {
    const int n = int(course.point.size());
    std::vector<glm::dvec3> tangent(static_cast<size_t>(n));
    for (int i = 0; i < n; ++i) {
        tangent[size_t(i)] = normalize(course.point[size_t(std::min(i + 1, n - 1))] -
                                       course.point[size_t(std::max(i - 1, 0))]);
    }
    glm::dvec3 r = cross(tangent[0], glm::dvec3(0, 0, 1));
    if (length(r) < 1e-3) r = cross(tangent[0], glm::dvec3(1, 0, 0));
    r = normalize(r);
    for (int i = 0; i < n; ++i) {
        course.normal.push_back(r);
        course.binormal.push_back(cross(tangent[size_t(i)], r));
        if (i + 1 == n) break;
        const glm::dvec3 v1 = course.point[size_t(i + 1)] - course.point[size_t(i)];
        const double c1 = dot(v1, v1);
        const glm::dvec3 rL = r - (2.0 / c1) * dot(v1, r) * v1;
        const glm::dvec3 tL = tangent[size_t(i)] - (2.0 / c1) * dot(v1, tangent[size_t(i)]) * v1;
        const glm::dvec3 v2 = tangent[size_t(i + 1)] - tL;
        const double c2 = dot(v2, v2);
        r = normalize(c2 > 1e-20 ? rL - (2.0 / c2) * dot(v2, rL) * v2 : rL);
    }
}

// One radius scale for the whole colon: the largest (at most 1) that keeps the wall inside the
// box (whose inner margin is `lo`) and every pair of parts that are far apart along the course
// from touching. Scales the radii by it.
void fitRadii(Course& course, const glm::dvec3& lo) {
    const int n = int(course.point.size());
    const double rMax = *std::max_element(course.radius.begin(), course.radius.end());
    double scale = 1.0;
    for (int a = 0; a < 3; ++a) scale = std::min(scale, (lo[a] - kColonWallMm - kPadMm) / rMax);
    for (int i = 0; i < n; i += kSegmentSamples) {
        for (int j = i + kSegmentSamples; j < n; j += kSegmentSamples) {
            const double ri = course.radius[size_t(i)], rj = course.radius[size_t(j)];
            if ((j - i) * course.step < 3.0 * (ri + rj) + 10.0) continue;  // same bend
            const double gap = length(course.point[size_t(i)] - course.point[size_t(j)]);
            scale = std::min(scale, (gap - 2.0 * kColonWallMm - kPadMm) / (ri + rj));
        }
    }
    if (!(scale > 0.05)) {
        throw std::invalid_argument("the volume is too small for the synthetic colon");
    }
    course.scale = scale;
    for (double& x : course.radius) x *= scale;
}

// The course: control points placed in the volume, the spline through them resampled by arc
// length, its frames, and the radii scaled to fit.
Course buildCourse(const ColonParams& params, SplitMix64& rng) {
    const Controls controls = placeControls(params, rng);
    Course course = sampleCourse(controls, rng);
    addFrames(course);
    fitRadii(course, controls.lo);
    return course;
}

Folds placeFolds(const Course& course, SplitMix64& rng) {
    Folds folds;
    const double total = course.step * double(course.point.size() - 1);
    for (auto& sector : folds.at) {
        for (double s = rng.uniform(5.0, 5.0 + kFoldSpacingMm[0]); s < total;
             s += rng.uniform(kFoldSpacingMm[0], kFoldSpacingMm[1])) {
            sector.push_back(s);
        }
    }
    return folds;
}

// Fold profile at arc length s in one sector: a raised cosine of half-width kFoldHalfWidthMm
// around the nearest fold; g in [0, 1] and its derivative along s.
void foldProfile(const std::vector<double>& at, double s, double& g, double& dg) {
    g = dg = 0.0;
    const auto it = std::lower_bound(at.begin(), at.end(), s);
    double nearest = std::numeric_limits<double>::infinity();
    if (it != at.end()) nearest = *it - s;
    if (it != at.begin() && s - *(it - 1) < std::abs(nearest)) nearest = *(it - 1) - s;
    if (std::abs(nearest) >= kFoldHalfWidthMm) return;
    const double x = kPi * nearest / kFoldHalfWidthMm;
    g = 0.5 * (1.0 + std::cos(x));
    dg = 0.5 * std::sin(x) * kPi / kFoldHalfWidthMm;
}

// Linear interpolation of a per-sample quantity at arc length s.
double sampleAt(const std::vector<double>& v, double step, double s) {
    const double f = std::clamp(s / step, 0.0, double(v.size() - 1));
    const size_t i = std::min(size_t(f), v.size() - 2);
    return v[i] + (v[i + 1] - v[i]) * (f - double(i));
}

std::vector<ColonTruth::Polyp> placePolyps(const Course& course, const Folds& folds,
                                           SplitMix64& rng) {
    std::vector<ColonTruth::Polyp> polyps;
    std::vector<double> placedAt;
    const double total = course.step * double(course.point.size() - 1);
    const int count = 6 + int(rng.next() % 5);
    // At least 30 mm apart along the course, closer only where the course is short.
    const double separation = std::min(30.0, 0.4 * total / count);
    for (int attempt = 0; attempt < 200 && int(polyps.size()) < count; ++attempt) {
        double s = rng.uniform(0.06 * total, 0.94 * total);
        const double theta = rng.uniform(0.0, 2.0 * kPi);
        const double rpU = rng.uniform(), embedU = rng.uniform();
        // Midway between two folds of its sector, so the wall there is at the plain radius.
        const auto& at = folds.at[std::min(2, int(theta / (2.0 * kPi / 3.0)))];
        const auto it = std::upper_bound(at.begin(), at.end(), s);
        if (it != at.begin() && it != at.end()) s = 0.5 * (*(it - 1) + *it);
        bool crowded = false;
        for (double other : placedAt) crowded = crowded || std::abs(other - s) < separation;
        if (crowded) continue;
        const size_t i = size_t(std::lround(s / course.step));
        const double r = sampleAt(course.radius, course.step, s);
        const double rpMax = std::min(kPolypRadiusMm[1], 0.45 * r);
        const double rp = rpMax <= kPolypRadiusMm[0]
                              ? rpMax
                              : kPolypRadiusMm[0] + rpU * (rpMax - kPolypRadiusMm[0]);
        // Sessile (centre on the wall, a hemisphere) to partly pedunculated (centre 0.4 rp in).
        const double embed = 0.4 * embedU;
        const size_t i0 = std::min(size_t(s / course.step), course.point.size() - 2);
        const glm::dvec3 axis = course.point[i0] + (course.point[i0 + 1] - course.point[i0]) *
                                                       (s / course.step - double(i0));
        const glm::dvec3 dir =
            std::cos(theta) * course.normal[i] + std::sin(theta) * course.binormal[i];
        polyps.push_back({axis + (r - embed * rp) * dir, rp});
        placedAt.push_back(s);
    }
    return polyps;
}

// Per-cell lists of the axis segments that can be nearest to a point in the cell (and are within
// `reach`), and of the polyps that can touch it.
struct CandidateGrid {
    glm::i64vec3 dims;
    std::vector<std::vector<int32_t>> segments;
    std::vector<uint32_t> polypMask;
};

double distanceToSegment(const glm::dvec3& p, const glm::dvec3& a, const glm::dvec3& b, double& t) {
    const glm::dvec3 ab = b - a;
    const double len2 = dot(ab, ab);
    t = len2 > 0.0 ? std::clamp(dot(p - a, ab) / len2, 0.0, 1.0) : 0.0;
    return length(p - (a + t * ab));
}

CandidateGrid buildCandidates(const glm::dvec3& extent, const std::vector<glm::dvec3>& axis,
                              const std::vector<ColonTruth::Polyp>& polyps, double reach,
                              double blend) {
    CandidateGrid grid;
    grid.dims = glm::i64vec3(glm::floor(extent / kCellMm)) + int64_t(1);
    const int64_t cells = grid.dims.x * grid.dims.y * grid.dims.z;
    grid.segments.resize(size_t(cells));
    grid.polypMask.assign(size_t(cells), 0u);
    const double halfDiag = 0.5 * std::sqrt(3.0) * kCellMm;
    const auto cellIndex = [&](int64_t x, int64_t y, int64_t z) {
        return size_t(x + grid.dims.x * (y + grid.dims.y * z));
    };

    // Every cell whose centre is within reach of a segment's bounding box gets it; in segment
    // order, so the lists (and the voxels' tie-breaking) do not depend on threads.
    const int32_t segCount = int32_t(axis.size()) - 1;
    for (int32_t s = 0; s < segCount; ++s) {
        const glm::dvec3 lo = glm::min(axis[size_t(s)], axis[size_t(s + 1)]) - reach - halfDiag;
        const glm::dvec3 hi = glm::max(axis[size_t(s)], axis[size_t(s + 1)]) + reach + halfDiag;
        glm::i64vec3 c0, c1;
        for (int a = 0; a < 3; ++a) {
            c0[a] = std::max<int64_t>(0, int64_t(std::ceil(lo[a] / kCellMm - 0.5)));
            c1[a] = std::min<int64_t>(grid.dims[a] - 1, int64_t(std::floor(hi[a] / kCellMm - 0.5)));
        }
        for (int64_t z = c0.z; z <= c1.z; ++z)
            for (int64_t y = c0.y; y <= c1.y; ++y)
                for (int64_t x = c0.x; x <= c1.x; ++x)
                    grid.segments[cellIndex(x, y, z)].push_back(s);
    }

    // Prune: a segment whose distance to the cell is more than the smallest upper bound on the
    // nearest distance cannot be nearest to any point in the cell.
    tbb::parallel_for(tbb::blocked_range<int64_t>(0, cells), [&](const auto& range) {
        for (int64_t c = range.begin(); c != range.end(); ++c) {
            const glm::i64vec3 ci(c % grid.dims.x, (c / grid.dims.x) % grid.dims.y,
                                  c / (grid.dims.x * grid.dims.y));
            const glm::dvec3 center = (glm::dvec3(ci) + 0.5) * kCellMm;
            for (size_t p = 0; p < polyps.size(); ++p) {
                if (length(center - polyps[p].centerMm) <= polyps[p].radiusMm + blend + halfDiag) {
                    grid.polypMask[size_t(c)] |= 1u << p;
                }
            }
            auto& list = grid.segments[size_t(c)];
            if (list.empty()) continue;
            std::vector<double> d(list.size());
            double bestUpper = std::numeric_limits<double>::infinity();
            for (size_t i = 0; i < list.size(); ++i) {
                double t;
                d[i] =
                    distanceToSegment(center, axis[size_t(list[i])], axis[size_t(list[i] + 1)], t);
                bestUpper = std::min(bestUpper, d[i] + halfDiag);
            }
            const double limit = std::min(bestUpper, reach);
            size_t kept = 0;
            for (size_t i = 0; i < list.size(); ++i) {
                if (d[i] - halfDiag <= limit) list[kept++] = list[i];
            }
            list.resize(kept);
            list.shrink_to_fit();
        }
    });
    return grid;
}

// Everything the voxel pass reads, and the noise-free value at a point.
struct ColonModel {
    const Course& course;
    const Folds& folds;
    const std::vector<ColonTruth::Polyp>& polyps;
    std::vector<glm::dvec3> axis;  // every kSegmentSamples-th centreline sample
    std::vector<double> axisArc;   // their arc lengths
    CandidateGrid grid;
    double blend = 1.0;  // partial-volume width, mm
    double reach = 0.0;  // beyond this distance from the axis everything is fat

    // Signed distance d (negative inside) to coverage in [0, 1], blended over one voxel.
    double inside(double d) const { return smoothstep01(0.5 - d / blend); }

    double hu(const glm::dvec3& p) const {
        // Nearest point on the axis among the cell's candidate segments.
        const glm::i64vec3 cell = glm::min(glm::i64vec3(p / kCellMm), grid.dims - int64_t(1));
        const size_t c = size_t(cell.x + grid.dims.x * (cell.y + grid.dims.y * cell.z));
        double best = std::numeric_limits<double>::infinity(), bestT = 0.0;
        size_t seg = 0;
        for (int32_t candidate : grid.segments[c]) {
            double t;
            const size_t sc = size_t(candidate);
            const double d = distanceToSegment(p, axis[sc], axis[sc + 1], t);
            if (d < best) {
                best = d;
                bestT = t;
                seg = sc;
            }
        }
        if (!(best <= reach)) return kFatHu;

        // Local radius, fold weight and angle around the axis from the 1 mm samples.
        const double s = axisArc[seg] + bestT * (axisArc[seg + 1] - axisArc[seg]);
        const double r0 = sampleAt(course.radius, course.step, s);
        const double w = sampleAt(course.haustra, course.step, s);
        const size_t at = std::min(size_t(std::lround(s / course.step)), course.point.size() - 1);
        const glm::dvec3 v = p - (axis[seg] + bestT * (axis[seg + 1] - axis[seg]));
        double theta = std::atan2(dot(v, course.binormal[at]), dot(v, course.normal[at]));
        if (theta < 0.0) theta += 2.0 * kPi;

        // Folds lie between the three taeniae (at 0, 120 and 240 degrees), highest midway.
        const int sector = std::min(2, int(theta / (2.0 * kPi / 3.0)));
        const double a = std::sin(1.5 * (theta - sector * 2.0 * kPi / 3.0));
        double g, dg;
        foldProfile(folds.at[sector], s, g, dg);
        const double r = r0 * (1.0 - kFoldDepth * w * a * g);
        // Dividing by the slope of the fold keeps the blend about one voxel wide on its flanks.
        const double drds = r0 * kFoldDepth * w * a * dg;
        const double dLumen = (best - r) / std::sqrt(1.0 + drds * drds);

        // Polyps displace air only; the wall's outer surface ignores folds and polyps.
        double dPolyp = std::numeric_limits<double>::infinity();
        for (uint32_t m = grid.polypMask[c]; m != 0; m &= m - 1) {
            const auto& q = polyps[size_t(std::countr_zero(m))];
            dPolyp = std::min(dPolyp, length(p - q.centerMm) - q.radiusMm);
        }
        const double air = inside(dLumen) * (1.0 - inside(dPolyp));
        const double tissue = inside(best - (r0 + kColonWallMm));
        return air * kAirHu + (1.0 - air) * (tissue * kWallHu + (1.0 - tissue) * kFatHu);
    }
};

}  // namespace

SyntheticColon generateColon(const ColonParams& params, const ProgressCallback& progress) {
    SyntheticColon out;
    const glm::dvec3 extent = (glm::dvec3(params.dims) - 1.0) * params.spacing;
    if (std::min({extent.x, extent.y, extent.z}) < kMinColonExtentMm ||
        std::max({extent.x, extent.y, extent.z}) > kMaxColonExtentMm) {
        throw std::invalid_argument("the synthetic colon needs " +
                                    std::to_string(int(kMinColonExtentMm)) + " to " +
                                    std::to_string(int(kMaxColonExtentMm)) +
                                    " mm of extent on every axis, (dims - 1) x spacing");
    }
    out.volume = Volume(VoxelType::I16, params.dims, params.spacing);  // validates dims, spacing

    SplitMix64 rng(SplitMix64::mix(params.seed ^ 0x636f6c6f6eull));
    const Course course = buildCourse(params, rng);
    const Folds folds = placeFolds(course, rng);
    out.truth.centerlineMm = course.point;
    out.truth.polyps = placePolyps(course, folds, rng);
    const uint64_t noiseSeed = rng.next();

    // The distance search runs on every kSegmentSamples-th sample; between them the polyline
    // strays from the 1 mm one by well under 0.1 mm at the course's tightest bends.
    std::vector<glm::dvec3> axis;
    std::vector<double> axisArc;
    for (size_t i = 0;; i = std::min(i + kSegmentSamples, course.point.size() - 1)) {
        axis.push_back(course.point[i]);
        axisArc.push_back(double(i) * course.step);
        if (i + 1 == course.point.size()) break;
    }
    // CT blurs an edge over about 1.5 mm. A blend of one voxel is not band-limited, and
    // trilinear iso-surfaces of it show the voxel grid as ripples; so 1.5 mm, kept between one
    // and two voxels (coarse test volumes keep their 3 mm wall).
    const double voxel = std::max({params.spacing.x, params.spacing.y, params.spacing.z});
    const double blend = std::clamp(1.5, voxel, 2.0 * voxel);
    const double rMax = *std::max_element(course.radius.begin(), course.radius.end());
    const double reach = rMax + kColonWallMm + blend;
    CandidateGrid grid = buildCandidates(extent, axis, out.truth.polyps, reach, blend);
    const ColonModel model{
        course, folds, out.truth.polyps, std::move(axis), std::move(axisArc), std::move(grid),
        blend,  reach};

    const glm::i64vec3 n = params.dims;
    int16_t* voxels = out.volume.data<int16_t>();
    const auto fillSlice = [&](int64_t k) {
        for (int64_t j = 0; j < n.y; ++j) {
            for (int64_t i = 0; i < n.x; ++i) {
                const int64_t index = out.volume.index(i, j, k);
                const double hu =
                    model.hu(glm::dvec3(double(i), double(j), double(k)) * params.spacing);
                // Deterministic noise from the voxel index: the sum of two uniforms.
                const uint64_t h = SplitMix64::mix(noiseSeed ^ uint64_t(index));
                const double noise = kNoiseHu * (double(h >> 40) * 0x1.0p-24 +
                                                 double(h & 0xffffff) * 0x1.0p-24 - 1.0);
                voxels[index] = int16_t(std::clamp(std::lround(hu + noise), -32768L, 32767L));
            }
        }
    };

    // Slices in parallel; progress from whichever worker finishes a chunk, never two at once.
    std::atomic<int64_t> slicesDone{0};
    std::mutex progressMutex;
    double reported = 0.0;
    tbb::parallel_for(tbb::blocked_range<int64_t>(0, n.z), [&](const auto& range) {
        for (int64_t k = range.begin(); k != range.end(); ++k) fillSlice(k);
        const int64_t done = slicesDone += int64_t(range.size());
        if (!progress) return;
        std::unique_lock lock(progressMutex, std::try_to_lock);
        const double f = double(done) / double(n.z);
        if (lock && f > reported && f < 1.0) {
            reported = f;
            progress(f);
        }
    });
    if (progress) progress(1.0);
    return out;
}

}  // namespace leapscope
