// The soak's meter and report (app/soak.h), and `bench --soak` on a small scene. The long soaks
// themselves are the CTests soak_bench and soak_window (tests/CMakeLists.txt); their figures are
// in the README. Nothing here times anything: the frame times are given.
#include "app/soak.h"
#include "app_test_util.h"
#include "test_util.h"

#include <gtest/gtest.h>
#include <nlohmann/json.hpp>

#include <cmath>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <limits>
#include <memory>

namespace leapscope {
namespace {

namespace fs = std::filesystem;
constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();

TEST(Soak, WindowIsAThousandFramesOrATenthOfAShorterRun) {
    EXPECT_EQ(soakWindow(10000), 1000);
    EXPECT_EQ(soakWindow(50000), 1000);
    EXPECT_EQ(soakWindow(1000), 100);
    EXPECT_EQ(soakWindow(5), 1);
}

// The resident memory is the process's: touching 64 MB more shows (at least 48 MB of it, as the
// allocator may already hold some free pages).
TEST(Soak, ResidentMemoryFollowsWhatIsTouched) {
    const double before = residentMb();
    ASSERT_TRUE(std::isfinite(before));
    ASSERT_GT(before, 0.0);
    const size_t bytes = size_t(64) << 20;
    std::unique_ptr<char[]> block(new char[bytes]);
    std::memset(block.get(), 1, bytes);
    EXPECT_GE(residentMb() - before, 48.0);
    EXPECT_EQ(block[bytes / 2], 1);
}

// Verification frames are left out of the percentiles; the first and the last window are
// compared, memory from the end of the first window on.
TEST(Soak, ReportComparesTheFirstAndLastWindowsWithoutVerificationFrames) {
    SoakReport r;
    r.frames = 20;
    r.window = 5;
    // First window 10 ms (and a verification frame that would be the slowest), middle 50 ms,
    // last window 10.5 ms.
    r.frameMs = {10, 10, 10, kNaN, 10, 50,   50,   50,   50,   50,
                 50, 50, 50, 50,   50, 10.5, 10.5, kNaN, 10.5, 10.5};
    r.memory = {{0, 100.0}, {5, 200.0}, {10, 201.0}, {20, 201.0}};
    EXPECT_DOUBLE_EQ(r.firstMs(0.5), 10.0);
    EXPECT_DOUBLE_EQ(r.firstMs(0.99), 10.0);
    EXPECT_DOUBLE_EQ(r.lastMs(0.5), 10.5);
    EXPECT_DOUBLE_EQ(r.secondMs(0.5), 50.0);
    EXPECT_DOUBLE_EQ(r.warmMb(), 200.0) << "the sample at the end of the first window";
    EXPECT_DOUBLE_EQ(r.endMb(), 201.0);
    EXPECT_DOUBLE_EQ(r.peakMb(), 201.0);
    EXPECT_NEAR(r.memoryGrowth(), 0.005, 1e-12);
    EXPECT_TRUE(r.memoryFlat());
    EXPECT_TRUE(r.timeSteady()) << "+5%";
    r.frameMs.back() = 12;  // the last window's p99 is now 12 ms: +20%
    EXPECT_FALSE(r.timeSteady());
    r.memory.back().residentMb = 203.0;  // +1.5%
    EXPECT_FALSE(r.memoryFlat());
}

TEST(Soak, MeterSamplesMemoryEveryHundredFramesAndAtTheEnd) {
    SoakMeter m(250);
    for (int i = 0; i < 250; ++i) m.frame(1.0, i % 100 != 99);
    // The meter adds up the counts it is given (no image is rendered here), and any count above
    // 0 makes the soak fail (exit 1 of bench and fly; a rendered soak:
    // BenchSoakReportsTimesMemoryAndVerification).
    m.verified(0);
    EXPECT_TRUE(m.report().exact());
    m.verified(3);
    const SoakReport& r = m.report();
    EXPECT_FALSE(r.exact()) << "3 differing pixels must fail the soak";
    ASSERT_EQ(r.memory.size(), 4u);  // before the first frame, after 100, 200 and 250
    EXPECT_EQ(r.memory[1].frame, 100);
    EXPECT_EQ(r.memory[3].frame, 250);
    EXPECT_EQ(r.window, 25);
    EXPECT_TRUE(std::isnan(r.frameMs[99]));
    EXPECT_EQ(r.verifiedFrames, 2);
    EXPECT_EQ(r.differingPixels, 3);
}

class SoakCommand : public ::testing::Test {
  protected:
    void SetUp() override {
        dir_ = fs::path(::testing::TempDir()) /
               ("leapscope_soak_" +
                std::string(::testing::UnitTest::GetInstance()->current_test_info()->name()));
        fs::remove_all(dir_);
        fs::create_directories(dir_);
        scene_ = dir_ / "ball.json";
        std::ofstream(scene_) << R"({
  "volume": {"generator": "sphere", "dims": [24, 24, 24], "radius": 7},
  "transfer_function": {"points": [[0, 0, 0, 0, 0], [0.3, 0, 0, 0, 0], [1, 1, 0.8, 0.6, 0.9]]},
  "camera": {"eye": [11.5, 11.5, -20], "look_at": [11.5, 11.5, 11.5], "fov_deg": 50},
  "image": {"width": 48, "height": 40},
  "render": {"step_mm": 0.5, "shading": true}
})";
    }
    fs::path dir_, scene_;
};

