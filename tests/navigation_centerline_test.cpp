// Compiled only into binaries that link leapscope_navigation, which defines this macro.

#include "datasets/synthetic.h"
#include "navigation/centerline.h"
#include "navigation/lumen.h"
#include "renderer/util/file_error.h"

#include <glm/geometric.hpp>
#include <gtest/gtest.h>

#include <unistd.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <iostream>
#include <string>
#include <vector>

namespace leapscope {
namespace {

namespace fs = std::filesystem;

double distanceToSegment(const glm::dvec3& p, const glm::dvec3& a, const glm::dvec3& b) {
    const glm::dvec3 ab = b - a;
    const double t = std::clamp(glm::dot(p - a, ab) / glm::dot(ab, ab), 0.0, 1.0);
    return glm::length(p - (a + t * ab));
}

// Air (-1000 HU) within radiusMm of a chain of segments (capsules, so the ends are round like
// the colon's), soft tissue (+40 HU) elsewhere.
Volume makeTube(glm::i64vec3 dims, glm::dvec3 spacing, const std::vector<glm::dvec3>& axis,
                double radiusMm) {
    Volume v(VoxelType::I16, dims, spacing);
    for (int64_t k = 0; k < dims.z; ++k)
        for (int64_t j = 0; j < dims.y; ++j)
            for (int64_t i = 0; i < dims.x; ++i) {
                const glm::dvec3 p = glm::dvec3(i, j, k) * spacing;
                double d = 1e30;
                for (size_t s = 1; s < axis.size(); ++s) {
                    d = std::min(d, distanceToSegment(p, axis[s - 1], axis[s]));
                }
                v.setValue(i, j, k, d < radiusMm ? kAirHu : kWallHu);
            }
    return v;
}

bool inLumen(const Volume& v, const glm::dvec3& p) {
    const glm::i64vec3 ijk(glm::round((p - v.origin()) / v.spacing()));
    return v.value(ijk.x, ijk.y, ijk.z) < -600.0;
}

TEST(NavigationCenterline, StraightTubeGivesItsAxis) {
    // Anisotropic voxels; a capsule of radius 7 mm from x = 12 to x = 48 mm.
    const glm::dvec3 spacing(1.0, 0.8, 1.2);
    const glm::dvec3 a(12.0, 12.0, 12.0), b(48.0, 12.0, 12.0);
    const Volume tube = makeTube({61, 31, 21}, spacing, {a, b}, 7.0);
    const std::vector<glm::dvec3> c = extractCenterline(tube);
    ASSERT_GE(c.size(), 2u);
    // The voxelised tube is symmetric about its axis only to within the voxel grid, and the
    // medial ridge of the distance field is found on voxel centres: half the largest spacing
    // (0.6 mm) bounds the offset of the smoothed line.
    for (const glm::dvec3& p : c) {
        EXPECT_LT(std::hypot(p.y - a.y, p.z - a.z), 0.6) << p.x << " " << p.y << " " << p.z;
        EXPECT_TRUE(inLumen(tube, p));
    }
    // The ends are the centres of the round caps, to the same half voxel plus the one-voxel
    // allowance of the cap test (1.2 mm).
    const double endA = std::min(glm::length(c.front() - a), glm::length(c.front() - b));
    const double endB = std::min(glm::length(c.back() - a), glm::length(c.back() - b));
    EXPECT_LT(endA, 1.8);
    EXPECT_LT(endB, 1.8);
    EXPECT_NEAR(polylineLengthMm(c), 36.0, 3.6);
    for (size_t i = 1; i < c.size(); ++i) {
        EXPECT_NEAR(glm::length(c[i] - c[i - 1]), 1.0, 0.05);  // resampled every ~1 mm
    }
}

TEST(NavigationCenterline, LShapedTubeTurnsItsCorner) {
    const glm::dvec3 a(10, 10, 12), corner(46, 10, 12), b(46, 46, 12);
    const Volume tube = makeTube({58, 58, 25}, glm::dvec3(1.0), {a, corner, b}, 6.0);
    const std::vector<glm::dvec3> c = extractCenterline(tube);
    // Away from the corner the axis is the medial ridge (half a voxel, as above, plus a
    // quarter voxel for the smoothing's reach into the bend).
    double nearestCorner = 1e30;
    for (const glm::dvec3& p : c) {
        const double d = std::min(distanceToSegment(p, a, corner), distanceToSegment(p, corner, b));
        if (glm::length(p - corner) > 12.0) {
            EXPECT_LT(d, 0.75) << p.x << " " << p.y << " " << p.z;
        }
        // At the cut corner (below): 3.65 mm from the corner on the bisector is 2.6 mm from
        // either arm.
        EXPECT_LT(d, 2.6) << p.x << " " << p.y << " " << p.z;
        EXPECT_TRUE(inLumen(tube, p));
        nearestCorner = std::min(nearestCorner, glm::length(p - corner));
    }
    // The corner is cut, by design: the joint's largest inscribed ball is centred 1.46 mm
    // inside it, on the bisector where the two outer walls (6 + t / sqrt 2) and the inner
    // corner (6 sqrt 2 - t) are equally far, and a Gaussian of sigma 3 mm moves a right-angle
    // apex a further sigma / sqrt(pi) = 1.69 mm. 3.15 mm plus half a voxel.
    EXPECT_LT(nearestCorner, 3.65);
    EXPECT_GT(nearestCorner, 1.0);
    EXPECT_NEAR(polylineLengthMm(c), 72.0, 6.0);
}

TEST(NavigationCenterline, SyntheticColonCenterlineFollowsTheTruth) {
    // 128 x 128 x 96 voxels of 2.8 mm: the default colon's extent at a quarter of its
    // resolution, a fraction of a second to generate and extract.
    for (uint64_t seed : {1, 2, 3}) {
        const SyntheticColon colon = generateColon({seed, {128, 128, 96}, glm::dvec3(2.8)});
        const auto t0 = std::chrono::steady_clock::now();
        const std::vector<glm::dvec3> c = extractCenterline(colon.volume);
        const double seconds =
            std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
        const PolylineDeviation toTruth = deviationFromPolyline(c, colon.truth.centerlineMm);
        const PolylineDeviation fromTruth = deviationFromPolyline(colon.truth.centerlineMm, c);
        std::cout << "[ figures  ] seed " << seed << ": extracted to truth mean " << toTruth.meanMm
                  << " mm, max " << toTruth.maxMm << " mm; truth to extracted mean "
                  << fromTruth.meanMm << " mm, max " << fromTruth.maxMm << " mm; " << seconds
                  << " s\n";
        // The haustral folds (up to 30% of the radius, in only some of the three sectors) move
        // the medial ridge off the generator's spline axis, and the path lives on a 2.8 mm
        // grid: measured means are 1.0 to 1.2 mm and maxima 3 to 5 mm over seeds 1 to 8. The
        // bounds, 0.6 and 2 voxels, leave a margin of about 15% on the worst seed.
        EXPECT_LT(toTruth.meanMm, 0.6 * 2.8) << "seed " << seed;
        EXPECT_LT(fromTruth.meanMm, 0.6 * 2.8) << "seed " << seed;
        EXPECT_LT(toTruth.maxMm, 2.0 * 2.8) << "seed " << seed;
        EXPECT_LT(fromTruth.maxMm, 2.0 * 2.8) << "seed " << seed;
        // The smoothed line still follows the voxel path's small wiggles: a few % longer.
        const double truthLength = polylineLengthMm(colon.truth.centerlineMm);
        EXPECT_NEAR(polylineLengthMm(c), truthLength, 0.05 * truthLength) << "seed " << seed;
        for (const glm::dvec3& p : c) ASSERT_TRUE(inLumen(colon.volume, p)) << "seed " << seed;
    }
}

TEST(NavigationCenterline, GivenSeedSelectsItsComponent) {
    // Two separate tubes; a seed in the smaller one picks it although the other is wider.
    Volume v = makeTube({50, 40, 20}, glm::dvec3(1.0), {{8, 10, 10}, {42, 10, 10}}, 6.0);
    const Volume other = makeTube({50, 40, 20}, glm::dvec3(1.0), {{8, 29, 10}, {42, 29, 10}}, 4.0);
    for (int64_t k = 0; k < 20; ++k)
        for (int64_t j = 0; j < 40; ++j)
            for (int64_t i = 0; i < 50; ++i)
                v.setValue(i, j, k, std::min(v.value(i, j, k), other.value(i, j, k)));
    CenterlineSettings s;
    s.lumen.seedMm = glm::dvec3(25, 29, 10);
    for (const glm::dvec3& p : extractCenterline(v, s)) EXPECT_NEAR(p.y, 29.0, 0.5);
    for (const glm::dvec3& p : extractCenterline(v)) EXPECT_NEAR(p.y, 10.0, 0.5);  // deepest
    s.lumen.seedMm = glm::dvec3(25, 20, 10);  // in the tissue between
    EXPECT_THROW(extractCenterline(v, s), std::invalid_argument);
}

TEST(NavigationLumen, AirAroundThePatientIsNotTheLumen) {
    // Air in a slab at the volume's low-z face (the room), deeper than the tube is wide.
    Volume v = makeTube({40, 40, 40}, glm::dvec3(1.0), {{8, 20, 28}, {32, 20, 28}}, 5.0);
    for (int64_t k = 0; k < 16; ++k)
        for (int64_t j = 0; j < 40; ++j)
            for (int64_t i = 0; i < 40; ++i) v.setValue(i, j, k, kAirHu);
    const Lumen lumen = segmentLumen(v);
    EXPECT_EQ(lumen.seedVoxel.z, 28);
    EXPECT_EQ(lumen.distance.at(20, 20, 8), 0.0f);  // the slab is not lumen
    EXPECT_GT(lumen.distance.at(20, 20, 28), 0.0f);
}

TEST(NavigationLumen, DownsamplingKeepsWorldCoordinates) {
    const Volume tube = makeTube({64, 32, 32}, glm::dvec3(0.5), {{6, 8, 8}, {26, 8, 8}}, 5.0);
    LumenSettings lumen;
    lumen.downsample = 2;
    EXPECT_EQ(workGridFactor(tube.dims(), lumen), 2);
    const Lumen l = segmentLumen(tube, lumen);
    EXPECT_EQ(l.distance.dims, glm::i64vec3(32, 16, 16));
    EXPECT_EQ(l.distance.grid.spacing, glm::dvec3(1.0));
    EXPECT_EQ(l.distance.grid.origin, glm::dvec3(0.25));  // the centre of the first 2x2x2 block
    CenterlineSettings s;
    s.lumen = lumen;
    // The axis at y = z = 8 mm lies between work voxel centres 7.25 and 8.25: half a work
    // voxel of offset is allowed.
    for (const glm::dvec3& p : extractCenterline(tube, s)) {
        EXPECT_LT(std::hypot(p.y - 8.0, p.z - 8.0), 0.75);
    }
    // The automatic factor keeps the work grid under the budget.
    LumenSettings automatic;
    automatic.maxWorkVoxels = 5000;
    EXPECT_EQ(workGridFactor({64, 32, 32}, automatic), 3);  // 21 x 10 x 10; factor 2 has 8192
    EXPECT_EQ(workGridFactor({512, 512, 361}, LumenSettings()), 2);
}

TEST(NavigationCenterline, ReportsProgressInOrderEndingWithOne) {
    const Volume tube = makeTube({40, 20, 20}, glm::dvec3(1.0), {{6, 10, 10}, {34, 10, 10}}, 5.0);
    std::vector<double> seen;
    extractCenterline(tube, {}, [&](double f) { seen.push_back(f); });
    ASSERT_FALSE(seen.empty());
    EXPECT_TRUE(std::is_sorted(seen.begin(), seen.end()));
    EXPECT_EQ(seen.back(), 1.0);
}

TEST(NavigationCenterline, RejectsAVolumeWithoutAir) {
    const Volume solid(VoxelType::I16, {10, 10, 10});
    EXPECT_THROW(extractCenterline(solid), std::invalid_argument);
    CenterlineSettings s;
    s.sampleSpacingMm = 0.0;
    EXPECT_THROW(extractCenterline(solid, s), std::invalid_argument);
}

// ---- JSON ------------------------------------------------------------------------------------

class NavigationCenterlineJson : public ::testing::Test {
  protected:
    void SetUp() override {
        dir_ = fs::temp_directory_path() /
               ("leapscope_nav_centerline_" + std::to_string(::getpid()) + "_" +
                ::testing::UnitTest::GetInstance()->current_test_info()->name());
        fs::create_directories(dir_);
    }
    void TearDown() override { fs::remove_all(dir_); }
    fs::path write(const std::string& text) {
        const fs::path p = dir_ / "centerline.json";
        std::ofstream(p) << text;
        return p;
    }
    // The message names the file and contains `what`.
    void expectRejected(const std::string& text, const std::string& what) {
        const fs::path p = write(text);
        try {
            readCenterlineJson(p);
            ADD_FAILURE() << "accepted: " << text;
        } catch (const FileError& e) {
            const std::string m = e.what();
            EXPECT_NE(m.find(p.string()), std::string::npos) << m;
            EXPECT_NE(m.find(what), std::string::npos) << m;
        }
    }
    fs::path dir_;
};

TEST_F(NavigationCenterlineJson, RoundTripIsExact) {
    const std::vector<glm::dvec3> points = {
        {0.1, 0.2, 0.3}, {1.0 / 3.0, -2e-300, 1e300}, {5, 6, 7}};
    const fs::path p = dir_ / "c.json";
    writeCenterlineJson(points, p);
    EXPECT_EQ(readCenterlineJson(p), points);
    // Atomic: no temporary file is left beside it.
    EXPECT_EQ(std::distance(fs::directory_iterator(dir_), fs::directory_iterator()), 1);
}

TEST_F(NavigationCenterlineJson, RejectsEveryMalformedFile) {
    expectRejected("{\"points_mm\": [[0,0,0], [1,1,1]", "not valid JSON");
    expectRejected("[]", "must be an object");
    expectRejected("{}", "missing key \"points_mm\"");
    expectRejected("{\"points_mm\": [[0,0,0], [1,1,1]], \"extra\": 1}", "unknown key \"extra\"");
    expectRejected("{\"points_mm\": 3}", "points_mm: must be an array");
    expectRejected("{\"points_mm\": [[0,0,0]]}", "at least 2 points");
    expectRejected("{\"points_mm\": [[0,0,0], [1,1]]}", "points_mm[1]: must be an array of 3");
    expectRejected("{\"points_mm\": [[0,0,0], [1,\"1\",1]]}", "points_mm[1][1]: must be a number");
    expectRejected("{\"points_mm\": [[0,0,0], [1,1,1e999]]}", "not valid JSON");
    expectRejected("{\"points_mm\": [[0,0,0], [1,1,null]]}", "points_mm[1][2]: must be a number");
    EXPECT_THROW(readCenterlineJson(dir_ / "missing.json"), FileError);
}

TEST_F(NavigationCenterlineJson, RefusesAKeyGivenTwice) {
    expectRejected("{\"points_mm\": [[0,0,0], [1,1,1]], \"points_mm\": [[0,0,0], [2,2,2]]}",
                   "key \"points_mm\" appears twice in one object");
}

TEST_F(NavigationCenterlineJson, RefusesToWriteWhatItCouldNotRead) {
    const fs::path p = dir_ / "c.json";
    EXPECT_THROW(writeCenterlineJson({{0, 0, 0}}, p), FileError);
    EXPECT_THROW(writeCenterlineJson({{0, 0, 0}, {std::nan(""), 0, 0}}, p), FileError);
    EXPECT_FALSE(fs::exists(p));
    EXPECT_THROW(writeCenterlineJson({{0, 0, 0}, {1, 1, 1}}, dir_ / "no" / "such" / "dir.json"),
                 FileError);
}

}  // namespace
}  // namespace leapscope
