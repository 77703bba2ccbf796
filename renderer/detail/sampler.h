// Trilinear sampling and empty-cell tests in index space, templated on the voxel type.
//
// Border policy (volume.h): positions are clamped to [0, n-1] per axis and the cell is
// min(floor(x), n-2). cellOf() is the one function that maps a coordinate to a cell; it is
// monotonic in the coordinate, which the leap guarantee relies on (a position between two
// others has its cell between theirs). An axis of size 1 has one "cell" whose two corners are
// the same voxel.
#pragma once

#include "renderer/detail/simd.h"
#include "renderer/volume.h"

#include <glm/vec3.hpp>

#include <array>
#include <cstdint>
#include <cstring>
#include <limits>
#include <type_traits>

#if defined(__SSE2__)
#include <emmintrin.h>
#endif

namespace leapscope::detail {

// Inclusive cell-index box.
struct CellBox {
    glm::ivec3 lo, hi;
    bool contains(const CellBox& b) const {
        return lo.x <= b.lo.x && lo.y <= b.lo.y && lo.z <= b.lo.z && hi.x >= b.hi.x &&
               hi.y >= b.hi.y && hi.z >= b.hi.z;
    }
};

// Running min/max over voxels. For float voxels a NaN widens the range to everything: a NaN
// corner makes every sample of its cell NaN, which classifies as the table's first entry, and a
// box mixes such cells with others, so only the whole table is a safe answer. (Loaders replace
// NaN anyway, see volume.h; this keeps render() exact for volumes that were never sanitized.)
template <typename T>
struct RangeAccumulator {
    T mn, mx;
    bool nan = false;
    explicit RangeAccumulator(T first) : mn(first), mx(first) { add(first); }
    void add(T v) {
        if constexpr (std::is_floating_point_v<T>) nan = nan || v != v;
        mn = v < mn ? v : mn;
        mx = v > mx ? v : mx;
    }
    void result(float& lo, float& hi) const {
        if (nan) {
            lo = -std::numeric_limits<float>::infinity();
            hi = std::numeric_limits<float>::infinity();
            return;
        }
        lo = static_cast<float>(mn);
        hi = static_cast<float>(mx);
    }
};

// Whether the packet kernels' sample and gradient loads (two 16-bit voxels per lane and row)
// use AVX2 gathers by default, or eight scalar loads. Same values either way; the speed depends
// on the processor: on the AMD EPYC (Zen 5) of docs/performance.md scalar loads make the cast
// faster, on an Intel Xeon gathers measured faster. Box ranges and transfer-function lookups
// gather on both.
inline bool pairGathersByDefault() {
#if defined(__x86_64__) || defined(__i386__)
    static const bool intel = __builtin_cpu_is("intel");
    return intel;
#else
    return false;
#endif
}

template <typename T>
class VolumeView {
  public:
    // gather: let the packet kernels index voxels by 32-bit indices and load them with AVX2
    // gathers, which they do for 16-bit volumes of fewer than 2^31 voxels (tests turn it off to
    // reach the per-lane pointer path that larger volumes take). pairGathers: whether samples
    // and gradients gather too, or load each lane's voxel pair on its own (the default depends
    // on the processor, see pairGathersByDefault()).
    explicit VolumeView(const Volume& v, bool gather = true,
                        bool pairGathers = pairGathersByDefault())
        : data_(v.data<T>()), count_(v.voxelCount()) {
        const glm::i64vec3 n = v.dims();
        stride_ = {1, n.x, n.x * n.y};
        gather_ = kGather && gather && count_ < (int64_t(1) << 31);
        pairGathers_ = gather_ && pairGathers;
        for (int a = 0; a < 3; ++a) {
            maxPos_[a] = static_cast<float>(n[a] - 1);
            maxCell_[a] = n[a] > 1 ? static_cast<int>(n[a] - 2) : 0;
            maxIndex_[a] = static_cast<int>(n[a] - 1);
            next_[a] = n[a] > 1 ? stride_[a] : 0;
        }
    }

    // Cell of coordinate x on axis a, and the fractional position inside it (in [0, 1]).
    int cellOf(int a, float x, float& frac) const {
        x = x > 0.0f ? x : 0.0f;  // NaN goes to 0 too
        x = x < maxPos_[a] ? x : maxPos_[a];
        int c = static_cast<int>(x);
        c = c < maxCell_[a] ? c : maxCell_[a];
        frac = x - static_cast<float>(c);
        return c;
    }
    int cellOf(int a, float x) const {
        float f;
        return cellOf(a, x, f);
    }

    // Trilinear value at index-space position p (clamp to edge).
    float sample(const glm::vec3& p) const {
        float fx, fy, fz;
        const int cx = cellOf(0, p.x, fx), cy = cellOf(1, p.y, fy), cz = cellOf(2, p.z, fz);
        const T* c = data_ + (cx + stride_[1] * cy + stride_[2] * cz);
        const int64_t ox = next_[0], oy = next_[1], oz = next_[2];
        const float c000 = c[0], c100 = c[ox], c010 = c[oy], c110 = c[ox + oy];
        const float c001 = c[oz], c101 = c[ox + oz], c011 = c[oy + oz], c111 = c[ox + oy + oz];
        const float x00 = c000 + fx * (c100 - c000), x10 = c010 + fx * (c110 - c010);
        const float x01 = c001 + fx * (c101 - c001), x11 = c011 + fx * (c111 - c011);
        const float y0 = x00 + fy * (x10 - x00), y1 = x01 + fy * (x11 - x01);
        return y0 + fz * (y1 - y0);
    }

