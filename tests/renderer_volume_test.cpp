#include "renderer/volume.h"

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
}  // namespace leapscope
