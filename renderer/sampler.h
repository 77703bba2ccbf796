// Trilinear sampling and empty-cell tests in index space, templated on the voxel type.
//
// Border policy (volume.h): positions are clamped to [0, n-1] per axis and the cell is
// min(floor(x), n-2). cellOf() is the one function that maps a coordinate to a cell; it is
// monotonic in the coordinate, which the leap guarantee relies on (a position between two
// others has its cell between theirs). An axis of size 1 has one "cell" whose two corners are
// the same voxel.
#pragma once

#include "renderer/volume.h"

#include <glm/vec3.hpp>

#include <cstdint>
#include <limits>
#include <type_traits>

namespace leapscope {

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

template <typename T>
class VolumeView {
public:
    explicit VolumeView(const Volume& v) : data_(v.data<T>()) {
        const glm::i64vec3 n = v.dims();
        stride_ = {1, n.x, n.x * n.y};
        for (int a = 0; a < 3; ++a) {
            maxPos_[a] = static_cast<float>(n[a] - 1);
            maxCell_[a] = n[a] > 1 ? static_cast<int>(n[a] - 2) : 0;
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

    // Central differences of the trilinear field, one voxel either side on each axis:
    // (f(p+x) - f(p-x), f(p+y) - f(p-y), f(p+z) - f(p-z)), in index units. Away from the
    // border the six shifted samples share p's fractional weights, so they are computed from
    // the 32 voxels around p's cell, each read once; near the border each shifted sample is a
    // full clamped sample. Which way is taken depends on p alone, so the result is a function
    // of the position, the same in every leap mode.
    glm::vec3 centralDifference(const glm::vec3& p) const {
        float fx, fy, fz;
        const int cx = cellOf(0, p.x, fx), cy = cellOf(1, p.y, fy), cz = cellOf(2, p.z, fz);
        const bool interior = p.x >= 1.0f && p.y >= 1.0f && p.z >= 1.0f &&
                              p.x < maxPos_.x - 1.0f && p.y < maxPos_.y - 1.0f &&
                              p.z < maxPos_.z - 1.0f;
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

    // Range over the 8 corners of one cell (the oracle's and the backtracking's test).
    void cellRange(const glm::ivec3& cell, float& lo, float& hi) const {
        const T* c = data_ + (cell.x + stride_[1] * cell.y + stride_[2] * cell.z);
        const int64_t ox = next_[0], oy = next_[1], oz = next_[2];
        const T v[8] = {c[0], c[ox], c[oy], c[ox + oy], c[oz], c[ox + oz], c[oy + oz], c[ox + oy + oz]};
        RangeAccumulator<T> r(v[0]);
        for (int i = 1; i < 8; ++i) r.add(v[i]);
        r.result(lo, hi);
    }

private:
    const T* data_;
    glm::i64vec3 stride_;
    glm::i64vec3 next_;
    glm::vec3 maxPos_;
    glm::ivec3 maxCell_;
};

}  // namespace leapscope