    // The uniform cubic B-spline through the voxels at p (SampleFilter::BSpline): the 4 x 4 x 4
    // voxels c-1 .. c+2 around p's cell c, clamped to the volume, weighted by the B-spline's
    // weights, which are not negative and sum to 1: a sample lies within the range of its
    // support (cubicSupport()) up to ClassifiedTable::kBSplineRelError.
    float bsplineSample(const glm::vec3& p) const {
        float f[3];
        int64_t off[3][4];
        for (int a = 0; a < 3; ++a) {
            const int c = cellOf(a, p[a], f[a]);
            for (int i = 0; i < 4; ++i) off[a][i] = stride_[a] * clampIndex(a, c - 1 + i);
        }
        return bsplineValueOf(f[0], f[1], f[2], [&](int j, int k, float v[4]) {
            const T* row = data_ + (off[1][j] + off[2][k]);
            for (int i = 0; i < 4; ++i) v[i] = static_cast<float>(row[off[0][i]]);
        });
    }

    // A box of cells grown to the voxels a B-spline sample in any of its cells reads: one cell
    // more each side, clamped to the volume's cells. A cell c covers voxels c and c + 1, so the
    // grown box covers c-1 .. c+2 (clamped, as bsplineSample() clamps).
    CellBox cubicSupport(const CellBox& b) const {
        CellBox g;
        for (int a = 0; a < 3; ++a) {
            g.lo[a] = b.lo[a] > 0 ? b.lo[a] - 1 : 0;
            g.hi[a] = b.hi[a] < maxCell_[a] ? b.hi[a] + 1 : maxCell_[a];
        }
        return g;
    }

    // Central differences of the trilinear field, one voxel either side on each axis:
    // (f(p+x) - f(p-x), f(p+y) - f(p-y), f(p+z) - f(p-z)), in index units. Away from the
    // border the six shifted samples share p's fractional weights, so they are computed from
    // the 32 voxels around p's cell, each read once; near the border each shifted sample is a
    // full clamped sample. Which way is taken depends on p alone, so the result is a function
    // of the position, the same in every leap mode.
    glm::vec3 centralDifference(const glm::vec3& p) const {
        float fx, fy, fz;
        const int cx = cellOf(0, p.x, fx), cy = cellOf(1, p.y, fy), cz = cellOf(2, p.z, fz);
        const bool interior = p.x >= 1.0f && p.y >= 1.0f && p.z >= 1.0f && p.x < maxPos_.x - 1.0f &&
                              p.y < maxPos_.y - 1.0f && p.z < maxPos_.z - 1.0f;
        if (!interior) {
            const glm::vec3 ex(1, 0, 0), ey(0, 1, 0), ez(0, 0, 1);
            return {sample(p + ex) - sample(p - ex), sample(p + ey) - sample(p - ey),
                    sample(p + ez) - sample(p - ez)};
        }
        const int64_t sx = 1, sy = stride_[1], sz = stride_[2];
        const T* c = data_ + (cx + sy * cy + sz * cz);
        auto lx = [&](const T* q) {  // lerp along x from voxel q
            const float a = q[0], b = q[sx];
            return a + fx * (b - a);
        };
        auto yz = [&](float x00, float x10, float x01, float x11) {  // then y, then z
            const float y0 = x00 + fy * (x10 - x00), y1 = x01 + fy * (x11 - x01);
            return y0 + fz * (y1 - y0);
        };
        auto tri = [&](const T* q) { return yz(lx(q), lx(q + sy), lx(q + sz), lx(q + sy + sz)); };
        const float gx = tri(c + sx) - tri(c - sx);
        // y and z shifts share the x-lerps of the centre columns.
        const float r0m = lx(c - sy), r00 = lx(c), r01 = lx(c + sy), r02 = lx(c + 2 * sy);
        const float r1m = lx(c + sz - sy), r10 = lx(c + sz), r11 = lx(c + sz + sy),
                    r12 = lx(c + sz + 2 * sy);
        const float gy = yz(r01, r02, r11, r12) - yz(r0m, r00, r1m, r10);
        const float q0m = lx(c - sz), q0p = lx(c - sz + sy), q2m = lx(c + 2 * sz),
                    q2p = lx(c + 2 * sz + sy);
        const float gz = yz(r10, r11, q2m, q2p) - yz(q0m, q0p, r00, r01);
        return {gx, gy, gz};
    }

    // The precomputed gradient volume (GradientVolume: three floats per voxel, the B-spline
    // gradient there) to interpolate in precomputedGradient(); null until given.
    void useGradients(const float* g) { grad_ = g; }

    // The gradient volume's trilinear interpolation at p, in index units: per component the
    // arithmetic of sample() on the 8 corners of p's cell. Equals bsplineGradient() at every
    // voxel up to float rounding (the build sums separably); between voxels it is linear where
    // the B-spline's is cubic.
    glm::vec3 precomputedGradient(const glm::vec3& p) const {
        float fx, fy, fz;
        const int cx = cellOf(0, p.x, fx), cy = cellOf(1, p.y, fy), cz = cellOf(2, p.z, fz);
        const float* c = grad_ + 3 * (cx + stride_[1] * cy + stride_[2] * cz);
        const int64_t ox = 3 * next_[0], oy = 3 * next_[1], oz = 3 * next_[2];
        glm::vec3 g;
        for (int a = 0; a < 3; ++a) {
            const float* q = c + a;
            const float c000 = q[0], c100 = q[ox], c010 = q[oy], c110 = q[ox + oy];
            const float c001 = q[oz], c101 = q[ox + oz], c011 = q[oy + oz], c111 = q[ox + oy + oz];
            const float x00 = c000 + fx * (c100 - c000), x10 = c010 + fx * (c110 - c010);
            const float x01 = c001 + fx * (c101 - c001), x11 = c011 + fx * (c111 - c011);
            const float y0 = x00 + fy * (x10 - x00), y1 = x01 + fy * (x11 - x01);
            g[a] = y0 + fz * (y1 - y0);
        }
        return g;
    }

