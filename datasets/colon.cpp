// The synthetic colon (see synthetic.h).
//
// Construction. A centripetal Catmull-Rom spline through hand-placed control points (normalised
// to the volume's inner box, jittered by the seed) is resampled every ~1 mm of arc length; that
// polyline is the truth centreline. Each sample carries a lumen radius, a haustra weight and a
// rotation-minimising frame, whose angle around the axis places the haustral folds between the
// three taeniae. Each voxel then needs its nearest point on the axis: a grid of 4 mm cells lists,
// per cell, the only segments of a 4 mm polyline that can be nearest to a point of the cell, so
// a voxel tests a handful of segments instead of the whole course, and cells far from the colon
// are plain fat. From the polyline's nearest point, Newton's method finds the nearest point of
// the smooth curve through the samples, so that the field does not step where the polyline bends
// (generator version 3 did, and the voxels aliased the steps into lumps); only the tightest
// bends, tighter than the lumen, crease and can step on their inner walls (the Lipschitz bound's
// comment).
//
// All of that is the model (detail/colon_model.h), built once: generateColon samples its value
// at the voxels and adds noise; ColonField (fields.h) exposes the same value everywhere.
#include "datasets/detail/colon_model.h"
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
#include <memory>
#include <mutex>
#include <numbers>
#include <span>
#include <stdexcept>
#include <string>

