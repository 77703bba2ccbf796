// Ray casting kernels and the leap-buffer frame (Lakare & Kaufman 2004, sections 3 and 4).
//
// Why leaping is exact
// --------------------
// A plain ray composites samples j = jBegin .. jEnd-1 and skips, exactly, every sample whose
// classified opacity is 0 (compositing it would change nothing). A leaped ray composites the
// same samples from some s onwards with the same code, so its pixel is bit-identical to the
// plain one iff every sample it starts past has opacity 0. Each start must be proved so.
//
// (1) Empty-cell test (transfer_function.h). A cell is empty when every corner-value range
//     it can interpolate maps to table entries of opacity 0, widened by the rounding error of
//     trilinear interpolation. A sample inside an empty cell has opacity exactly 0. This is the
//     post-classification test; the paper's OR of corner opacities is only right when opacity
//     is interpolated.
//
// (2) Same-index distance. All rays sample t_j = j*dt along unit directions from a common
//     origin (perspective) or from origins a pixel pitch apart (orthographic). For 4-adjacent
//     pixels r and d, |p_r(t_j) - p_d(t_j)| <= delta(t_j) with delta(t) = t / f (perspective,
//     f = focal length in pixels: the angle between adjacent rays is at most 1/f, and a chord
//     is shorter than its arc) or delta = pixel pitch (orthographic).
//
// (3) Dilated detectors. A detector ray tests, at each of its samples, not the one cell of the
//     sample but every cell that any point within delta(t_j) of it (per axis, in voxels, plus a
//     float-rounding margin) falls in. cellOf() is monotonic, so this is a box of cells. The
//     detector's count c_d is its first index whose box is not empty: for every j < c_d, the
//     samples p_r(t_j) of each 4-neighbour r lie in empty cells.
//
// (4) Leap rays start one sample before the minimum count of their adjacent detectors (the
//     paper's rule; by (3) any one adjacent detector would do). By (3) every skipped sample is
//     in an empty cell. No assumption about cell-group sizes, grazing rays or where samples fall
//     inside a cell is needed; those are the gaps in the paper's argument (its section 4.1 needs
//     each crossed cell group to be sampled, which a grazing ray does not do). The paper's
//     backtracking (section 4.4) is kept as a run-time check: it tests the first sample and
//     backs up while it is in a non-empty cell. By (4) it never moves; RenderStats counts it.
//
// (5) The perspective accuracy bound. delta(t) grows with depth, and so does the box a detector
//     tests. The paper limits leaping to the depth where adjacent rays are p_max apart: from its
//     equation 7, t_max = ex_1 + x_1x_n = ex_1 * p_max / p (its equation 8 as printed drops the
//     division by p). Here p_max is the largest dilation we allow (maxDilationVoxels, in voxels
//     of the finest axis), so t_max = maxDilation * mu_min * f. Detectors stop proving emptiness
//     there; leap rays that would have gone further are counted as limited. The orthographic
//     analogue is the paper's equation 4: when the pixel pitch exceeds the allowed dilation,
//     leaping is dropped for the frame and the note says so.
//
// (7) Block rays, an extension of the paper's detectors. Near the eye, rays are far denser than
//     voxels and neighbouring detectors test nearly the same cells. So one coarse detector per
//     8 x 8 pixels, through the block's centre, first proves emptiness for all of them: its box
//     at sample j is dilated to contain every detector's box at j (the same-index argument of
//     (2) with the pixel distance to the block centre), so a detector starts its own tests
//     where the block ray stopped. The same holds one level up: a ray per 16 x 16 pixels whose
//     box contains every box of their detectors proves emptiness for them too, so its four
//     8 x 8 block rays start where it stopped, and likewise 32 x 32 above 16 x 16 (a level's
//     proof is about the detectors, so it needs no containment of the finer levels' boxes).
//     Block rays stop where their dilation reaches four times the detectors' limit; beyond
//     that the finer levels and then the detectors continue alone.
//
// (6) Image border (section 4.3): every border pixel is a detector, and in the zig-zag lattice
//     every other pixel has an adjacent detector (leap_buffer.h), so (4) applies everywhere.
// The counts are 16-bit and saturate; a saturated count only shortens a leap.

#include "renderer/raycaster.h"

#include "renderer/leap_buffer.h"
#include "renderer/sampler.h"
#include "renderer/simd.h"
#include "renderer/testing.h"

#include <glm/geometric.hpp>
#include <tbb/blocked_range.h>
#include <tbb/blocked_range2d.h>
#include <tbb/enumerable_thread_specific.h>
#include <tbb/parallel_for.h>

#include <algorithm>
#include <cassert>
#include <chrono>
#include <cmath>
#include <limits>
#include <memory>
#include <sstream>
#include <stdexcept>

namespace leapscope {

const char* leapModeName(LeapMode mode) {
    switch (mode) {
        case LeapMode::None: return "none";
        case LeapMode::Buffer: return "buffer";
        case LeapMode::Oracle: return "oracle";
    }
    return "?";
}

LeapMode parseLeapMode(const std::string& name) {
    if (name == "none") return LeapMode::None;
    if (name == "buffer") return LeapMode::Buffer;
    if (name == "oracle") return LeapMode::Oracle;
    throw std::invalid_argument("unknown leap mode '" + name + "' (choose none, buffer or oracle)");
}

namespace {

using Clock = std::chrono::steady_clock;
double msSince(Clock::time_point t0) {
    return std::chrono::duration<double, std::milli>(Clock::now() - t0).count();
}

constexpr int32_t kMaxSampleIndex = 1 << 30;
constexpr int kBlock = 8;  // block rays: one per 8 x 8 pixels at level 0
// Levels of block rays: level n has one ray per (kBlock << n)^2 pixels, and its 2 x 2 children
// at level n - 1 start where it stopped (point (7) above).
constexpr int kBlockLevels = 3;
// Rays are set up kRayW at a time in double precision: 8 with AVX-512 (one register; measured
// 2% faster per frame than 4 on the EPYC), 4 with AVX (with AVX2, on the Xeon, eight were two
// registers and no faster), else 2 (one SSE2 register).
#if defined(__AVX512F__)
constexpr int kRayW = 8;
#elif defined(__AVX__)
constexpr int kRayW = 4;
#else
constexpr int kRayW = 2;
#endif
// Cast packets: kLanes neighbouring pixels, as square as the width allows (2 x 2 or 4 x 2):
// close rays agree most on depth and voxels.
constexpr int kPacketW = simd::kLanes >= 8 ? 4 : 2;
constexpr int kPacketH = simd::kLanes / kPacketW;
static_assert(kPacketW * kPacketH == simd::kLanes && simd::kLanes % kRayW == 0);  // makeRays()
// Block rays test the hull of the boxes 12 samples apart first (detect()); detectors, which
// mostly start next to a wall, do better without. Both measured on the default colon path
// (12 against 8 on an AVX-512 EPYC: about 3% less search time; 4, 6 and 16 were no better).
constexpr int kBlockLookAhead = 12;

// Per-thread counters, summed after each phase (integer sums: thread-count independent).
struct Counters {
    int64_t raysInVolume = 0, samples = 0, gradient = 0, tests = 0, leaped = 0, skipped = 0,
            limited = 0, backtrack = 0, detectors = 0;
    void add(const Counters& o) {
        detectors += o.detectors;
        raysInVolume += o.raysInVolume;
        samples += o.samples;
        gradient += o.gradient;
        tests += o.tests;
        leaped += o.leaped;
        skipped += o.skipped;
        limited += o.limited;
        backtrack += o.backtrack;
    }
};

// One ray in index space. position() is the only place a sample position is computed, so
// every mode and every phase computes bit-identical positions for the same index.
struct Ray {
    glm::vec3 o, d;         // index-space origin and direction (per mm of t)
    glm::vec3 dirWorld;     // unit direction in world space (for the headlight)
    int32_t jBegin = 0, jEnd = 0;  // lattice samples [jBegin, jEnd) inside the volume
    glm::vec3 position(int32_t j, float dt) const {
        const float t = static_cast<float>(j) * dt;
        return o + t * d;
    }
};

// Ray parameter interval inside the box [lo, hi] (index space), clipped to t >= 0, for the ray
// o + t d given as o and invD = 1 / d (per axis, as computed by the caller once per ray).
bool clipToBox(const glm::dvec3& o, const glm::dvec3& invD, const glm::dvec3& lo,
               const glm::dvec3& hi, double& t0, double& t1) {
    t0 = 0.0;
    t1 = std::numeric_limits<double>::infinity();
    for (int a = 0; a < 3; ++a) {
        const double inv = invD[a];
        if (!std::isfinite(inv)) {  // parallel to the slab (or nearly): inside it or never
            if (o[a] < lo[a] || o[a] > hi[a]) return false;
            continue;
        }
        double ta = (lo[a] - o[a]) * inv, tb = (hi[a] - o[a]) * inv;
        if (ta > tb) std::swap(ta, tb);
        t0 = std::max(t0, ta);
        t1 = std::min(t1, tb);
    }
    return t0 <= t1;
}

void latticeRange(bool hit, double t0, double t1, double dt, int32_t& j0, int32_t& j1) {
    if (!hit) {
        j0 = j1 = 0;
        return;
    }
    const double a = std::ceil(t0 / dt), b = std::floor(t1 / dt) + 1.0;
    j0 = static_cast<int32_t>(std::clamp(a, 0.0, double(kMaxSampleIndex)));
    j1 = static_cast<int32_t>(std::clamp(b, double(j0), double(kMaxSampleIndex)));
}

// Everything fixed for one frame.
struct Frame {
    CameraFrame cam;
    glm::dvec3 origin, spacing, invSpacing, boxLo, boxHi;
    double dtD;
    float dt;
    float ert;
    Shading shade;
    glm::vec3 gradScale;  // per-axis 1/spacing, normalised to a largest component of 1
    // Leap buffer (section (3) and (5) of the comment above).
    glm::vec3 dilationSlope{0.0f};  // voxels of dilation per mm of depth (perspective)
    glm::vec3 dilationBias{0.0f};   // constant dilation in voxels (orthographic pitch, rounding)
    glm::dvec3 growLo, growHi;      // the box detectors test in (volume grown by the dilation)
    int32_t jCap = kMaxSampleIndex; // last index a detector may prove empty
    // Block rays (point (7) above), level n: one coarse detector per (kBlock << n)^2 pixels.
    // A level is on only if the finer ones are.
    struct BlockLevel {
        bool on = false;
        glm::vec3 slope{0.0f}, bias{0.0f};  // dilation, as dilationSlope and dilationBias
        glm::dvec3 growLo, growHi;          // the box its rays test in
        int32_t jCap = 0;                   // last index it may prove empty
    };
    BlockLevel blockLevel[kBlockLevels];