    // ---- kLanes-wide versions (simd.h): lane l equals the scalar function at
    // (x[l], y[l], z[l]) bit for bit. Every lane must hold a real position (any float: cellOf
    // clamps it), since every lane reads voxels.

    __attribute__((always_inline)) simd::Vi cellOfPacket(int a, simd::Vf x, simd::Vf& frac) const {
        using namespace simd;
        x = select(x > 0.0f, x, splat(0.0f));  // NaN goes to 0 too
        x = select(x < maxPos_[a], x, splat(maxPos_[a]));
        Vi c = truncToInt(x);
        c = select(c < maxCell_[a], c, splat(maxCell_[a]));
        frac = x - toFloat(c);
        return c;
    }

    // The first voxel of each lane's cell: pointers, or voxel indices when gathering.
    struct Cells {
        const T* ptr[simd::kLanes];
        simd::Vi index;
    };
    __attribute__((always_inline)) Cells cellsOf(simd::Vi cx, simd::Vi cy, simd::Vi cz) const {
        Cells c;
        if (gather_) {
            c.index =
                cx + static_cast<int32_t>(stride_[1]) * cy + static_cast<int32_t>(stride_[2]) * cz;
        } else {
            for (int l = 0; l < simd::kLanes; ++l) {
                c.ptr[l] = data_ + (cx[l] + stride_[1] * cy[l] + stride_[2] * cz[l]);
            }
        }
        return c;
    }

    // The 8 corner voxels of each lane's cell at p, in cellRange()'s order (x fastest), and the
    // fractional position in the cell.
    __attribute__((always_inline)) void cornersPacket(const simd::V3& p, simd::Vf v[8],
                                                      simd::V3& frac) const {
        using namespace simd;
        const Cells c = cellsOf(cellOfPacket(0, p.x, frac.x), cellOfPacket(1, p.y, frac.y),
                                cellOfPacket(2, p.z, frac.z));
        const int64_t oy = next_[1], oz = next_[2];
        xPair(c, 0, v[0], v[1]);
        xPair(c, oy, v[2], v[3]);
        xPair(c, oz, v[4], v[5]);
        xPair(c, oy + oz, v[6], v[7]);
    }

    __attribute__((always_inline)) simd::Vf samplePacket(const simd::V3& p) const {
        simd::Vf v[8];
        simd::V3 frac;
        cornersPacket(p, v, frac);
        return trilinearPacket(v, frac);
    }
    // bsplineSample() for kLanes positions: lane l equals the scalar result bit for bit. Away
    // from the border each row of four voxels comes as two pairs (xPair); near it, lane by lane.
    simd::Vf bsplineSamplePacket(const simd::V3& p) const {
        using namespace simd;
        if (!allInterior(p)) {
            Vf v;
            for (int l = 0; l < kLanes; ++l)
                v[l] = bsplineSample(glm::vec3(p.x[l], p.y[l], p.z[l]));
            return v;
        }
        Vf fx, fy, fz;
        const Vi cx = cellOfPacket(0, p.x, fx), cy = cellOfPacket(1, p.y, fy),
                 cz = cellOfPacket(2, p.z, fz);
        const Cells c = cellsOf(cx - 1, cy - 1, cz - 1);  // voxel (c-1, c-1, c-1) of each lane
        const int64_t sy = stride_[1], sz = stride_[2];
        return bsplineValueOf(fx, fy, fz, [&](int j, int k, Vf v[4]) {
            const int64_t row = j * sy + k * sz;
            xPair(c, row, v[0], v[1]);
            xPair(c, row + 2, v[2], v[3]);
        });
    }

    // cubicSupport() for kLanes boxes of cells (inclusive, lo <= hi), in place.
    __attribute__((always_inline)) void cubicSupportPacket(simd::Vi lo[3], simd::Vi hi[3]) const {
        using namespace simd;
        for (int a = 0; a < 3; ++a) {
            lo[a] = simd::max(lo[a] - 1, splat(0));
            hi[a] = simd::min(hi[a] + 1, splat(maxCell_[a]));
        }
    }

    simd::V3 centralDifferencePacket(const simd::V3& p) const {
        using namespace simd;
        if (!allInterior(p)) {  // near the border: the scalar code, lane by lane
            return laneByLane(p, [this](const glm::vec3& q) { return centralDifference(q); });
        }
        Vf fx, fy, fz;
        const Vi cx = cellOfPacket(0, p.x, fx), cy = cellOfPacket(1, p.y, fy),
                 cz = cellOfPacket(2, p.z, fz);
        const Cells c = cellsOf(cx, cy, cz);
        const int64_t sy = stride_[1], sz = stride_[2];
        auto lerp = [](Vf a, Vf b, Vf t) { return a + t * (b - a); };
        auto yz = [&](Vf x00, Vf x10, Vf x01, Vf x11) {
            const Vf y0 = x00 + fy * (x10 - x00), y1 = x01 + fy * (x11 - x01);
            return y0 + fz * (y1 - y0);
        };
        // The four central rows (y, y+1) x (z, z+1) need voxels x-1 .. x+2: lerps at x-1, x and
        // x+1 (the scalar code's lx(q - 1), lx(q), lx(q + 1)).
        Vf m[4], o[4], pl[4];
        const int64_t central[4] = {0, sy, sz, sy + sz};
        for (int r = 0; r < 4; ++r) {
            Vf a, b, cc, d;
            xPair(c, central[r] - 1, a, b);
            xPair(c, central[r] + 1, cc, d);
            m[r] = lerp(a, b, fx);
            o[r] = lerp(b, cc, fx);
            pl[r] = lerp(cc, d, fx);
        }
        auto lx = [&](int64_t off) __attribute__((always_inline)) {
            Vf a, b;
            xPair(c, off, a, b);
            return lerp(a, b, fx);
        };
        const Vf gx = yz(pl[0], pl[1], pl[2], pl[3]) - yz(m[0], m[1], m[2], m[3]);
        const Vf r0m = lx(-sy), r00 = o[0], r01 = o[1], r02 = lx(2 * sy);
        const Vf r1m = lx(sz - sy), r10 = o[2], r11 = o[3], r12 = lx(sz + 2 * sy);
        const Vf gy = yz(r01, r02, r11, r12) - yz(r0m, r00, r1m, r10);
        const Vf q0m = lx(-sz), q0p = lx(-sz + sy), q2m = lx(2 * sz), q2p = lx(2 * sz + sy);
        const Vf gz = yz(r10, r11, q2m, q2p) - yz(q0m, q0p, r00, r01);
        return {gx, gy, gz};
    }

