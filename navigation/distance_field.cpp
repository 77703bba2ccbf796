#include "navigation/distance_field.h"

#include "renderer/volume.h"

#include <oneapi/tbb/blocked_range.h>
#include <oneapi/tbb/parallel_for.h>

#include <algorithm>
#include <cmath>
#include <limits>
#include <sstream>
#include <stdexcept>
#include <string>

namespace leapscope {

namespace {

constexpr double kInf = std::numeric_limits<double>::infinity();

// Scratch for one 1-D transform: the envelope's parabola apexes v and boundaries z.
struct EnvelopeScratch {
    std::vector<int64_t> v;
    std::vector<double> z;
    void reserve(int64_t n) {
        v.resize(size_t(n));
        z.resize(size_t(n) + 1);
    }
};

// d[p] = min_q s2 * (p - q)^2 + f[q] over q with finite f (Felzenszwalb-Huttenlocher lower
// envelope); +inf when every f is infinite. f and d may not alias.
void lowerEnvelope(const double* f, double* d, int64_t n, double s2, EnvelopeScratch& w) {
    int64_t k = -1;
    for (int64_t q = 0; q < n; ++q) {
        if (f[q] == kInf) continue;
        const double fq = f[q] + s2 * double(q) * double(q);
        if (k < 0) {
            k = 0;
            w.v[0] = q;
            w.z[0] = -kInf;
            w.z[1] = kInf;
            continue;
        }
        // Pop the parabolas that the new one hides; z[0] = -inf stops the loop at k = 0 (and so
        // does k = 0 itself, should s be NaN: checkArguments() bounds the spacing so it is not).
        double s;
        for (;;) {
            const int64_t v = w.v[size_t(k)];
            const double fv = f[v] + s2 * double(v) * double(v);
            s = (fq - fv) / (2.0 * s2 * double(q - v));
            if (s > w.z[size_t(k)] || k == 0) break;
            --k;
        }
        ++k;
        w.v[size_t(k)] = q;
        w.z[size_t(k)] = s;
        w.z[size_t(k) + 1] = kInf;
    }
    if (k < 0) {
        std::fill(d, d + n, kInf);
        return;
    }
    int64_t j = 0;
    for (int64_t p = 0; p < n; ++p) {
        while (w.z[size_t(j) + 1] < double(p)) ++j;
        const double dp = double(p - w.v[size_t(j)]);
        d[p] = s2 * dp * dp + f[w.v[size_t(j)]];
    }
}

void checkArguments(const std::vector<uint8_t>& mask, glm::i64vec3 dims, glm::dvec3 spacing) {
    if (dims.x <= 0 || dims.y <= 0 || dims.z <= 0) {
        throw std::invalid_argument("distance transform: dims must be positive");
    }
    for (int a = 0; a < 3; ++a) {
        if (!(spacing[a] >= kMinSpacingMm && spacing[a] <= kMaxSpacingMm)) {
            std::ostringstream msg;
            msg << "distance transform: spacing must be between " << kMinSpacingMm << " and "
                << kMaxSpacingMm << " mm";
            throw std::invalid_argument(msg.str());
        }
    }
    if (uint64_t(mask.size()) != uint64_t(dims.x) * uint64_t(dims.y) * uint64_t(dims.z)) {
        throw std::invalid_argument("distance transform: mask has " + std::to_string(mask.size()) +
                                    " bytes for a grid of " +
                                    std::to_string(dims.x * dims.y * dims.z) + " voxels");
    }
}

}  // namespace

std::vector<float> euclideanDistanceMm(const std::vector<uint8_t>& mask, glm::i64vec3 dims,
                                       glm::dvec3 spacing) {
    checkArguments(mask, dims, spacing);
    const int64_t nx = dims.x, ny = dims.y, nz = dims.z, slice = nx * ny;
    const double sx2 = spacing.x * spacing.x, sy2 = spacing.y * spacing.y;
    const double sz2 = spacing.z * spacing.z;
    std::vector<float> out(size_t(slice * nz));

    // x then y inside each z slice, in double; the slice's squared distances go out as float.
    tbb::parallel_for(tbb::blocked_range<int64_t>(0, nz), [&](const auto& range) {
        const size_t longest = size_t(std::max(nx, ny));
        std::vector<double> g(static_cast<size_t>(slice));
        std::vector<double> f(longest);
        std::vector<double> d(longest);
        EnvelopeScratch w;
        w.reserve(std::max(nx, ny));
        for (int64_t k = range.begin(); k != range.end(); ++k) {
            const uint8_t* m = mask.data() + k * slice;
            for (int64_t j = 0; j < ny; ++j) {
                for (int64_t i = 0; i < nx; ++i) f[size_t(i)] = m[j * nx + i] ? kInf : 0.0;
                lowerEnvelope(f.data(), g.data() + j * nx, nx, sx2, w);
            }
            for (int64_t i = 0; i < nx; ++i) {
                for (int64_t j = 0; j < ny; ++j) f[size_t(j)] = g[size_t(j * nx + i)];
                lowerEnvelope(f.data(), d.data(), ny, sy2, w);
                for (int64_t j = 0; j < ny; ++j)
                    out[size_t(k * slice + j * nx + i)] = float(d[size_t(j)]);
            }
        }
    });

    // z per column; columns are gathered in runs of consecutive x so that the strided reads
    // touch whole cache lines.
    constexpr int64_t kRun = 16;
    const int64_t runsPerRow = (nx + kRun - 1) / kRun;
    tbb::parallel_for(tbb::blocked_range<int64_t>(0, ny * runsPerRow), [&](const auto& range) {
        std::vector<double> f(size_t(nz * kRun));
        std::vector<double> d(static_cast<size_t>(nz));
        EnvelopeScratch w;
        w.reserve(nz);
        for (int64_t r = range.begin(); r != range.end(); ++r) {
            const int64_t j = r / runsPerRow, i0 = (r % runsPerRow) * kRun;
            const int64_t len = std::min(kRun, nx - i0);
            for (int64_t k = 0; k < nz; ++k) {
                const float* src = out.data() + k * slice + j * nx + i0;
                for (int64_t t = 0; t < len; ++t) f[size_t(t * nz + k)] = double(src[t]);
            }
            for (int64_t t = 0; t < len; ++t) {
                lowerEnvelope(f.data() + t * nz, d.data(), nz, sz2, w);
                for (int64_t k = 0; k < nz; ++k) {
                    out[size_t(k * slice + j * nx + i0 + t)] = float(std::sqrt(d[size_t(k)]));
                }
            }
        }
    });
    return out;
}

DistanceField makeDistanceField(const std::vector<uint8_t>& mask, glm::i64vec3 dims,
                                const GridPlacement& grid) {
    DistanceField field;
    field.distanceMm = euclideanDistanceMm(mask, dims, grid.spacing);
    field.dims = dims;
    field.grid = grid;
    return field;
}

bool DistanceField::nearestVoxel(const glm::dvec3& pMm, glm::i64vec3& voxel) const {
    const glm::dvec3 ijk = grid.worldToIndex(pMm);
    for (int a = 0; a < 3; ++a) {
        const double u = ijk[a];
        if (!(u >= -0.5 && u <= double(dims[a]) - 0.5)) return false;
        voxel[a] = std::clamp<int64_t>(int64_t(std::floor(u + 0.5)), 0, dims[a] - 1);
    }
    return true;
}

double DistanceField::sample(const glm::dvec3& pMm) const {
    int64_t i0[3];
    double t[3];
    const glm::dvec3 ijk = grid.worldToIndex(pMm);
    for (int a = 0; a < 3; ++a) {
        double u = ijk[a];
        if (!(u >= -0.5 && u <= double(dims[a]) - 0.5)) return 0.0;
        u = std::clamp(u, 0.0, double(dims[a] - 1));
        i0[a] = std::min<int64_t>(int64_t(u), std::max<int64_t>(dims[a] - 2, 0));
        t[a] = u - double(i0[a]);
    }
    // Neighbours past the last voxel of an axis of size 1 repeat it (its weight is 0 anyway).
    const int64_t i1[3] = {std::min(i0[0] + 1, dims.x - 1), std::min(i0[1] + 1, dims.y - 1),
                           std::min(i0[2] + 1, dims.z - 1)};
    double c[2][2];
    for (int dz = 0; dz < 2; ++dz) {
        for (int dy = 0; dy < 2; ++dy) {
            const int64_t j = dy ? i1[1] : i0[1], k = dz ? i1[2] : i0[2];
            const double a = at(i0[0], j, k), b = at(i1[0], j, k);
            c[dz][dy] = a + t[0] * (b - a);
        }
    }
    const double c0 = c[0][0] + t[1] * (c[0][1] - c[0][0]);
    const double c1 = c[1][0] + t[1] * (c[1][1] - c[1][0]);
    return c0 + t[2] * (c1 - c0);
}

glm::dvec3 DistanceField::gradient(const glm::dvec3& pMm) const {
    glm::dvec3 g(0.0);  // along the grid's axes
    for (int a = 0; a < 3; ++a) {
        glm::dvec3 h(0.0);
        h[a] = 0.5 * grid.spacing[a];
        h = grid.toWorldAxes(h);
        g[a] = (sample(pMm + h) - sample(pMm - h)) / grid.spacing[a];
    }
    return grid.toWorldAxes(g);
}

}  // namespace leapscope