    explicit Frame(const CameraFrame& c) : cam(c) {}

    // The ray through image position (px, py), with its samples inside the box [lo, hi].
    Ray rayThrough(double px, double py, const glm::dvec3& lo, const glm::dvec3& hi) const {
        Ray r;
        glm::dvec3 ov, dv;
        setUp(px, py, r, ov, dv);
        double t0, t1;
        const bool hit = clipToBox(ov, 1.0 / dv, lo, hi, t0, t1);
        latticeRange(hit, t0, t1, dtD, r.jBegin, r.jEnd);
        return r;
    }
    Ray makeRay(int x, int y) const { return rayThrough(x + 0.5, y + 0.5, boxLo, boxHi); }

    // makeRay() for kRayW pixels at once: the same double operations in the same order (the
    // camera's rayThrough(), clipToBox(), latticeRange()), kRayW lanes wide, so each ray is
    // bit-identical to makeRay()'s (debug builds check every one). Ray set-up was a tenth of a
    // frame, mostly its six double divisions and square root per ray.
    void makeRays(const int x[kRayW], const int y[kRayW], Ray out[kRayW]) const;

    // A detector pixel's ray, and its test range [j0, j1): the ray inside the grown box, at
    // least its own samples. A ray that misses the grown box gets [kMax, kMax): all its
    // samples are outside, so detect() proves them all (up to its depth limit).
    Ray detectorRay(int x, int y, int32_t& j0, int32_t& j1) const {
        Ray r;
        glm::dvec3 ov, dv;
        setUp(x + 0.5, y + 0.5, r, ov, dv);
        double t0, t1;
        const glm::dvec3 invD = 1.0 / dv;
        const bool inside = clipToBox(ov, invD, boxLo, boxHi, t0, t1);  // before t0, t1 are read
        latticeRange(inside, t0, t1, dtD, r.jBegin, r.jEnd);
        const bool grown = clipToBox(ov, invD, growLo, growHi, t0, t1);
        latticeRange(grown, t0, t1, dtD, j0, j1);
        finishDetectorRange(r, j0, j1);
        return r;
    }
    // detectorRay() for kRayW pixels at once (as makeRays() is makeRay()), but without the
    // rays' own sample ranges (jBegin, jEnd), which the search does not read: the grown box
    // contains the volume's box and clipping is monotonic in the box, so the grown range
    // already holds the ray's own samples (finishDetectorRange() never widens it; debug builds
    // check the ranges against detectorRay()'s).
    void detectorRays(const int x[kRayW], const int y[kRayW], Ray out[kRayW], int32_t j0[kRayW],
                      int32_t j1[kRayW]) const;