    // precomputedGradient() for kLanes positions: each lane's 24 floats loaded on their own,
    // interpolated side by side.
    simd::V3 precomputedGradientPacket(const simd::V3& p) const {
        using namespace simd;
        V3 frac;
        const Vi cx = cellOfPacket(0, p.x, frac.x), cy = cellOfPacket(1, p.y, frac.y),
                 cz = cellOfPacket(2, p.z, frac.z);
        const int64_t ox = 3 * next_[0], oy = 3 * next_[1], oz = 3 * next_[2];
        const int64_t corner[8] = {0, ox, oy, ox + oy, oz, ox + oz, oy + oz, ox + oy + oz};
        Vf v[3][8];
        for (int l = 0; l < kLanes; ++l) {
            const float* c = grad_ + 3 * (cx[l] + stride_[1] * cy[l] + stride_[2] * cz[l]);
            for (int k = 0; k < 8; ++k) {
                v[0][k][l] = c[corner[k]];
                v[1][k][l] = c[corner[k] + 1];
                v[2][k][l] = c[corner[k] + 2];
            }
        }
        return {trilinearPacket(v[0], frac), trilinearPacket(v[1], frac),
                trilinearPacket(v[2], frac)};
    }

    // The gradient of the uniform cubic B-spline through the voxels (the derivative of the
    // B-spline kernel, a smoothing estimator), in index units: it reads the 4 x 4 x 4 voxels
    // c-1 .. c+2 around p's cell c, clamped to the volume. The spline is C2, so its gradient
    // is continuous with its derivative, where the trilinear field's central differences kink
    // at every voxel plane (the voxel-grid ripple of shaded walls).
    glm::vec3 bsplineGradient(const glm::vec3& p) const {
        float f[3];
        int64_t off[3][4];
        for (int a = 0; a < 3; ++a) {
            const int c = cellOf(a, p[a], f[a]);
            for (int i = 0; i < 4; ++i) off[a][i] = stride_[a] * clampIndex(a, c - 1 + i);
        }
        const auto g = bsplineGradientOf(f[0], f[1], f[2], [&](int j, int k, float v[4]) {
            const T* row = data_ + (off[1][j] + off[2][k]);
            for (int i = 0; i < 4; ++i) v[i] = static_cast<float>(row[off[0][i]]);
        });
        return {g[0], g[1], g[2]};
    }

    // bsplineGradient() for kLanes positions: lane l equals the scalar result bit for bit.
    // Away from the border (the interior of centralDifference(), where c-1 .. c+2 are inside
    // on every axis) each row of four voxels comes as two pairs (xPair); near it, lane by lane.
    simd::V3 bsplineGradientPacket(const simd::V3& p) const {
        using namespace simd;
        if (!allInterior(p)) {
            return laneByLane(p, [this](const glm::vec3& q) { return bsplineGradient(q); });
        }
        Vf fx, fy, fz;
        const Vi cx = cellOfPacket(0, p.x, fx), cy = cellOfPacket(1, p.y, fy),
                 cz = cellOfPacket(2, p.z, fz);
        const Cells c = cellsOf(cx - 1, cy - 1, cz - 1);  // voxel (c-1, c-1, c-1) of each lane
        const int64_t sy = stride_[1], sz = stride_[2];
        const auto g = bsplineGradientOf(fx, fy, fz, [&](int j, int k, Vf v[4]) {
            const int64_t row = j * sy + k * sz;
            xPair(c, row, v[0], v[1]);
            xPair(c, row + 2, v[2], v[3]);
        });
        return {g[0], g[1], g[2]};
    }

    // The cell a sample at p interpolates from.
    glm::ivec3 cellAt(const glm::vec3& p) const {
        return {cellOf(0, p.x), cellOf(1, p.y), cellOf(2, p.z)};
    }