namespace leapscope {

namespace {

constexpr double kPi = std::numbers::pi;
constexpr double kSampleMm = 1.0;   // truth centreline spacing
constexpr int kSegmentSamples = 4;  // axis segments for the distance search span 4 samples
constexpr double kCellMm = 4.0;     // candidate grid cell size
// The search's polyline (every kSegmentSamples-th sample) strays from the curve through the
// samples by 4^2 / (8 rc) for a curvature radius rc: 0.11 mm at the default colon's tightest
// bend (18 mm). A larger stray only matters within the blend's half-width of the reach, where
// the field is fat either way (saturatedAtReach).
constexpr double kAxisSlackMm = 0.5;
constexpr double kMinRadiusMm = 10.0;  // lumen radius bounds before scaling
constexpr double kMaxRadiusMm = 30.0;
constexpr double kPadMm = 3.0;      // fat kept between the wall and the box or another part
constexpr double kFoldDepth = 0.3;  // fold height as a fraction of the local radius
// Wide enough that a fold's crest and foot curve with a radius of at least 2 H^2 / (pi^2 k r):
// over 1 mm for every lumen radius r, so that 0.7 mm voxels resolve them (3.5 mm made crests
// of 0.3 mm, which the voxels aliased into stripes across every fold).
constexpr double kFoldHalfWidthMm = 7.0;
constexpr double kFoldSpacingMm[2] = {18.0, 28.0};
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
// The integral of the uniform cubic B-spline over [0, 1] (its four knot intervals scaled to
// quarters): 0 below, 1 above, C3, a scanner-like edge whose slope's spectrum falls as 1 / f^4
// (a smoothstep's slope's falls as 1 / f^2, and aliases at the voxel pitch). Slope at most 8 / 3.
double bsplineEdge01(double t) {
    const auto lowerHalf = [](double u) {  // u = 4 t in [0, 2]
        if (u <= 1.0) return u * u * u * u / 24.0;
        return (((-0.75 * u + 4.0) * u - 6.0) * u + 4.0) * u / 6.0 - 1.0 / 6.0;
    };
    const double u = 4.0 * std::clamp(t, 0.0, 1.0);
    return u <= 2.0 ? lowerHalf(u) : 1.0 - lowerHalf(4.0 - u);
}
constexpr double kEdgeSlope = 8.0 / 3.0;  // the largest d bsplineEdge01 / dt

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
    // The first fold clear of the caecum's blind end (the Lipschitz bound needs none there).
    const double first = kFoldHalfWidthMm + 1.5;
    for (auto& sector : folds.at) {
        for (double s = rng.uniform(first, first + kFoldSpacingMm[0]); s < total;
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

// The tube's axis: the uniform Catmull-Rom curve through the 1 mm samples (the ends extended by
// reflection), at s = (i + u) step on the piece between samples i and i + 1. It is C1, so the
// distance to it and the arc length of its nearest point are smooth wherever that point is unique
// and nearer than the curve's curvature radius (the Lipschitz bound says where that fails). The
// polyline the search runs on is not: its nearest point jumps across every vertex's inner side.
struct CurvePoint {
    glm::dvec3 c, d1, d2;  // the point, dC/ds and d2C/ds2 (s in mm)
};

CurvePoint curveAt(const Course& course, size_t i, double u) {
    const std::vector<glm::dvec3>& P = course.point;
    const glm::dvec3 p1 = P[i], p2 = P[i + 1];
    const glm::dvec3 p0 = i > 0 ? P[i - 1] : 2.0 * p1 - p2;
    const glm::dvec3 p3 = i + 2 < P.size() ? P[i + 2] : 2.0 * p2 - p1;
    const glm::dvec3 a = 0.5 * (p2 - p0), b = p0 - 2.5 * p1 + 2.0 * p2 - 0.5 * p3,
                     c = 0.5 * (3.0 * (p1 - p2) + p3 - p0);  // C = p1 + a u + b u^2 + c u^3
    const double h = course.step;
    return {p1 + u * (a + u * (b + u * c)), (a + u * (2.0 * b + 3.0 * u * c)) / h,
            (2.0 * b + 6.0 * u * c) / (h * h)};
}

// A point's coordinates about the axis: the nearest curve point's arc length s (piece and u), the
// offset v from it (perpendicular to the curve but at the clamped ends) and its length.
struct TubePoint {
    double distance = 0.0, s = 0.0;
    size_t piece = 0;
    double u = 0.0;
    glm::dvec3 v{0.0}, d1{0.0};
};

// Newton's method on g(s) = (C(s) - p) . C'(s) = 0 from s0 (the polyline's foot, a few
// millimetres from the root at most), a sample at most per step, clamped to the ends. It
// stops where g' = |C'|^2 + (C - p) . C'' is not positive: beyond the bend's centre of
// curvature, which only the tightest bends bring within the wall (the Lipschitz bound's
// comment).
TubePoint projectOnAxis(const Course& course, const glm::dvec3& p, double s0) {
    const size_t lastPiece = course.point.size() - 2;
    const double end = double(lastPiece + 1);
    double f = std::clamp(s0 / course.step, 0.0, end);  // in samples
    const auto pieceOf = [&](double x) { return std::min(size_t(x), lastPiece); };
    for (int iteration = 0; iteration < 30; ++iteration) {
        const size_t i = pieceOf(f);
        const CurvePoint q = curveAt(course, i, f - double(i));
        const glm::dvec3 w = q.c - p;
        const double g = dot(w, q.d1), slope = dot(q.d1, q.d1) + dot(w, q.d2);
        if (!(slope > 0.0)) break;
        const double next =
            std::clamp(f - std::clamp(g / slope / course.step, -1.0, 1.0), 0.0, end);
        const bool converged = std::abs(next - f) <= 1e-12 * std::max(1.0, f);
        f = next;
        if (converged) break;
    }
    TubePoint t;
    t.piece = pieceOf(f);
    t.u = f - double(t.piece);
    t.s = f * course.step;
    const CurvePoint q = curveAt(course, t.piece, t.u);
    t.v = p - q.c;
    t.d1 = q.d1;
    t.distance = length(t.v);
    return t;
}

// The frame theta is measured in at a curve point: the samples' rotation-minimising normals
// interpolated, made perpendicular to the curve's tangent t (unit), and the binormal t x normal.
void frameAt(const Course& course, size_t i, double u, const glm::dvec3& t, glm::dvec3& normal,
             glm::dvec3& binormal) {
    const glm::dvec3 n = course.normal[i] + u * (course.normal[i + 1] - course.normal[i]);
    normal = normalize(n - dot(n, t) * t);
    binormal = cross(t, normal);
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

// The axis segments that can be nearest to a point, and the polyps that can touch it.
struct Candidates {
    std::span<const int32_t> segments;
    uint32_t polypMask;
};

// The nearest point on the axis among some segments.
struct AxisFoot {
    double distance = std::numeric_limits<double>::infinity();
    size_t segment = 0;
    double t = 0.0;  // along the segment, in [0, 1]
};

// The volume's extent, (dims - 1) x spacing. Throws std::invalid_argument unless every axis has
// kMinColonExtentMm to kMaxColonExtentMm of it at a positive spacing.
glm::dvec3 checkedExtent(const ColonParams& params) {
    const glm::dvec3 extent = (glm::dvec3(params.dims) - 1.0) * params.spacing;
    for (int a = 0; a < 3; ++a) {
        if (!(params.spacing[a] > 0.0 && extent[a] >= kMinColonExtentMm &&
              extent[a] <= kMaxColonExtentMm)) {
            throw std::invalid_argument(
                "the synthetic colon needs " + std::to_string(int(kMinColonExtentMm)) + " to " +
                std::to_string(int(kMaxColonExtentMm)) +
                " mm of extent on every axis, (dims - 1) x spacing, at a positive "
                "spacing");
        }
    }
    return extent;
}

}  // namespace

namespace detail {

// Everything the voxel pass reads, and the noise-free value at a point.
struct ColonModel {
    Course course;
    Folds folds;
    ColonTruth truth;
    uint64_t noiseSeed = 0;
    std::vector<glm::dvec3> axis;      // every kSegmentSamples-th centreline sample
    std::vector<double> axisArc;       // their arc lengths
    std::vector<int32_t> allSegments;  // the candidates of a point outside the grid
    uint32_t allPolyps = 0;
    CandidateGrid grid;
    double blend = 1.0;  // partial-volume width (the edge's support), mm
    double reach = 0.0;  // beyond this distance from the axis everything is fat

    // Signed distance d (negative inside) to coverage in [0, 1], blended over `blend`.
    double inside(double d) const { return bsplineEdge01(0.5 - d / blend); }

    // The cell's lists inside the grid (which covers the volume); every segment and polyp
    // outside it, so that the field is the same function everywhere.
    Candidates candidatesAt(const glm::dvec3& p) const {
        const glm::dvec3 f = glm::floor(p / kCellMm);
        for (int a = 0; a < 3; ++a) {
            if (!(f[a] >= 0.0 && f[a] < double(grid.dims[a]))) return {allSegments, allPolyps};
        }
        const glm::i64vec3 cell(f);
        const size_t c = size_t(cell.x + grid.dims.x * (cell.y + grid.dims.y * cell.z));
        return {grid.segments[c], grid.polypMask[c]};
    }

    AxisFoot nearestOnAxis(const glm::dvec3& p, std::span<const int32_t> segments) const {
        AxisFoot foot;
        for (int32_t candidate : segments) {
            double t;
            const size_t sc = size_t(candidate);
            const double d = distanceToSegment(p, axis[sc], axis[sc + 1], t);
            if (d < foot.distance) foot = {d, sc, t};
        }
        return foot;
    }

    // Signed distance (negative inside) to the lumen's surface with its folds, at tube
    // coordinates t where the plain radius is r0.
    double lumenDistance(const TubePoint& t, double r0) const {
        const double w = sampleAt(course.haustra, course.step, t.s);
        glm::dvec3 normal, binormal;
        frameAt(course, t.piece, t.u, normalize(t.d1), normal, binormal);
        double theta = std::atan2(dot(t.v, binormal), dot(t.v, normal));
        if (theta < 0.0) theta += 2.0 * kPi;

        // Folds lie between the three taeniae (at 0, 120 and 240 degrees), highest midway, and
        // fade into them flat (sin^2): a sector's folds need not meet its neighbour's, and a
        // crease where they end would be sharper than the voxels.
        const int sector = std::min(2, int(theta / (2.0 * kPi / 3.0)));
        const double sa = std::sin(1.5 * (theta - sector * 2.0 * kPi / 3.0));
        const double a = sa * sa;  // |da / dtheta| = 1.5 |sin(3 theta)| <= kSectorSlope
        double g, dg;
        foldProfile(folds.at[sector], t.s, g, dg);
        const double r = r0 * (1.0 - kFoldDepth * w * a * g);
        // Dividing by the slope of the fold keeps the blend `blend` wide on its flanks too.
        const double drds = r0 * kFoldDepth * w * a * dg;
        return (t.distance - r) / std::sqrt(1.0 + drds * drds);
    }

    double polypDistance(const glm::dvec3& p, uint32_t mask) const {
        double d = std::numeric_limits<double>::infinity();
        for (uint32_t m = mask; m != 0; m &= m - 1) {
            const auto& q = truth.polyps[size_t(std::countr_zero(m))];
            d = std::min(d, length(p - q.centerMm) - q.radiusMm);
        }
        return d;
    }

    double hu(const glm::dvec3& p) const {
        const Candidates near = candidatesAt(p);
        const AxisFoot foot = nearestOnAxis(p, near.segments);
        if (!(foot.distance <= reach + kAxisSlackMm)) return kFatHu;
        const size_t seg = foot.segment;
        const TubePoint t =
            projectOnAxis(course, p, axisArc[seg] + foot.t * (axisArc[seg + 1] - axisArc[seg]));
        if (!(t.distance <= reach)) return kFatHu;
        const double r0 = sampleAt(course.radius, course.step, t.s);
        // Polyps displace air only; the wall's outer surface ignores folds and polyps.
        const double air =
            inside(lumenDistance(t, r0)) * (1.0 - inside(polypDistance(p, near.polypMask)));
        const double tissue = inside(t.distance - (r0 + kColonWallMm));
        return air * kAirHu + (1.0 - air) * (tissue * kWallHu + (1.0 - tissue) * kFatHu);
    }
};

namespace {

// The axis the distance search runs on: every kSegmentSamples-th sample; between them the
// polyline strays from the 1 mm one by about a tenth of a millimetre at the course's tightest
// bends.
void addAxis(ColonModel& m) {
    const Course& course = m.course;
    for (size_t i = 0;; i = std::min(i + kSegmentSamples, course.point.size() - 1)) {
        m.axis.push_back(course.point[i]);
        m.axisArc.push_back(double(i) * course.step);
        if (i + 1 == course.point.size()) break;
    }
    for (int32_t s = 0; s + 1 < int32_t(m.axis.size()); ++s) m.allSegments.push_back(s);
}

}  // namespace

std::shared_ptr<const ColonModel> buildColonModel(const ColonParams& params) {
    const glm::dvec3 extent = checkedExtent(params);
    auto m = std::make_shared<ColonModel>();
    SplitMix64 rng(SplitMix64::mix(params.seed ^ 0x636f6c6f6eull));
    m->course = buildCourse(params, rng);
    // A scanner's point-spread function blurs an edge: the B-spline edge over 2.8 mm has the
    // spread (sigma) of a Gaussian of 0.4 mm, about 1 mm across at half height, like CT's: four
    // voxels at the default 0.7 mm, enough that the voxels show no grid on the walls. At most
    // four voxels, so that finer volumes stay sharp; at least 1.5, so that coarse test volumes
    // (2 to 3 mm voxels) keep an edge of their own, at the price of ripples and a wall (3 mm)
    // no thicker than its blend, so that it peaks below kWallHu.
    const double voxel = std::max({params.spacing.x, params.spacing.y, params.spacing.z});
    m->blend = std::clamp(2.8, 1.5 * voxel, 4.0 * voxel);
    m->folds = placeFolds(m->course, rng);
    m->truth.centerlineMm = m->course.point;
    m->truth.polyps = placePolyps(m->course, m->folds, rng);
    m->allPolyps = uint32_t((uint64_t(1) << m->truth.polyps.size()) - 1);
    m->noiseSeed = rng.next();
    addAxis(*m);
    const double rMax = *std::max_element(m->course.radius.begin(), m->course.radius.end());
    m->reach = rMax + kColonWallMm + m->blend;
    m->grid = buildCandidates(extent, m->axis, m->truth.polyps, m->reach + kAxisSlackMm, m->blend);
    return m;
}

// ---- The Lipschitz bound -----------------------------------------------------------------
//
// hu = F + tissue (W - F) + air (A - F - tissue (W - F)) with air and tissue in [0, 1], so
//   |grad hu| <= (W - A) |grad air| + (W - F) |grad tissue|,
// both B-spline edges of distances over the blend b, whose slope is at most kEdgeSlope / b.
// Tube coordinates (projectOnAxis): s the arc length of the nearest curve point C(s), v = p - C(s)
// (perpendicular to the tangent T), best = |v|, theta v's angle in the frame (N, B) of frameAt.
// Differentiating (C(s) - p) . C'(s) = 0 gives grad s = C' / (|C'|^2 + (C - p) . C''), along T,
// of length at most S = max|C'| / (min|C'|^2 - D max|C''|) for best <= D (a piece's bounds; D is
// at most kBendShare of the curvature radius min|C'|^2 / max|C''|, see below), and grad best =
// v / |v|. Writing v = best (cos theta N + sin theta B) and differentiating gives
// grad theta = e_theta / best - Omega grad s, with e_theta = T x v / |v| and Omega = B . dN/ds
// the frame's twist. So grad best, grad s and the first part of grad theta are mutually
// perpendicular. Per 1 mm piece, with r0 in [lo, hi], haustra w <= wh, R = |r0'|, Wd = |w'|, the
// fold g(s) in [0, 1] with |g'| <= G1 = pi / (2 H) and |g''| <= G2 = pi^2 / (2 H^2), a(theta) in
// [0, 1] with |a'| <= 1.5, and k = kFoldDepth:
// - tissue = smooth(best - r0 - wall): |grad(best - r0)| <= sqrt(1 + (R S)^2). Where best >=
//   hi + wall + b / 2 it is fat (and so is air), so D = hi + wall + b / 2 serves.
// - air = smooth(dLumen) (1 - smooth(dPolyp)), the polyp distance being 1-Lipschitz:
//   |grad air| <= kEdgeSlope / b (|grad dLumen| + 1).
// - dLumen = (best - r) / q, r = r0 (1 - k w a g), q = sqrt(1 + d^2), d = drds = k r0 w a g',
//   matters only where |dLumen| < b / 2, so where rho = lo (1 - k wh) - q b / 2 <= best <=
//   hi + q b / 2 (the air term's D), and
//     grad dLumen = grad(best - r) / q - (best - r) d grad(d) / q^3,
//   whose second term is at most b |grad d| / 4 (|best - r| < q b / 2, |d| / q^2 <= 1 / 2).
//   dr/ds = -d + r0' (1 - k w a g) - r0 k w' a g, so |dr/ds| <= |d| + R + hi k Wd; |dr/dtheta|
//   <= turn = hi k wh 1.5. grad(best - r) has 1 along v, at most (|d| + e) S along T with e = R
//   + hi k Wd + turn Omega (the twist's part of grad theta), and at most turn / rho across. With
//   (1 + (|d| + e)^2) / (1 + d^2) <= 1 + e + e^2 and S >= 1,
//     |grad(best - r)| / q <= sqrt(S^2 (1 + e + e^2) + (turn / rho)^2),
//     |grad d| <= k (R wh G1 + hi Wd G1 + hi wh G2) S + turn G1 (1 / rho + Omega S).
// The bound is +infinity where this fails: where the air's blend reaches the axis (rho not
// positive: voxels as large as the lumen), where the folds do not vanish at the blind ends
// (beyond them the nearest point is the end for a half-space of any theta; the rectum has no
// haustra and the first fold ends 1.5 mm or more from the caecum's end), and where the formula
// is not fat at the reach beyond which the search returns fat (saturatedAtReach).
//
// What it does not cover. Inside a bend whose curvature radius rc is less than D / kBendShare,
// points farther than kBendShare rc from the curve: s runs faster there, as 1 / (1 - best / rc)
// towards the bend's centre, and beyond rc the nearest point is not unique, so the field creases
// where the two nearest points meet and can step there (Newton's method may land on either).
// The default colon's tightest bends have rc down to 18 mm, less than their lumen's radius and
// wall, so parts of their inner walls are such places. And where two parts of the course far apart
// along it are equally near, the search's nearest segment, which starts Newton's method, changes
// part: fitRadii keeps such parts apart by their radii, walls and kPadMm, so that is in the fat
// between them unless their radii differ much. A ray marcher that skips by the bound can
// overshoot there by at most a skip.

namespace {

constexpr double kFoldSlope = 0.5 * kPi / kFoldHalfWidthMm;                             // G1
constexpr double kFoldCurve = 0.5 * kPi * kPi / (kFoldHalfWidthMm * kFoldHalfWidthMm);  // G2
constexpr double kSectorSlope = 1.5;  // |da/dtheta|
// The share of a bend's curvature radius (from the curve, inside the bend) that the bound
// covers: |grad s| grows as 1 / (1 - share) towards it, and so does the bound.
constexpr double kBendShare = 0.5;

// Bounds of piece i: |grad s| for points within D of the curve, and the frame's twist Omega.
// C'' is linear in u, so |C''| peaks at an end; every point is within half a step of an end, so
// |C'| is within step max|C''| / 2 of an end's. The tangent turns at kappa <= max|C''| / min|C'|.
// Omega = B . x' / |x| for x = n - (n . T) T, n the interpolated normal, and B . x' = B . n' -
// (n . T) B . T'; |n . T| (tilt) moves at most |n'| + kappa from an end's; |n| >= sqrt(1 -
// |dn|^2 / 4) between two unit vectors dn apart, so |x| >= that - tilt; and B moves at most
// kappa + |dN/ds| <= kappa + (|n'| + 2 kappa) / |x| from the start's, which bounds B . dn.
struct Piece {
    CurvePoint q0, q1;
    double c1min = 0.0, c1max = 0.0, c2 = 0.0;
};

Piece pieceAt(const Course& c, size_t i) {
    Piece p{curveAt(c, i, 0.0), curveAt(c, i, 1.0)};
    p.c2 = std::max(length(p.q0.d2), length(p.q1.d2));
    p.c1min = std::min(length(p.q0.d1), length(p.q1.d1)) - 0.5 * c.step * p.c2;
    p.c1max = std::max(length(p.q0.d1), length(p.q1.d1)) + 0.5 * c.step * p.c2;
    return p;
}

// S: the largest |grad s| within D of the piece, D at most kBendShare of its curvature radius.
double arcSlope(const Piece& p, double D) {
    if (!(p.c1min > 0.0)) return std::numeric_limits<double>::infinity();
    const double den = p.c1min * p.c1min - std::min(D * p.c2, kBendShare * p.c1min * p.c1min);
    return den > 0.0 ? std::max(1.0, p.c1max / den) : std::numeric_limits<double>::infinity();
}

double frameTwist(const Course& c, size_t i, const Piece& p) {
    if (!(p.c1min > 0.0)) return std::numeric_limits<double>::infinity();
    const double h = c.step, kappa = p.c2 / p.c1min;
    const glm::dvec3 dn = c.normal[i + 1] - c.normal[i];
    const double nPrime = length(dn) / h;
    const glm::dvec3 t0 = normalize(p.q0.d1), t1 = normalize(p.q1.d1);
    const double tilt =
        std::max(std::abs(dot(c.normal[i], t0)), std::abs(dot(c.normal[i + 1], t1))) +
        0.5 * h * (nPrime + kappa);
    const double across = std::sqrt(std::max(0.0, 1.0 - 0.25 * dot(dn, dn))) - tilt;
    if (!(across > 0.0)) return std::numeric_limits<double>::infinity();
    glm::dvec3 n0, b0;
    frameAt(c, i, 0.0, t0, n0, b0);
    const double bMoves = h * (kappa + (nPrime + 2.0 * kappa) / across);
    const double bDotN = (std::abs(dot(b0, dn)) + bMoves * length(dn)) / h;
    return (bDotN + tilt * kappa) / across;
}

bool endsAreFoldFree(const ColonModel& m) {
    const double total = m.axisArc.back();
    for (double s : {0.0, total}) {
        const double w = sampleAt(m.course.haustra, m.course.step, s);
        for (const auto& sector : m.folds.at) {
            double g, dg;
            foldProfile(sector, s, g, dg);
            if (w * g != 0.0 || w * dg != 0.0) return false;
        }
    }
    return true;
}

// Whether the formula is fat at distance reach from the axis where the foot's interval has
// radius at most hi and haustra at most wh. Tissue is (reach - r0 - wall >= b); air needs
// (reach - r) / q >= b / 2. With c = reach - hi, K = k r0 w a and g the fold, r = r0 - K g and
// d^2 = (K pi / H)^2 g (1 - g), so that is P = (c + K g)^2 - (b/2)^2 (1 + (K pi / H)^2 g (1 - g))
// >= 0. P rises with c. In K it is a quadratic with a non-negative linear term, so its minimum
// over [0, k hi wh] is at an end, and P(K = 0) = c^2 - (b/2)^2 > 0; at K = k hi wh it is a
// quadratic in g, whose minimum over [0, 1] is checked.
bool saturatedAtReach(const ColonModel& m, double hi, double wh) {
    const double c = m.reach - hi, K = kFoldDepth * hi * wh, h = 0.5 * m.blend;
    const double hm2 = h * h * (K * kPi / kFoldHalfWidthMm) * (K * kPi / kFoldHalfWidthMm);
    const double a2 = K * K + hm2, a1 = 2.0 * c * K - hm2, a0 = c * c - h * h;
    const double g = a2 > 0.0 ? std::clamp(-a1 / (2.0 * a2), 0.0, 1.0) : 0.0;
    return a0 >= 0.0 && (a2 * g + a1) * g + a0 >= 0.0;
}

// The bound for points whose nearest curve point lies in piece i, or +infinity.
double intervalBound(const ColonModel& m, size_t i) {
    const Course& c = m.course;
    const double b = m.blend, k = kFoldDepth;
    const double lo = std::min(c.radius[i], c.radius[i + 1]);
    const double hi = std::max(c.radius[i], c.radius[i + 1]);
    const double wh = std::max(c.haustra[i], c.haustra[i + 1]);
    const double R = std::abs(c.radius[i + 1] - c.radius[i]) / c.step;
    const double Wd = std::abs(c.haustra[i + 1] - c.haustra[i]) / c.step;
    const double qMax = std::sqrt(1.0 + (k * hi * wh * kFoldSlope) * (k * hi * wh * kFoldSlope));
    const double rho = lo * (1.0 - k * wh) - 0.5 * b * qMax;
    // The air's edge matters within hi + q b / 2 of the curve, the tissue's within D (above).
    const Piece piece = pieceAt(c, i);
    const double S = arcSlope(piece, hi + 0.5 * b * qMax);
    const double tissueS = arcSlope(piece, hi + kColonWallMm + 0.5 * b);
    const double twist = frameTwist(c, i, piece);
    if (!(rho > 0.0) || !std::isfinite(tissueS) || !std::isfinite(twist) ||
        !saturatedAtReach(m, hi, wh)) {
        return std::numeric_limits<double>::infinity();
    }
    const double turn = hi * k * wh * kSectorSlope;  // |dr/dtheta|
    const double e = R + hi * k * Wd + turn * twist;
    const double surface = std::sqrt(S * S * (1.0 + e + e * e) + (turn / rho) * (turn / rho));
    const double drdsSlope =
        k * (R * wh * kFoldSlope + hi * Wd * kFoldSlope + hi * wh * kFoldCurve) * S +
        turn * kFoldSlope * (1.0 / rho + twist * S);
    const double lumenSlope = surface + 0.25 * b * drdsSlope;
    const double air = kEdgeSlope / b * (lumenSlope + 1.0);
    const double tissue = kEdgeSlope / b * std::sqrt(1.0 + R * tissueS * R * tissueS);
    return (kWallHu - kAirHu) * air + (kWallHu - kFatHu) * tissue;
}

}  // namespace

double colonLipschitz(const ColonModel& m) {
    if (!endsAreFoldFree(m)) return std::numeric_limits<double>::infinity();
    double bound = 0.0;
    for (size_t i = 0; i + 1 < m.course.radius.size(); ++i) {
        bound = std::max(bound, intervalBound(m, i));
    }
    // The derivation bounds every term, and comes to 3.6 to 11.6 times the steepest slope
    // sampled (the tests); the margin is for a term it might have overlooked, and shortens the
    // truth renderer's skips by a fifth.
    constexpr double kSafety = 1.25;
    return kSafety * bound;
}

double colonHu(const ColonModel& model, const glm::dvec3& p) { return model.hu(p); }
const ColonTruth& colonTruth(const ColonModel& model) { return model.truth; }
uint64_t colonNoiseSeed(const ColonModel& model) { return model.noiseSeed; }

}  // namespace detail

SyntheticColon generateColon(const ColonParams& params, const ProgressCallback& progress) {
    const std::shared_ptr<const detail::ColonModel> model = detail::buildColonModel(params);
    SyntheticColon out;
    out.volume = Volume(VoxelType::I16, params.dims, params.spacing);  // validates dims, spacing
    out.truth = detail::colonTruth(*model);
    const uint64_t noiseSeed = detail::colonNoiseSeed(*model);

    const glm::i64vec3 n = params.dims;
    int16_t* voxels = out.volume.data<int16_t>();
    const auto fillSlice = [&](int64_t k) {
        for (int64_t j = 0; j < n.y; ++j) {
            for (int64_t i = 0; i < n.x; ++i) {
                const int64_t index = out.volume.index(i, j, k);
                const double hu =
                    model->hu(glm::dvec3(double(i), double(j), double(k)) * params.spacing);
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