    // [j0, j1) is the ray's lattice range in the grown box ([0, 0) when it misses): an empty
    // range becomes [kMax, kMax), and the range grows to hold the ray's own samples.
    static void finishDetectorRange(const Ray& r, int32_t& j0, int32_t& j1) {
        if (j0 >= j1) j0 = j1 = kMaxSampleIndex;
        if (r.jBegin < r.jEnd) {
            j0 = std::min(j0, r.jBegin);
            j1 = j1 == kMaxSampleIndex ? r.jEnd : std::max(j1, r.jEnd);
        }
    }

private:
    void setUp(double px, double py, Ray& r, glm::dvec3& ov, glm::dvec3& dv) const {
        glm::dvec3 o, d;
        cam.rayThrough(px, py, o, d);
        ov = (o - origin) * invSpacing;
        dv = d * invSpacing;
        r.o = glm::vec3(ov);
        r.d = glm::vec3(dv);
        r.dirWorld = glm::vec3(d);
    }
};

// kRayW doubles or 64-bit masks side by side (GCC vector extensions: one AVX-512, AVX or
// SSE2 register).
typedef double Vd __attribute__((vector_size(8 * kRayW)));
typedef int64_t Vm __attribute__((vector_size(8 * kRayW)));

Vd splatD(double v) {
    Vd r;
    for (int l = 0; l < kRayW; ++l) r[l] = v;
    return r;
}
Vd selectD(Vm m, Vd a, Vd b) { return m ? a : b; }
Vd sqrtD(Vd v) {
#if defined(__AVX512F__)
    // Zero-masked with every lane selected: _mm512_sqrt_pd's undefined pass-through operand
    // draws a false -Wmaybe-uninitialized from GCC 12.
    return reinterpret_cast<Vd>(_mm512_maskz_sqrt_pd(0xFF, reinterpret_cast<__m512d>(v)));
#elif defined(__AVX__)
    return reinterpret_cast<Vd>(_mm256_sqrt_pd(reinterpret_cast<__m256d>(v)));
#elif defined(__SSE2__)
    return reinterpret_cast<Vd>(_mm_sqrt_pd(reinterpret_cast<__m128d>(v)));
#else
    for (int l = 0; l < kRayW; ++l) v[l] = std::sqrt(v[l]);
    return v;
#endif
}
Vd ceilD(Vd v) {
    for (int l = 0; l < kRayW; ++l) v[l] = std::ceil(v[l]);  // vroundpd with -march: exact either way
    return v;
}
Vd floorD(Vd v) {
    for (int l = 0; l < kRayW; ++l) v[l] = std::floor(v[l]);
    return v;
}

// Frame::setUp() for kRayW pixels (x + 0.5, y + 0.5): index-space origins ov and directions
// dv, and the world directions d.
struct RayBatch {
    Vd ov[3], dv[3], d[3];
};
RayBatch setUpRays(const Frame& f, const int x[kRayW], const int y[kRayW]) {
    // CameraFrame::rayThrough().
    const CameraFrame& cam = f.cam;
    Vd px, py;
    for (int l = 0; l < kRayW; ++l) px[l] = x[l] + 0.5, py[l] = y[l] + 0.5;
    const Vd u = px - 0.5 * cam.width(), v = 0.5 * cam.height() - py;
    const glm::dvec3 F = cam.forward(), R = cam.right(), U = cam.up(), E = cam.eye();
    Vd o[3];
    RayBatch r;
    if (cam.projection() == Projection::Perspective) {
        const glm::dvec3 Ff = F * cam.focalPixels();
        Vd w[3];
        for (int a = 0; a < 3; ++a) w[a] = (Ff[a] + R[a] * u) + U[a] * v;
        const Vd len2 = (w[0] * w[0] + w[1] * w[1]) + w[2] * w[2];  // glm::dot
        const Vd inv = 1.0 / sqrtD(len2);                            // glm::inversesqrt
        for (int a = 0; a < 3; ++a) o[a] = splatD(E[a]), r.d[a] = w[a] * inv;
    } else {
        const double pitch = cam.pixelMm();
        for (int a = 0; a < 3; ++a) o[a] = E[a] + (R[a] * u + U[a] * v) * pitch, r.d[a] = splatD(F[a]);
    }
    for (int a = 0; a < 3; ++a) {
        r.ov[a] = (o[a] - f.origin[a]) * f.invSpacing[a];
        r.dv[a] = r.d[a] * f.invSpacing[a];
    }
    return r;
}

// clipToBox(ov, 1 / dv, lo, hi) and latticeRange() for kRayW rays: [j0, j1) per lane, 0 and 0
// where a ray misses the box.
void rangeOfRays(const RayBatch& r, double dt, const glm::dvec3& boxLo, const glm::dvec3& boxHi,
                 int32_t j0[kRayW], int32_t j1[kRayW]) {
    Vd t0 = splatD(0.0), t1 = splatD(std::numeric_limits<double>::infinity());
    Vm miss = Vm{};
    for (int a = 0; a < 3; ++a) {
        const Vd inv = 1.0 / r.dv[a];
        const Vm finite = (inv - inv) == 0.0;  // std::isfinite
        miss |= ~finite & ((r.ov[a] < boxLo[a]) | (r.ov[a] > boxHi[a]));
        const Vd ta = (boxLo[a] - r.ov[a]) * inv, tb = (boxHi[a] - r.ov[a]) * inv;
        const Vm swap = ta > tb;
        const Vd lo = selectD(swap, tb, ta), hi = selectD(swap, ta, tb);
        t0 = selectD(finite & (t0 < lo), lo, t0);  // std::max(t0, ta)
        t1 = selectD(finite & (hi < t1), hi, t1);  // std::min(t1, tb)
    }
    const Vm hit = ~miss & (t0 <= t1);
    const double kMax = kMaxSampleIndex;
    const Vd a = ceilD(t0 / dt), b = floorD(t1 / dt) + 1.0;
    const Vd c0 = selectD(a < 0.0, splatD(0.0), selectD(kMax < a, splatD(kMax), a));  // std::clamp
    const Vd c1 = selectD(b < c0, c0, selectD(kMax < b, splatD(kMax), b));
    for (int l = 0; l < kRayW; ++l) {
        j0[l] = hit[l] ? static_cast<int32_t>(c0[l]) : 0;
        j1[l] = hit[l] ? static_cast<int32_t>(c1[l]) : 0;
    }
}

Ray laneRay(const RayBatch& r, int l) {
    Ray q;
    q.o = glm::vec3(float(r.ov[0][l]), float(r.ov[1][l]), float(r.ov[2][l]));
    q.d = glm::vec3(float(r.dv[0][l]), float(r.dv[1][l]), float(r.dv[2][l]));
    q.dirWorld = glm::vec3(float(r.d[0][l]), float(r.d[1][l]), float(r.d[2][l]));
    return q;
}

#ifndef NDEBUG
bool sameRay(const Ray& a, const Ray& b) {
    return a.o == b.o && a.d == b.d && a.dirWorld == b.dirWorld && a.jBegin == b.jBegin && a.jEnd == b.jEnd;
}
#endif

void Frame::makeRays(const int x[kRayW], const int y[kRayW], Ray out[kRayW]) const {
    const RayBatch r = setUpRays(*this, x, y);
    int32_t j0[kRayW], j1[kRayW];
    rangeOfRays(r, dtD, boxLo, boxHi, j0, j1);
    for (int l = 0; l < kRayW; ++l) {
        out[l] = laneRay(r, l);
        out[l].jBegin = j0[l];
        out[l].jEnd = j1[l];
        assert(sameRay(out[l], makeRay(x[l], y[l])));
    }
}

void Frame::detectorRays(const int x[kRayW], const int y[kRayW], Ray out[kRayW], int32_t j0[kRayW],
                         int32_t j1[kRayW]) const {
    const RayBatch r = setUpRays(*this, x, y);
    rangeOfRays(r, dtD, growLo, growHi, j0, j1);
    for (int l = 0; l < kRayW; ++l) {
        out[l] = laneRay(r, l);
        finishDetectorRange(out[l], j0[l], j1[l]);  // the lane's own range is empty: never widens
#ifndef NDEBUG
        int32_t c0, c1;
        const Ray q = detectorRay(x[l], y[l], c0, c1);
        assert(q.o == out[l].o && q.d == out[l].d && c0 == j0[l] && c1 == j1[l]);
#endif
    }
}

template <typename T>
bool cellIsEmpty(const VolumeView<T>& vol, const ClassifiedTable& tf, const glm::vec3& p) {
    float lo, hi;
    vol.cellRange(vol.cellAt(p), lo, hi);
    return tf.rangeIsEmpty(lo, hi);
}

// Headlight shading of kLanes samples with colours `col` at p (two-sided Blinn-Phong; with the
// light at the eye the half vector is the view vector). Each lane's arithmetic is scalar float
// arithmetic in a fixed order (simd.h), so a sample's colour is a function of its position,
// direction and classified colour alone.
template <typename T>
simd::V3 shade4(const VolumeView<T>& vol, const Frame& f, const simd::V3& p, const simd::V3& dir,
                const simd::V3& col) {
    using namespace simd;
    // Central differences of the interpolated field, one voxel either side, in index units
    // scaled per axis to world units (up to a common factor, which the normalisation removes).
    const V3 cd = vol.centralDifference4(p);
    const V3 g{cd.x * f.gradScale.x, cd.y * f.gradScale.y, cd.z * f.gradScale.z};
    const Vf len2 = (g.x * g.x + g.y * g.y) + g.z * g.z;  // glm::dot's order
    const Vi ok = (len2 > 0.0f) & (len2 <= std::numeric_limits<float>::max());
    const Vf root = simd::sqrt(len2);
    const Vf gd = (g.x * dir.x + g.y * dir.y) + g.z * dir.z;
    const Vf q = reinterpret_cast<Vf>(reinterpret_cast<Vi>(gd) & splat(0x7fffffff)) / root;  // |gd| / root
    const Vf ndotl = select(ok, select(q < 1.0f, q, splat(1.0f)), splat(1.0f));  // std::min(1, q)
    Vf spec = splat(1.0f), base = ndotl;  // ndotl^shininess by squaring, cheaper than pow
    for (int e = f.shade.shininess; e > 0; e >>= 1) {
        if (e & 1) spec *= base;
        base *= base;
    }
    const Vf lit = f.shade.ambient + f.shade.diffuse * ndotl;
    const Vf highlight = f.shade.specular * spec;
    return {col.x * lit + highlight, col.y * lit + highlight, col.z * lit + highlight};
}

// The backtracking of section 4.4 as a run-time check of point (4). march() tests the cell of
// each leap ray's first sample with the corners it interpolates anyway; the lanes whose cell is
// not empty (`failed`; the proof says there are none) back up here with the scalar cell test
// until their first sample is in an empty cell or is the ray's first. Returns whether any did.
template <typename T>
bool backtrack(const VolumeView<T>& vol, const ClassifiedTable& tf, const Frame& f,
               const Ray rays[], simd::Vi failed, simd::Vi& j, Counters& k) {
    if (!simd::any(failed)) return false;
    for (int l = 0; l < simd::kLanes; ++l) {
        if (!failed[l]) continue;
        const Ray& r = rays[l];
        int32_t s = j[l];
        do {
            --s;
            ++k.backtrack;
            --k.leaped;
        } while (s > r.jBegin && (++k.tests, !cellIsEmpty(vol, tf, r.position(s, f.dt))));
        j[l] = s;
    }
    return true;
}

// Front-to-back compositing, the kernel every mode renders with, for kLanes rays side by side
// (simd.h). Lane l composites samples [start[l], rays[l].jEnd) of its ray; lanes from `lanes`
// on idle. Transparent samples (opacity 0) are skipped, so starting past them changes nothing;
// a ray stops once its opacity reaches the early-termination threshold. Each lane computes
// what a scalar loop over its own ray would, in the same order, so a pixel depends only on its
// ray and its first sample, never on the rays sharing its packet or on when its samples are
// taken. The packet steps while any lane is active.
template <typename T, bool Shade>
void march(const VolumeView<T>& vol, const ClassifiedTable& tf, const Frame& f,
            const Ray rays[simd::kLanes], const int32_t start[simd::kLanes],
            const bool check[simd::kLanes], int lanes, glm::vec4 out[simd::kLanes], Counters& k) {
    using namespace simd;
    V3 o, d, dir;
    Vi j, jEnd;
    for (int l = 0; l < kLanes; ++l) {
        const Ray& r = rays[l < lanes ? l : 0];
        o.x[l] = r.o.x, o.y[l] = r.o.y, o.z[l] = r.o.z;
        d.x[l] = r.d.x, d.y[l] = r.d.y, d.z[l] = r.d.z;
        dir.x[l] = r.dirWorld.x, dir.y[l] = r.dirWorld.y, dir.z[l] = r.dirWorld.z;
        jEnd[l] = r.jEnd;
        j[l] = l < lanes ? start[l] : r.jEnd;
    }
    Vi active = j < jEnd;
    Vi checking = splat(0);
    for (int l = 0; l < lanes; ++l) checking[l] = check[l] ? -1 : 0;
    checking &= active;
    V3 C{splat(0.0f), splat(0.0f), splat(0.0f)};
    Vf A = splat(0.0f);
    int64_t n = 0, shaded = 0;
    // With shading, a lane whose sample is visible waits (pend) with that sample's position,
    // opacity and colour while other lanes walk on through transparent samples, until every
    // active lane has one waiting or kShadeWait steps have passed; then one shade4() serves
    // them all. Leap rays start at different depths, so visible samples rarely line up on
    // their own (shaded lane steps per shaded sample on the default path: 1.37 -> 1.12).
    constexpr int kShadeWait = 2;
    Vi pend = splat(0);
    V3 pp{splat(0.0f), splat(0.0f), splat(0.0f)}, pcol = pp;
    Vf pa = splat(0.0f);
    int waited = 0;
    auto composite = [&](Vi m, Vf a, const V3& col) {
        const Vf w = (1.0f - A) * a;
        C.x = select(m, C.x + w * col.x, C.x);
        C.y = select(m, C.y + w * col.y, C.y);
        C.z = select(m, C.z + w * col.z, C.z);
        A = select(m, A + w, A);
        active &= ~(m & (A >= f.ert));
    };
    while (any(active)) {
        const Vi go = active & ~pend;  // lanes that take a sample this step
        if (any(go)) {
            const Vf t = toFloat(j) * f.dt;  // Ray::position()
            const V3 p{o.x + t * d.x, o.y + t * d.y, o.z + t * d.z};
            Vf v;
            if (any(checking)) {  // the first step: its cells are the backtracking's test
                Vf lo, hi;
                v = vol.sample4(p, lo, hi);
                k.tests += count(checking);
                if (backtrack(vol, tf, f, rays, checking & ~tf.rangeIsEmpty4(lo, hi), j, k)) {
                    checking = splat(0);
                    continue;  // nothing composited yet: take the first step again
                }
                checking = splat(0);
            } else {
                v = vol.sample4(p);
            }
            n += count(go);
            const ClassifiedTable::Place4 q = tf.place4(v);
            const Vf a = tf.alpha4(q);
            const Vi vis = go & (a > 0.0f);  // transparent samples change nothing
            if (any(vis)) {
                const V3 col = tf.rgb4(q);  // used in the visible lanes only
                if constexpr (Shade) {
                    pend |= vis;
                    pp = {select(vis, p.x, pp.x), select(vis, p.y, pp.y), select(vis, p.z, pp.z)};
                    pcol = {select(vis, col.x, pcol.x), select(vis, col.y, pcol.y),
                            select(vis, col.z, pcol.z)};
                    pa = select(vis, a, pa);
                } else {
                    composite(vis, a, col);
                }
            }
            // Every lane but the pending ones steps, finished lanes too (their samples are
            // never used): so the next sample's position depends on no loaded value, only on
            // the branches above, and the processor can start its loads early.
            j -= ~pend;  // masks are -1
            active &= j < jEnd;
        }
        if constexpr (Shade) {
            if (any(pend) && (bits(pend) == bits(active) || waited++ >= kShadeWait)) {
                // Lanes without a waiting sample borrow the first waiting lane's position, so
                // every lane reads voxels where a visible sample does.
                const int lead = __builtin_ctz(bits(pend));
                const V3 ps{select(pend, pp.x, splat(pp.x[lead])), select(pend, pp.y, splat(pp.y[lead])),
                            select(pend, pp.z, splat(pp.z[lead]))};
                composite(pend, pa, shade4(vol, f, ps, dir, pcol));
                shaded += count(pend);
                j -= pend;
                active &= j < jEnd;
                pend = splat(0);
                waited = 0;
            }
        }
    }
    for (int l = 0; l < lanes; ++l) out[l] = glm::vec4(C.x[l], C.y[l], C.z[l], A[l]);
    k.samples += n;
    k.gradient += 6 * shaded;
}

// The boxes a detector tests (detect()'s boxAt()) for kLanes samples at once: lane l holds
// sample j[l] of the ray with index-space origin o[l] and direction d[l], and its box is
// computed with boxAt()'s float operations in boxAt()'s order, so lane by lane it is the same.
template <typename T, Projection P>
void boxes4(const VolumeView<T>& vol, const simd::V3& o, const simd::V3& d, simd::Vi j, float dt,
            glm::vec3 slope, glm::vec3 bias, simd::Vi lo[3], simd::Vi hi[3]) {
    using namespace simd;
    const Vf t = toFloat(j) * dt;  // Ray::position()
    const V3 p{o.x + t * d.x, o.y + t * d.y, o.z + t * d.z};
    V3 delta{splat(bias.x), splat(bias.y), splat(bias.z)};
    if constexpr (P == Projection::Perspective) {
        delta = {bias.x + t * slope.x, bias.y + t * slope.y, bias.z + t * slope.z};
    }
    Vf frac;
    lo[0] = vol.cellOf4(0, p.x - delta.x, frac);
    lo[1] = vol.cellOf4(1, p.y - delta.y, frac);
    lo[2] = vol.cellOf4(2, p.z - delta.z, frac);
    hi[0] = vol.cellOf4(0, p.x + delta.x, frac);
    hi[1] = vol.cellOf4(1, p.y + delta.y, frac);
    hi[2] = vol.cellOf4(2, p.z + delta.z, frac);
}

// A detector's (or block ray's) empty-space search, points (3) and (7) above. Tests samples
// [j0, min(j1, jLimit)) with boxes dilated by bias + slope * t, where [j0, j1) is the ray inside
// the grown box, and returns the first index whose own box is not empty. Samples outside the
// grown box count as proved (an adjacent ray is then outside the volume), but only up to
// jLimit, the depth to which the dilation and the grown box are valid: the count never
// exceeds jLimit.
//
// A sample whose box lies inside the last box proved empty needs no test (those are found
// kLanes samples at a time, each box computed as boxAt() computes it). With a look-ahead
// (block rays), a sample that does need one first tests the hull of its box and the box
// `ahead` samples on; when that hull is empty it becomes the known box, when not the ray tests
// its own box and halves the look-ahead. Either way a sample is passed only if its own box is
// inside a box proved empty, so the count is the same with or without look-ahead; only the
// number of tests changes.
template <typename T, Projection P>
int32_t detect(const VolumeView<T>& vol, const ClassifiedTable& tf, float dt, const Ray& r,
               int32_t j0, int32_t j1, int32_t jLimit, glm::vec3 slope, glm::vec3 bias,
               Counters& k, int32_t ahead) {
    const int32_t jStop = std::min(j1, jLimit);
    auto boxAt = [&](int32_t j) {
        const glm::vec3 p = r.position(j, dt);
        glm::vec3 delta = bias;
        if constexpr (P == Projection::Perspective) {
            delta += (static_cast<float>(j) * dt) * slope;
        }
        return CellBox{{vol.cellOf(0, p.x - delta.x), vol.cellOf(1, p.y - delta.y),
                        vol.cellOf(2, p.z - delta.z)},
                       {vol.cellOf(0, p.x + delta.x), vol.cellOf(1, p.y + delta.y),
                        vol.cellOf(2, p.z + delta.z)}};
    };
    auto empty = [&](const CellBox& b) {
        ++k.tests;
        float lo, hi;
        vol.boxRange(b, lo, hi);
        return tf.rangeIsEmpty(lo, hi);
    };
    // How many samples from j on have their box inside `known` (at most kLanes, never past
    // jStop): the boxes of kLanes samples at once, each computed exactly as boxAt() does.
    const simd::V3 o{simd::splat(r.o.x), simd::splat(r.o.y), simd::splat(r.o.z)};
    const simd::V3 d{simd::splat(r.d.x), simd::splat(r.d.y), simd::splat(r.d.z)};
    auto insideFrom = [&](int32_t j, const CellBox& known) {
        using namespace simd;
        Vi jv;
        for (int l = 0; l < kLanes; ++l) jv[l] = j + l;
        Vi lo[3], hi[3];
        boxes4<T, P>(vol, o, d, jv, dt, slope, bias, lo, hi);
        const Vi inside = (jv < jStop) & (lo[0] >= known.lo.x) & (lo[1] >= known.lo.y) &
                          (lo[2] >= known.lo.z) & (hi[0] <= known.hi.x) & (hi[1] <= known.hi.y) &
                          (hi[2] <= known.hi.z);
        return __builtin_ctz(~bits(inside));  // the leading lanes inside
    };
    CellBox known{{1, 1, 1}, {0, 0, 0}};  // the last box proved empty (none yet)
    for (int32_t j = j0; j < jStop; ++j) {
        if (known.lo.x <= known.hi.x) {  // skip what the known box covers, kLanes at a time
            int32_t n;
            while ((n = insideFrom(j, known)) == simd::kLanes) j += n;
            j += n;
            if (j >= jStop) break;
        }
        const CellBox b = boxAt(j);
        if (known.contains(b)) continue;
        if (ahead > 0 && j + ahead < jStop) {
            const CellBox a = boxAt(j + ahead);
            const CellBox hull{glm::min(b.lo, a.lo), glm::max(b.hi, a.hi)};
            if (empty(hull)) {
                known = hull;
                continue;
            }
            ahead /= 2;
        }
        if (!empty(b)) return j;
        known = b;
    }
    return std::min(std::max(j0, jStop), jLimit);
}

// detect() with no look-ahead for a stream of rays, kLanes at a time (the detectors of phase
// 1). Each lane does what detect() does for one ray: the same boxes from the same float
// operations, the same skips of boxes inside the last box proved empty, the same tests; so each
// count is detect()'s, which debug builds check. A lane that finishes takes the next ray.
// next(ray, j0, j1, id) supplies rays (false when there are no more); done(id, count) takes
// the results. The boxes of all lanes that need a test are tested together by gathers when
// they span at most 2 cells per axis (the usual case: rays are far denser than voxels near the
// eye), others one by one with boxRange().
template <typename T, Projection P, typename Next, typename Done>
void detectLanes(const VolumeView<T>& vol, const ClassifiedTable& tf, float dt, int32_t jLimit,
                 glm::vec3 slope, glm::vec3 bias, Counters& k, Next&& next, Done&& done) {
    using namespace simd;
    V3 o{splat(0.0f), splat(0.0f), splat(0.0f)}, d = o;
    Vi j = splat(0), jStop = splat(0), active = splat(0);
    Vi knownLo[3] = {splat(1), splat(1), splat(1)}, knownHi[3] = {splat(0), splat(0), splat(0)};
    int id[kLanes] = {};
    bool more = true;
    // Loads the next ray that has samples to test into lane l (a ray with none is done at once);
    // false when there are no more.
    auto load = [&](int l) {
        Ray r;
        int32_t j0, j1;
        while (more && next(r, j0, j1, id[l])) {
            const int32_t stop = std::min(j1, jLimit);
            if (j0 >= stop) {
                done(id[l], std::min(std::max(j0, stop), jLimit));
                continue;
            }
            o.x[l] = r.o.x, o.y[l] = r.o.y, o.z[l] = r.o.z;
            d.x[l] = r.d.x, d.y[l] = r.d.y, d.z[l] = r.d.z;
            j[l] = j0;
            jStop[l] = stop;
            return true;
        }
        more = false;
        return false;
    };
    // Refills the lanes whose bit is set in `free`: those that take a ray start with no box
    // proved, the others go idle. (Lanes are visited by their bits, not by a loop over all
    // lanes with a test each: the finished lanes are unpredictable, and those branches
    // mispredicted. Measured: search 8% faster.)
    auto refill = [&](unsigned free) {
        unsigned loaded = 0;
        for (unsigned m = free; m != 0; m &= m - 1) {
            const int l = __builtin_ctz(m);
            if (load(l)) loaded |= 1u << l;
        }
        const Vi fresh = fromBits(loaded);
        for (int a = 0; a < 3; ++a) {
            knownLo[a] = select(fresh, splat(1), knownLo[a]);
            knownHi[a] = select(fresh, splat(0), knownHi[a]);
        }
        active = (active & ~fromBits(free)) | fresh;
    };
    refill((1u << kLanes) - 1);
    const bool gathers = vol.gathersBoxes();
    while (any(active)) {
        Vi lo[3], hi[3];
        boxes4<T, P>(vol, o, d, j, dt, slope, bias, lo, hi);
        const Vi inside = (knownLo[0] <= lo[0]) & (knownLo[1] <= lo[1]) & (knownLo[2] <= lo[2]) &
                          (knownHi[0] >= hi[0]) & (knownHi[1] >= hi[1]) & (knownHi[2] >= hi[2]);
        const Vi need = active & ~inside;
        Vi found = splat(0);  // lanes whose count is this sample
        if (any(need)) {
            const Vi small = gathers ? ((hi[0] - lo[0]) <= 1) & ((hi[1] - lo[1]) <= 1) & ((hi[2] - lo[2]) <= 1)
                                     : splat(0);
            Vf mn = splat(0.0f), mx = splat(0.0f);
            if (any(need & small)) vol.smallBoxRange4(lo, hi, mn, mx);
            for (unsigned m = bits(need & ~small); m != 0; m &= m - 1) {
                const int l = __builtin_ctz(m);
                float a, b;
                vol.boxRange(CellBox{{lo[0][l], lo[1][l], lo[2][l]}, {hi[0][l], hi[1][l], hi[2][l]}}, a, b);
                mn[l] = a;
                mx[l] = b;
            }
            k.tests += count(need);
            const Vi empty = tf.rangeIsEmpty4(mn, mx);
            const Vi proved = need & empty;
            for (int a = 0; a < 3; ++a) {
                knownLo[a] = select(proved, lo[a], knownLo[a]);
                knownHi[a] = select(proved, hi[a], knownHi[a]);
            }
            found = need & ~empty;
            for (unsigned m = bits(found); m != 0; m &= m - 1) {
                const int l = __builtin_ctz(m);
                done(id[l], j[l]);
            }
        }
        j -= active;  // active lanes are -1: they step, idle lanes stay put
        // Lanes that tested up to jStop: detect() returns min(max(j0, jStop), jLimit) = jStop.
        const Vi ran = active & ~found & (j >= jStop);
        for (unsigned m = bits(ran); m != 0; m &= m - 1) {
            const int l = __builtin_ctz(m);
            done(id[l], jStop[l]);
        }
        if (const unsigned free = bits(found | ran)) refill(free);
    }
}

template <typename F>
void forEachTile(int width, int height, int tile, F&& f) {
    tbb::parallel_for(tbb::blocked_range2d<int>(0, height, tile, 0, width, tile),
                      [&](const tbb::blocked_range2d<int>& b) {
                          for (int y = b.rows().begin(); y < b.rows().end(); ++y) {
                              for (int x = b.cols().begin(); x < b.cols().end(); ++x) f(x, y);
                          }
                      });
}

// The leap buffer's per-frame arrays, kept per thread from frame to frame: a fresh megabyte per
// frame costs page faults (about 1% of a frame). Every element a frame reads it first writes.
struct BufferScratch {
    LeapBuffer lb;
    std::vector<int32_t> blockStart, blockCount;
    std::vector<int32_t> detectorCount;  // per pixel, written and read for detectors only
};
// The calling thread's scratch for one frame; a fresh one if that thread is already inside a
// frame (a render() called from a task of another render()'s parallel loop).
class ScratchLease {
public:
    ScratchLease() {
        if (busy()) {
            own_ = std::make_unique<BufferScratch>();
        } else {
            busy() = true;
        }
    }
    ~ScratchLease() {
        if (!own_) busy() = false;
    }
    ScratchLease(const ScratchLease&) = delete;
    ScratchLease& operator=(const ScratchLease&) = delete;
    BufferScratch& get() { return own_ ? *own_ : kept(); }

private:
    static bool& busy() {
        thread_local bool b = false;
        return b;
    }
    static BufferScratch& kept() {
        thread_local BufferScratch s;
        return s;
    }
    std::unique_ptr<BufferScratch> own_;
};

template <typename T, Projection P, bool Shade>
class FrameRenderer {
public:
    FrameRenderer(const Volume& v, const ClassifiedTable& tf, const Frame& f,
                  const RenderSettings& s, Image& img)
        : vol_(v), tf_(tf), f_(f), s_(s), img_(img) {}