    // Smallest and largest voxel over the corners of every cell in the box.
    void boxRange(const CellBox& b, float& lo, float& hi) const {
        // Voxel ranges: a cell c covers voxels c and c + 1 (c alone on a 1-voxel axis).
        const int x1 = b.hi.x + (next_[0] ? 1 : 0);
        const int y1 = b.hi.y + (next_[1] ? 1 : 0);
        const int z1 = b.hi.z + (next_[2] ? 1 : 0);
        if constexpr (kSimdRange) {
            if (boxRange16(b, x1, y1, z1, lo, hi)) return;
        }
        if (x1 - b.lo.x <= 2 && y1 - b.lo.y <= 2 && z1 - b.lo.z <= 2) {
            // The common case (dilation under half a voxel): at most 3 voxels per axis. Read a
            // fixed 3x3x3 pattern, repeating the last voxel where an axis spans fewer, so the
            // loop has no data-dependent bounds.
            const int64_t xs[3] = {b.lo.x, (b.lo.x + x1 + 1) / 2, x1};
            const int64_t ys[3] = {stride_[1] * b.lo.y, stride_[1] * ((b.lo.y + y1 + 1) / 2),
                                   stride_[1] * y1};
            const int64_t zs[3] = {stride_[2] * b.lo.z, stride_[2] * ((b.lo.z + z1 + 1) / 2),
                                   stride_[2] * z1};
            RangeAccumulator<T> r(data_[xs[0] + ys[0] + zs[0]]);
            for (int z = 0; z < 3; ++z) {
                for (int y = 0; y < 3; ++y) {
                    const T* row = data_ + ys[y] + zs[z];
                    for (int x = 0; x < 3; ++x) r.add(row[xs[x]]);
                }
            }
            r.result(lo, hi);
            return;
        }
        RangeAccumulator<T> r(data_[b.lo.x + stride_[1] * b.lo.y + stride_[2] * b.lo.z]);
        for (int z = b.lo.z; z <= z1; ++z) {
            for (int y = b.lo.y; y <= y1; ++y) {
                const T* row = data_ + stride_[1] * y + stride_[2] * z;
                for (int x = b.lo.x; x <= x1; ++x) r.add(row[x]);
            }
        }
        r.result(lo, hi);
    }

    // boxRange() for kLanes boxes at once, by gathers: lane l's lo and hi equal boxRange(b_l)
    // where b_l = {lo[.][l], hi[.][l]}, for boxes of at most 2 cells on each axis. Needs
    // gathersBoxes(). Lanes with larger boxes get meaningless values (from voxels inside the
    // volume); the caller tests those with boxRange(). Like boxRange's 3 x 3 x 3 pattern, an
    // axis with 2 voxels reads one twice.
    bool gathersBoxes() const { return gather_ && next_[0] == 1 && next_[1] > 0 && next_[2] > 0; }
    void smallBoxRangePacket(const simd::Vi lo[3], const simd::Vi hi[3], simd::Vf& mn,
                             simd::Vf& mx) const {
        using namespace simd;
#if defined(__AVX2__)
        if constexpr (kGather) {
            Vi v1[3], vm[3];  // last and middle voxel of each axis (the first is lo)
            for (int a = 0; a < 3; ++a) {
                v1[a] = hi[a] + 1;
                vm[a] = (lo[a] + v1[a] + 1) >> 1;
            }
            const int32_t sy = static_cast<int32_t>(stride_[1]),
                          sz = static_cast<int32_t>(stride_[2]);
            const Vi ys[3] = {lo[1] * sy, vm[1] * sy, v1[1] * sy};
            const Vi zs[3] = {lo[2] * sz, vm[2] * sz, v1[2] * sz};
#if defined(__AVX512BW__) && defined(__AVX512VL__) && defined(__BMI2__)
            if (quadBoxRange(lo, v1, ys, zs, mn, mx)) return;
#endif
            Vi mnI = splat(std::numeric_limits<int32_t>::max());
            Vi mxI = splat(std::numeric_limits<int32_t>::min());
            for (int z = 0; z < 3; ++z) {
                for (int y = 0; y < 3; ++y) {
                    const Vi row = ys[y] + zs[z];
                    // Voxels x0, x0 + 1 and x1 - 1, x1: every voxel of a row of 2 or 3.
                    const Vi pairs[2] = {gatherPairs(row + lo[0]), gatherPairs(row + v1[0] - 1)};
                    for (const Vi& w : pairs) {
                        Vi first, second;
                        split16(w, first, second);
                        mnI = simd::min(mnI, simd::min(first, second));
                        mxI = simd::max(mxI, simd::max(first, second));
                    }
                }
            }
            mn = toFloat(mnI);
            mx = toFloat(mxI);
            return;
        }
#endif
        mn = mx = splat(0.0f);  // not reached: gathersBoxes() is false without gathers
    }

    // Range over the 8 corners of one cell (the oracle's test).
    void cellRange(const glm::ivec3& cell, float& lo, float& hi) const {
        const T* c = data_ + (cell.x + stride_[1] * cell.y + stride_[2] * cell.z);
        const int64_t ox = next_[0], oy = next_[1], oz = next_[2];
        const T v[8] = {c[0],  c[ox],      c[oy],      c[ox + oy],
                        c[oz], c[ox + oz], c[oy + oz], c[ox + oy + oz]};
        RangeAccumulator<T> r(v[0]);
        for (int i = 1; i < 8; ++i) r.add(v[i]);
        r.result(lo, hi);
    }

  private:
    // Whether every lane's position p has 1 <= p < n - 2 on every axis: its cell c and the
    // voxels c - 1 .. c + 2 around it are inside the volume (false on axes of 3 voxels or fewer).
    bool allInterior(const simd::V3& p) const {
        using namespace simd;
        const Vi in = (p.x >= 1.0f) & (p.y >= 1.0f) & (p.z >= 1.0f) & (p.x < maxPos_.x - 1.0f) &
                      (p.y < maxPos_.y - 1.0f) & (p.z < maxPos_.z - 1.0f);
        return count(in) == kLanes;
    }
    // The scalar gradient f at each lane's position.
    template <typename F>
    static simd::V3 laneByLane(const simd::V3& p, F&& f) {
        simd::V3 g;
        for (int l = 0; l < simd::kLanes; ++l) {
            const glm::vec3 gl = f(glm::vec3(p.x[l], p.y[l], p.z[l]));
            g.x[l] = gl.x;
            g.y[l] = gl.y;
            g.z[l] = gl.z;
        }
        return g;
    }

    int clampIndex(int a, int i) const { return i < 0 ? 0 : (i > maxIndex_[a] ? maxIndex_[a] : i); }

