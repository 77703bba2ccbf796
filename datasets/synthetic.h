// Deterministic synthetic volumes: a CT-like colon with its ground truth, and small analytic
// scenes for renderer tests.
//
// Determinism. Every generator is a pure function of its parameters: the same parameters give
// the same bytes for any number of threads, and each voxel depends only on its own index. Random
// choices come from a seeded SplitMix64 (below), never from <random>'s distributions, whose
// output differs between standard libraries. Across machines only libm's last-bit rounding of
// sin/cos/atan2 could differ, and the colon rounds to whole HU.
#pragma once

#include "renderer/util/atomic_file.h"
#include "renderer/util/progress.h"
#include "renderer/volume.h"

#include <glm/ext/vector_int3_sized.hpp>
#include <glm/vec3.hpp>

#include <cstdint>
#include <filesystem>
#include <optional>
#include <vector>

namespace leapscope {

// SplitMix64 (Steele, Lea, Flood 2014): tiny, fast, and identical everywhere.
class SplitMix64 {
  public:
    explicit SplitMix64(uint64_t seed) : state_(seed) {}
    uint64_t next() { return mix(state_ += 0x9e3779b97f4a7c15ull); }
    // Uniform in [0, 1) from the top 53 bits.
    double uniform() { return double(next() >> 11) * 0x1.0p-53; }
    double uniform(double lo, double hi) { return lo + (hi - lo) * uniform(); }
    // The SplitMix64 output function, a good 64-bit hash on its own.
    static uint64_t mix(uint64_t z) {
        z = (z ^ (z >> 30)) * 0xbf58476d1ce4e5b9ull;
        z = (z ^ (z >> 27)) * 0x94d049bb133111ebull;
        return z ^ (z >> 31);
    }