    void plain(RenderStats& st) {
        const auto t0 = Clock::now();
        runPackets(st, [&](int, int, const Ray& r, Counters& k, bool&) {
            if (r.jBegin < r.jEnd) ++k.raysInVolume;
            return r.jBegin;
        });
        st.castMs = st.totalMs = msSince(t0);
    }

    void oracle(RenderStats& st) {
        const int w = img_.width, h = img_.height;
        // Untimed: the first sample whose cell is not empty, by brute force.
        const auto t0 = Clock::now();
        std::vector<int32_t> first(static_cast<size_t>(w) * h);
        forEachTile(w, h, s_.tileSize, [&](int x, int y) {
            const Ray r = f_.makeRay(x, y);
            int32_t j = r.jBegin;
            while (j < r.jEnd && cellIsEmpty(vol_, tf_, r.position(j, f_.dt))) ++j;
            first[static_cast<size_t>(y) * w + x] = j;
        });
        st.oraclePrepassMs = msSince(t0);
        const auto t1 = Clock::now();
        runPackets(st, [&](int x, int y, const Ray& r, Counters& k, bool&) {
            if (r.jBegin < r.jEnd) ++k.raysInVolume;
            const int32_t j = first[static_cast<size_t>(y) * w + x];
            k.leaped += j - r.jBegin;
            return j;
        });
        st.castMs = st.totalMs = msSince(t1);
    }

