// The headless commands as a user runs them: exit codes, messages, files written or not.
#include "app/commands.h"
#include "app/scene.h"

#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>
#include <sstream>

namespace leapscope {
namespace {

namespace fs = std::filesystem;

struct Result {
    int code;
    std::string out, err;
};

Result run(std::vector<std::string> args) {
    std::ostringstream out, err;
    const int code = runCommandLine(args, out, err);
    return {code, out.str(), err.str()};
}

class Commands : public ::testing::Test {
protected:
    void SetUp() override {
        dir_ = fs::path(::testing::TempDir()) /
               ("leapscope_cmd_" + std::string(::testing::UnitTest::GetInstance()->current_test_info()->name()));
        fs::remove_all(dir_);
        fs::create_directories(dir_);
    }
    fs::path write(const std::string& name, const std::string& text) {
        const fs::path p = dir_ / name;
        std::ofstream(p) << text;
        return p;
    }
    // A small, fast scene: a ball from the sphere generator.
    fs::path ballScene(const std::string& extra = "") {
        return write("ball.json", R"({
  "volume": {"generator": "sphere", "dims": [24, 24, 24], "radius": 7)" + extra + R"(},
  "transfer_function": {"points": [[0, 0, 0, 0, 0], [0.3, 0, 0, 0, 0], [1, 1, 0.8, 0.6, 0.9]]},
  "camera": {"eye": [11.5, 11.5, -20], "look_at": [11.5, 11.5, 11.5], "fov_deg": 50},
  "image": {"width": 48, "height": 40},
  "render": {"step_mm": 0.5, "shading": true}
})");
    }
    fs::path dir_;
};

TEST_F(Commands, HelpListsTheCommandsAndExitsZero) {
    const Result r = run({"--help"});
    EXPECT_EQ(r.code, kExitOk);
    for (const char* c : {"render", "verify", "make-colon"}) {
        EXPECT_NE(r.out.find(c), std::string::npos) << c;
    }
    EXPECT_EQ(run({"render", "--help"}).code, kExitOk);
}

TEST_F(Commands, UnknownCommandOrOptionIsBadUsage) {
    EXPECT_EQ(run({"fly-to-the-moon"}).code, kExitBadInput);
    const Result r = run({"render", "--out", (dir_ / "x.png").string(), "--leap", "fast"});
    EXPECT_EQ(r.code, kExitBadInput);
    EXPECT_NE(r.err.find("--leap"), std::string::npos) << r.err;
    EXPECT_FALSE(fs::exists(dir_ / "x.png"));
}

TEST_F(Commands, RenderWritesTheImageAndStatistics) {
    const fs::path scene = ballScene();
    const Result r = run({"render", "--scene", scene.string(), "--out", (dir_ / "ball.png").string(),
                       "--stats", (dir_ / "ball.json.out").string()});
    ASSERT_EQ(r.code, kExitOk) << r.err;
    EXPECT_GT(fs::file_size(dir_ / "ball.png"), 100u);
    std::ifstream stats(dir_ / "ball.json.out");
    const std::string text((std::istreambuf_iterator<char>(stats)), std::istreambuf_iterator<char>());
    EXPECT_NE(text.find("\"samples_interpolated\""), std::string::npos);
    EXPECT_NE(text.find("\"leap\": \"buffer\""), std::string::npos);
    // No temporary files left behind.
    int files = 0;
    for (const auto& e : fs::directory_iterator(dir_)) files += e.path().filename().string()[0] == '.';
    EXPECT_EQ(files, 0);
}

TEST_F(Commands, VerifyPassesWithZeroDifferingPixels) {
    const Result r = run({"verify", "--scene", ballScene().string(), "--diff", (dir_ / "diff.png").string()});
    EXPECT_EQ(r.code, kExitOk) << r.out << r.err;
    EXPECT_NE(r.out.find(" 0 of 1920 pixels differ"), std::string::npos) << r.out;
    EXPECT_TRUE(fs::exists(dir_ / "diff.png"));
    EXPECT_EQ(run({"verify", "--scene", ballScene().string(), "--mode", "oracle"}).code, kExitOk);
}

TEST_F(Commands, BadSceneFilesNameTheFileAndTheKey) {
    struct Case {
        std::string json, expect;
    };
    const std::vector<Case> cases = {
        {"{", "not valid JSON"},
        {R"({"volume": {"generator": "sphere"}, "transfer_function": {"preset": "colon"},
             "camera": {"eye": [0,0,-5], "look_at": [0,0,0]}, "colour": 1})", "colour: unknown key"},
        {R"({"volume": {"generator": "sphere"}, "transfer_function": {"preset": "colon"},
             "camera": {"eye": [0,0,"x"], "look_at": [0,0,0]}})", "camera.eye"},
        {R"({"volume": {"generator": "sphere"}, "transfer_function": {"preset": "colon"},
             "camera": {"eye": [0,0,-5], "look_at": [0,0,0], "fov_deg": 200}})", "camera.fov_deg"},
        {R"({"volume": {"generator": "sphere"}, "transfer_function": {"preset": "neon"},
             "camera": {"eye": [0,0,-5], "look_at": [0,0,0]}})", "transfer_function.preset"},
        {R"({"volume": {"generator": "sphere"}, "transfer_function": {"points": [[0, 0, 0, 0]]},
             "camera": {"eye": [0,0,-5], "look_at": [0,0,0]}})", "transfer_function.points[0]"},
        {R"({"volume": {"file": "missing.nrrd"}, "transfer_function": {"preset": "colon"},
             "camera": {"eye": [0,0,-5], "look_at": [0,0,0]}})", "missing.nrrd"},
        {R"({"volume": {"generator": "sphere"}, "transfer_function": {"preset": "colon"},
             "camera": {"eye": [0,0,0], "look_at": [0,0,0]}})", "camera"},
        {R"({"volume": {"generator": "sphere"}, "transfer_function": {"preset": "colon"},
             "camera": {"eye": [0,0,-5], "look_at": [0,0,0]}, "render": {"leap": "fast"}})", "render.leap"},
        {R"({"volume": {"generator": "sphere"}, "transfer_function": {"preset": "colon"},
             "camera": {"eye": [0,0,-5], "look_at": [0,0,0]}, "image": {"width": 0}})", "image.width"},
    };
    const fs::path out = dir_ / "never.png";
    for (size_t i = 0; i < cases.size(); ++i) {
        const fs::path scene = write("bad" + std::to_string(i) + ".json", cases[i].json);
        const Result r = run({"render", "--scene", scene.string(), "--out", out.string()});
        EXPECT_EQ(r.code, kExitBadInput) << cases[i].json;
        EXPECT_NE(r.err.find(scene.filename().string()), std::string::npos) << r.err;
        EXPECT_NE(r.err.find(cases[i].expect), std::string::npos) << r.err;
        EXPECT_FALSE(fs::exists(out));
    }
}