  private:
    uint64_t state_;
};

// ---- The colon -------------------------------------------------------------------------------

// The colon is laid out in the volume as in a supine abdominal CT: x runs from the patient's
// right to left, y from anterior to posterior, z from inferior to superior. The course (caecum
// and ascending colon up the low-x side, transverse colon across the top, descending colon down
// the high-x side, sigmoid loops and rectum at the bottom) is scaled to the volume's physical
// extent, so any size of at least kMinColonExtentMm per axis holds a full colon.
struct ColonParams {
    uint64_t seed = 1;
    glm::i64vec3 dims{512, 512, 361};
    glm::dvec3 spacing{0.7, 0.7, 0.7};  // mm
};

constexpr double kMinColonExtentMm = 100.0;
// And at most this much: the generator's work grows with the extent in mm, not with the voxels.
constexpr double kMaxColonExtentMm = 1000.0;

// Bump when generateColon's output changes for the same parameters: it names cached colons.
constexpr int kColonGeneratorVersion = 4;

// Hounsfield units of the colon volume's tissues (before noise and partial-volume blending).
constexpr double kAirHu = -1000.0;
constexpr double kWallHu = 40.0;
constexpr double kFatHu = -100.0;
constexpr double kColonWallMm = 3.0;

// Ground truth in world millimetres (the volume's origin is 0, so voxel (i, j, k) is at
// (i, j, k) * spacing).
struct ColonTruth {
    // The lumen axis from the caecum to the rectum, sampled every ~1 mm of arc length.
    std::vector<glm::dvec3> centerlineMm;
    struct Polyp {
        glm::dvec3 centerMm;  // sphere centre, on or just inside the lumen wall
        double radiusMm;      // 3 to 10 mm where the lumen is wide enough
    };
    std::vector<Polyp> polyps;
    // What the colon cache records in its truth file to tell that the pair is the one it wrote
    // (datasets/colon_cache.h computes and verifies it); empty in a generated truth.
    struct CacheCheck {
        glm::i64vec3 dims{0};
        glm::dvec3 spacing{0.0};
        uint32_t volumeCrc32 = 0;  // of the voxel bytes
        uint32_t truthCrc32 = 0;   // of centerlineMm and polyps
    };
    std::optional<CacheCheck> cacheCheck;
};

struct SyntheticColon {
    Volume volume;  // i16, Hounsfield units
    ColonTruth truth;
};

// A CT-like i16 volume: air (~-1000 HU) in a lumen of 10 to 30 mm radius along the course, with
// haustral folds every 18 to 28 mm narrowing it by up to 30%, a wall of kColonWallMm (~+40 HU),
// fat (~-100 HU) around it, 6 to 10 polyps on the wall, every boundary blurred as a scanner
// would (over 2.8 mm, sigma 0.4 mm; kept between 1.5 and 4 voxels of the largest spacing: the
// default 0.7 mm voxels resolve it, coarser ones alias it) and +-4 HU of deterministic noise. In
// boxes too small for the full radii (below about 180 x 180 x 180 mm), all radii, polyps
// included, shrink together so that separate parts of the colon never touch.
// Throws std::invalid_argument for non-positive dims or spacing or an extent below
// kMinColonExtentMm. Multithreaded (TBB); the bytes do not depend on the thread count.
SyntheticColon generateColon(const ColonParams& params,
                             const ProgressCallback& progress = ProgressCallback());

// {"centerline_mm": [[x, y, z], ...], "polyps": [{"center_mm": [x, y, z], "radius_mm": r}, ...]},
// and with a cacheCheck, "cache_check": {"dims": [x, y, z], "spacing": [x, y, z],
// "volume_crc32": n, "truth_crc32": n} (read when present; its numbers are checked for range only).
// Writing is atomic (renderer/util/atomic_file.h); the StagedFile form writes for the caller to
// publish. Both throw FileError.
void writeColonTruthJson(const ColonTruth& truth, const std::filesystem::path& file);
void writeColonTruthJson(const ColonTruth& truth, StagedFile& out);
ColonTruth readColonTruthJson(const std::filesystem::path& file);

// ---- Small analytic scenes -------------------------------------------------------------------
// Spacing 1 mm and origin 0 unless stated, so index and world coordinates coincide. `type` may
// be any voxel type; values are stored through Volume::setValue (rounded and clamped for
// integer types).

// Zeros, and `value` at voxel `index`.
Volume makeSingleVoxel(glm::i64vec3 dims, glm::i64vec3 index, double value = 1.0,
                       VoxelType type = VoxelType::F32);

// Zeros, and `value` on the one-voxel plane {p : p[axis] == index} (axis 0, 1 or 2).
Volume makeThinSheet(glm::i64vec3 dims, int axis, int64_t index, double value = 1.0,
                     VoxelType type = VoxelType::F32);

// A ball of `value` with centre and radius in voxel units, its edge blended over one voxel
// (smoothstep of the signed distance), zero outside.
Volume makeSphere(glm::i64vec3 dims, glm::dvec3 centerVoxels, double radiusVoxels,
                  double value = 1.0, VoxelType type = VoxelType::F32);

// value(i, j, k) = offset + dot(gradient, (i, j, k)): a linear ramp along `gradient`
// (value per voxel).
Volume makeLinearRamp(glm::i64vec3 dims, glm::dvec3 gradient, double offset = 0.0,
                      VoxelType type = VoxelType::F32);

// The Marschner-Lobb test signal (Marschner and Lobb 1994) on [-1, 1]^3:
//   rho(x, y, z) = (1 - sin(pi z / 2) + alpha (1 + rho_r(sqrt(x^2 + y^2)))) / (2 (1 + alpha)),
//   rho_r(r) = cos(2 pi fM cos(pi r / 2)),
// in [0, 1], f32. Voxel (i, j, k) samples x = -1 + 2 i / (dims.x - 1), and likewise y and z; the
// volume's spacing and origin are set to match (spacing 2 / (n - 1), origin -1), so world
// coordinates are the signal's coordinates. Needs dims >= 2 on every axis.
struct MarschnerLobbParams {
    glm::i64vec3 dims{41, 41, 41};
    double fM = 6.0;
    double alpha = 0.25;
};
double marschnerLobb(glm::dvec3 p, double fM = 6.0, double alpha = 0.25);
Volume makeMarschnerLobb(const MarschnerLobbParams& params = MarschnerLobbParams());

}  // namespace leapscope
