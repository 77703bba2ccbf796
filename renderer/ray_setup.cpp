#include "renderer/detail/ray_setup.h"

#include <glm/geometric.hpp>

#if defined(__SSE2__)
#include <immintrin.h>
#endif

#include <algorithm>
#include <cassert>
#include <cmath>
#include <limits>
#include <stdexcept>
#include <string>

namespace leapscope::detail {

// Ray parameter interval inside the box [lo, hi] (index space), clipped to t >= 0, for the ray
// o + t d given as o and invD = 1 / d (per axis, computed once per ray by the caller).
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

void checkRenderSettings(const RenderSettings& s, int width, int height) {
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

Frame::Frame(const Camera& camera, int width, int height, const Volume& volume,
             const RenderSettings& settings)
    : cam(cameraInGridAxes(camera, volume.placement()), width, height),
      origin(volume.origin()),
      spacing(volume.spacing()),
      invSpacing(1.0 / spacing),
      boxLo(-0.5),
      boxHi(glm::dvec3(volume.dims()) - 0.5),
      dtD(settings.stepMm),
      dt(static_cast<float>(settings.stepMm)),
      ert(settings.earlyTermination),
      shade(settings.shading ? settings.shade : Shading{}) {
    const double invMax = 1.0 / std::min({spacing.x, spacing.y, spacing.z});
    gradScale = glm::vec3(glm::dvec3(1.0) / (spacing * invMax));
}

void Frame::setUp(double px, double py, Ray& r, glm::dvec3& ov, glm::dvec3& dv) const {
    glm::dvec3 o, d;
    cam.rayThrough(px, py, o, d);
    ov = (o - origin) * invSpacing;
    dv = d * invSpacing;
    r.o = glm::vec3(ov);
    r.d = glm::vec3(dv);
    r.dirWorld = glm::vec3(d);
}

Ray Frame::rayThrough(double px, double py, const glm::dvec3& lo, const glm::dvec3& hi) const {
    Ray r;
    glm::dvec3 ov, dv;
    setUp(px, py, r, ov, dv);
    double t0, t1;
    const bool hit = clipToBox(ov, 1.0 / dv, lo, hi, t0, t1);
    latticeRange(hit, t0, t1, dtD, r.jBegin, r.jEnd);
    return r;
}

namespace {

// [j0, j1) is the ray's lattice range in the grown box ([0, 0) when it misses): an empty range
// becomes [kMaxSampleIndex, kMaxSampleIndex), and the range grows to hold the ray's own samples.
void finishDetectorRange(const Ray& r, int32_t& j0, int32_t& j1) {
    if (j0 >= j1) j0 = j1 = kMaxSampleIndex;
    if (r.jBegin < r.jEnd) {
        j0 = std::min(j0, r.jBegin);
        j1 = j1 == kMaxSampleIndex ? r.jEnd : std::max(j1, r.jEnd);
    }
}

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
    for (int l = 0; l < kRayW; ++l)
        v[l] = std::ceil(v[l]);  // vroundpd with -march: exact either way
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
        const Vd inv = 1.0 / sqrtD(len2);                           // glm::inversesqrt
        for (int a = 0; a < 3; ++a) o[a] = splatD(E[a]), r.d[a] = w[a] * inv;
    } else {
        const double pitch = cam.pixelMm();
        for (int a = 0; a < 3; ++a)
            o[a] = E[a] + (R[a] * u + U[a] * v) * pitch, r.d[a] = splatD(F[a]);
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
    return a.o == b.o && a.d == b.d && a.dirWorld == b.dirWorld && a.jBegin == b.jBegin &&
           a.jEnd == b.jEnd;
}
#endif

}  // namespace

Ray Frame::detectorRay(int x, int y, const glm::dvec3& growLo, const glm::dvec3& growHi,
                       int32_t& j0, int32_t& j1) const {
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

void Frame::detectorRays(const int x[kRayW], const int y[kRayW], const glm::dvec3& growLo,
                         const glm::dvec3& growHi, Ray out[kRayW], int32_t j0[kRayW],
                         int32_t j1[kRayW]) const {
    const RayBatch r = setUpRays(*this, x, y);
    rangeOfRays(r, dtD, growLo, growHi, j0, j1);
    for (int l = 0; l < kRayW; ++l) {
        out[l] = laneRay(r, l);
        finishDetectorRange(out[l], j0[l], j1[l]);  // the lane's own range is empty: never widens
#ifndef NDEBUG
        int32_t c0, c1;
        const Ray q = detectorRay(x[l], y[l], growLo, growHi, c0, c1);
        assert(q.o == out[l].o && q.d == out[l].d && c0 == j0[l] && c1 == j1[l]);
#endif
    }
}

}  // namespace leapscope::detail
