#include "navigation/lumen.h"

#include <oneapi/tbb/blocked_range.h>
#include <oneapi/tbb/parallel_for.h>

#include <algorithm>
#include <cmath>
#include <stdexcept>
#include <string>
#include <type_traits>
#include <vector>

namespace leapscope {

namespace {

// Mask states while segmenting.
constexpr uint8_t kWall = 0, kAir = 1, kMarked = 2;

// Air/wall on the work grid: the block mean compared with the threshold.
std::vector<uint8_t> thresholdBlocks(const Volume& volume, int f, glm::i64vec3 work,
                                     double threshold) {
    std::vector<uint8_t> mask(size_t(work.x * work.y * work.z));
    const glm::i64vec3 n = volume.dims();
    const double inv = 1.0 / double(f * f * f);
    dispatchVoxelType(volume.type(), [&](auto* tag) {
        using T = std::remove_pointer_t<decltype(tag)>;
        const T* v = volume.data<T>();
        tbb::parallel_for(tbb::blocked_range<int64_t>(0, work.z), [&](const auto& range) {
            for (int64_t K = range.begin(); K != range.end(); ++K) {
                for (int64_t J = 0; J < work.y; ++J) {
                    for (int64_t I = 0; I < work.x; ++I) {
                        double sum = 0.0;
                        for (int64_t c = 0; c < f; ++c) {
                            for (int64_t b = 0; b < f; ++b) {
                                const T* row =
                                    v + (f * I) + n.x * ((f * J + b) + n.y * (f * K + c));
                                for (int64_t a = 0; a < f; ++a) sum += double(row[a]);
                            }
                        }
                        mask[size_t(I + work.x * (J + work.y * K))] =
                            sum * inv < threshold ? kAir : kWall;
                    }
                }
            }
        });
    });
    return mask;
}

// Breadth-first flood over voxels in state `from`, setting them to `to`, from the queue's
// initial entries (already set to `to`).
void flood(std::vector<uint8_t>& mask, glm::i64vec3 dims, Connectivity connectivity,
           std::vector<int64_t>& queue, uint8_t from, uint8_t to) {
    for (size_t head = 0; head < queue.size(); ++head) {
        const int64_t v = queue[head];
        const int64_t i = v % dims.x, j = (v / dims.x) % dims.y, k = v / (dims.x * dims.y);
        for (int64_t dk = -1; dk <= 1; ++dk) {
            for (int64_t dj = -1; dj <= 1; ++dj) {
                for (int64_t di = -1; di <= 1; ++di) {
                    const int64_t order = std::abs(di) + std::abs(dj) + std::abs(dk);
                    if (order == 0 || (connectivity == Connectivity::Six && order > 1)) continue;
                    const int64_t x = i + di, y = j + dj, z = k + dk;
                    if (x < 0 || y < 0 || z < 0 || x >= dims.x || y >= dims.y || z >= dims.z) {
                        continue;
                    }
                    const int64_t u = x + dims.x * (y + dims.y * z);
                    if (mask[size_t(u)] != from) continue;
                    mask[size_t(u)] = to;
                    queue.push_back(u);
                }
            }
        }
    }
}

bool onFace(glm::i64vec3 d, int64_t i, int64_t j, int64_t k) {
    return i == 0 || j == 0 || k == 0 || i == d.x - 1 || j == d.y - 1 || k == d.z - 1;
}

// Air touching the faces is the outside of the patient; without a seed it would win the
// deepest-voxel contest, so it becomes wall unless a seed is given. Then the faces themselves
// become wall.
void wallOffFaces(std::vector<uint8_t>& mask, glm::i64vec3 work, const LumenSettings& settings) {
    if (!settings.seedMm) {
        std::vector<int64_t> queue;
        for (int64_t k = 0; k < work.z; ++k) {
            for (int64_t j = 0; j < work.y; ++j) {
                for (int64_t i = 0; i < work.x; ++i) {
                    const int64_t v = i + work.x * (j + work.y * k);
                    if (onFace(work, i, j, k) && mask[size_t(v)] == kAir) {
                        mask[size_t(v)] = kMarked;
                        queue.push_back(v);
                    }
                }
            }
        }
        flood(mask, work, settings.connectivity, queue, kAir, kMarked);
        for (uint8_t& m : mask) m = m == kMarked ? kWall : m;
    }
    for (int64_t k = 0; k < work.z; ++k) {
        for (int64_t j = 0; j < work.y; ++j) {
            for (int64_t i = 0; i < work.x; ++i) {
                if (onFace(work, i, j, k)) mask[size_t(i + work.x * (j + work.y * k))] = kWall;
            }
        }
    }
}

// The seed's work-grid index: the given seed, which must be air, or else the first voxel of
// the largest distance, so ties resolve the same way every time.
int64_t findSeed(const std::vector<uint8_t>& mask, const DistanceField& field,
                 const LumenSettings& settings) {
    if (settings.seedMm) {
        glm::i64vec3 s;
        if (!field.nearestVoxel(*settings.seedMm, s) ||
            mask[size_t(field.index(s.x, s.y, s.z))] != kAir) {
            const glm::dvec3 p = *settings.seedMm;
            throw std::invalid_argument("lumen: the seed (" + std::to_string(p.x) + ", " +
                                        std::to_string(p.y) + ", " + std::to_string(p.z) +
                                        ") mm is not in the air inside the volume");
        }
        return field.index(s.x, s.y, s.z);
    }
    const std::vector<float>& dist = field.distanceMm;
    int64_t seed = -1;
    float best = 0.0f;
    for (size_t v = 0; v < dist.size(); ++v) {
        if (dist[v] > best) {
            best = dist[v];
            seed = int64_t(v);
        }
    }
    if (seed < 0) {
        throw std::invalid_argument(
            "lumen: no voxel inside the volume is below the air "
            "threshold of " +
            std::to_string(settings.airThresholdHu) + " HU");
    }
    return seed;
}

}  // namespace

int workGridFactor(glm::i64vec3 dims, const LumenSettings& settings) {
    if (settings.downsample < 0) throw std::invalid_argument("lumen: downsample must be >= 0");
    if (settings.downsample > 0) return settings.downsample;
    if (settings.maxWorkVoxels <= 0) {
        throw std::invalid_argument("lumen: maxWorkVoxels must be positive");
    }
    for (int f = 1;; ++f) {
        const glm::i64vec3 w = dims / int64_t(f);
        if (w.x * w.y * w.z <= settings.maxWorkVoxels || w.x < 3 || w.y < 3 || w.z < 3) return f;
    }
}

Lumen segmentLumen(const Volume& volume, const LumenSettings& settings,
                   const ProgressCallback& progress) {
    const auto report = [&](double f) {
        if (progress) progress(f);
    };
    if (!std::isfinite(settings.airThresholdHu)) {
        throw std::invalid_argument("lumen: the air threshold must be finite");
    }
    const int f = workGridFactor(volume.dims(), settings);
    const glm::i64vec3 work = volume.dims() / int64_t(f);
    if (work.x < 3 || work.y < 3 || work.z < 3) {
        throw std::invalid_argument("lumen: the work grid needs at least 3 voxels per axis (dims " +
                                    std::to_string(work.x) + " x " + std::to_string(work.y) +
                                    " x " + std::to_string(work.z) + " at factor " +
                                    std::to_string(f) + ")");
    }
    Lumen lumen;
    lumen.downsample = f;
    lumen.distance.dims = work;
    lumen.distance.grid = volume.placement();
    lumen.distance.grid.spacing = volume.spacing() * double(f);
    // The centre of the first f x f x f block.
    lumen.distance.grid.origin = volume.placement().indexToWorld(glm::dvec3(0.5 * double(f - 1)));

    std::vector<uint8_t> mask = thresholdBlocks(volume, f, work, settings.airThresholdHu);
    report(0.25);
    wallOffFaces(mask, work, settings);
    report(0.35);

    // One transform serves both the seed and the result: for a voxel of the component, the
    // nearest non-component voxel is always a non-air one (any other air component lies behind
    // wall that is at least as close, within the box between the two voxels).
    lumen.distance.distanceMm = euclideanDistanceMm(mask, work, lumen.distance.grid.spacing);
    std::vector<float>& dist = lumen.distance.distanceMm;
    report(0.8);

    const int64_t seed = findSeed(mask, lumen.distance, settings);
    lumen.seedVoxel = {seed % work.x, (seed / work.x) % work.y, seed / (work.x * work.y)};

    // The lumen: the air connected to the seed.
    std::vector<int64_t> queue(1, seed);
    mask[size_t(seed)] = kMarked;
    flood(mask, work, settings.connectivity, queue, kAir, kMarked);
    lumen.voxelCount = int64_t(queue.size());
    for (size_t v = 0; v < dist.size(); ++v) {
        if (mask[v] != kMarked) dist[v] = 0.0f;
    }
    report(1.0);
    return lumen;
}

}  // namespace leapscope