    void buffer(RenderStats& st) {
        const int w = img_.width, h = img_.height;
        ScratchLease lease;
        BufferScratch& scratch = lease.get();
        LeapBuffer& lb = scratch.lb;
        lb.resize(w, h);
        scratch.detectorCount.resize(size_t(w) * h);
        const auto t0 = Clock::now();
        // Phase 1: the empty-space search, tile by tile, a tile being one cell of the coarsest
        // block level. First its block rays (point (7)), coarsest first: how far empty space
        // reaches for every detector of a cell at once, each level starting where its parent
        // stopped. Then the tile's detector rays (section 3.1) search on from there for the
        // first sample they cannot prove empty; they read voxels the block rays just read, while
        // those are still in cache. (Detector rays composite their own pixel in phase 3, with
        // everybody else, so that "detect" times only what leaping adds. Detectors after each
        // 16 x 16 cell's blocks instead of each tile's measured 3 to 6% slower: their lanes
        // drain four times as often.)
        const int bw = (w + kBlock - 1) / kBlock, bh = (h + kBlock - 1) / kBlock;
        std::vector<int32_t>& blockStart = scratch.blockStart;
        std::vector<int32_t>& blockCount = scratch.blockCount;
        blockStart.resize(size_t(bw) * bh);  // trace() writes every block, on or off
        blockCount.resize(size_t(bw) * bh);
        for (int n = 0; n < kBlockLevels; ++n) {
            const int size = kBlock << n;
            if (f_.blockLevel[n].on) st.blockRays += int64_t((w + size - 1) / size) * ((h + size - 1) / size);
        }
        std::vector<int32_t>& detectorCount = scratch.detectorCount;
        constexpr int kTop = kBlock << (kBlockLevels - 1);
        tbb::enumerable_thread_specific<Counters> local;
        tbb::parallel_for(tbb::blocked_range2d<int>(0, (h + kTop - 1) / kTop, 0, (w + kTop - 1) / kTop),
                          [&](const tbb::blocked_range2d<int>& tb) {
            Counters& k = local.local();
            // Detector (x, y)'s ray and the range left to test. The block proved [its start,
            // its count) empty for this detector's boxes; that covers the detector's range only
            // if the block started no later.
            auto afterBlock = [&](int x, int y, int32_t& j0) {
                const size_t b = size_t(y / kBlock) * bw + x / kBlock;
                if (j0 >= blockStart[b]) j0 = std::max(j0, blockCount[b]);
            };
            // The detectors of pixels [xBegin, xEnd) x [yBegin, yEnd), whose blocks are done.
            auto detectors = [&](int xBegin, int xEnd, int yBegin, int yEnd) {
                // The detector pixels in row order, set up kRayW at a time.
                int x = xBegin, y = yBegin;
                Ray qRay[kRayW];
                int qx[kRayW], qy[kRayW], qn = 0, qi = 0;
                int32_t q0[kRayW], q1[kRayW];
                auto next = [&](Ray& r, int32_t& j0, int32_t& j1, int& id) {
                    if (qi == qn) {
                        qn = qi = 0;
                        for (; y < yEnd; ++y, x = xBegin) {
                            for (; x < xEnd && qn < kRayW; ++x) {
                                if (LeapBuffer::isDetector(x, y, w, h)) qx[qn] = x, qy[qn] = y, ++qn;
                            }
                            if (qn == kRayW) break;
                        }
                        if (qn == 0) return false;
                        for (int l = qn; l < kRayW; ++l) qx[l] = qx[0], qy[l] = qy[0];  // unused lanes
                        f_.detectorRays(qx, qy, qRay, q0, q1);
                    }
                    r = qRay[qi];
                    j0 = q0[qi];
                    j1 = q1[qi];
                    afterBlock(qx[qi], qy[qi], j0);
                    id = qy[qi] * w + qx[qi];
                    ++qi;
                    return true;
                };
                auto done = [&](int id, int32_t count) {
                    const int px = id % w, py = id / w;
#ifndef NDEBUG
                    int32_t j0, j1;
                    const Ray r = f_.detectorRay(px, py, j0, j1);
                    afterBlock(px, py, j0);
                    Counters scratch;
                    const int32_t scalar = detect<T, P>(vol_, tf_, f_.dt, r, j0, j1, f_.jCap + 1,
                                                        f_.dilationSlope, f_.dilationBias, scratch, 0);
                    assert(count == scalar);
#endif
                    lb.storeDetector(px, py, count);
                    detectorCount[size_t(id)] = count;
                    ++k.detectors;
                };
                detectLanes<T, P>(vol_, tf_, f_.dt, f_.jCap + 1, f_.dilationSlope, f_.dilationBias, k,
                                  next, done);
            };
            // Cell (cx, cy) of level n, whose parent proved [start, count) empty for the
            // cell's detectors (start = kMaxSampleIndex: nothing), then its children.
            auto trace = [&](auto& self, int n, int cx, int cy, int32_t start, int32_t count) -> void {
                const int size = kBlock << n, x0 = cx * size, y0 = cy * size;
                if (x0 >= w || y0 >= h) return;
                const int x1 = std::min(x0 + size, w), y1 = std::min(y0 + size, h);
                const Frame::BlockLevel& L = f_.blockLevel[n];
                int32_t ownStart = kMaxSampleIndex, ownCount = 0;
                if (L.on) {
                    const Ray r = f_.rayThrough(0.5 * (x0 + x1), 0.5 * (y0 + y1), L.growLo, L.growHi);
                    if (r.jBegin < r.jEnd) {  // a ray that misses proves nothing and costs nothing
                        // The parent's proof covers this ray's range only if it started no later.
                        const int32_t j0 = r.jBegin >= start ? std::max(r.jBegin, count) : r.jBegin;
                        ownStart = r.jBegin;
                        ownCount = detect<T, P>(vol_, tf_, f_.dt, r, j0, r.jEnd, L.jCap + 1, L.slope,
                                                L.bias, k, kBlockLookAhead);
                    }
                }
                if (n == 0) {
                    blockStart[size_t(cy) * bw + cx] = ownStart;
                    blockCount[size_t(cy) * bw + cx] = ownCount;
                    return;
                }
                for (int c = 0; c < 4; ++c) self(self, n - 1, 2 * cx + (c & 1), 2 * cy + (c >> 1), ownStart, ownCount);
            };
            for (int cy = tb.rows().begin(); cy < tb.rows().end(); ++cy) {
                for (int cx = tb.cols().begin(); cx < tb.cols().end(); ++cx) {
                    trace(trace, kBlockLevels - 1, cx, cy, kMaxSampleIndex, 0);
                    detectors(cx * kTop, std::min(w, (cx + 1) * kTop), cy * kTop, std::min(h, (cy + 1) * kTop));
                }
            }
        });
        addCounters(st, local);
        st.detectMs = msSince(t0);

        // Phase 2: fill the leap buffer (section 3.2).
        const auto t1 = Clock::now();
        const int rowsPerTask = std::max(1, s_.tileSize);
        tbb::parallel_for(tbb::blocked_range<int>(0, h, rowsPerTask),
                          [&](const tbb::blocked_range<int>& b) { lb.fillRows(b.begin(), b.end()); });
        st.fillMs = msSince(t1);

        // Phase 3: cast. Detector rays start at their own count (every sample before it is in
        // an empty cell); leap rays (section 3.3) one sample before their leap-buffer value,
        // limited and backtracked (sections 4.1 and 4.4).
        const auto t2 = Clock::now();
        const int32_t limitCount = std::min<int32_t>(
            f_.jCap >= kMaxSampleIndex ? kMaxSampleIndex : f_.jCap + 1, LeapBuffer::kSaturated);
        runPackets(st, [&](int x, int y, const Ray& r, Counters& k, bool& check) {
            if (r.jBegin < r.jEnd) ++k.raysInVolume;
            if (LeapBuffer::isDetector(x, y, w, h)) {
                const int32_t start = std::max(r.jBegin, std::min(detectorCount[size_t(y) * w + x], r.jEnd));
                k.skipped += start - r.jBegin;
                return start;
            }
            const int32_t count = lb.at(x, y);
            int32_t s = count > 0 ? count - 1 : 0;  // one sample before the count
            if (count >= limitCount && s < r.jEnd - 1) ++k.limited;
            if (count > 0) s += testing::leapStartBias;  // 0 except in tests (testing.h)
            s = std::min(std::max(s, r.jBegin), r.jEnd);
            k.leaped += s - r.jBegin;
            check = s > r.jBegin && s < r.jEnd;  // a leap: runPackets checks its first sample
            return s;
        });
        st.castMs = msSince(t2);
        st.totalMs = msSince(t0);
        st.leapRays = int64_t(w) * h - st.detectorRays;
    }

private:
    // The cast: rays in packets of kPacketW x kPacketH pixels (closer together than a row, so
    // their depths and voxels agree more: 2 x 2 measured 3% faster than 1 x 4).
    // start(x, y, ray, counters, check) takes pixel (x, y)'s ray (makeRays) and returns its
    // first sample, setting check when that sample must be proved empty first (a leap ray's
    // backtracking, point (4), which march() does on its first step); march() composites the
    // packet.
    template <typename F>
    void runPackets(RenderStats& st, F&& start) {
        tbb::enumerable_thread_specific<Counters> local;
        const int tile = s_.tileSize;
        tbb::parallel_for(tbb::blocked_range2d<int>(0, img_.height, tile, 0, img_.width, tile),
                          [&](const tbb::blocked_range2d<int>& b) {
            Counters& k = local.local();
            Ray rays[simd::kLanes];
            int32_t j0[simd::kLanes];
            glm::vec4 out[simd::kLanes];
            int px[simd::kLanes], py[simd::kLanes];
            for (int y = b.rows().begin(); y < b.rows().end(); y += kPacketH) {
                for (int x = b.cols().begin(); x < b.cols().end(); x += kPacketW) {
                    int n = 0;  // the pixels of this packet that lie in the tile
                    for (int dy = 0; dy < kPacketH; ++dy) {
                        for (int dx = 0; dx < kPacketW; ++dx) {
                            if (x + dx >= b.cols().end() || y + dy >= b.rows().end()) continue;
                            px[n] = x + dx;
                            py[n] = y + dy;
                            ++n;
                        }
                    }
                    for (int l = n; l < simd::kLanes; ++l) px[l] = px[0], py[l] = py[0];  // unused
                    for (int l = 0; l < simd::kLanes; l += kRayW) f_.makeRays(px + l, py + l, rays + l);
                    bool check[simd::kLanes] = {};
                    for (int l = 0; l < n; ++l) j0[l] = start(px[l], py[l], rays[l], k, check[l]);
                    march<T, Shade>(vol_, tf_, f_, rays, j0, check, n, out, k);
                    for (int l = 0; l < n; ++l) img_.at(px[l], py[l]) = out[l];
                }
            }
        });
        addCounters(st, local);
    }

