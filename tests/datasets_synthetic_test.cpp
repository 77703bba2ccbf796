// The small analytic scenes, the Marschner-Lobb signal and the PRNG. The colon is tested in
// datasets_colon_test.cpp.
#include "datasets/synthetic.h"

#include <gtest/gtest.h>

#include <cmath>
#include <numbers>
#include <stdexcept>

namespace leapscope {
namespace {

double sum(const Volume& v) {
    double s = 0.0;
    const glm::i64vec3 n = v.dims();
    for (int64_t k = 0; k < n.z; ++k)
        for (int64_t j = 0; j < n.y; ++j)
            for (int64_t i = 0; i < n.x; ++i) s += v.value(i, j, k);
    return s;
}

TEST(DatasetsSplitMix64, MatchesTheReferenceSequence) {
    // The first outputs of Vigna's splitmix64.c for seed 1234567.
    SplitMix64 rng(1234567);
    EXPECT_EQ(rng.next(), 6457827717110365317ull);
    EXPECT_EQ(rng.next(), 3203168211198807973ull);
    EXPECT_EQ(rng.next(), 9817491932198370423ull);
    EXPECT_EQ(rng.next(), 4593380528125082431ull);
    EXPECT_EQ(rng.next(), 16408922859458223821ull);
    for (int i = 0; i < 1000; ++i) {
        const double u = rng.uniform();
        ASSERT_GE(u, 0.0);
        ASSERT_LT(u, 1.0);
    }
}

TEST(DatasetsScenes, SingleVoxelIsOneInZeros) {
    const Volume v = makeSingleVoxel({7, 5, 3}, {6, 0, 2});
    EXPECT_EQ(v.type(), VoxelType::F32);
    EXPECT_EQ(v.spacing(), glm::dvec3(1.0));
    EXPECT_EQ(v.value(6, 0, 2), 1.0);
    EXPECT_EQ(sum(v), 1.0);
    const Volume u8 = makeSingleVoxel({4, 4, 4}, {1, 2, 3}, 255.0, VoxelType::U8);
    EXPECT_EQ(u8.value(1, 2, 3), 255.0);
    EXPECT_EQ(sum(u8), 255.0);
    EXPECT_THROW(makeSingleVoxel({4, 4, 4}, {4, 0, 0}), std::invalid_argument);
}

TEST(DatasetsScenes, ThinSheetIsOneVoxelThickOnEachAxis) {
    const glm::i64vec3 dims(6, 7, 8);
    for (int axis = 0; axis < 3; ++axis) {
        const Volume v = makeThinSheet(dims, axis, 3);
        for (int64_t k = 0; k < dims.z; ++k) {
            for (int64_t j = 0; j < dims.y; ++j) {
                for (int64_t i = 0; i < dims.x; ++i) {
                    const double expected = glm::i64vec3(i, j, k)[axis] == 3 ? 1.0 : 0.0;
                    ASSERT_EQ(v.value(i, j, k), expected)
                        << "axis " << axis << " at " << i << " " << j << " " << k;
                }
            }
        }
    }
    EXPECT_THROW(makeThinSheet(dims, 3, 0), std::invalid_argument);
    EXPECT_THROW(makeThinSheet(dims, 0, 6), std::invalid_argument);
}

TEST(DatasetsScenes, SphereIsSmoothAndHasTheBallsVolume) {
    const glm::dvec3 c(15.5, 16.0, 14.25);
    const double r = 9.0;
    const Volume v = makeSphere({32, 32, 30}, c, r);
    for (int64_t k = 0; k < 30; ++k) {
        for (int64_t j = 0; j < 32; ++j) {
            for (int64_t i = 0; i < 32; ++i) {
                const double d = std::hypot(i - c.x, j - c.y, k - c.z);
                const double x = v.value(i, j, k);
                if (d <= r - 0.5) {
                    ASSERT_EQ(x, 1.0) << "inside at distance " << d;
                }
                if (d >= r + 0.5) {
                    ASSERT_EQ(x, 0.0) << "outside at distance " << d;
                }
                ASSERT_GE(x, 0.0);
                ASSERT_LE(x, 1.0);
            }
        }
    }
    // A one-voxel blend centred on the surface keeps the ball's volume to about a percent.
    const double ball = 4.0 / 3.0 * std::numbers::pi * r * r * r;
    EXPECT_NEAR(sum(v), ball, 0.01 * ball);
}

TEST(DatasetsScenes, LinearRampFollowsItsGradient) {
    const glm::dvec3 g(0.5, -0.25, 2.0);
    const Volume v = makeLinearRamp({5, 6, 7}, g, 10.0);
    for (int64_t k = 0; k < 7; ++k)
        for (int64_t j = 0; j < 6; ++j)
            for (int64_t i = 0; i < 5; ++i)
                ASSERT_EQ(v.value(i, j, k), 10.0 + 0.5 * i - 0.25 * j + 2.0 * k);
    const Volume u8 = makeLinearRamp({300, 1, 1}, {1, 0, 0}, 0.0, VoxelType::U8);
    EXPECT_EQ(u8.value(200, 0, 0), 200.0);
    EXPECT_EQ(u8.value(299, 0, 0), 255.0);  // clamped to the type
}

TEST(DatasetsMarschnerLobb, MatchesKnownValues) {
    // rho(0, 0, z) = (1 - sin(pi z / 2) + 2 alpha) / (2 + 2 alpha), since rho_r(0) = cos(12 pi)
    // = 1.
    EXPECT_NEAR(marschnerLobb({0, 0, 0}), 0.6, 1e-15);
    EXPECT_NEAR(marschnerLobb({0, 0, 1}), 0.2, 1e-15);
    EXPECT_NEAR(marschnerLobb({0, 0, -1}), 1.0, 1e-15);
    // At r = 1, cos(pi / 2) = 0 and rho_r = 1 again.
    EXPECT_NEAR(marschnerLobb({1, 0, 0}), 0.6, 1e-15);
    // Reference values from an independent evaluation of the formula.
    EXPECT_NEAR(marschnerLobb({0.5, 0, 0}), 0.5046223450489282, 1e-14);
    EXPECT_NEAR(marschnerLobb({0.5, 0.25, 0.5}), 0.2662538013923224, 1e-14);

    const Volume v = makeMarschnerLobb();  // 41^3: voxel 20 is 0, voxel 30 is 0.5
    ASSERT_EQ(v.type(), VoxelType::F32);
    EXPECT_NEAR(v.value(20, 20, 20), 0.6, 1e-7);
    EXPECT_NEAR(v.value(20, 20, 40), 0.2, 1e-7);
    EXPECT_NEAR(v.value(20, 20, 0), 1.0, 1e-7);
    EXPECT_NEAR(v.value(30, 20, 20), 0.5046223450489282, 1e-7);
    EXPECT_NEAR(v.value(30, 25, 30), 0.2662538013923224, 1e-7);
}

TEST(DatasetsMarschnerLobb, SpansMinusOneToOneAndStaysInTheUnitRange) {
    MarschnerLobbParams p;
    p.dims = {17, 33, 9};
    const Volume v = makeMarschnerLobb(p);
    EXPECT_EQ(v.origin(), glm::dvec3(-1.0));
    EXPECT_EQ(v.spacing(), glm::dvec3(2.0 / 16, 2.0 / 32, 2.0 / 8));
    const glm::dvec3 last = v.origin() + glm::dvec3(v.dims() - int64_t(1)) * v.spacing();
    EXPECT_EQ(last, glm::dvec3(1.0));
    double lo, hi;
    v.valueRange(lo, hi);
    EXPECT_GE(lo, 0.0);
    EXPECT_LE(hi, 1.0);
    EXPECT_THROW(makeMarschnerLobb({{1, 5, 5}}), std::invalid_argument);
}

}  // namespace
}  // namespace leapscope
