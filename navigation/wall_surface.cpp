#include "navigation/wall_surface.h"

#include <glm/geometric.hpp>
#include <tbb/blocked_range.h>
#include <tbb/parallel_for.h>

#include <array>
#include <algorithm>
#include <cmath>
#include <limits>

namespace leapscope {

namespace {

// Face f steps along axis f / 2, in the direction -1 (even f) or +1 (odd f).
glm::i64vec3 faceStep(int f) {
    glm::i64vec3 d(0);
    d[f / 2] = f % 2 ? 1 : -1;
    return d;
}

// Octahedral coordinates of a unit vector, 12 bits each (Meyer et al. 2010): about 0.05 degrees.
uint64_t encodeNormal(const glm::dvec3& n) {
    const double l1 = std::abs(n.x) + std::abs(n.y) + std::abs(n.z);
    glm::dvec2 p(n.x / l1, n.y / l1);
    if (n.z < 0.0) {
        p = glm::dvec2((1.0 - std::abs(p.y)) * (p.x >= 0.0 ? 1.0 : -1.0),
                       (1.0 - std::abs(p.x)) * (p.y >= 0.0 ? 1.0 : -1.0));
    }
    const auto q = [](double v) { return uint64_t(std::lround((v + 1.0) * 0.5 * 4095.0)); };
    return q(p.x) << 12 | q(p.y);
}

glm::dvec3 decodeNormal(uint64_t bits) {
    const glm::dvec2 p(double(bits >> 12 & 4095u) / 4095.0 * 2.0 - 1.0,
                       double(bits & 4095u) / 4095.0 * 2.0 - 1.0);
    glm::dvec3 n(p.x, p.y, 1.0 - std::abs(p.x) - std::abs(p.y));
    if (n.z < 0.0) {
        n.x = (1.0 - std::abs(p.y)) * (p.x >= 0.0 ? 1.0 : -1.0);
        n.y = (1.0 - std::abs(p.x)) * (p.y >= 0.0 ? 1.0 : -1.0);
    }
    return glm::normalize(n);
}

}  // namespace

WallSurface::WallSurface(const DistanceField& field) : dims_(field.dims), grid_(field.grid) {
    const int64_t B = kBrick;
    bricks_ = (dims_ + (B - 1)) / B;
    for (int f = 0; f < 6; ++f) {
        normals_[size_t(f)] = grid_.toWorldAxes(glm::dvec3(faceStep(f)));
    }
    const glm::dvec3 s = grid_.spacing;
    areas_ = {s.y * s.z, s.x * s.z, s.x * s.y};
    brickRadiusMm_ = 0.5 * glm::length(s * double(B + 1));
    const auto lumen = [&](int64_t i, int64_t j, int64_t k) {
        return i >= 0 && j >= 0 && k >= 0 && i < dims_.x && j < dims_.y && k < dims_.z &&
               field.at(i, j, k) > 0.0f;
    };
    // The wall's normal at face f of voxel (i, j, k): the distance falls toward the wall; the
    // face's own where the gradient vanishes or points away from the face.
    const auto normal = [&](int64_t i, int64_t j, int64_t k, int f) {
        const glm::dvec3 g = field.gradient(grid_.indexToWorld(glm::dvec3(i, j, k)));
        const double len = glm::length(g);
        const glm::dvec3 n = len > 1e-12 ? -g / len : normals_[size_t(f)];
        return encodeNormal(glm::dot(n, normals_[size_t(f)]) > 0.0 ? n : normals_[size_t(f)]);
    };
    // One slab of bricks (fixed brick z) per task, each brick's elements in index order; the
    // slabs are joined in order afterwards, so the order does not depend on the threads.
    std::vector<std::vector<uint64_t>> slab(size_t(bricks_.z));
    std::vector<std::vector<size_t>> slabCounts(size_t(bricks_.z));
    tbb::parallel_for(int64_t(0), bricks_.z, [&](int64_t bz) {
        std::vector<uint64_t>& out = slab[size_t(bz)];
        std::vector<size_t>& counts = slabCounts[size_t(bz)];
        for (int64_t by = 0; by < bricks_.y; ++by) {
            for (int64_t bx = 0; bx < bricks_.x; ++bx) {
                const size_t before = out.size();
                for (int64_t k = bz * B; k < std::min(dims_.z, (bz + 1) * B); ++k)
                    for (int64_t j = by * B; j < std::min(dims_.y, (by + 1) * B); ++j)
                        for (int64_t i = bx * B; i < std::min(dims_.x, (bx + 1) * B); ++i) {
                            if (!lumen(i, j, k)) continue;
                            for (int f = 0; f < 6; ++f) {
                                const glm::i64vec3 n = glm::i64vec3(i, j, k) + faceStep(f);
                                if (lumen(n.x, n.y, n.z)) continue;
                                const uint64_t key = uint64_t(field.index(i, j, k)) << 3 | uint64_t(f);
                                out.push_back(key << kNormalBits | normal(i, j, k, f));
                            }
                        }
                counts.push_back(out.size() - before);
            }
        }
    });
    brickStart_.reserve(size_t(brickCount()) + 1);
    brickStart_.push_back(0);
    for (int64_t bz = 0; bz < bricks_.z; ++bz) {
        elements_.insert(elements_.end(), slab[size_t(bz)].begin(), slab[size_t(bz)].end());
        for (size_t c : slabCounts[size_t(bz)]) brickStart_.push_back(brickStart_.back() + c);
        std::vector<uint64_t>().swap(slab[size_t(bz)]);
    }
    for (size_t i = 0; i < elements_.size(); ++i) totalAreaMm2_ += areaMm2(i);
}

glm::dvec3 WallSurface::normal(size_t i) const {
    return decodeNormal(elements_[i] & ((uint64_t(1) << kNormalBits) - 1));
}

double WallSurface::areaMm2(size_t i) const {
    return areas_[size_t(face(i)) / 2] * std::max(0.0, glm::dot(normal(i), faceNormal(i)));
}

glm::i64vec3 WallSurface::voxel(size_t i) const {
    const int64_t v = int64_t(elements_[i] >> (kNormalBits + 3));
    return {v % dims_.x, (v / dims_.x) % dims_.y, v / (dims_.x * dims_.y)};
}

glm::dvec3 WallSurface::centerMm(size_t i) const {
    return grid_.indexToWorld(glm::dvec3(voxel(i)) + 0.5 * glm::dvec3(faceStep(face(i))));
}

glm::dvec3 WallSurface::brickCenterMm(int64_t b) const {
    const glm::i64vec3 bi(b % bricks_.x, (b / bricks_.x) % bricks_.y, b / (bricks_.x * bricks_.y));
    return grid_.indexToWorld(glm::dvec3(bi * int64_t(kBrick)) + 0.5 * (kBrick - 1));
}

int64_t WallSurface::brickOf(const glm::i64vec3& v) const {
    const glm::i64vec3 b = v / int64_t(kBrick);
    return b.x + bricks_.x * (b.y + bricks_.y * b.z);
}

std::pair<size_t, size_t> WallSurface::facesOf(const glm::i64vec3& v) const {
    if (glm::any(glm::lessThan(v, glm::i64vec3(0))) || glm::any(glm::greaterThanEqual(v, dims_))) {
        return {0, 0};
    }
    const int64_t b = brickOf(v);
    const uint64_t index = uint64_t(v.x + dims_.x * (v.y + dims_.y * v.z));
    const auto first = elements_.begin() + std::ptrdiff_t(brickStart_[size_t(b)]);
    const auto last = elements_.begin() + std::ptrdiff_t(brickStart_[size_t(b) + 1]);
    const auto lo = std::lower_bound(first, last, index << (3 + kNormalBits));
    auto hi = lo;
    while (hi != last && *hi >> (3 + kNormalBits) == index) ++hi;  // at most 6 faces
    return {size_t(lo - elements_.begin()), size_t(hi - elements_.begin())};
}

int64_t WallSurface::find(const glm::i64vec3& v, int f) const {
    const auto [first, last] = facesOf(v);
    for (size_t e = first; e < last; ++e) {
        if (face(e) == f) return int64_t(e);
    }
    return -1;
}

int64_t WallSurface::nearestElement(const glm::dvec3& p) const {
    // The 27 voxels about p's nearest voxel, nearest first.
    static const std::array<glm::i64vec3, 27> order = [] {
        std::array<glm::i64vec3, 27> o;
        for (int i = 0; i < 27; ++i) o[size_t(i)] = glm::i64vec3(i % 3 - 1, i / 3 % 3 - 1, i / 9 - 1);
        std::stable_sort(o.begin(), o.end(), [](const glm::i64vec3& a, const glm::i64vec3& b) {
            return glm::dot(glm::dvec3(a), glm::dvec3(a)) < glm::dot(glm::dvec3(b), glm::dvec3(b));
        });
        return o;
    }();
    const glm::dvec3 u = grid_.worldToIndex(p);
    const glm::i64vec3 c(std::llround(u.x), std::llround(u.y), std::llround(u.z));
    const glm::dvec3 s2 = grid_.spacing * grid_.spacing;
    int64_t best = -1;
    double bestD2 = std::numeric_limits<double>::infinity();
    for (const glm::i64vec3& o : order) {
        const glm::i64vec3 v = c + o;
        // A voxel's faces lie on its box: one no nearer than the best face so far is skipped
        // without a search, so usually only a voxel or two are searched.
        const glm::dvec3 gap = glm::max(glm::abs(glm::dvec3(v) - u) - 0.5, 0.0);
        if (glm::dot(gap * gap, s2) >= bestD2) continue;
        const auto [first, last] = facesOf(v);
        for (size_t e = first; e < last; ++e) {
            const glm::dvec3 d = glm::dvec3(v) + 0.5 * glm::dvec3(faceStep(face(e))) - u;
            const double d2 = glm::dot(d * d, s2);
            if (d2 < bestD2) best = int64_t(e), bestD2 = d2;
        }
    }
    return best;
}

}  // namespace leapscope
