#include "renderer/detail/leap_search.h"

#include "renderer/detail/counters.h"
#include "renderer/detail/simd.h"

#include <glm/geometric.hpp>
#include <tbb/blocked_range2d.h>
#include <tbb/parallel_for.h>

#include <algorithm>
#include <cassert>
#include <cmath>
#include <sstream>

namespace leapscope::detail {

namespace {

// Block rays test the hull of the boxes 12 samples apart first (detect()); detectors, which
// mostly start next to a wall, do better without (docs/performance.md).
constexpr int kBlockLookAhead = 12;

// The boxes a detector tests (detect()'s boxAt()) for kLanes samples at once: lane l holds
// sample j[l] of the ray with index-space origin o[l] and direction d[l], and its box is
// computed with boxAt()'s float operations in boxAt()'s order, so lane by lane it is the same.
// With the B-spline sample filter every box is grown to its cubic support.
template <typename T, Projection P, SampleFilter R>
void boxesPacket(const VolumeView<T>& vol, const simd::V3& o, const simd::V3& d, simd::Vi j,
                 float dt, glm::vec3 slope, glm::vec3 bias, simd::Vi lo[3], simd::Vi hi[3]) {
    using namespace simd;
    const Vf t = toFloat(j) * dt;  // Ray::position()
    const V3 p{o.x + t * d.x, o.y + t * d.y, o.z + t * d.z};
    V3 delta{splat(bias.x), splat(bias.y), splat(bias.z)};
    if constexpr (P == Projection::Perspective) {
        delta = {bias.x + t * slope.x, bias.y + t * slope.y, bias.z + t * slope.z};
    }
    Vf frac;
    lo[0] = vol.cellOfPacket(0, p.x - delta.x, frac);
    lo[1] = vol.cellOfPacket(1, p.y - delta.y, frac);
    lo[2] = vol.cellOfPacket(2, p.z - delta.z, frac);
    hi[0] = vol.cellOfPacket(0, p.x + delta.x, frac);
    hi[1] = vol.cellOfPacket(1, p.y + delta.y, frac);
    hi[2] = vol.cellOfPacket(2, p.z + delta.z, frac);
    if constexpr (R == SampleFilter::BSpline) vol.cubicSupportPacket(lo, hi);
}

// A detector's (or block ray's) empty-space search, points (3) and (7) of the proof. Tests
// samples [j0, min(j1, jLimit)) with boxes dilated by bias + slope * t, where [j0, j1) is the ray
// inside the grown box, and returns the first index whose own box is not empty. Samples outside
// the grown box count as proved (an adjacent ray is then outside the volume), but only up to
// jLimit, the depth to which the dilation and the grown box are valid: the count never exceeds
// jLimit.
//
// A sample whose box lies inside the last box proved empty needs no test (those are found
// kLanes samples at a time, each box computed as boxAt() computes it). With a look-ahead
// (block rays), a sample that does need one first tests the hull of its box and the box
// `ahead` samples on; when that hull is empty it becomes the known box, when not the ray tests
// its own box and halves the look-ahead. Either way a sample is passed only if its own box is
// inside a box proved empty, so the count is the same with or without look-ahead; only the
// number of tests changes.
template <typename T, Projection P, SampleFilter R>
int32_t detect(const VolumeView<T>& vol, const ClassifiedTable& tf, float dt, const Ray& r,
               int32_t j0, int32_t j1, int32_t jLimit, glm::vec3 slope, glm::vec3 bias, Counters& k,
               int32_t ahead) {
    const int32_t jStop = std::min(j1, jLimit);
    auto boxAt = [&](int32_t j) {
        const glm::vec3 p = r.position(j, dt);
        glm::vec3 delta = bias;
        if constexpr (P == Projection::Perspective) {
            delta += (static_cast<float>(j) * dt) * slope;
        }
        const CellBox b{{vol.cellOf(0, p.x - delta.x), vol.cellOf(1, p.y - delta.y),
                         vol.cellOf(2, p.z - delta.z)},
                        {vol.cellOf(0, p.x + delta.x), vol.cellOf(1, p.y + delta.y),
                         vol.cellOf(2, p.z + delta.z)}};
        if constexpr (R == SampleFilter::BSpline) return vol.cubicSupport(b);
        return b;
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
        boxesPacket<T, P, R>(vol, o, d, jv, dt, slope, bias, lo, hi);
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
template <typename T, Projection P, SampleFilter R, typename Next, typename Done>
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
    // mispredicted; docs/performance.md has the measurement.)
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
        boxesPacket<T, P, R>(vol, o, d, j, dt, slope, bias, lo, hi);
        const Vi inside = (knownLo[0] <= lo[0]) & (knownLo[1] <= lo[1]) & (knownLo[2] <= lo[2]) &
                          (knownHi[0] >= hi[0]) & (knownHi[1] >= hi[1]) & (knownHi[2] >= hi[2]);
        const Vi need = active & ~inside;
        Vi found = splat(0);  // lanes whose count is this sample
        if (any(need)) {
            const Vi small =
                gathers ? ((hi[0] - lo[0]) <= 1) & ((hi[1] - lo[1]) <= 1) & ((hi[2] - lo[2]) <= 1)
                        : splat(0);
            Vf mn = splat(0.0f), mx = splat(0.0f);
            if (any(need & small)) vol.smallBoxRangePacket(lo, hi, mn, mx);
            for (unsigned m = bits(need & ~small); m != 0; m &= m - 1) {
                const int l = __builtin_ctz(m);
                float a, b;
                vol.boxRange(
                    CellBox{{lo[0][l], lo[1][l], lo[2][l]}, {hi[0][l], hi[1][l], hi[2][l]}}, a, b);
                mn[l] = a;
                mx[l] = b;
            }
            k.tests += count(need);
            const Vi empty = tf.rangeIsEmptyPacket(mn, mx);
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

// The detector pixels of a rectangle in row order, their rays set up kRayW at a time: what
// detectLanes() takes its rays from.
class DetectorQueue {
  public:
    DetectorQueue(const Frame& f, const LeapSetup& s, int width, int height, int xBegin, int xEnd,
                  int yBegin, int yEnd)
        : f_(f),
          s_(s),
          w_(width),
          h_(height),
          xBegin_(xBegin),
          xEnd_(xEnd),
          yEnd_(yEnd),
          x_(xBegin),
          y_(yBegin) {}

    // The next detector pixel (x, y), its ray and the range [j0, j1) it tests; false when there
    // are no more.
    bool next(Ray& r, int32_t& j0, int32_t& j1, int& x, int& y) {
        if (i_ == n_ && !refill()) return false;
        r = rays_[i_];
        j0 = j0_[i_];
        j1 = j1_[i_];
        x = qx_[i_];
        y = qy_[i_];
        ++i_;
        return true;
    }

  private:
    // The next kRayW detector pixels (fewer at the end), and their rays.
    bool refill() {
        n_ = i_ = 0;
        for (; y_ < yEnd_; ++y_, x_ = xBegin_) {
            for (; x_ < xEnd_ && n_ < kRayW; ++x_) {
                if (LeapBuffer::isDetector(x_, y_, w_, h_)) qx_[n_] = x_, qy_[n_] = y_, ++n_;
            }
            if (n_ == kRayW) break;
        }
        if (n_ == 0) return false;
        for (int l = n_; l < kRayW; ++l) qx_[l] = qx_[0], qy_[l] = qy_[0];  // unused lanes
        f_.detectorRays(qx_, qy_, s_.growLo, s_.growHi, rays_, j0_, j1_);
        return true;
    }

    const Frame& f_;
    const LeapSetup& s_;
    const int w_, h_, xBegin_, xEnd_, yEnd_;
    int x_, y_;  // where the row-order scan goes on
    Ray rays_[kRayW];
    int qx_[kRayW], qy_[kRayW], n_ = 0, i_ = 0;
    int32_t j0_[kRayW], j1_[kRayW];
};

// The search of one tile after another, on one thread.
template <typename T, Projection P, SampleFilter R>
class TileSearch {
  public:
    TileSearch(const VolumeView<T>& vol, const ClassifiedTable& tf, const Frame& f,
               const LeapSetup& s, LeapScratch& scratch, Counters& k)
        : vol_(vol),
          tf_(tf),
          f_(f),
          s_(s),
          scratch_(scratch),
          k_(k),
          w_(scratch.lb.width()),
          h_(scratch.lb.height()),
          bw_((w_ + kBlock - 1) / kBlock) {}

    // Tile (cx, cy): its block rays, coarsest first, each level starting where its parent
    // stopped; then its detector rays, which search on from where their finest block stopped.
    void run(int cx, int cy) {
        traceBlock(kBlockLevels - 1, cx, cy, kMaxSampleIndex, 0);
        detectors(cx * kSearchTile, std::min(w_, (cx + 1) * kSearchTile), cy * kSearchTile,
                  std::min(h_, (cy + 1) * kSearchTile));
    }

  private:
    // Cell (cx, cy) of level n, whose parent proved [start, count) empty for the cell's
    // detectors (start = kMaxSampleIndex: nothing); then its children, or at level 0 the proved
    // range stored for the block's detectors.
    void traceBlock(int n, int cx, int cy, int32_t start, int32_t count) {
        const int size = kBlock << n, x0 = cx * size, y0 = cy * size;
        if (x0 >= w_ || y0 >= h_) return;
        const int x1 = std::min(x0 + size, w_), y1 = std::min(y0 + size, h_);
        const BlockLevel& L = s_.blockLevel[n];
        int32_t ownStart = kMaxSampleIndex, ownCount = 0;
        if (L.on) {
            const Ray r = f_.rayThrough(0.5 * (x0 + x1), 0.5 * (y0 + y1), L.growLo, L.growHi);
            if (r.jBegin < r.jEnd) {  // a ray that misses proves nothing and costs nothing
                // The parent's proof covers this ray's range only if it started no later.
                const int32_t j0 = r.jBegin >= start ? std::max(r.jBegin, count) : r.jBegin;
                ownStart = r.jBegin;
                ownCount = detect<T, P, R>(vol_, tf_, f_.dt, r, j0, r.jEnd, L.jCap + 1, L.slope,
                                           L.bias, k_, kBlockLookAhead);
            }
        }
        if (n == 0) {
            scratch_.blockStart[size_t(cy) * bw_ + cx] = ownStart;
            scratch_.blockCount[size_t(cy) * bw_ + cx] = ownCount;
            return;
        }
        for (int c = 0; c < 4; ++c) {
            traceBlock(n - 1, 2 * cx + (c & 1), 2 * cy + (c >> 1), ownStart, ownCount);
        }
    }

    // The block proved [its start, its count) empty for every box of the detectors under it;
    // that covers detector (x, y)'s range only if the block started no later.
    void skipProvedByBlock(int x, int y, int32_t& j0) const {
        const size_t b = size_t(y / kBlock) * bw_ + x / kBlock;
        if (j0 >= scratch_.blockStart[b]) j0 = std::max(j0, scratch_.blockCount[b]);
    }

    // The detectors of pixels [xBegin, xEnd) x [yBegin, yEnd), whose blocks are done.
    void detectors(int xBegin, int xEnd, int yBegin, int yEnd) {
        DetectorQueue queue(f_, s_, w_, h_, xBegin, xEnd, yBegin, yEnd);
        const auto next = [&](Ray& r, int32_t& j0, int32_t& j1, int& id) {
            int x, y;
            if (!queue.next(r, j0, j1, x, y)) return false;
            skipProvedByBlock(x, y, j0);
            id = y * w_ + x;
            return true;
        };
        const auto done = [&](int id, int32_t count) { store(id % w_, id / w_, count); };
        detectLanes<T, P, R>(vol_, tf_, f_.dt, s_.jCap + 1, s_.dilationSlope, s_.dilationBias, k_,
                             next, done);
    }

    // Detector (x, y)'s count, for the fill and for its own ray.
    void store(int x, int y, int32_t count) {
#ifndef NDEBUG
        int32_t j0, j1;
        const Ray r = f_.detectorRay(x, y, s_.growLo, s_.growHi, j0, j1);
        skipProvedByBlock(x, y, j0);
        Counters unused;
        const int32_t scalar = detect<T, P, R>(vol_, tf_, f_.dt, r, j0, j1, s_.jCap + 1,
                                               s_.dilationSlope, s_.dilationBias, unused, 0);
        assert(count == scalar);
#endif
        scratch_.lb.store(x, y, count);
        scratch_.detectorCount[size_t(y) * w_ + x] = count;
        ++k_.detectors;
    }

    const VolumeView<T>& vol_;
    const ClassifiedTable& tf_;
    const Frame& f_;
    const LeapSetup& s_;
    LeapScratch& scratch_;
    Counters& k_;
    const int w_, h_, bw_;
};

// What bounds every dilation of the frame: the finest spacing, the depth of the farthest
// sample any ray takes (plus margins), and the float-rounding margin per axis of point (3).
struct FrameExtent {
    double muMin = 0.0, tMax = 0.0;
    glm::dvec3 rounding{0.0};
};

FrameExtent frameExtent(const Frame& f, const Volume& vol) {
    const glm::dvec3 n(vol.dims());
    FrameExtent e;
    e.muMin = std::min({f.spacing.x, f.spacing.y, f.spacing.z});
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
    const double halfImage =
        persp ? 0.0
              : 0.5 * f.cam.pixelMm() * std::hypot(double(f.cam.width()), double(f.cam.height()));
    tMax += halfImage + 2.0 * e.muMin;
    const double ulp = std::ldexp(1.0, -24);
    for (int a = 0; a < 3; ++a) {
        const double mag = std::abs(eyeV[a]) + (halfImage + tMax) / f.spacing[a] + n[a];
        e.rounding[a] = 8.0 * ulp * mag + 1e-5;
    }
    e.tMax = tMax;
    return e;
}

// The detectors' dilation, point (3), and depth cap, point (5): in perspective a slope of one
// pixel's angle per mm of depth, up to the depth where it reaches the allowed dilation; in
// orthographic projection one pixel pitch at every depth, the paper's equation 4. False, with
// the reason, when even the first step is past the allowed dilation.
bool setUpDetectors(const Frame& f, const RenderSettings& s, const FrameExtent& e, glm::dvec3& bias,
                    glm::dvec3& slope, LeapSetup& setup, std::string& note) {
    bias = e.rounding;
    slope = glm::dvec3(0.0);
    if (f.cam.projection() == Projection::Perspective) {
        // Angle between adjacent rays <= 1/f; the 1e-6 covers the double-precision rays.
        for (int a = 0; a < 3; ++a) slope[a] = (1.0 + 1e-6) / (f.cam.focalPixels() * f.spacing[a]);
        const double biasMax = std::max({bias.x, bias.y, bias.z});
        const double tCap =
            (s.maxDilationVoxels - biasMax) * e.muMin * f.cam.focalPixels() / (1.0 + 1e-6);
        if (!(tCap > f.dtD)) {
            std::ostringstream m;
            m << "leaping dropped: adjacent rays are already " << 1.0 / f.cam.focalPixels()
              << " mm apart per mm of depth (field of view too wide for " << f.cam.height()
              << " pixels), past the allowed dilation of " << s.maxDilationVoxels << " voxels";
            note = m.str();
            return false;
        }
        const double jc = std::floor(tCap / f.dtD);
        setup.jCap = static_cast<int32_t>(std::min(jc, double(kMaxSampleIndex - 1)));
        return true;
    }
    // Equation 4's analogue: adjacent rays are one pixel pitch apart at every depth.
    for (int a = 0; a < 3; ++a) bias[a] += (1.0 + 1e-6) * f.cam.pixelMm() / f.spacing[a];
    if (f.cam.pixelMm() / e.muMin > s.maxDilationVoxels) {
        std::ostringstream m;
        m << "leaping dropped: orthographic pixel pitch " << f.cam.pixelMm()
          << " mm exceeds the allowed " << s.maxDilationVoxels << " voxels of " << e.muMin
          << " mm (equation 4); render more pixels or a smaller view";
        note = m.str();
        return false;
    }
    return true;
}

// Block rays, point (7): a block ray's box must contain the box of every detector of its
// block, whose sample j is within (distance in pixels) * t / f of the block ray's; so its
// dilation is (farthest pixel centre + the detector's own 1 pixel) * t / f plus both rounding
// margins. A coarser level's box so contains the box of every detector under it, which is all
// its children need to start where it stopped. Blocks of every level may dilate four times as
// far as detectors before they stop.
void setUpBlockLevels(const Frame& f, const RenderSettings& s, const FrameExtent& e,
                      const glm::dvec3& bias, const glm::dvec3& slope, LeapSetup& setup) {
    const bool persp = f.cam.projection() == Projection::Perspective;
    const double blockMax = 4.0 * s.maxDilationVoxels;
    for (int level = 0; level < kBlockLevels; ++level) {
        BlockLevel& L = setup.blockLevel[level];
        const int size = kBlock << level;
        const double blockPx = std::hypot(0.5 * (size - 1), 0.5 * (size - 1)) + 1.0;
        const bool finerOn = level == 0 || setup.blockLevel[level - 1].on;
        const int32_t finerCap = level == 0 ? setup.jCap : setup.blockLevel[level - 1].jCap;
        glm::dvec3 bBias = 2.0 * bias, bSlope(0.0);
        double tReachBlock = 0.0;
        if (persp) {
            const double biasMax = std::max({bBias.x, bBias.y, bBias.z});
            bSlope = slope * blockPx;
            const double tCapB =
                (blockMax - biasMax) * e.muMin * f.cam.focalPixels() / (blockPx * (1.0 + 1e-6));
            L.jCap =
                static_cast<int32_t>(std::clamp(std::floor(tCapB / f.dtD), -1.0, double(finerCap)));
            L.on = finerOn && L.jCap >= 4;
            tReachBlock = std::min(e.tMax, (L.jCap + 1) * f.dtD);
        } else {
            // bias already holds the detector's one pixel pitch: add the distance to the centre.
            for (int a = 0; a < 3; ++a) {
                bBias[a] =
                    2.0 * bias[a] + (blockPx - 1.0) * (1.0 + 1e-6) * f.cam.pixelMm() / f.spacing[a];
            }
            L.on = finerOn && blockPx * f.cam.pixelMm() / e.muMin <= blockMax;
            L.jCap = kMaxSampleIndex - 1;
            tReachBlock = e.tMax;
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
}

}  // namespace

bool setUpLeaping(const Frame& f, const Volume& volume, const RenderSettings& s, LeapSetup& setup,
                  std::string& note) {
    const FrameExtent e = frameExtent(f, volume);
    glm::dvec3 bias, slope;
    if (!setUpDetectors(f, s, e, bias, slope, setup, note)) return false;
    setup.dilationSlope = glm::vec3(slope);
    setup.dilationBias = glm::vec3(bias);
    setUpBlockLevels(f, s, e, bias, slope, setup);
    // Detectors must cover every depth at which an adjacent ray is inside the volume.
    glm::dvec3 grow = bias;
    const double tReach =
        std::min(e.tMax, setup.jCap >= kMaxSampleIndex - 1 ? e.tMax : (setup.jCap + 1) * f.dtD);
    for (int a = 0; a < 3; ++a) grow[a] += slope[a] * tReach;
    setup.growLo = f.boxLo - grow;
    setup.growHi = f.boxHi + grow;
    return true;
}

namespace {

bool& leaseBusy() {
    thread_local bool busy = false;
    return busy;
}

LeapScratch& keptScratch() {
    thread_local LeapScratch s;
    return s;
}

}  // namespace

ScratchLease::ScratchLease() {
    if (leaseBusy()) {
        own_ = std::make_unique<LeapScratch>();
    } else {
        leaseBusy() = true;
    }
}

ScratchLease::~ScratchLease() {
    if (!own_) leaseBusy() = false;
}

LeapScratch& ScratchLease::get() { return own_ ? *own_ : keptScratch(); }

template <typename T, Projection P, SampleFilter R>
void searchEmptySpace(const VolumeView<T>& vol, const ClassifiedTable& tf, const Frame& f,
                      const LeapSetup& setup, LeapScratch& scratch, RenderStats& st) {
    const int w = scratch.lb.width(), h = scratch.lb.height();
    const int bw = (w + kBlock - 1) / kBlock, bh = (h + kBlock - 1) / kBlock;
    scratch.blockStart.resize(size_t(bw) * bh);  // traceBlock() writes every block, on or off
    scratch.blockCount.resize(size_t(bw) * bh);
    for (int n = 0; n < kBlockLevels; ++n) {
        const int size = kBlock << n;
        if (setup.blockLevel[n].on) {
            st.blockRays += int64_t((w + size - 1) / size) * ((h + size - 1) / size);
        }
    }
    ThreadCounters local;
    const int tilesX = (w + kSearchTile - 1) / kSearchTile;
    const int tilesY = (h + kSearchTile - 1) / kSearchTile;
    tbb::parallel_for(tbb::blocked_range2d<int>(0, tilesY, 0, tilesX),
                      [&](const tbb::blocked_range2d<int>& tiles) {
                          TileSearch<T, P, R> search(vol, tf, f, setup, scratch, local.local());
                          for (int cy = tiles.rows().begin(); cy < tiles.rows().end(); ++cy) {
                              for (int cx = tiles.cols().begin(); cx < tiles.cols().end(); ++cx) {
                                  search.run(cx, cy);
                              }
                          }
                      });
    addCounters(st, local);
}

// searchEmptySpace() for every voxel type, both projections and both sample filters.
#define LEAPSCOPE_SEARCH(T, P, R)                                                         \
    template void searchEmptySpace<T, P, R>(const VolumeView<T>&, const ClassifiedTable&, \
                                            const Frame&, const LeapSetup&, LeapScratch&, \
                                            RenderStats&);
#define LEAPSCOPE_SEARCH_ALL(T)                                            \
    LEAPSCOPE_SEARCH(T, Projection::Perspective, SampleFilter::Trilinear)  \
    LEAPSCOPE_SEARCH(T, Projection::Orthographic, SampleFilter::Trilinear) \
    LEAPSCOPE_SEARCH(T, Projection::Perspective, SampleFilter::BSpline)    \
    LEAPSCOPE_SEARCH(T, Projection::Orthographic, SampleFilter::BSpline)
LEAPSCOPE_SEARCH_ALL(uint8_t)
LEAPSCOPE_SEARCH_ALL(uint16_t)
LEAPSCOPE_SEARCH_ALL(int16_t)
LEAPSCOPE_SEARCH_ALL(float)
#undef LEAPSCOPE_SEARCH_ALL
#undef LEAPSCOPE_SEARCH

}  // namespace leapscope::detail
