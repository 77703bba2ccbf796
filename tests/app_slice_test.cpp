// `leapscope slice`: the voxels through voxel centres in the float output, the windowed image
// beside it, and bad options refused with exit 2.
#include "datasets/volume_io.h"
#include "tests/app_test_util.h"
#include "tests/test_util.h"

#include <OpenImageIO/imageio.h>
#include <gtest/gtest.h>

#include <cmath>
#include <filesystem>
#include <string>
#include <vector>

namespace leapscope {
namespace {

namespace fs = std::filesystem;
using test::Result;
using test::run;

bool contains(const std::string& s, const std::string& part) {
    return s.find(part) != std::string::npos;
}

std::vector<float> readFloats(const fs::path& file, int& w, int& h) {
    auto in = OIIO::ImageInput::open(file.string());
    if (!in) return {};
    w = in->spec().width;
    h = in->spec().height;
    std::vector<float> v(size_t(w) * size_t(h) * size_t(in->spec().nchannels));
    in->read_image(0, 0, 0, in->spec().nchannels, OIIO::TypeDesc::FLOAT, v.data());
    return v;
}

// A rotated i16 volume (90 degrees about z) whose voxel (i, j, k) holds 100 i + 10 j + k.
fs::path writeVolume(const fs::path& dir) {
    const glm::dmat3 aboutZ(glm::dvec3(0, 1, 0), glm::dvec3(-1, 0, 0), glm::dvec3(0, 0, 1));
    Volume v(VoxelType::I16, {6, 5, 4}, {0.5, 0.5, 2.0}, {10.0, 20.0, 30.0}, aboutZ);
    for (int k = 0; k < 4; ++k)
        for (int j = 0; j < 5; ++j)
            for (int i = 0; i < 6; ++i) v.setValue(i, j, k, 100 * i + 10 * j + k);
    const fs::path file = dir / "v.nrrd";
    saveVolume(v, file);
    return file;
}

TEST(AppSlice, AnAxialSliceThroughAVoxelCentreHoldsTheVoxels) {
    const fs::path dir = test::testDir(), file = writeVolume(dir);
    // Voxel (2, 3, 1) is at origin + R (1, 1.5, 2) = (10 - 1.5, 20 + 1, 32).
    const Result r = run({"slice", "--volume", file.string(), "--plane", "axial", "--at",
                          "8.5,21,32", "--spacing", "0.5", "--size", "5x5", "--out",
                          (dir / "a.png").string(), "--raw", (dir / "a.exr").string()});
    ASSERT_EQ(r.code, 0) << r.err;
    EXPECT_TRUE(contains(r.out, "wrote ")) << r.out;
    int w = 0, h = 0;
    const std::vector<float> hu = readFloats(dir / "a.exr", w, h);
    ASSERT_EQ(w, 5);
    ASSERT_EQ(h, 5);
    // Image right is world +x = the volume's -j axis, image down is world +y = its +i axis.
    for (int y = 0; y < 5; ++y) {
        for (int x = 0; x < 5; ++x) {
            const int i = 2 + (y - 2), j = 3 - (x - 2);
            const float got = hu[size_t(y * 5 + x)];
            if (i < 0 || i > 5 || j < 0 || j > 4) {
                EXPECT_TRUE(std::isnan(got)) << x << ", " << y;
            } else {
                EXPECT_EQ(got, float(100 * i + 10 * j + 1)) << x << ", " << y;
            }
        }
    }
    int gw = 0, gh = 0;
    EXPECT_EQ(readFloats(dir / "a.png", gw, gh).size(), 5u * 5u * 3u);
}

TEST(AppSlice, BadOptionsExitTwo) {
    const fs::path dir = test::testDir(), file = writeVolume(dir);
    const std::string out = (dir / "x.png").string();
    const std::vector<std::vector<std::string>> bad = {
        {"slice", "--volume", file.string(), "--plane", "transverse", "--out", out},
        {"slice", "--volume", file.string(), "--at", "1,2", "--out", out},
        {"slice", "--volume", file.string(), "--window", "brain", "--out", out},
        {"slice", "--volume", file.string(), "--window", "0,40", "--out", out},
        {"slice", "--volume", file.string(), "--size", "0x5", "--out", out},
        {"slice", "--volume", file.string()},
        {"slice", "--volume", file.string(), "--scene", "s.json", "--out", out},
        {"slice", "--volume", (dir / "missing.nrrd").string(), "--out", out},
    };
    for (const auto& args : bad) {
        const Result r = run(args);
        EXPECT_EQ(r.code, 2) << args[3] << ": " << r.err;
        EXPECT_FALSE(r.err.empty());
    }
    EXPECT_FALSE(fs::exists(out));
}

}  // namespace
}  // namespace leapscope
