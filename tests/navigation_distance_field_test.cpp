// Compiled only into binaries that link leapscope_navigation, which defines this macro.

#include "datasets/synthetic.h"
#include "navigation/distance_field.h"
#include "tests/test_util.h"

#include <gtest/gtest.h>

#include <cmath>
#include <cstring>
#include <limits>
#include <vector>

namespace leapscope {
namespace {

// Brute force in double: the definition of the header comment.
std::vector<double> bruteForce(const std::vector<uint8_t>& mask, glm::i64vec3 n, glm::dvec3 s) {
    std::vector<double> out(mask.size(), std::numeric_limits<double>::infinity());
    for (int64_t k = 0; k < n.z; ++k)
        for (int64_t j = 0; j < n.y; ++j)
            for (int64_t i = 0; i < n.x; ++i) {
                double best = std::numeric_limits<double>::infinity();
                for (int64_t c = 0; c < n.z; ++c)
                    for (int64_t b = 0; b < n.y; ++b)
                        for (int64_t a = 0; a < n.x; ++a) {
                            if (mask[size_t(a + n.x * (b + n.y * c))]) continue;
                            const double dx = double(i - a) * s.x, dy = double(j - b) * s.y,
                                         dz = double(k - c) * s.z;
                            best = std::min(best, dx * dx + dy * dy + dz * dz);
                        }
                out[size_t(i + n.x * (j + n.y * k))] = std::sqrt(best);
            }
    return out;
}

std::vector<uint8_t> randomMask(SplitMix64& rng, glm::i64vec3 n, double foreground) {
    std::vector<uint8_t> mask(size_t(n.x * n.y * n.z));
    for (uint8_t& m : mask) m = rng.uniform() < foreground ? 1 : 0;
    return mask;
}

TEST(NavigationDistanceField, MatchesBruteForceOnRandomAnisotropicMasks) {
    SplitMix64 rng(20240611);
    const glm::dvec3 spacings[] = {{1.0, 1.0, 1.0}, {0.7, 1.3, 2.9}, {2.5, 0.4, 0.9}};
    for (int trial = 0; trial < 60; ++trial) {
        const glm::i64vec3 n(1 + int64_t(rng.next() % 13), 1 + int64_t(rng.next() % 11),
                             1 + int64_t(rng.next() % 9));
        const glm::dvec3 s = spacings[trial % 3];
        // From mostly background to a single background voxel in a sea of foreground.
        const double foreground = trial % 4 == 3 ? 0.99 : rng.uniform(0.3, 0.97);
        const std::vector<uint8_t> mask = randomMask(rng, n, foreground);
        const std::vector<float> got = euclideanDistanceMm(mask, n, s);
        const std::vector<double> want = bruteForce(mask, n, s);
        for (size_t v = 0; v < mask.size(); ++v) {
            // Two float roundings (the slice's squared distances, then the result) stand
            // between the transform and the double brute force: 2^-22 relative covers both.
            if (std::isinf(want[v])) {
                EXPECT_TRUE(std::isinf(got[v])) << "trial " << trial << " voxel " << v;
            } else {
                EXPECT_NEAR(got[v], want[v], want[v] * 0x1.0p-22)
                    << "trial " << trial << " voxel " << v << " dims " << n.x << "x" << n.y << "x"
                    << n.z;
            }
            if (!mask[v]) {
                EXPECT_EQ(got[v], 0.0f);
            }
        }
    }
}

TEST(NavigationDistanceField, MaskWithoutBackgroundIsInfinitelyFar) {
    const std::vector<uint8_t> mask(4 * 3 * 2, 1);
    for (float d : euclideanDistanceMm(mask, {4, 3, 2}, glm::dvec3(1.0))) {
        EXPECT_TRUE(std::isinf(d));
    }
}

TEST(NavigationDistanceField, SingleBackgroundVoxelGivesEuclideanDistanceInMm) {
    const glm::i64vec3 n(9, 7, 5);
    const glm::dvec3 s(0.5, 1.5, 3.0);
    std::vector<uint8_t> mask(size_t(n.x * n.y * n.z), 1);
    mask[size_t(4 + n.x * (3 + n.y * 2))] = 0;
    const std::vector<float> d = euclideanDistanceMm(mask, n, s);
    // Corner voxel (0, 0, 0): offsets (4, 3, 2) voxels, the same float rounding bound as above.
    const double want = std::sqrt(2.0 * 2.0 + 4.5 * 4.5 + 6.0 * 6.0);
    EXPECT_NEAR(d[0], want, want * 0x1.0p-22);
}

TEST(NavigationDistanceField, ResultDoesNotDependOnTheThreadCount) {
    SplitMix64 rng(7);
    const glm::i64vec3 n(70, 45, 38);
    const std::vector<uint8_t> mask = randomMask(rng, n, 0.995);
    std::vector<std::vector<float>> runs;
    for (int threads : test::kThreadCounts) {
        runs.push_back(test::withThreads(
            threads, [&] { return euclideanDistanceMm(mask, n, {0.7, 0.9, 1.6}); }));
    }
    for (size_t r = 1; r < runs.size(); ++r) {
        ASSERT_EQ(runs[r].size(), runs[0].size());
        EXPECT_EQ(std::memcmp(runs[r].data(), runs[0].data(), runs[0].size() * sizeof(float)), 0)
            << test::kThreadCounts[r] << " threads";
    }
}

TEST(NavigationDistanceField, RejectsMismatchedArguments) {
    const std::vector<uint8_t> mask(10, 1);
    EXPECT_THROW(euclideanDistanceMm(mask, {3, 3, 1}, glm::dvec3(1.0)), std::invalid_argument);
    EXPECT_THROW(euclideanDistanceMm(mask, {10, 1, 1}, {1.0, 0.0, 1.0}), std::invalid_argument);
    EXPECT_THROW(euclideanDistanceMm(mask, {10, 1, 0}, glm::dvec3(1.0)), std::invalid_argument);
    // Squared spacings that underflow to 0 or overflow: NaN parabola intersections once ran the
    // lower envelope's stack below its start.
    EXPECT_THROW(euclideanDistanceMm(mask, {10, 1, 1}, {1e-170, 1.0, 1.0}), std::invalid_argument);
    EXPECT_THROW(euclideanDistanceMm(mask, {10, 1, 1}, {1e160, 1.0, 1.0}), std::invalid_argument);
}

TEST(NavigationDistanceField, SamplesTrilinearlyAndIsZeroOutsideTheGrid) {
    // A 1-D ramp along x: background at i = 0, so voxel i holds 2 i mm (spacing 2 mm).
    const glm::i64vec3 n(6, 3, 3);
    std::vector<uint8_t> mask(size_t(n.x * n.y * n.z), 1);
    for (int64_t k = 0; k < n.z; ++k)
        for (int64_t j = 0; j < n.y; ++j) mask[size_t(n.x * (j + n.y * k))] = 0;
    const DistanceField f =
        makeDistanceField(mask, n, GridPlacement{{10.0, 0.0, 0.0}, {2.0, 1.0, 1.0}});
    // Between voxels 2 (4 mm) and 3 (6 mm), a quarter of the way: 4.5 mm; exact in double.
    EXPECT_DOUBLE_EQ(f.sample({10.0 + 2.0 * 2.25, 1.0, 1.0}), 4.5);
    EXPECT_DOUBLE_EQ(f.gradient({10.0 + 2.0 * 2.5, 1.0, 1.0}).x, 1.0);
    EXPECT_EQ(f.sample({10.0 - 1.01 * 1.0, 1.0, 1.0}), 0.0);  // beyond the half voxel
    glm::i64vec3 v;
    EXPECT_TRUE(f.nearestVoxel({10.0 + 2.0 * 4.4, 0.2, 1.6}, v));
    EXPECT_EQ(v, glm::i64vec3(4, 0, 2));
    EXPECT_FALSE(f.nearestVoxel({10.0, 3.0, 1.0}, v));
}

}  // namespace
}  // namespace leapscope