    // Uniform cubic B-spline weights w of the voxels c-1 .. c+2 at fraction x of cell c, and
    // their derivatives dw. F is float or simd::Vf: the same operations in the same order.
    template <typename F>
    static void cubicBSplineWeights(F x, F w[4]) {
        const F y = 1.0f - x, x2 = x * x, y2 = y * y;
        w[0] = y2 * y * (1.0f / 6.0f);
        w[1] = (x2 * x * 3.0f - x2 * 6.0f + 4.0f) * (1.0f / 6.0f);
        w[2] = (y2 * y * 3.0f - y2 * 6.0f + 4.0f) * (1.0f / 6.0f);  // w[1] mirrored
        w[3] = x2 * x * (1.0f / 6.0f);
    }
    template <typename F>
    static void cubicBSpline(F x, F w[4], F dw[4]) {
        cubicBSplineWeights(x, w);
        const F y = 1.0f - x, x2 = x * x, y2 = y * y;
        dw[0] = y2 * -0.5f;
        dw[1] = x2 * 1.5f - x * 2.0f;
        dw[2] = y * 2.0f - y2 * 1.5f;  // -dw[1] mirrored
        dw[3] = x2 * 0.5f;
    }

    // The B-spline gradient from fractions fx, fy, fz and row(j, k, v), which gives the four
    // voxels v[0..3] along x of row j (along y) in slab k (along z). Separable: per row the
    // smoothed value and its x-derivative, then y, then z; F as cubicBSpline's.
    template <typename F, typename Row>
    __attribute__((always_inline)) static std::array<F, 3> bsplineGradientOf(F fx, F fy, F fz,
                                                                             Row&& row) {
        F wx[4], dx[4], wy[4], dy[4], wz[4], dz[4];
        cubicBSpline(fx, wx, dx);
        cubicBSpline(fy, wy, dy);
        cubicBSpline(fz, wz, dz);
        F gx = F(), gy = F(), gz = F();
        for (int k = 0; k < 4; ++k) {
            F s = F(), sy = F(), sx = F();  // sum over j of wy*value, dy*value, wy*x-derivative
            for (int j = 0; j < 4; ++j) {
                F v[4];
                row(j, k, v);
                const F value = ((wx[0] * v[0] + wx[1] * v[1]) + wx[2] * v[2]) + wx[3] * v[3];
                const F slope = ((dx[0] * v[0] + dx[1] * v[1]) + dx[2] * v[2]) + dx[3] * v[3];
                s = s + wy[j] * value;
                sy = sy + dy[j] * value;
                sx = sx + wy[j] * slope;
            }
            gx = gx + wz[k] * sx;
            gy = gy + wz[k] * sy;
            gz = gz + dz[k] * s;
        }
        return {gx, gy, gz};
    }

    // The B-spline value from fractions and row() as bsplineGradientOf's: per row along x, then
    // the rows along y, then the slabs along z, each a sum in index order.
    template <typename F, typename Row>
    __attribute__((always_inline)) static F bsplineValueOf(F fx, F fy, F fz, Row&& row) {
        F wx[4], wy[4], wz[4];
        cubicBSplineWeights(fx, wx);
        cubicBSplineWeights(fy, wy);
        cubicBSplineWeights(fz, wz);
        F value = F();
        for (int k = 0; k < 4; ++k) {
            F s = F();
            for (int j = 0; j < 4; ++j) {
                F v[4];
                row(j, k, v);
                s = s + wy[j] * (((wx[0] * v[0] + wx[1] * v[1]) + wx[2] * v[2]) + wx[3] * v[3]);
            }
            value = value + wz[k] * s;
        }
        return value;
    }

    __attribute__((always_inline)) static simd::Vf trilinearPacket(const simd::Vf v[8],
                                                                   const simd::V3& frac) {
        const simd::Vf fx = frac.x, fy = frac.y, fz = frac.z;
        const simd::Vf c000 = v[0], c100 = v[1], c010 = v[2], c110 = v[3];
        const simd::Vf c001 = v[4], c101 = v[5], c011 = v[6], c111 = v[7];
        const simd::Vf x00 = c000 + fx * (c100 - c000), x10 = c010 + fx * (c110 - c010);
        const simd::Vf x01 = c001 + fx * (c101 - c001), x11 = c011 + fx * (c111 - c011);
        const simd::Vf y0 = x00 + fy * (x10 - x00), y1 = x01 + fy * (x11 - x01);
        return y0 + fz * (y1 - y0);
    }

    // Voxels q[l][off] and q[l][off + next_x] of each lane as floats. For 16-bit voxels on an
    // axis of at least 2 voxels the two are adjacent in memory and come in one 32-bit load
    // (little-endian: the first voxel is the low half); the conversion is exact either way.
    __attribute__((always_inline)) void xPair(const Cells& q, int64_t off, simd::Vf& a,
                                              simd::Vf& b) const {
        using namespace simd;
        if constexpr (k16) {
            if (next_[0] == 1) {
                Vi w;
                if (pairGathers_) {
                    w = gatherPairs(q.index + static_cast<int32_t>(off));  // in the array: >= 0
                } else {
                    for (int l = 0; l < kLanes; ++l) {
                        int32_t t;
                        std::memcpy(&t, (gather_ ? data_ + q.index[l] : q.ptr[l]) + off, sizeof t);
                        w[l] = t;
                    }
                }
                Vi first, second;
                split16(w, first, second);
                a = toFloat(first);
                b = toFloat(second);
                return;
            }
        }
        float ta[kLanes], tb[kLanes];
        for (int l = 0; l < kLanes; ++l) {
            const T* v = gather_ ? data_ + q.index[l] : q.ptr[l];
            ta[l] = static_cast<float>(v[off]);
            tb[l] = static_cast<float>(v[off + next_[0]]);
        }
        std::memcpy(&a, ta, sizeof a);
        std::memcpy(&b, tb, sizeof b);
    }

