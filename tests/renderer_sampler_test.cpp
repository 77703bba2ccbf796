#include "renderer/sampler.h"
#include "tests/test_util.h"

#include <gtest/gtest.h>

#include <cmath>

namespace leapscope {
namespace {

Volume randomVolume(glm::i64vec3 dims, uint64_t seed) {
    Volume v(VoxelType::F32, dims);
    test::Rng rng(seed);
    for (int64_t k = 0; k < dims.z; ++k)
        for (int64_t j = 0; j < dims.y; ++j)
            for (int64_t i = 0; i < dims.x; ++i) v.setValue(i, j, k, rng.uniform(0, 100));
    return v;
}

TEST(Sampler, TrilinearReproducesVoxelsAndClampsToTheEdge) {
    const Volume v = randomVolume({5, 4, 3}, 1);
    const VolumeView<float> s(v);
    for (int k = 0; k < 3; ++k)
        for (int j = 0; j < 4; ++j)
            for (int i = 0; i < 5; ++i) {
                // Exact where the fraction is 0; on the upper border voxel the fraction is 1
                // and a + 1 * (b - a) may round by an ulp, so compare to 4 ulps there.
                const bool upper = i == 4 || j == 3 || k == 2;
                if (upper) EXPECT_FLOAT_EQ(s.sample(glm::vec3(i, j, k)), float(v.value(i, j, k)));
                else EXPECT_EQ(s.sample(glm::vec3(i, j, k)), float(v.value(i, j, k)));
            }
    // Outside [0, n-1] the border voxel repeats (the volume's outer half voxel).
    EXPECT_EQ(s.sample(glm::vec3(-0.5f, 0, 0)), float(v.value(0, 0, 0)));
    EXPECT_FLOAT_EQ(s.sample(glm::vec3(4.5f, 3.4f, 2.5f)), float(v.value(4, 3, 2)));
}

TEST(Sampler, LinearFieldIsInterpolatedExactlyEnough) {
    // Trilinear interpolation reproduces a linear function (up to float rounding).
    Volume v(VoxelType::F32, {6, 6, 6});
    for (int k = 0; k < 6; ++k)
        for (int j = 0; j < 6; ++j)
            for (int i = 0; i < 6; ++i) v.setValue(i, j, k, 2.0 * i - 3.0 * j + 0.5 * k);
    const VolumeView<float> s(v);
    test::Rng rng(2);
    for (int t = 0; t < 1000; ++t) {
        const glm::vec3 p(rng.uniform(0, 5), rng.uniform(0, 5), rng.uniform(0, 5));
        EXPECT_NEAR(s.sample(p), 2.0 * p.x - 3.0 * p.y + 0.5 * p.z, 1e-4);
    }
}

TEST(Sampler, FastCentralDifferenceAgreesWithSixFullSamples) {
    // The shared-weight gradient and the plain one differ only by float rounding: a few ulps
    // of the values (<= 100 here, ulp 7.6e-6), so 1e-4 is a generous bound.
    const Volume v = randomVolume({9, 8, 7}, 3);
    const VolumeView<float> s(v);
    test::Rng rng(4);
    const glm::vec3 ex(1, 0, 0), ey(0, 1, 0), ez(0, 0, 1);
    for (int t = 0; t < 20000; ++t) {
        const glm::vec3 p(rng.uniform(-0.5, 8.5), rng.uniform(-0.5, 7.5), rng.uniform(-0.5, 6.5));
        const glm::vec3 g = s.centralDifference(p);
        EXPECT_NEAR(g.x, s.sample(p + ex) - s.sample(p - ex), 1e-4) << p.x << " " << p.y << " " << p.z;
        EXPECT_NEAR(g.y, s.sample(p + ey) - s.sample(p - ey), 1e-4);
        EXPECT_NEAR(g.z, s.sample(p + ez) - s.sample(p - ez), 1e-4);
    }
}

TEST(Sampler, CellOfIsMonotonic) {
    // The leap guarantee needs: a <= b implies cellOf(a) <= cellOf(b), clamps included.
    const Volume v(VoxelType::U8, {7, 1, 2});
    const VolumeView<uint8_t> s(v);
    for (int a = 0; a < 3; ++a) {
        int last = -1;
        for (float x = -3.0f; x < 10.0f; x += 0.01f) {
            const int c = s.cellOf(a, x);
            EXPECT_GE(c, last);
            last = c;
        }
        EXPECT_LE(last, std::max<int>(0, int(v.dims()[a]) - 2));
    }
}

}  // namespace
}  // namespace leapscope