TEST_F(Commands, AFailedRenderLeavesAnExistingImageUntouched) {
    const fs::path out = write("keep.png", "precious");
    const fs::path scene = write("bad.json", R"({"volume": {"generator": "sphere"}})");
    EXPECT_EQ(run({"render", "--scene", scene.string(), "--out", out.string()}).code, kExitBadInput);
    std::ifstream in(out);
    std::string text;
    in >> text;
    EXPECT_EQ(text, "precious");
}

TEST_F(Commands, MakeColonWritesVolumeAndTruthThatLoadBack) {
    const fs::path vol = dir_ / "small.nrrd";
    const Result r = run({"make-colon", "--out", vol.string(), "--seed", "3", "--dims", "64", "64",
                       "48", "--spacing", "3", "3", "3"});
    ASSERT_EQ(r.code, kExitOk) << r.err;
    EXPECT_TRUE(fs::exists(dir_ / "small.truth.json"));
    // The written colon renders from a scene that names the file relative to itself.
    const fs::path scene = write("colon.json", R"({
  "volume": {"file": "small.nrrd"},
  "transfer_function": {"preset": "colon"},
  "camera": {"projection": "orthographic", "eye": [96, 96, -20], "look_at": [96, 96, 60], "height_mm": 200},
  "image": {"width": 32, "height": 32}
})");
    EXPECT_EQ(run({"verify", "--scene", scene.string()}).code, kExitOk);
    EXPECT_EQ(run({"make-colon", "--out", (dir_ / "x.txt").string()}).code, kExitBadInput);
    EXPECT_EQ(run({"make-colon", "--out", vol.string(), "--dims", "64", "64"}).code, kExitBadInput);
}

TEST(Scene, CameraOnCenterlineLooksAlongIt) {
    const std::vector<glm::dvec3> line = {{0, 0, 0}, {10, 0, 0}, {20, 0, 0}};
    const Camera c = cameraOnCenterline(line, 0.5, 5.0, 60.0);
    EXPECT_NEAR(c.eye.x, 10.0, 1e-12);
    EXPECT_NEAR(c.lookAt.x, 15.0, 1e-12);
    EXPECT_NO_THROW(CameraFrame(c, 4, 4));
}

}  // namespace
}  // namespace leapscope
