#include "renderer/camera.h"
#include "renderer/volume.h"
#include "tests/test_util.h"

#include <glm/geometric.hpp>
#include <gtest/gtest.h>

#include <cmath>
#include <limits>

namespace leapscope {
namespace {

TEST(Volume, IndexesPast32BitsWithoutOverflow) {
    // The same arithmetic Volume::index uses, on a 2^33-voxel grid (not allocated here).
    const glm::i64vec3 dims{2048, 2048, 2048};
    EXPECT_EQ(Volume::linearIndex(dims, 2047, 2047, 2047), int64_t(8589934591));
    EXPECT_EQ(Volume::linearIndex(dims, 0, 0, 1024), int64_t(1) << 32);
    Volume v(VoxelType::U8, {4, 4, 4});
    EXPECT_EQ(v.index(3, 3, 3), 63);
    EXPECT_EQ(v.index(1, 2, 3), Volume::linearIndex({4, 4, 4}, 1, 2, 3));
}

TEST(Volume, RejectsBadSizesAndSpacing) {
    EXPECT_THROW(Volume(VoxelType::U8, {0, 1, 1}), std::invalid_argument);
    EXPECT_THROW(Volume(VoxelType::U8, {1, 1, 1}, {0.0, 1.0, 1.0}), std::invalid_argument);
    EXPECT_THROW(Volume(VoxelType::U8, {1, 1, 1}, {std::nan(""), 1.0, 1.0}), std::invalid_argument);
    // Positive and finite, but squared distances in mm underflow or overflow a double.
    EXPECT_THROW(Volume(VoxelType::U8, {1, 1, 1}, {1e-170, 1.0, 1.0}), std::invalid_argument);
    EXPECT_THROW(Volume(VoxelType::U8, {1, 1, 1}, {1.0, 1.0, 1e160}), std::invalid_argument);
    EXPECT_NO_THROW(Volume(VoxelType::U8, {1, 1, 1}, {kMinSpacingMm, 1.0, kMaxSpacingMm}));
    const int64_t big = int64_t(1) << 22;
    EXPECT_THROW(Volume(VoxelType::F32, {big, big, big}), std::invalid_argument);  // overflow
    // An axis past 2^24 voxels cannot be addressed by float sample positions.
    EXPECT_THROW(Volume(VoxelType::U8, {kMaxAxisVoxels + 1, 1, 1}), std::invalid_argument);
}

TEST(Volume, SanitizesNonFiniteFloatVoxels) {
    Volume v(VoxelType::F32, {4, 1, 1});
    float* d = v.data<float>();
    d[0] = std::numeric_limits<float>::quiet_NaN();
    d[1] = std::numeric_limits<float>::infinity();
    d[2] = -std::numeric_limits<float>::infinity();
    d[3] = 2.5f;
    EXPECT_EQ(v.sanitize(), 3);
    EXPECT_EQ(d[0], -kMaxVoxelMagnitude);
    EXPECT_EQ(d[1], kMaxVoxelMagnitude);
    EXPECT_EQ(d[2], -kMaxVoxelMagnitude);
    EXPECT_EQ(d[3], 2.5f);
}

TEST(Volume, TypedAccessChecksTheVoxelType) {
    Volume v(VoxelType::I16, {2, 2, 2});
    EXPECT_NO_THROW(v.data<int16_t>());
    EXPECT_THROW(v.data<float>(), std::logic_error);
    v.setValue(1, 1, 1, -40000.0);  // clamps to the type's range
    EXPECT_EQ(v.value(1, 1, 1), -32768.0);
}

}  // namespace
TEST(VolumeDirection, AcceptsRotationsAndRefusesReflectionsAndShears) {
    // Cosines with six decimals, as DICOM holds them: accepted and made exactly orthonormal.
    const glm::dmat3 six(glm::dvec3(0.866025, 0.5, 0.0), glm::dvec3(-0.5, 0.866025, 0.0),
                         glm::dvec3(0.0, 0.0, 1.0));
    const glm::dmat3 r = checkedRotation(six);
    EXPECT_NEAR(glm::dot(r[0], r[1]), 0.0, 1e-15);
    EXPECT_NEAR(glm::length(r[2]), 1.0, 1e-15);
    EXPECT_EQ(checkedRotation(r), r);  // idempotent: a saved direction reads back to the bit
    const glm::dmat3 mirror(glm::dvec3(-1, 0, 0), glm::dvec3(0, 1, 0), glm::dvec3(0, 0, 1));
    EXPECT_THROW(checkedRotation(mirror), std::invalid_argument);
    const glm::dmat3 shear(glm::dvec3(1, 0, 0), glm::dvec3(0.1, 1, 0), glm::dvec3(0, 0, 1));
    EXPECT_THROW(checkedRotation(shear), std::invalid_argument);
    glm::dmat3 nan(1.0);
    nan[1][2] = std::numeric_limits<double>::quiet_NaN();
    EXPECT_THROW(Volume(VoxelType::U8, {2, 2, 2}, glm::dvec3(1.0), glm::dvec3(0.0), nan),
                 std::invalid_argument);
}

TEST(VolumeDirection, PlacesVoxelsAndBoundsInTheWorld) {
    // 90 degrees about z: i runs along world +y, j along world -x.
    const glm::dmat3 rz(glm::dvec3(0, 1, 0), glm::dvec3(-1, 0, 0), glm::dvec3(0, 0, 1));
    const Volume v(VoxelType::U8, {4, 3, 2}, {1.0, 2.0, 3.0}, {10.0, 20.0, 30.0}, rz);
    EXPECT_EQ(v.placement().indexToWorld({1, 1, 1}), glm::dvec3(8.0, 21.0, 33.0));
    EXPECT_EQ(v.placement().worldToIndex({8.0, 21.0, 33.0}), glm::dvec3(1.0, 1.0, 1.0));
    // The world box of the index box [-1/2, n - 1/2]: x from j, y from i.
    EXPECT_EQ(v.boundsMinMm(), glm::dvec3(10.0 - 5.0, 20.0 - 0.5, 30.0 - 1.5));
    EXPECT_EQ(v.boundsMaxMm(), glm::dvec3(10.0 + 1.0, 20.0 + 3.5, 30.0 + 4.5));
    // Random rotations: the two maps are inverse to rounding.
    test::Rng rng(5);
    for (int n = 0; n < 100; ++n) {
        const glm::dvec3 a =
            glm::normalize(glm::dvec3(rng.uniform(-1, 1), rng.uniform(-1, 1), 1.0));
        const glm::dvec3 b = glm::normalize(glm::cross(a, glm::dvec3(rng.uniform(-1, 1), 1, 0)));
        const GridPlacement g{{rng.uniform(-50, 50), 0, 3},
                              {0.7, 0.8, 2.5},
                              checkedRotation(glm::dmat3(a, b, glm::cross(a, b)))};
        const glm::dvec3 ijk(rng.uniform(0, 9), rng.uniform(0, 9), rng.uniform(0, 9));
        EXPECT_LT(glm::length(g.worldToIndex(g.indexToWorld(ijk)) - ijk), 1e-12);
    }
}

TEST(VolumeDirection, CameraInGridAxesIsTheIdentityForAxisAlignedGrids) {
    Camera c;
    c.eye = {0.1, 0.2, 0.3};
    c.lookAt = {1.0, -2.0, 5.0};
    c.up = {0.3, 1.0, 0.0};
    const Camera same =
        cameraInGridAxes(c, GridPlacement{{5, 6, 7}, {0.5, 0.5, 2}, glm::dmat3(1.0)});
    EXPECT_EQ(same.eye, c.eye);
    EXPECT_EQ(same.lookAt, c.lookAt);
    EXPECT_EQ(same.up, c.up);
    // A rotated grid: the eye's index position is the same either way.
    const glm::dmat3 rz(glm::dvec3(0, 1, 0), glm::dvec3(-1, 0, 0), glm::dvec3(0, 0, 1));
    const GridPlacement g{{10, 20, 30}, {1, 2, 3}, rz};
    const Camera turned = cameraInGridAxes(c, g);
    const GridPlacement aligned{g.origin, g.spacing, glm::dmat3(1.0)};
    EXPECT_LT(glm::length(aligned.worldToIndex(turned.eye) - g.worldToIndex(c.eye)), 1e-12);
}

}  // namespace leapscope