    void addCounters(RenderStats& st, const tbb::enumerable_thread_specific<Counters>& local) {
        Counters k;
        for (const Counters& c : local) k.add(c);
        st.raysInVolume += k.raysInVolume;
        st.samplesInterpolated += k.samples;
        st.gradientSamples += k.gradient;
        st.emptyCellTests += k.tests;
        st.samplesLeaped += k.leaped;
        st.samplesSkippedByDetectors += k.skipped;
        st.raysLimited += k.limited;
        st.backtrackSteps += k.backtrack;
        st.detectorRays += k.detectors;
    }

    VolumeView<T> vol_;
    const ClassifiedTable& tf_;
    const Frame& f_;
    const RenderSettings& s_;
    Image& img_;
};

void checkSettings(const RenderSettings& s, int width, int height) {
    auto bad = [](const std::string& what) { throw std::invalid_argument(what); };
    if (!(s.stepMm > 0.0 && std::isfinite(s.stepMm))) bad("step_mm must be a positive number");
    if (!(s.referenceStepMm > 0.0 && std::isfinite(s.referenceStepMm))) {
        bad("reference step must be a positive number");
    }
    if (!(s.earlyTermination > 0.0f && s.earlyTermination <= 1.0f)) {
        bad("early termination opacity must be in (0, 1]");
    }
    if (!(s.maxDilationVoxels > 0.0 && std::isfinite(s.maxDilationVoxels))) {
        bad("maximum dilation must be a positive number");
    }
    if (s.tileSize < 1) bad("tile size must be at least 1");
    if (width <= 0 || height <= 0) bad("image size must be positive");
    if (int64_t(width) * height > (int64_t(1) << 28)) bad("image has more than 2^28 pixels");
}

// Sets the dilation, grown box and depth cap of sections (3) and (5). Returns false (with a
// note) when the conditions of the guarantee fail for the whole frame.
bool setUpLeaping(Frame& f, const Volume& vol, const RenderSettings& s, std::string& note) {
    const glm::dvec3 n(vol.dims());
    const double muMin = std::min({f.spacing.x, f.spacing.y, f.spacing.z});
    const bool persp = f.cam.projection() == Projection::Perspective;
    // Float-rounding margin per axis: positions o + t*d are computed in float, so two rays'
    // positions carry errors of a few ulps of |o| + |t d| (and of the coordinate itself).
    // 8 ulps of the largest magnitude in the frame plus 1e-5 voxel covers both rays and the
    // p +- delta roundings with room to spare.
    const glm::dvec3 eyeV = (f.cam.eye() - f.origin) / f.spacing;
    double tMax = 0.0;
    for (int c = 0; c < 8; ++c) {
        const glm::dvec3 corner((c & 1) ? f.boxHi.x : f.boxLo.x, (c & 2) ? f.boxHi.y : f.boxLo.y,
                                (c & 4) ? f.boxHi.z : f.boxLo.z);
        tMax = std::max(tMax, glm::length((corner - eyeV) * f.spacing));
    }
    const double halfImage = persp ? 0.0
                                   : 0.5 * f.cam.pixelMm() *
                                         std::hypot(double(f.cam.width()), double(f.cam.height()));
    tMax += halfImage + 2.0 * muMin;
    const double ulp = std::ldexp(1.0, -24);
    glm::dvec3 bias, slope(0.0);
    for (int a = 0; a < 3; ++a) {
        const double mag = std::abs(eyeV[a]) + (halfImage + tMax) / f.spacing[a] + n[a];
        bias[a] = 8.0 * ulp * mag + 1e-5;
    }
    if (persp) {
        // Angle between adjacent rays <= 1/f; the 1e-6 covers the double-precision rays.
        for (int a = 0; a < 3; ++a) slope[a] = (1.0 + 1e-6) / (f.cam.focalPixels() * f.spacing[a]);
        const double biasMax = std::max({bias.x, bias.y, bias.z});
        const double tCap = (s.maxDilationVoxels - biasMax) * muMin * f.cam.focalPixels() / (1.0 + 1e-6);
        if (!(tCap > f.dtD)) {
            std::ostringstream m;
            m << "leaping dropped: adjacent rays are already " << 1.0 / f.cam.focalPixels()
              << " mm apart per mm of depth (field of view too wide for " << f.cam.height()
              << " pixels), past the allowed dilation of " << s.maxDilationVoxels << " voxels";
            note = m.str();
            return false;
        }
        const double jc = std::floor(tCap / f.dtD);
        f.jCap = static_cast<int32_t>(std::min(jc, double(kMaxSampleIndex - 1)));
    } else {
        // Equation 4's analogue: adjacent rays are one pixel pitch apart at every depth.
        for (int a = 0; a < 3; ++a) bias[a] += (1.0 + 1e-6) * f.cam.pixelMm() / f.spacing[a];
        if (f.cam.pixelMm() / muMin > s.maxDilationVoxels) {
            std::ostringstream m;
            m << "leaping dropped: orthographic pixel pitch " << f.cam.pixelMm()
              << " mm exceeds the allowed " << s.maxDilationVoxels << " voxels of " << muMin
              << " mm (equation 4); render more pixels or a smaller view";
            note = m.str();
            return false;
        }
    }
    f.dilationSlope = glm::vec3(slope);
    f.dilationBias = glm::vec3(bias);

    // Block rays (point (7)): a block ray's box must contain the box of every detector of its
    // block, whose sample j is within (distance in pixels) * t / f of the block ray's; so its
    // dilation is (farthest pixel centre + the detector's own 1 pixel) * t / f plus both
    // rounding margins. A coarser level's box so contains the box of every detector under it,
    // which is all its children need to start where it stopped. Blocks of every level may
    // dilate four times as far as detectors before they stop.
    const double blockMax = 4.0 * s.maxDilationVoxels;
    for (int level = 0; level < kBlockLevels; ++level) {
        Frame::BlockLevel& L = f.blockLevel[level];
        const int size = kBlock << level;
        const double blockPx = std::hypot(0.5 * (size - 1), 0.5 * (size - 1)) + 1.0;
        const bool finerOn = level == 0 || f.blockLevel[level - 1].on;
        const int32_t finerCap = level == 0 ? f.jCap : f.blockLevel[level - 1].jCap;
        glm::dvec3 bBias = 2.0 * bias, bSlope(0.0);
        double tReachBlock = 0.0;
        if (persp) {
            const double biasMax = std::max({bBias.x, bBias.y, bBias.z});
            bSlope = slope * blockPx;
            const double tCapB = (blockMax - biasMax) * muMin * f.cam.focalPixels() / (blockPx * (1.0 + 1e-6));
            L.jCap = static_cast<int32_t>(std::clamp(std::floor(tCapB / f.dtD), -1.0, double(finerCap)));
            L.on = finerOn && L.jCap >= 4;
            tReachBlock = std::min(tMax, (L.jCap + 1) * f.dtD);
        } else {
            // bias already holds the detector's one pixel pitch: add the distance to the centre.
            for (int a = 0; a < 3; ++a) {
                bBias[a] = 2.0 * bias[a] + (blockPx - 1.0) * (1.0 + 1e-6) * f.cam.pixelMm() / f.spacing[a];
            }
            L.on = finerOn && blockPx * f.cam.pixelMm() / muMin <= blockMax;
            L.jCap = kMaxSampleIndex - 1;
            tReachBlock = tMax;
        }
        L.slope = glm::vec3(bSlope);
        L.bias = glm::vec3(bBias);
        // One voxel more than needed, so a block never starts after one of its detectors. (All
        // levels grow by about the same, so a finer ray may start before its parent; it then
        // searches from its own start.)
        const glm::dvec3 bGrow = bBias + bSlope * tReachBlock + 1.0;
        L.growLo = f.boxLo - bGrow;
        L.growHi = f.boxHi + bGrow;
    }
    // Detectors must cover every depth at which an adjacent ray is inside the volume.
    glm::dvec3 grow = bias;
    const double tReach = std::min(tMax, f.jCap >= kMaxSampleIndex - 1 ? tMax : (f.jCap + 1) * f.dtD);
    for (int a = 0; a < 3; ++a) grow[a] += slope[a] * tReach;
    f.growLo = f.boxLo - grow;
    f.growHi = f.boxHi + grow;
    return true;
}

}  // namespace

RenderStats render(const Volume& volume, const TransferFunction& tf, const Camera& camera,
                   int width, int height, const RenderSettings& settings, Image& image) {
    checkSettings(settings, width, height);
    if (volume.voxelCount() <= 0) throw std::invalid_argument("volume is empty");
    Frame f{CameraFrame(camera, width, height)};
    f.origin = volume.origin();
    f.spacing = volume.spacing();
    f.invSpacing = 1.0 / f.spacing;
    f.boxLo = glm::dvec3(-0.5);
    f.boxHi = glm::dvec3(volume.dims()) - 0.5;
    f.dtD = settings.stepMm;
    f.dt = static_cast<float>(settings.stepMm);
    f.ert = settings.earlyTermination;
    f.shade = settings.shading ? settings.shade : Shading{};
    const double invMax = 1.0 / std::min({f.spacing.x, f.spacing.y, f.spacing.z});
    f.gradScale = glm::vec3(glm::dvec3(1.0) / (f.spacing * invMax));

    const ClassifiedTable table(tf, settings.stepMm / settings.referenceStepMm);
    image.resize(width, height);

    RenderStats st;
    st.rays = int64_t(width) * height;
    st.leap = settings.leap;
    st.leapDepthLimitMm = std::numeric_limits<double>::infinity();
    if (settings.leap == LeapMode::Buffer) {
        if (!setUpLeaping(f, volume, settings, st.leapNote)) {
            st.leap = LeapMode::None;
        } else if (f.jCap < kMaxSampleIndex - 1) {
            st.leapDepthLimitMm = (f.jCap + 1) * f.dtD;
        }
    }

    dispatchVoxelType(volume.type(), [&](auto* tag) {
        using T = std::remove_pointer_t<decltype(tag)>;
        auto go = [&](auto renderer) {
            switch (st.leap) {
                case LeapMode::None: renderer.plain(st); break;
                case LeapMode::Oracle: renderer.oracle(st); break;
                case LeapMode::Buffer: renderer.buffer(st); break;
            }
        };
        // Specialise the kernels once per frame on projection and shading.
        const bool persp = f.cam.projection() == Projection::Perspective;
        if (persp && settings.shading) {
            go(FrameRenderer<T, Projection::Perspective, true>(volume, table, f, settings, image));
        } else if (persp) {
            go(FrameRenderer<T, Projection::Perspective, false>(volume, table, f, settings, image));
        } else if (settings.shading) {
            go(FrameRenderer<T, Projection::Orthographic, true>(volume, table, f, settings, image));
        } else {
            go(FrameRenderer<T, Projection::Orthographic, false>(volume, table, f, settings, image));
        }
    });
    if (st.leap == LeapMode::Buffer && st.raysLimited > 0) {
        std::ostringstream m;
        m << "leaping limited: " << st.raysLimited << " leap rays stopped at the depth bound of "
          << st.leapDepthLimitMm << " mm or the 65535-sample buffer limit";
        st.leapNote = m.str();
    }
    return st;
}

}  // namespace leapscope