    static constexpr bool k16 =
        (std::is_same_v<T, int16_t> || std::is_same_v<T, uint16_t>)&&__BYTE_ORDER__ ==
        __ORDER_LITTLE_ENDIAN__;
#if defined(__AVX2__)
    static constexpr bool kGather = k16;
#else
    static constexpr bool kGather = false;
#endif
#if defined(__SSE2__)
    static constexpr bool kSimdRange = k16;
#else
    static constexpr bool kSimdRange = false;
#endif

    // Two 16-bit voxels per 32-bit lane (the first in the low half) as two int lanes.
    static void split16(simd::Vi w, simd::Vi& first, simd::Vi& second) {
        using namespace simd;
        if constexpr (std::is_signed_v<T>) {
            // Shift left as unsigned (no signed overflow), then arithmetic right.
            first = reinterpret_cast<Vi>(reinterpret_cast<Vu>(w) << 16) >> 16;
            second = w >> 16;
        } else {
            first = w & 0xFFFF;
            second = reinterpret_cast<Vi>(reinterpret_cast<Vu>(w) >> 16);
        }
    }

#if defined(__AVX512BW__) && defined(__AVX512VL__) && defined(__BMI2__)
    // smallBoxRangePacket() with AVX-512: each row of every lane's box (2 or 3 voxels from lo) in
    // one 64-bit gather of four voxels instead of two 32-bit gathers of two, and 16-bit min and
    // max with the words past the row's end masked out (less search time on the Zen 5 EPYC of
    // docs/performance.md). Declines (returns false) when a lane's last row would read past the
    // array's end.
    bool quadBoxRange(const simd::Vi lo[3], const simd::Vi v1[3], const simd::Vi ys[3],
                      const simd::Vi zs[3], simd::Vf& mn, simd::Vf& mx) const {
        using namespace simd;
        static_assert(kLanes == 8 && sizeof(T) == 2);
        if (any(ys[2] + zs[2] + lo[0] > static_cast<int32_t>(count_ - 4))) return false;
        // Words 0 and 1 of every lane's four, word 2 where the row has three voxels.
        const __mmask8 three =
            _mm256_cmpeq_epi32_mask(reinterpret_cast<__m256i>(v1[0] - lo[0]), _mm256_set1_epi32(2));
        const __mmask32 keep = 0x33333333u | _pdep_u32(three, 0x44444444u);
        constexpr bool kSigned = std::is_signed_v<T>;
        __m512i lo16 = _mm512_set1_epi16(kSigned ? int16_t(32767) : int16_t(-1));
        __m512i hi16 = _mm512_set1_epi16(kSigned ? int16_t(-32768) : int16_t(0));
        for (int z = 0; z < 3; ++z) {
            for (int y = 0; y < 3; ++y) {
                // (The masked form: GCC 12's plain one warns of its undefined source.)
                const __m512i g = _mm512_mask_i32gather_epi64(
                    _mm512_setzero_si512(), 0xFF, reinterpret_cast<__m256i>(ys[y] + zs[z] + lo[0]),
                    static_cast<const void*>(data_), sizeof(T));
                if constexpr (kSigned) {
                    lo16 = _mm512_mask_min_epi16(lo16, keep, lo16, g);
                    hi16 = _mm512_mask_max_epi16(hi16, keep, hi16, g);
                } else {
                    lo16 = _mm512_mask_min_epu16(lo16, keep, lo16, g);
                    hi16 = _mm512_mask_max_epu16(hi16, keep, hi16, g);
                }
            }
        }
        // Fold each lane's four words into its word 0 (the shifts bring zeros into the upper
        // words only), then keep word 0 as a 32-bit lane.
        typedef uint64_t Vq __attribute__((vector_size(64)));
        auto fold = [](__m512i v, auto op) {
            v = op(v, reinterpret_cast<__m512i>(reinterpret_cast<Vq>(v) >> 32));
            v = op(v, reinterpret_cast<__m512i>(reinterpret_cast<Vq>(v) >> 16));
            Vi first, rest;
            split16(__builtin_convertvector(reinterpret_cast<Vq>(v), Vi), first, rest);  // vpmovqd
            return toFloat(first);
        };
        if constexpr (kSigned) {
            mn = fold(lo16, [](__m512i a, __m512i b) { return _mm512_min_epi16(a, b); });
            mx = fold(hi16, [](__m512i a, __m512i b) { return _mm512_max_epi16(a, b); });
        } else {
            mn = fold(lo16, [](__m512i a, __m512i b) { return _mm512_min_epu16(a, b); });
            mx = fold(hi16, [](__m512i a, __m512i b) { return _mm512_max_epu16(a, b); });
        }
        return true;
    }
#endif

    // Voxels index[l] and index[l] + 1 of every lane in one 32-bit gather (kGather only).
    simd::Vi gatherPairs(simd::Vi index) const {
#if defined(__AVX2__)
        return reinterpret_cast<simd::Vi>(_mm256_i32gather_epi32(
            reinterpret_cast<const int*>(data_), reinterpret_cast<__m256i>(index), sizeof(T)));
#else
        (void)index;
        return simd::splat(0);  // not reached: gather_ is false without AVX2
#endif
    }