// 300 frames: every 100th verified (3, none differing), the report printed and written, the
// chart an image.
TEST_F(SoakCommand, BenchSoakReportsTimesMemoryAndVerification) {
    const fs::path json = dir_ / "soak.json", plot = dir_ / "soak.png";
    const test::Result r = test::run({"bench", "--scene", scene_.string(), "--soak", "300",
                                      "--json", json.string(), "--plot", plot.string()});
    ASSERT_EQ(r.code, kExitOk) << r.err;
    EXPECT_NE(r.out.find("soak (bench"), std::string::npos) << r.out;
    EXPECT_NE(r.out.find("first 30 frames"), std::string::npos) << r.out;
    EXPECT_NE(r.out.find("3 frames (every 100), 0 pixels differ"), std::string::npos) << r.out;
    EXPECT_NE(r.err.find("soak: frame 300 of 300"), std::string::npos) << "progress: " << r.err;
    std::ifstream in(json);
    const nlohmann::json j = nlohmann::json::parse(in);
    EXPECT_EQ(j["frames"], 300);
    EXPECT_EQ(j["frame_ms"].size(), 300u);
    EXPECT_TRUE(j["frame_ms"][99].is_null()) << "a verification frame is not timed";
    EXPECT_EQ(j["verification"]["frames"], 3);
    EXPECT_EQ(j["resident_samples"].size(), 4u);
    EXPECT_GT(fs::file_size(plot), 1000u);
}

TEST_F(SoakCommand, BenchSoakRefusesTheOptionsOfTheOtherBench) {
    for (const char* other : {"--frames", "--repeat"}) {
        const test::Result r =
            test::run({"bench", "--scene", scene_.string(), "--soak", "100", other, "2"});
        EXPECT_EQ(r.code, kExitBadInput) << other;
        EXPECT_NE(r.err.find("--soak"), std::string::npos) << r.err;
    }
    const test::Result tooShort = test::run({"bench", "--scene", scene_.string(), "--soak", "5"});
    EXPECT_EQ(tooShort.code, kExitBadInput);
}

TEST_F(SoakCommand, FlySoakNeedsBatchMode) {
    const test::Result r = test::run(
        {"fly", "--soak"}, [](const FlyOptions&, std::ostream&, std::ostream&) { return 0; });
    EXPECT_EQ(r.code, kExitBadInput);
    EXPECT_NE(r.err.find("--frames"), std::string::npos) << r.err;
}

}  // namespace
}  // namespace leapscope
