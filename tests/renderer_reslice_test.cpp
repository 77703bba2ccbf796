// Slices (renderer/reslice.h): voxel values themselves where a slice passes through voxel
// centres, trilinear elsewhere against an independent reference, and the radiological
// orientation rule.
#include "renderer/reslice.h"
#include "tests/test_util.h"

#include <glm/geometric.hpp>
#include <gtest/gtest.h>

#include <cmath>
#include <limits>

namespace leapscope {
namespace {

const glm::dmat3 kAboutZ(glm::dvec3(0, 1, 0), glm::dvec3(-1, 0, 0), glm::dvec3(0, 0, 1));

Volume randomVolume(VoxelType type, const glm::dmat3& direction, uint64_t seed) {
    Volume v(type, {9, 7, 5}, {0.5, 0.5, 2.0}, {3.0, -4.0, 10.0}, direction);
    test::Rng rng(seed);
    for (int64_t k = 0; k < 5; ++k)
        for (int64_t j = 0; j < 7; ++j)
            for (int64_t i = 0; i < 9; ++i) v.setValue(i, j, k, rng.uniform(0.0, 250.0));
    return v;
}

// Where pixel (x, y) of a w x h slice lies, as reslice.h defines it.
glm::dvec3 pixelWorld(const SlicePlane& p, int w, int h, int x, int y) {
    return p.center + double(x - w / 2) * p.pixelMm.x * p.right +
           double(y - h / 2) * p.pixelMm.y * p.down;
}

// Every pixel inside the volume lies on a voxel centre and holds that voxel's value exactly;
// pixels outside are NaN.
void expectVoxelValues(const Volume& v, const SlicePlane& p, int w, int h) {
    const std::vector<float> s = reslice(v, p, w, h);
    int inside = 0;
    for (int y = 0; y < h; ++y) {
        for (int x = 0; x < w; ++x) {
            const glm::dvec3 world = pixelWorld(p, w, h, x, y);
            const glm::dvec3 ijk = glm::round(v.placement().worldToIndex(world));
            const float got = s[size_t(y * w + x)];
            bool in = true;
            for (int a = 0; a < 3; ++a) in &= ijk[a] >= 0 && ijk[a] < double(v.dims()[a]);
            if (!in) {
                EXPECT_TRUE(std::isnan(got)) << x << ", " << y;
                continue;
            }
            ++inside;
            EXPECT_EQ(got, float(v.value(int64_t(ijk.x), int64_t(ijk.y), int64_t(ijk.z))))
                << x << ", " << y;
        }
    }
    EXPECT_GT(inside, 20);
}

TEST(Reslice, AxisAlignedSlicesThroughVoxelCentresAreTheVoxels) {
    for (VoxelType t : {VoxelType::U8, VoxelType::U16, VoxelType::I16, VoxelType::F32}) {
        for (const glm::dmat3& d : {glm::dmat3(1.0), kAboutZ}) {
            SCOPED_TRACE(voxelTypeName(t));
            const Volume v = randomVolume(t, d, 7);
            const glm::dvec3 c = v.placement().indexToWorld({4, 3, 2});
            SlicePlane axial = standardPlane(SliceOrientation::Axial, c, 0.5);
            expectVoxelValues(v, axial, 13, 11);
            SlicePlane coronal = standardPlane(SliceOrientation::Coronal, c, 0.5);
            coronal.pixelMm = {0.5, 2.0};
            expectVoxelValues(v, coronal, 12, 6);
            SlicePlane sagittal = standardPlane(SliceOrientation::Sagittal, c, 0.5);
            sagittal.pixelMm = {0.5, 2.0};
            expectVoxelValues(v, sagittal, 10, 7);
        }
    }
}

// An independent trilinear reference: Volume::value() and the border policy written out.
double reference(const Volume& v, glm::dvec3 p) {
    const glm::dvec3 u = v.placement().worldToIndex(p);
    glm::dvec3 c;
    for (int a = 0; a < 3; ++a) {
        if (u[a] < -0.5 || u[a] > double(v.dims()[a]) - 0.5) {
            return std::numeric_limits<double>::quiet_NaN();
        }
        c[a] = std::clamp(u[a], 0.0, double(v.dims()[a] - 1));
    }
    const glm::i64vec3 lo(glm::floor(c));
    double sum = 0.0;
    for (int corner = 0; corner < 8; ++corner) {
        double w = 1.0;
        glm::i64vec3 q;
        for (int a = 0; a < 3; ++a) {
            const bool up = corner >> a & 1;
            q[a] = std::min<int64_t>(lo[a] + up, v.dims()[a] - 1);
            w *= up ? c[a] - double(lo[a]) : 1.0 - (c[a] - double(lo[a]));
        }
        sum += w * v.value(q.x, q.y, q.z);
    }
    return sum;
}

TEST(Reslice, ObliqueSlicesAreTrilinear) {
    const Volume v = randomVolume(VoxelType::F32, kAboutZ, 11);
    const glm::dvec3 c = v.placement().indexToWorld({4.3, 2.7, 1.6});
    const SlicePlane p =
        standardPlane(SliceOrientation::Oblique, c, 0.37, {0.3, -0.5, 0.8}, {0.1, 0.0, 1.0});
    EXPECT_NEAR(glm::dot(p.right, p.down), 0.0, 1e-12);
    const int w = 17, h = 15;
    const std::vector<float> s = reslice(v, p, w, h);
    int inside = 0;
    for (int y = 0; y < h; ++y) {
        for (int x = 0; x < w; ++x) {
            const glm::dvec3 world = pixelWorld(p, w, h, x, y);
            const double want = reference(v, world);
            const float got = s[size_t(y * w + x)];
            if (std::isnan(want)) {
                EXPECT_TRUE(std::isnan(got));
                continue;
            }
            ++inside;
            // Both in double; the slice is stored as float (values up to 250: 2e-5 apart).
            EXPECT_NEAR(got, want, 1e-4) << x << ", " << y;
        }
    }
    EXPECT_GT(inside, 50);
}

// A marker in the voxel at the patient's right, anterior, superior corner (LPS: smallest x,
// smallest y, largest z) shows at the top left of the axial and coronal images (right on the
// left, as radiologists read) and of the sagittal image (anterior on the left, head at the top).
TEST(Reslice, FollowsTheRadiologicalOrientation) {
    Volume v(VoxelType::U8, {6, 6, 6}, glm::dvec3(1.0), glm::dvec3(0.0));
    v.setValue(0, 0, 5, 200.0);
    struct Case {
        SliceOrientation o;
        glm::dvec3 through;  // the plane passes through the marker
    };
    for (const Case& k :
         {Case{SliceOrientation::Axial, {2, 2, 5}}, Case{SliceOrientation::Coronal, {2, 0, 3}},
          Case{SliceOrientation::Sagittal, {0, 2, 3}}}) {
        SCOPED_TRACE(sliceOrientationName(k.o));
        const int w = 5, h = 5;
        const std::vector<float> s = reslice(v, standardPlane(k.o, k.through, 1.0), w, h);
        int markerX = -1, markerY = -1;
        for (int y = 0; y < h; ++y)
            for (int x = 0; x < w; ++x)
                if (s[size_t(y * w + x)] == 200.0f) markerX = x, markerY = y;
        EXPECT_EQ(markerX, 0);
        EXPECT_EQ(markerY, 0);
    }
}

// slicePointMm() puts each pixel's centre where reslice() samples it; sliceImagePosition()
// inverts it and measures the distance off the plane.
TEST(Reslice, ImagePositionsMapToTheSamplesAndBack) {
    const SlicePlane p =
        standardPlane(SliceOrientation::Oblique, {3.0, -4.0, 10.0}, 0.37, {0.3, -0.5, 0.8});
    for (const auto& [w, h] : {std::pair{17, 15}, std::pair{16, 10}}) {
        for (int y = 0; y < h; y += 3) {
            for (int x = 0; x < w; x += 4) {
                const glm::dvec3 c = slicePointMm(p, w, h, {x + 0.5, y + 0.5});
                EXPECT_NEAR(glm::length(c - pixelWorld(p, w, h, x, y)), 0.0, 1e-12);
                double off = 1.0;
                const glm::dvec2 back = sliceImagePosition(p, w, h, c + 2.5 * p.normal(), &off);
                EXPECT_NEAR(back.x, x + 0.5, 1e-9);
                EXPECT_NEAR(back.y, y + 0.5, 1e-9);
                EXPECT_NEAR(off, 2.5, 1e-12);
            }
        }
    }
}

TEST(Reslice, WindowsMapHuToGreyAndRefuseBadNames) {
    const WindowLevel soft = windowPreset("soft-tissue");
    EXPECT_EQ(soft.width, 400.0);
    EXPECT_EQ(soft.level, 40.0);
    EXPECT_EQ(windowPreset("lung").level, -200.0);
    EXPECT_EQ(windowPreset("bone").width, 2000.0);
    EXPECT_THROW(windowPreset("brain"), std::invalid_argument);
    EXPECT_EQ(parseSliceOrientation("coronal"), SliceOrientation::Coronal);
    EXPECT_THROW(parseSliceOrientation("transverse"), std::invalid_argument);
    const Image g =
        windowed({-160.0f, 40.0f, 240.0f, std::numeric_limits<float>::quiet_NaN()}, 2, 2, soft);
    EXPECT_EQ(g.at(0, 0), glm::vec4(0, 0, 0, 1));
    EXPECT_EQ(g.at(1, 0), glm::vec4(0.5f, 0.5f, 0.5f, 1));
    EXPECT_EQ(g.at(0, 1), glm::vec4(1, 1, 1, 1));
    EXPECT_EQ(g.at(1, 1), glm::vec4(0));  // outside the volume: transparent
}

}  // namespace
}  // namespace leapscope