    // boxRange for 16-bit voxels (the CT types) with SSE2: each row of the box is read 8 voxels
    // at a time (rows of up to 4 voxels two to a register) and reduced with pminsw / pmaxsw
    // (unsigned values are flipped by 0x8000 into signed order and back). The last chunk of a
    // row is masked: lanes past the row end take the neutral value. That chunk may read up to 7
    // voxels past the row, which is harmless inside the array; when it would run past the
    // array's end the function declines (returns false) and the scalar loops answer. The result
    // is the exact min and max either way.
    bool boxRange16(const CellBox& b, int x1, int y1, int z1, float& lo, float& hi) const {
#if defined(__SSE2__)
        if constexpr (kSimdRange) {
            const int64_t len = int64_t(x1) - b.lo.x + 1;               // voxels per row, >= 1
            const int64_t full = (len - 1) / 8, tail = len - 8 * full;  // tail in 1..8
            const int64_t lastRow = x1 + stride_[1] * y1 + stride_[2] * z1;
            alignas(16) static const int16_t kOnes[16] = {-1, -1, -1, -1, -1, -1, -1, -1,
                                                          0,  0,  0,  0,  0,  0,  0,  0};
            const __m128i flip = _mm_set1_epi16(std::is_same_v<T, uint16_t> ? int16_t(-32768) : 0);
            const __m128i top = _mm_set1_epi16(32767), bottom = _mm_set1_epi16(-32768);
            __m128i mn = top, mx = bottom;
            if (len <= 4 && lastRow + (4 - len) < count_) {
                // Short rows (the detectors' usual 2 to 4 voxels): two rows per register, each
                // read as 4 voxels.
                const __m128i k4 =
                    _mm_loadu_si128(reinterpret_cast<const __m128i*>(kOnes + 8 - len));
                const __m128i keep = _mm_unpacklo_epi64(k4, k4);
                const __m128i fillMin = _mm_andnot_si128(keep, top),
                              fillMax = _mm_andnot_si128(keep, bottom);
                auto two = [&](const T* a, const T* c) __attribute__((always_inline)) {
                    const __m128i lo64 = _mm_loadl_epi64(reinterpret_cast<const __m128i*>(a));
                    const __m128i hi64 = _mm_loadl_epi64(reinterpret_cast<const __m128i*>(c));
                    const __m128i v =
                        _mm_and_si128(_mm_xor_si128(_mm_unpacklo_epi64(lo64, hi64), flip), keep);
                    mn = _mm_min_epi16(mn, _mm_or_si128(v, fillMin));
                    mx = _mm_max_epi16(mx, _mm_or_si128(v, fillMax));
                };
                const T* pending = nullptr;
                for (int z = b.lo.z; z <= z1; ++z) {
                    for (int y = b.lo.y; y <= y1; ++y) {
                        const T* row = data_ + b.lo.x + stride_[1] * y + stride_[2] * z;
                        if (pending) {
                            two(pending, row);
                            pending = nullptr;
                        } else {
                            pending = row;
                        }
                    }
                }
                if (pending) two(pending, pending);
                reduce16(mn, mx, lo, hi);
                return true;
            }
            if (lastRow + (8 - tail) >= count_) return false;
            const __m128i keep =
                _mm_loadu_si128(reinterpret_cast<const __m128i*>(kOnes + 8 - tail));
            const __m128i fillMin = _mm_andnot_si128(keep, top),
                          fillMax = _mm_andnot_si128(keep, bottom);
            for (int z = b.lo.z; z <= z1; ++z) {
                for (int y = b.lo.y; y <= y1; ++y) {
                    const T* row = data_ + b.lo.x + stride_[1] * y + stride_[2] * z;
                    for (int64_t c = 0; c < full; ++c) {
                        const __m128i v = _mm_xor_si128(
                            _mm_loadu_si128(reinterpret_cast<const __m128i*>(row + 8 * c)), flip);
                        mn = _mm_min_epi16(mn, v);
                        mx = _mm_max_epi16(mx, v);
                    }
                    const __m128i v = _mm_and_si128(
                        _mm_xor_si128(
                            _mm_loadu_si128(reinterpret_cast<const __m128i*>(row + 8 * full)),
                            flip),
                        keep);
                    mn = _mm_min_epi16(mn, _mm_or_si128(v, fillMin));
                    mx = _mm_max_epi16(mx, _mm_or_si128(v, fillMax));
                }
            }
            reduce16(mn, mx, lo, hi);
            return true;
        }
#endif
        return false;
    }

#if defined(__SSE2__)
    // Horizontal min and max over the 8 lanes, undoing the unsigned flip.
    static void reduce16(__m128i mn, __m128i mx, float& lo, float& hi) {
        mn = _mm_min_epi16(mn, _mm_shuffle_epi32(mn, 0x4E));
        mx = _mm_max_epi16(mx, _mm_shuffle_epi32(mx, 0x4E));
        mn = _mm_min_epi16(mn, _mm_shuffle_epi32(mn, 0xB1));
        mx = _mm_max_epi16(mx, _mm_shuffle_epi32(mx, 0xB1));
        mn = _mm_min_epi16(mn, _mm_shufflelo_epi16(mn, 0xB1));
        mx = _mm_max_epi16(mx, _mm_shufflelo_epi16(mx, 0xB1));
        const int16_t fl = std::is_same_v<T, uint16_t> ? int16_t(-32768) : 0;
        lo = static_cast<float>(static_cast<T>(int16_t(_mm_cvtsi128_si32(mn)) ^ fl));
        hi = static_cast<float>(static_cast<T>(int16_t(_mm_cvtsi128_si32(mx)) ^ fl));
    }
#endif

    const T* data_;
    const float* grad_ = nullptr;  // useGradients()
    int64_t count_;
    bool gather_ = false;
    bool pairGathers_ = false;
    glm::i64vec3 stride_;
    glm::i64vec3 next_;
    glm::vec3 maxPos_;
    glm::ivec3 maxCell_;
    glm::ivec3 maxIndex_;  // n - 1 per axis
};

}  // namespace leapscope::detail
