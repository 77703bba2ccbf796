// The headless commands as a user runs them: exit codes, messages, files written or not.
#include "app/bench.h"
#include "app/command_line.h"
#include "app/commands.h"
#include "app/fly/fly_command.h"
#include "app/scene.h"
#include "datasets/fields.h"
#include "datasets/synthetic.h"
#include "datasets/volume_io.h"
#include "navigation/default_path.h"
#include "navigation/recorded_path.h"
#include "renderer/gradient_volume.h"
#include "renderer/raycaster.h"
#include "renderer/util/file_error.h"
#include "renderer/verify.h"
#include "tests/app_test_util.h"
#include "tests/test_util.h"

#include <OpenImageIO/imageio.h>
#include <gtest/gtest.h>
#include <nlohmann/json.hpp>
#include <tbb/task_arena.h>

#include <sys/stat.h>

#include <cmath>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <limits>
#include <map>
#include <sstream>
#include <vector>

namespace leapscope {
namespace {

namespace fs = std::filesystem;

using test::Result;
using test::run;

// The hidden files in a folder: the atomic saves' temporary files start with a dot.
int hiddenFiles(const fs::path& dir) {
    int n = 0;
    for (const auto& e : fs::directory_iterator(dir)) n += e.path().filename().string()[0] == '.';
    return n;
}

class Commands : public ::testing::Test {
  protected:
    void SetUp() override {
        dir_ = fs::path(::testing::TempDir()) /
               ("leapscope_cmd_" +
                std::string(::testing::UnitTest::GetInstance()->current_test_info()->name()));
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
  "volume": {"generator": "sphere", "dims": [24, 24, 24], "radius": 7)" +
                                      extra + R"(},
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
    const Result unknown = run({"fly-to-the-moon"});
    EXPECT_EQ(unknown.code, kExitBadInput);
    EXPECT_NE(unknown.err.find("unknown command 'fly-to-the-moon' (the commands: fly, render"),
              std::string::npos)
        << unknown.err;
    const Result r = run({"render", "--out", (dir_ / "x.png").string(), "--leap", "fast"});
    EXPECT_EQ(r.code, kExitBadInput);
    EXPECT_NE(r.err.find("--leap"), std::string::npos) << r.err;
    EXPECT_FALSE(fs::exists(dir_ / "x.png"));
}

TEST_F(Commands, OptionsWithoutACommandGoToTheWindow) {
    FlyOptions seen;
    int calls = 0;
    const FlyRunner window = [&](const FlyOptions& o, std::ostream&, std::ostream&) {
        seen = o;
        ++calls;
        return kExitOk;
    };
    const Result r = run({"--size", "64x48", "--no-adaptive"}, window);
    const Result bad = run({"--size", "64by48"}, window);
    EXPECT_EQ(r.code, kExitOk) << r.err;
    EXPECT_EQ(calls, 1);
    EXPECT_EQ(seen.width, 64);
    EXPECT_EQ(seen.height, 48);
    EXPECT_FALSE(seen.adaptive);
    EXPECT_EQ(bad.code, kExitBadInput);
    EXPECT_NE(bad.err.find("--size"), std::string::npos) << bad.err;
    EXPECT_NE(run({"--help"}).out.find("make-colon"), std::string::npos);  // still the overview
}

TEST_F(Commands, RenderWritesTheImageAndStatistics) {
    const fs::path scene = ballScene();
    const Result r =
        run({"render", "--scene", scene.string(), "--out", (dir_ / "ball.png").string(), "--stats",
             (dir_ / "ball.json.out").string()});
    ASSERT_EQ(r.code, kExitOk) << r.err;
    EXPECT_GT(fs::file_size(dir_ / "ball.png"), 100u);
    std::ifstream stats(dir_ / "ball.json.out");
    const std::string text((std::istreambuf_iterator<char>(stats)),
                           std::istreambuf_iterator<char>());
    EXPECT_NE(text.find("\"samples_interpolated\""), std::string::npos);
    EXPECT_NE(text.find("\"leap\": \"buffer\""), std::string::npos);
    EXPECT_EQ(hiddenFiles(dir_), 0) << "temporary files left behind";
}

// --depth writes the first-hit depth as a one-channel float image: the library's depths, +inf
// where a ray saw nothing (a field of view wide enough that the corners miss the volume).
TEST_F(Commands, RenderWritesTheFirstHitDepth) {
    std::string text = test::readFile(ballScene());
    text.replace(text.find("\"fov_deg\": 50"), 13, "\"fov_deg\": 100");
    const fs::path scene = write("wide.json", text), exr = dir_ / "depth.exr";
    const Result r = run({"render", "--scene", scene.string(), "--out",
                          (dir_ / "ball.png").string(), "--depth", exr.string()});
    ASSERT_EQ(r.code, kExitOk) << r.err;
    EXPECT_NE(r.out.find(exr.string()), std::string::npos) << r.out;
    auto in = OIIO::ImageInput::open(exr.string());
    ASSERT_TRUE(in);
    const OIIO::ImageSpec spec = in->spec();
    EXPECT_EQ(spec.width, 48);
    EXPECT_EQ(spec.height, 40);
    ASSERT_EQ(spec.nchannels, 1);
    std::vector<float> written(48 * 40);
    ASSERT_TRUE(in->read_image(0, 0, 0, 1, OIIO::TypeDesc::FLOAT, written.data()));

    const Scene s = loadScene(scene);
    Image img;
    DepthImage depth;
    render(s.volume, s.tf, s.camera, s.width, s.height, s.settings, img, &depth);
    EXPECT_EQ(written, depth.t);
    EXPECT_EQ(written[0], std::numeric_limits<float>::infinity()) << "a corner misses the volume";
    EXPECT_TRUE(std::isfinite(written[20 * 48 + 24])) << "the centre sees the ball";
    EXPECT_EQ(hiddenFiles(dir_), 0) << "temporary files left behind";
}

TEST_F(Commands, VerifyPassesWithZeroDifferingPixels) {
    const Result r =
        run({"verify", "--scene", ballScene().string(), "--diff", (dir_ / "diff.png").string()});
    EXPECT_EQ(r.code, kExitOk) << r.out << r.err;
    EXPECT_NE(r.out.find(" 0 of 1920 pixels differ"), std::string::npos) << r.out;
    EXPECT_TRUE(fs::exists(dir_ / "diff.png"));
    EXPECT_EQ(run({"verify", "--scene", ballScene().string(), "--mode", "oracle"}).code, kExitOk);
}

// The precomputed gradient filter, asked for by the scene file or by --gradient: the command
// builds the gradient volume after loading (and says so), renders what the library renders with
// it, and leaping stays exact.
TEST_F(Commands, ThePrecomputedGradientIsBuiltWhenTheSceneOrAnOptionAsksForIt) {
    std::string text = test::readFile(ballScene());
    text.replace(text.find("\"shading\": true"), 15,
                 "\"shading\": true, \"gradient\": \"precomputed\"");
    const fs::path scene = write("pre.json", text), png = dir_ / "pre.png";
    Result r = run({"render", "--scene", scene.string(), "--out", png.string()});
    ASSERT_EQ(r.code, kExitOk) << r.err;
    EXPECT_NE(r.err.find("computing the gradient volume (0 MB)"), std::string::npos) << r.err;
    Scene s = loadScene(scene);
    ASSERT_EQ(s.settings.gradient, GradientFilter::Precomputed);
    s.settings.gradientVolume = GradientVolume::build(s.volume);
    Image want;
    render(s.volume, s.tf, s.camera, s.width, s.height, s.settings, want);
    writeImage(want, dir_ / "want.png");  // as the command writes it
    auto pixels = [](const fs::path& file) {
        std::vector<uint8_t> p(48 * 40 * 3);
        auto in = OIIO::ImageInput::open(file.string());
        EXPECT_TRUE(in && in->spec().nchannels == 3);
        if (in) in->read_image(0, 0, 0, 3, OIIO::TypeDesc::UINT8, p.data());
        return p;
    };
    EXPECT_EQ(pixels(png), pixels(dir_ / "want.png"));

    r = run({"verify", "--scene", ballScene().string(), "--gradient", "precomputed"});
    EXPECT_EQ(r.code, kExitOk) << r.out << r.err;
    EXPECT_NE(r.out.find(" 0 of 1920 pixels differ"), std::string::npos) << r.out;
    EXPECT_NE(r.err.find("computing the gradient volume"), std::string::npos) << r.err;
    // Unshaded, no gradient at all.
    r = run({"verify", "--scene", ballScene().string(), "--gradient", "precomputed", "--shading",
             "off"});
    EXPECT_EQ(r.code, kExitOk) << r.out << r.err;
    EXPECT_EQ(r.err.find("computing the gradient volume"), std::string::npos) << r.err;
}

// B-spline sampling from the scene file or --sampling: the image is the library's with it,
// and leaping stays exact.
TEST_F(Commands, BSplineSamplingComesFromTheSceneFileOrTheOption) {
    std::string text = test::readFile(ballScene());
    text.replace(text.find("\"shading\": true"), 15,
                 "\"shading\": true, \"sampling\": \"bspline\"");
    const fs::path scene = write("cubic.json", text), png = dir_ / "cubic.png";
    ASSERT_EQ(run({"render", "--scene", scene.string(), "--out", png.string()}).code, kExitOk);
    Scene s = loadScene(scene);
    ASSERT_EQ(s.settings.sampling, SampleFilter::BSpline);
    Image want, trilinear;
    render(s.volume, s.tf, s.camera, s.width, s.height, s.settings, want);
    s.settings.sampling = SampleFilter::Trilinear;
    render(s.volume, s.tf, s.camera, s.width, s.height, s.settings, trilinear);
    EXPECT_FALSE(compareImages(want, trilinear).pass()) << "the filters should differ here";
    writeImage(want, dir_ / "want.png");  // as the command writes it
    EXPECT_EQ(test::readFile(png), test::readFile(dir_ / "want.png"));
    const Result r = run({"verify", "--scene", ballScene().string(), "--sampling", "bspline"});
    EXPECT_EQ(r.code, kExitOk) << r.out << r.err;
    EXPECT_NE(r.out.find(" 0 of 1920 pixels differ"), std::string::npos) << r.out;
    EXPECT_EQ(run({"verify", "--scene", ballScene().string(), "--sampling", "cubic"}).code,
              kExitBadInput);
}

// Every message is "FILE: WHERE: problem", WHERE the key path (none for the file as a whole).
TEST_F(Commands, BadSceneFilesNameTheFileAndTheKey) {
    struct Case {
        std::string json, expect;
    };
    const std::string volume = R"("volume": {"generator": "sphere"}, )";
    const std::string tf = R"("transfer_function": {"preset": "colon"}, )";
    const std::string camera = R"("camera": {"eye": [0,0,-5], "look_at": [0,0,0]})";
    const std::vector<Case> cases = {
        {"{", "not valid JSON: "},
        {"{" + volume + tf + camera + R"(, "colour": 1})",
         "unknown key \"colour\" (expected one of: volume, transfer_function, camera, image, "
         "render)"},
        {"{" + volume + camera + "}", "missing key \"transfer_function\""},
        {R"({"volume": {"seed": 1}, )" + tf + camera + "}",
         "volume: needs \"file\" or \"generator\""},
        {R"({"volume": {"generator": "sphere", "dims": [8, 8.5, 8]}, )" + tf + camera + "}",
         "volume.dims: must be 3 whole numbers from 1 to 65536"},
        {R"({"volume": {"generator": "colon", "seed": 4611686018427387905}, )" + tf + camera + "}",
         "volume.seed: must be in [0, 4611686018427387904], got 4611686018427387905"},
        {R"({"volume": {"file": "missing.nrrd"}, )" + tf + camera + "}", "volume.file: "},
        {"{" + volume + tf + R"("camera": {"eye": [0,0,"x"], "look_at": [0,0,0]}})",
         "camera.eye[2]: must be a number"},
        {"{" + volume + tf + R"("camera": {"eye": [0,0,-5], "look_at": [0,0,0], "fov_deg": 200}})",
         "camera.fov_deg: must be in [0.1, 179], got 200"},
        {"{" + volume + tf + R"("camera": {"eye": [0,0,-5], "look_at": [0,0,0], "height_mm": 20}})",
         "camera.height_mm: only for an orthographic camera"},
        {"{" + volume + tf +
             R"("camera": {"projection": "orthographic", "eye": [0,0,-5], "look_at": [0,0,0]}})",
         "camera: missing key \"height_mm\""},
        {"{" + volume + tf + R"("camera": {"eye": [0,0,0], "look_at": [0,0,0]}})", "camera: "},
        {"{" + volume + R"("transfer_function": {"preset": "neon"}, )" + camera + "}",
         "transfer_function.preset: "},
        {"{" + volume + R"("transfer_function": {"points": [[0, 0, 0, 0]]}, )" + camera + "}",
         "transfer_function.points[0]: must be [value, r, g, b, a]"},
        {"{" + volume + R"("transfer_function": {"points": [[0, 0, 0, 0, "a"]]}, )" + camera + "}",
         "transfer_function.points[0]: must be 5 numbers [value, r, g, b, a]"},
        {"{" + volume + tf + camera + R"(, "render": {"leap": "fast"}})", "render.leap: "},
        {"{" + volume + tf + camera + R"(, "render": {"sampling": "cubic"}})",
         "render.sampling: unknown sample filter 'cubic' (choose trilinear or bspline)"},
        {"{" + volume + tf + camera + R"(, "render": {"shading": 1}})",
         "render.shading: must be true or false"},
        {"{" + volume + tf + camera + R"(, "image": {"width": 0}})",
         "image.width: must be in [1, 16384], got 0"},
    };
    const fs::path out = dir_ / "never.png";
    for (size_t i = 0; i < cases.size(); ++i) {
        const fs::path scene = write("bad" + std::to_string(i) + ".json", cases[i].json);
        const Result r = run({"render", "--scene", scene.string(), "--out", out.string()});
        EXPECT_EQ(r.code, kExitBadInput) << cases[i].json;
        EXPECT_NE(r.err.find("leapscope: " + scene.string() + ": " + cases[i].expect),
                  std::string::npos)
            << r.err;
        EXPECT_FALSE(fs::exists(out));
    }
    // The volume's own message follows the key, naming the volume file.
    const Result missing =
        run({"render", "--scene", (dir_ / "bad6.json").string(), "--out", out.string()});
    EXPECT_NE(missing.err.find("volume.file: " + (dir_ / "missing.nrrd").string() + ": "),
              std::string::npos)
        << missing.err;
}

// loadScene throws the one reader's FileError, naming the scene file.
TEST_F(Commands, SceneErrorsAreFileErrors) {
    const fs::path scene = write("bad.json", R"({"volume": {"generator": "sphere"}})");
    try {
        loadScene(scene);
        FAIL() << "no error";
    } catch (const FileError& e) {
        EXPECT_EQ(e.file(), scene);
        EXPECT_EQ(e.problem(), "missing key \"transfer_function\"");
    }
}

TEST_F(Commands, AFailedRenderLeavesAnExistingImageUntouched) {
    const fs::path out = write("keep.png", "precious");
    const fs::path scene = write("bad.json", R"({"volume": {"generator": "sphere"}})");
    EXPECT_EQ(run({"render", "--scene", scene.string(), "--out", out.string()}).code,
              kExitBadInput);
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

TEST_F(Commands, BenchVersusGradientTimesBothFiltersAndChecksEach) {
    const fs::path json = dir_ / "versus.json";
    const Result r =
        run({"bench", "--scene", ballScene().string(), "--frames", "2", "--repeat", "1", "--modes",
             "none,buffer", "--versus-gradient", "central", "--json", json.string()});
    ASSERT_EQ(r.code, kExitOk) << r.err;
    EXPECT_NE(r.out.find("buffer/bspline"), std::string::npos) << r.out;
    EXPECT_NE(r.out.find("buffer/central: "), std::string::npos) << r.out;
    std::ifstream in(json);
    const nlohmann::json j = nlohmann::json::parse(in);
    EXPECT_EQ(j["gradient"], "bspline");  // the scene says nothing: the default
    for (const char* mode : {"none", "buffer"}) {
        const nlohmann::json& e = j["versus_gradient"]["central"][mode];
        EXPECT_EQ(e["diff_pixels_total"], 0) << "checked against plain casting with central";
        EXPECT_GT(e["time_vs_scene_gradient"].get<double>(), 0.0) << mode;
        EXPECT_EQ(e["frame_ms"].size(), 2u);
        EXPECT_EQ(j["modes"][mode]["frame_ms"].size(), 2u);
    }
    EXPECT_EQ(run({"bench", "--scene", ballScene().string(), "--versus-gradient", "sobel"}).code,
              kExitBadInput);
}

TEST_F(Commands, BenchVersusSamplingTimesBothSampleFiltersEachCheckedAgainstItsOwnPlainCast) {
    const fs::path json = dir_ / "sampling.json";
    const Result r =
        run({"bench", "--scene", ballScene().string(), "--frames", "2", "--repeat", "1", "--modes",
             "none,buffer,oracle", "--versus-sampling", "bspline", "--json", json.string()});
    ASSERT_EQ(r.code, kExitOk) << r.err;
    EXPECT_NE(r.out.find("buffer/trilinear sampling"), std::string::npos) << r.out;
    EXPECT_NE(r.out.find("buffer/bspline sampling: "), std::string::npos) << r.out;
    std::ifstream in(json);
    const nlohmann::json j = nlohmann::json::parse(in);
    EXPECT_EQ(j["sampling"], "trilinear");  // the default
    for (const char* mode : {"none", "buffer", "oracle"}) {
        const nlohmann::json& e = j.at("versus_sampling").at("bspline").at(mode);
        EXPECT_EQ(e.at("diff_pixels_total"), 0) << "checked against plain B-spline casting";
        EXPECT_GT(e.at("time_vs_scene_sampling").get<double>(), 0.0) << mode;
        EXPECT_EQ(e.at("frame_ms").size(), 2u);
    }
    // Each row rendered with its own filter: the cubic support reaches a voxel further (and
    // the ball's smoothed edge is softer), so the oracle's rays start earlier and take more.
    EXPECT_GT(j["versus_sampling"]["bspline"]["oracle"]["samples_per_ray"].get<double>(),
              j["modes"]["oracle"]["samples_per_ray"].get<double>());
    EXPECT_EQ(run({"bench", "--scene", ballScene().string(), "--versus-sampling", "nearest"}).code,
              kExitBadInput);
}

TEST_F(Commands, BenchVersusThreadsTimesFewerThreadsAndReportsTheSerialShare) {
    if (tbb::this_task_arena::max_concurrency() < 2) GTEST_SKIP() << "one hardware thread";
    const fs::path json = dir_ / "threads.json";
    const Result r = run({"bench", "--scene", ballScene().string(), "--frames", "2", "--repeat",
                          "1", "--threads", "2", "--versus-threads", "1", "--json", json.string()});
    ASSERT_EQ(r.code, kExitOk) << r.err;
    EXPECT_NE(r.out.find("buffer/1 thread"), std::string::npos) << r.out;
    EXPECT_NE(r.out.find("serial share"), std::string::npos) << r.out;
    EXPECT_NE(r.out.find("leaping memory: 6."), std::string::npos) << r.out;
    EXPECT_NE(r.out.find("peak resident memory"), std::string::npos) << r.out;
    std::ifstream in(json);
    const nlohmann::json j = nlohmann::json::parse(in);
    for (const char* mode : {"none", "buffer", "oracle"}) {
        const nlohmann::json& e = j.at("versus_threads").at("1").at(mode);
        EXPECT_EQ(e.at("diff_pixels_total"), 0) << "checked against plain casting on 1 thread";
        EXPECT_EQ(e.at("frame_ms").size(), 2u);
        EXPECT_GT(e.at("time_vs_all_threads").get<double>(), 0.0) << mode;
    }
    // 6 bytes per pixel (16-bit count, 32-bit detector count) and 8 per 8 x 8 block, at 48 x 40.
    EXPECT_EQ(j.at("leap_bytes"), 48 * 40 * 6 + 6 * 5 * 8);
    EXPECT_GT(j.at("peak_resident_mb").get<double>(), 1.0);
    // As many threads as the run, or more, is bad usage.
    EXPECT_EQ(
        run({"bench", "--scene", ballScene().string(), "--threads", "2", "--versus-threads", "2"})
            .code,
        kExitBadInput);
}

TEST(BenchResult, SerialShareSolvesAmdahlsLawForTheTwoThreadCounts) {
    // t(n) = t(1) (e + (1 - e) / n) with t(1) = 100 ms and e = 0.2: t(2) = 60, t(8) = 30. From
    // any two of them the serial share comes back as 0.2 (Karp and Flatt's form for 1 and n),
    // and the projection to 16 threads is 100 (0.2 + 0.8 / 16) = 25 ms.
    auto result = [](int few, double fewMs, int all, double allMs) {
        BenchResult r;
        r.threads = all;
        r.versusThreads = few;
        r.gradient = GradientFilter::BSpline;
        BenchModeResult m;
        m.mode = LeapMode::Buffer;
        m.gradient = GradientFilter::BSpline;
        m.threads = all;
        m.frameMs = {allMs, allMs};
        r.modes.push_back(m);
        m.threads = few;
        m.frameMs = {fewMs};
        r.modes.push_back(m);
        return r;
    };
    for (const BenchResult& r :
         {result(1, 100, 2, 60), result(1, 100, 8, 30), result(2, 60, 8, 30)}) {
        EXPECT_NEAR(r.serialShare(LeapMode::Buffer), 0.2, 1e-12)
            << r.versusThreads << " " << r.threads;
        EXPECT_NEAR(r.projectedMs(LeapMode::Buffer, 16), 25.0, 1e-9);
    }
    // Perfect scaling has no serial share; a mode or thread count that did not run has none.
    EXPECT_NEAR(result(1, 100, 2, 50).serialShare(LeapMode::Buffer), 0.0, 1e-12);
    EXPECT_TRUE(std::isnan(result(1, 100, 2, 50).serialShare(LeapMode::Oracle)));
    BenchResult alone = result(1, 100, 2, 50);
    alone.versusThreads = 0;
    EXPECT_TRUE(std::isnan(alone.serialShare(LeapMode::Buffer)));
}

TEST_F(Commands, BenchReportsEveryModeAndZeroDifferingPixels) {
    const fs::path json = dir_ / "bench.json", png = dir_ / "bench.png";
    const Result r = run({"bench", "--scene", ballScene().string(), "--frames", "3", "--repeat",
                          "2", "--json", json.string(), "--plot", png.string()});
    ASSERT_EQ(r.code, kExitOk) << r.err;
    EXPECT_NE(r.out.find("bit-identical"), std::string::npos) << r.out;
    EXPECT_NE(r.out.find("rendered 2 times per mode"), std::string::npos) << r.out;
    std::ifstream in(json);
    const std::string text((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
    for (const char* key :
         {"\"none\"", "\"buffer\"", "\"oracle\"", "\"oracle_saving_share\"",
          "\"diff_pixels_total\": 0", "\"threads\"", "\"machine\"", "\"repeat\": 2"}) {
        EXPECT_NE(text.find(key), std::string::npos) << key;
    }
    // Every view's time, per mode, and the leap buffer's search per view.
    const nlohmann::json j = nlohmann::json::parse(text);
    for (const char* mode : {"none", "buffer", "oracle"}) {
        EXPECT_EQ(j["modes"][mode]["frame_ms"].size(), 3u) << mode;
    }
    EXPECT_EQ(j["modes"]["buffer"]["leap_ms"].size(), 3u);
    std::ifstream image(png, std::ios::binary);
    char magic[4] = {};
    image.read(magic, 4);
    EXPECT_EQ(std::string(magic + 1, 3), "PNG");
    EXPECT_GT(fs::file_size(png), 1000u);
    EXPECT_EQ(run({"bench", "--scene", ballScene().string(), "--modes", "none,fast"}).code,
              kExitBadInput);
    EXPECT_EQ(run({"bench", "--scene", ballScene().string(), "--repeat", "0"}).code, kExitBadInput);
}

TEST_F(Commands, BenchPlaysARecordedPath) {
    RecordedPath path;
    Camera c;
    c.eye = {11.5, 11.5, -20};
    c.lookAt = {11.5, 11.5, 11.5};
    appendPose(path, poseFromCamera(0.0, c));
    c.eye = {11.5, 14.5, -18};
    appendPose(path, poseFromCamera(2.0, c));
    writeRecordedPath(path, dir_ / "p.json");
    const Result r = run({"bench", "--scene", ballScene().string(), "--path",
                          (dir_ / "p.json").string(), "--frames", "2", "--modes", "buffer"});
    EXPECT_EQ(r.code, kExitOk) << r.err;
    EXPECT_NE(r.out.find("recorded path"), std::string::npos) << r.out;
    write("bad.path.json", "{\"format\": \"leapscope-path\", \"version\": 9, \"poses\": []}");
    const Result bad = run(
        {"bench", "--scene", ballScene().string(), "--path", (dir_ / "bad.path.json").string()});
    EXPECT_EQ(bad.code, kExitBadInput);
    EXPECT_NE(bad.err.find("bad.path.json"), std::string::npos) << bad.err;
}

// Outputs that could not be written at the end fail at the start: before the scene is loaded
// or a frame rendered (no progress lines), naming the file, leaving every existing file alone.
TEST_F(Commands, UnwritableOutputsFailBeforeTheWork) {
    const fs::path keep = write("keep.json", "precious"), keepPng = write("keep.png", "precious");
    const std::string missing = (dir_ / "no-such-folder" / "out").string();
    const std::string scene = ballScene().string();
    struct Case {
        std::vector<std::string> args;
        std::string file, expect;
    };
    const Case cases[] = {
        {{"bench", "--scene", scene, "--json", keep.string(), "--plot", missing + ".png"},
         missing + ".png",
         "does not exist"},
        {{"bench", "--scene", scene, "--json", keep.string(), "--plot",
          (dir_ / "b.nosuchformat").string()},
         "b.nosuchformat",
         "no image writer"},
        {{"bench", "--scene", scene, "--json", dir_.string()}, dir_.string(), "it is a folder"},
        {{"tradeoff", "--scene", scene, "--csv", keep.string(), "--plot", missing + ".png"},
         missing + ".png",
         "does not exist"},
        {{"render", "--scene", scene, "--out", missing + ".png"},
         missing + ".png",
         "does not exist"},
        {{"render", "--scene", scene, "--out", (dir_ / "r.png").string(), "--stats",
          missing + ".json"},
         missing + ".json",
         "does not exist"},
        {{"render", "--scene", scene, "--out", (dir_ / "r.png").string(), "--depth",
          (dir_ / "d.xyz").string()},
         "d.xyz",
         "no image writer"},
        {{"verify", "--scene", scene, "--diff", (dir_ / "d.nosuchformat").string()},
         "d.nosuchformat",
         "no image writer"},
        {{"centerline", "--scene", scene, "--out", missing + ".json"},
         missing + ".json",
         "does not exist"},
        {{"make-path", "--out", missing + ".json"}, missing + ".json", "does not exist"},
        // A folder nobody may create files in (root neither): the second output fails its check,
        // so the first one (an existing file) is not replaced.
        {{"render", "--scene", scene, "--out", keepPng.string(), "--stats", "/proc/leapscope.json"},
         "/proc/leapscope.json",
         "cannot write in folder '/proc'"},
        {{"bench", "--scene", scene, "--json", keep.string(), "--plot", "/proc/leapscope.png"},
         "/proc/leapscope.png",
         "cannot write in folder '/proc'"},
    };
    for (const Case& c : cases) {
        const Result r = run(c.args);
        EXPECT_EQ(r.code, kExitBadInput) << c.args[0] << " " << c.file;
        EXPECT_NE(r.err.find(c.file), std::string::npos) << r.err;
        EXPECT_NE(r.err.find(c.expect), std::string::npos) << r.err;
        EXPECT_EQ(r.err.find("frame 1 of"), std::string::npos)
            << "rendered before failing: " << r.err;
        for (const fs::path& f : {keep, keepPng}) {
            std::ifstream in(f);
            std::string text;
            in >> text;
            EXPECT_EQ(text, "precious") << c.args[0] << " " << f;
        }
    }
    EXPECT_FALSE(fs::exists(dir_ / "r.png"));
    EXPECT_FALSE(fs::exists(dir_ / "d.xyz"));
}

// A command's outputs are published together, once all are written: when the second fails while
// it is written (a full disk, made with the file size limit), the first target keeps its old
// content and no temporary file is left behind. The limit hits the larger output, so here the
// second output is the larger: the statistics of a one-pixel image. (A failing image would not
// do: OpenImageIO's PNG writer ignores a short write, so writeImage does not report it.)
TEST_F(Commands, ARenderWhoseStatisticsCannotBeWrittenKeepsTheOldImage) {
    const std::string scene = ballScene().string();
    const auto render = [&](const fs::path& png, const fs::path& json) {
        return run({"render", "--scene", scene, "--size", "1x1", "--out", png.string(), "--stats",
                    json.string()});
    };
    // The outputs' sizes, from a run without a limit: the statistics are much the larger.
    ASSERT_EQ(render(dir_ / "sized.png", dir_ / "sized.json").code, kExitOk);
    const uintmax_t pngSize = fs::file_size(dir_ / "sized.png");
    const uintmax_t jsonSize = fs::file_size(dir_ / "sized.json");
    ASSERT_LT(2 * pngSize, jsonSize);
    const fs::path png = write("old.png", "old png"), json = write("old.json", "old json");
    Result r{};
    {
        const test::FileSizeLimit limit((pngSize + jsonSize) / 2);
        r = render(png, json);
    }
    EXPECT_EQ(r.code, kExitBadInput) << r.out << r.err;
    EXPECT_NE(r.err.find("leapscope: " + json.string() + ": cannot write"), std::string::npos)
        << r.err;
    EXPECT_EQ(test::readFile(png), "old png") << "the first output was published alone";
    EXPECT_EQ(test::readFile(json), "old json");
    EXPECT_EQ(hiddenFiles(dir_), 0) << "temporary files left behind";
}

// bench writes a small JSON and a large chart: when the chart cannot be written (a full disk), the
// JSON, written first, must not have replaced the old one either.
TEST_F(Commands, ABenchWhosePlotCannotBeWrittenKeepsTheOldJson) {
    const std::string scene = ballScene().string();
    const auto bench = [&](const fs::path& json, const fs::path& png) {
        return run({"bench", "--scene", scene, "--size", "16x16", "--frames", "1", "--repeat", "1",
                    "--json", json.string(), "--plot", png.string()});
    };
    ASSERT_EQ(bench(dir_ / "sized.json", dir_ / "sized.png").code, kExitOk);
    const uintmax_t jsonSize = fs::file_size(dir_ / "sized.json");
    const uintmax_t pngSize = fs::file_size(dir_ / "sized.png");
    ASSERT_LT(2 * jsonSize, pngSize);
    const fs::path json = write("old.json", "old json"), png = write("old.png", "old png");
    Result r{};
    {
        const test::FileSizeLimit limit((jsonSize + pngSize) / 2);
        r = bench(json, png);
    }
    EXPECT_EQ(r.code, kExitBadInput) << r.out << r.err;
    EXPECT_NE(r.err.find("leapscope: " + png.string() + ": cannot write"), std::string::npos)
        << r.err;
    EXPECT_EQ(test::readFile(json), "old json") << "the first output was published alone";
    EXPECT_EQ(test::readFile(png), "old png");
    EXPECT_EQ(hiddenFiles(dir_), 0) << "temporary files left behind";
}

// The same for make-colon's three files: a detached header's data file, the header, the truth.
TEST_F(Commands, AColonWhoseTruthCannotBeWrittenKeepsTheOldVolume) {
    // The smallest colon: 4 voxels a side, spaced for the generator's least extent (100 mm).
    const auto makeColon = [&](const fs::path& header) {
        return run({"make-colon", "--out", header.string(), "--dims", "4", "4", "4", "--spacing",
                    "34", "34", "34"});
    };
    ASSERT_EQ(makeColon(dir_ / "sized.nhdr").code, kExitOk);
    const uintmax_t headerSize = fs::file_size(dir_ / "sized.nhdr");
    const uintmax_t dataSize = fs::file_size(dir_ / "sized.raw.gz");
    const uintmax_t truthSize = fs::file_size(dir_ / "sized.truth.json");
    const uintmax_t volumeSize = std::max(headerSize, dataSize);
    ASSERT_LT(2 * volumeSize, truthSize);
    const fs::path header = write("vol.nhdr", "old header"), data = write("vol.raw.gz", "old data");
    const fs::path truth = write("vol.truth.json", "old truth");
    Result r{};
    {
        const test::FileSizeLimit limit((volumeSize + truthSize) / 2);
        r = makeColon(header);
    }
    EXPECT_EQ(r.code, kExitBadInput) << r.out << r.err;
    EXPECT_NE(r.err.find("leapscope: " + truth.string() + ": cannot write"), std::string::npos)
        << r.err;
    EXPECT_EQ(test::readFile(data), "old data");
    EXPECT_EQ(test::readFile(header), "old header");
    EXPECT_EQ(test::readFile(truth), "old truth");
    EXPECT_EQ(hiddenFiles(dir_), 0) << "temporary files left behind";
}

TEST_F(Commands, MakeColonChecksEveryOutputBeforeGenerating) {
    // The truth file's name is taken by a folder: nothing is generated, the volume kept.
    const fs::path vol = write("vol.nrrd", "precious");
    fs::create_directories(dir_ / "vol.truth.json");
    Result r = run({"make-colon", "--out", vol.string(), "--dims", "64", "64", "48", "--spacing",
                    "3", "3", "3"});
    EXPECT_EQ(r.code, kExitBadInput);
    EXPECT_NE(r.err.find("vol.truth.json: cannot write here: it is a folder"), std::string::npos)
        << r.err;
    EXPECT_EQ(r.err.find("generating"), std::string::npos) << r.err;
    std::ifstream in(vol);
    std::string text;
    in >> text;
    EXPECT_EQ(text, "precious");
    // A detached data file that belongs to another volume (scan.nhdr's scan.raw) is not replaced
    // by a save of scan.mhd.
    write("scan.nhdr",
          "NRRD0004\ntype: uint8\ndimension: 3\nsizes: 2 2 2\nencoding: raw\ndata file: "
          "scan.raw\n\n");
    const fs::path raw = write("scan.raw", "12345678");
    r = run({"make-colon", "--out", (dir_ / "scan.mhd").string(), "--raw", "--dims", "64", "64",
             "48", "--spacing", "3", "3", "3"});
    EXPECT_EQ(r.code, kExitBadInput);
    EXPECT_NE(r.err.find("scan.raw' exists already"), std::string::npos) << r.err;
    EXPECT_EQ(fs::file_size(raw), 8u);
    EXPECT_FALSE(fs::exists(dir_ / "scan.mhd"));
}

// Names up to the file system's 255 bytes: the temporary files of the atomic saves must fit too.
TEST_F(Commands, OutputsWithTheLongestNamesAreWritten) {
    const fs::path png = dir_ / (std::string(251, 'a') + ".png"),
                   json = dir_ / (std::string(250, 'b') + ".json");
    const fs::path vol = dir_ / (std::string(244, 'c') + ".nhdr");  // and .truth.json beside it
    EXPECT_EQ(run({"render", "--scene", ballScene().string(), "--out", png.string(), "--stats",
                   json.string()})
                  .code,
              kExitOk);
    const Result r = run({"make-colon", "--out", vol.string(), "--raw", "--dims", "64", "64", "48",
                          "--spacing", "3", "3", "3"});
    EXPECT_EQ(r.code, kExitOk) << r.err;
    for (const fs::path& f : {png, json, vol})
        EXPECT_TRUE(fs::exists(f)) << f.filename().string().size();
    // One character more and the truth file's name is too long: refused before generating.
    const Result longer =
        run({"make-colon", "--out", (dir_ / (std::string(245, 'd') + ".nhdr")).string()});
    EXPECT_EQ(longer.code, kExitBadInput);
    EXPECT_NE(longer.err.find("the name is longer than 255 bytes"), std::string::npos)
        << longer.err;
    EXPECT_EQ(hiddenFiles(dir_), 0) << "temporary files left behind";
}

TEST_F(Commands, OutOfRangeOptionValuesAreRefused) {
    const std::string scene = ballScene().string(), out = (dir_ / "x.png").string();
    const std::vector<std::vector<std::string>> cases = {
        {"render", "--scene", scene, "--out", out, "--step", "nan"},   // CLI11's checks pass NaN
        {"render", "--scene", scene, "--out", out, "--step", "1e-7"},  // a render of days
        {"render", "--scene", scene, "--out", out, "--step", "1e5"},
        {"tradeoff", "--scene", scene, "--steps", "1e-300"},
        {"tradeoff", "--scene", scene, "--steps", "0.5,1e308"},
        {"make-colon", "--out", (dir_ / "c.nrrd").string(), "--seed", "-1"},
        {"make-colon", "--out", (dir_ / "c.nrrd").string(), "--seed", "18446744073709551616"},
        {"make-colon", "--out", (dir_ / "c.nrrd").string(), "--spacing", "nan", "1", "1"},
        // Inside each option's range, but a colon 6 m wide (its generator works per mm).
        {"make-colon", "--out", (dir_ / "c.nrrd").string(), "--dims", "64", "64", "64", "--spacing",
         "100", "100", "100"},
    };
    for (const auto& args : cases) {
        const Result r = run(args);
        EXPECT_EQ(r.code, kExitBadInput) << args.back() << ": " << r.err;
        EXPECT_FALSE(r.err.empty());
    }
    EXPECT_FALSE(fs::exists(out));
    EXPECT_FALSE(fs::exists(dir_ / "c.nrrd"));
}

TEST_F(Commands, SceneFilesThatAreNotPlainJsonNameTheFile) {
    // A number beyond double, a pipe nobody writes to (would block), a transfer function too wide
    // for the classified table's float range.
    const fs::path huge =
        write("huge.json", R"({"volume": {"generator": "sphere"}, "image": {"width": 1e400}})");
    const fs::path fifo = dir_ / "fifo.json";
    ASSERT_EQ(::mkfifo(fifo.c_str(), 0600), 0);
    const fs::path wide = ballScene();
    {
        std::ifstream in(wide);
        std::string text((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
        text.replace(text.find("[0, 0, 0, 0, 0]"), 15, "[-1e308, 0, 0, 0, 0]");
        std::ofstream(dir_ / "wide.json") << text;
    }
    const fs::path dup = write("dup.json", R"({"volume": {"generator": "sphere"},
        "image": {"width": 8, "height": 8, "width": 16}})");
    const std::pair<fs::path, std::string> cases[] = {
        {huge, "not valid JSON"},
        {dup, "key \"width\" appears twice in one object"},
        {fifo, "not a regular file"},
        {dir_ / "wide.json", "within +-1e30"},
    };
    for (const auto& [file, expect] : cases) {
        const Result r =
            run({"render", "--scene", file.string(), "--out", (dir_ / "x.png").string()});
        EXPECT_EQ(r.code, kExitBadInput) << file;
        EXPECT_NE(r.err.find(file.filename().string()), std::string::npos) << r.err;
        EXPECT_NE(r.err.find(expect), std::string::npos) << r.err;
    }
}

TEST_F(Commands, TradeoffWritesCsvAndPlotWithExactLeaping) {
    const fs::path csv = dir_ / "t.csv", png = dir_ / "t.png";
    const Result r = run({"tradeoff", "--scene", ballScene().string(), "--frames", "1", "--sizes",
                          "32", "--steps", "0.5,2", "--csv", csv.string(), "--plot", png.string()});
    ASSERT_EQ(r.code, kExitOk) << r.err;
    std::ifstream in(csv);
    std::string header, line;
    std::getline(in, header);
    EXPECT_EQ(header.rfind("width,height,step_voxels,step_mm,mode,mean_ms,rms", 0), 0u) << header;
    int rows = 0;
    double rmsFine = -1, rmsCoarse = -1;
    while (std::getline(in, line)) {
        ++rows;
        // Leaped rows match plain rows pixel for pixel: the last column is 0.
        EXPECT_EQ(line.substr(line.rfind(',') + 1), "0") << line;
        std::vector<std::string> f;
        std::stringstream ls(line);
        for (std::string x; std::getline(ls, x, ',');) f.push_back(x);
        if (f[4] == "none") (f[2] == "0.5" ? rmsFine : rmsCoarse) = std::stod(f[6]);
    }
    EXPECT_EQ(rows, 4);  // 2 steps x 2 modes
    EXPECT_LT(rmsFine, rmsCoarse) << "a finer step must be closer to the reference";
    EXPECT_GT(fs::file_size(png), 1000u);
    EXPECT_EQ(run({"tradeoff", "--scene", ballScene().string(), "--steps", "0,-1"}).code,
              kExitBadInput);
}

TEST_F(Commands, TradeoffAgainstTheTruthReportsImageHitAndNormalErrors) {
    const fs::path csv = dir_ / "truth.csv", png = dir_ / "truth.png";
    const Result r =
        run({"tradeoff", "--scene", ballScene().string(), "--truth", "--frames", "1", "--sizes",
             "32", "--steps", "0.25,1", "--truth-step", "0.0625", "--samplings",
             "trilinear,bspline", "--csv", csv.string(), "--plot", png.string()});
    ASSERT_EQ(r.code, kExitOk) << r.err;
    std::ifstream in(csv);
    std::string header, line;
    std::getline(in, header);
    EXPECT_EQ(
        header.rfind("width,height,gradient,sampling,step_voxels,step_mm,mode,mean_ms,rms", 0), 0u)
        << header;
    std::map<std::string, std::vector<std::string>> plain;  // "gradient sampling step" -> fields
    int rows = 0;
    while (std::getline(in, line)) {
        ++rows;
        EXPECT_EQ(line.substr(line.rfind(',') + 1), "0") << "leaping is exact: " << line;
        std::vector<std::string> f;
        std::stringstream ls(line);
        for (std::string x; std::getline(ls, x, ',');) f.push_back(x);
        ASSERT_EQ(f.size(), 22u) << line;
        if (f[6] == "none") plain[f[2] + " " + f[3] + " " + f[4]] = f;
    }
    EXPECT_EQ(rows, 16);  // 2 sample filters x 2 gradient filters x 2 steps x 2 modes
    // The finer step hits closer to the truth's surface; every column is a number.
    EXPECT_LT(std::stod(plain["central trilinear 0.25"][10]),
              std::stod(plain["central trilinear 1"][10]));
    for (const auto& [key, f] : plain) {
        for (int c : {8, 10, 11, 14, 15, 17}) {
            EXPECT_TRUE(std::isfinite(std::stod(f[size_t(c)]))) << key;
        }
    }
    // Refining the depths between lattice samples leaves the reconstruction's error only: the
    // same at either step (within 5%), and at the coarse step below the lattice's own error.
    for (const char* filters : {"central trilinear", "bspline bspline"}) {
        const std::string name = filters;
        const double fine = std::stod(plain[name + " 0.25"][17]);
        const double coarse = std::stod(plain[name + " 1"][17]);
        EXPECT_NEAR(fine, coarse, 0.05 * coarse) << name;
        EXPECT_LT(coarse, std::stod(plain[name + " 1"][10])) << name;
    }
    // Sampling changes the image (its RMS against the truth), the gradient filter alone not the
    // first hits: a check that each row rendered with its own filters.
    EXPECT_NE(plain["bspline bspline 0.25"][8], plain["bspline trilinear 0.25"][8]);
    EXPECT_EQ(plain["bspline trilinear 0.25"][10], plain["central trilinear 0.25"][10]);
    EXPECT_GT(fs::file_size(png), 1000u);
}

TEST_F(Commands, RenderTruthDrawsTheFieldAndRefusesVolumeFiles) {
    const fs::path png = dir_ / "truth.png";
    Result r = run({"render", "--scene", ballScene().string(), "--truth", "--out", png.string()});
    ASSERT_EQ(r.code, kExitOk) << r.err;
    EXPECT_NE(r.out.find("rendered the truth"), std::string::npos) << r.out;
    EXPECT_GT(fs::file_size(png), 100u);
    const fs::path vol = dir_ / "ball.nrrd";
    saveVolume(makeSphere({16, 16, 16}, glm::dvec3(7.5), 5.0), vol);
    const fs::path scene = write("file.json", R"({"volume": {"file": "ball.nrrd"},
        "transfer_function": {"points": [[0, 0, 0, 0, 0], [1, 1, 1, 1, 1]]},
        "camera": {"eye": [7.5, 7.5, -20], "look_at": [7.5, 7.5, 7.5]}})");
    r = run({"render", "--scene", scene.string(), "--truth", "--out", (dir_ / "t2.png").string()});
    EXPECT_EQ(r.code, kExitBadInput);
    EXPECT_NE(r.err.find("only generated volumes"), std::string::npos) << r.err;
    EXPECT_FALSE(fs::exists(dir_ / "t2.png"));
    r = run({"tradeoff", "--scene", scene.string(), "--truth", "--csv", (dir_ / "x.csv").string(),
             "--plot", (dir_ / "x.png").string()});
    EXPECT_EQ(r.code, kExitBadInput);
    EXPECT_FALSE(fs::exists(dir_ / "x.csv"));
    // The truth's options need --truth, and --gradients and --samplings a known filter.
    const std::string ball = ballScene().string(), csv = (dir_ / "y.csv").string();
    for (const std::vector<std::string>& args :
         {std::vector<std::string>{"tradeoff", "--scene", ball, "--gradients", "central"},
          {"tradeoff", "--scene", ball, "--truth-step", "0.1"},
          {"tradeoff", "--scene", ball, "--truth", "--gradients", ""},
          {"tradeoff", "--scene", ball, "--truth", "--gradients", "sobel"},
          {"tradeoff", "--scene", ball, "--samplings", "bspline"},
          {"tradeoff", "--scene", ball, "--truth", "--samplings", "nearest"}}) {
        std::vector<std::string> a = args;
        a.insert(a.end(), {"--csv", csv});
        EXPECT_EQ(run(a).code, kExitBadInput) << a.back();
        EXPECT_FALSE(fs::exists(csv));
    }
}

TEST_F(Commands, CenterlineOfAGeneratedColonIsNearItsTruth) {
    const fs::path vol = dir_ / "c.nrrd";
    ASSERT_EQ(run({"make-colon", "--out", vol.string(), "--dims", "128", "128", "96", "--spacing",
                   "2.8", "2.8", "2.8"})
                  .code,
              kExitOk);
    const fs::path scene = write("c.json", R"({"volume": {"file": "c.nrrd"},
        "transfer_function": {"preset": "colon"}, "camera": {"eye": [0, 0, -5], "look_at": [0, 0, 0]}})");
    const Result r =
        run({"centerline", "--scene", scene.string(), "--out", (dir_ / "line.json").string()});
    ASSERT_EQ(r.code, kExitOk) << r.err;
    EXPECT_NE(r.out.find("points"), std::string::npos);
    EXPECT_TRUE(fs::exists(dir_ / "line.json"));
}

// One air voxel inside tissue: the library's centreline is one point, 0 mm; the command says
// there is nothing to follow instead of writing it.
TEST_F(Commands, CenterlineOfAVolumeWithoutALumenIsRefused) {
    std::string voxels(5 * 5 * 5 * 2, '\0');  // i16, 0 HU
    const int16_t air = -1000;
    std::memcpy(&voxels[(2 * 25 + 2 * 5 + 2) * 2], &air, 2);
    write("dot.nrrd",
          "NRRD0004\ntype: int16\ndimension: 3\nsizes: 5 5 5\nendian: little\n"
          "encoding: raw\n\n" +
              voxels);
    const fs::path scene = write("dot.json", R"({"volume": {"file": "dot.nrrd"},
        "transfer_function": {"preset": "colon"}, "camera": {"eye": [0, 0, -5], "look_at": [0, 0, 0]}})");
    const fs::path line = dir_ / "line.json";
    const Result r = run({"centerline", "--scene", scene.string(), "--out", line.string()});
    EXPECT_EQ(r.code, kExitBadInput);
    EXPECT_NE(r.err.find("dot.nrrd: the largest enclosed air region is shorter than a voxel"),
              std::string::npos)
        << r.err;
    EXPECT_FALSE(fs::exists(line));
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

namespace leapscope {
namespace {

TEST(DefaultPath, ShippedFileMatchesTheBuiltInColon) {
    // The shipped path is made by `leapscope make-path` from the built-in colon; if the colon
    // generator changes, this fails until the file is made again.
    const std::filesystem::path shipped = std::filesystem::path(LEAPSCOPE_TEST_DATA_DIR) / ".." /
                                          ".." / "datasets" / "paths" / "colon-default.path.json";
    const RecordedPath file = readRecordedPath(shipped);
    // The field's truth is generateColon's (datasets_fields_test), without the voxel pass.
    const RecordedPath made =
        defaultColonFlightPath(ColonField(ColonParams{}).truth().centerlineMm);
    ASSERT_EQ(file.poses.size(), made.poses.size());
    for (size_t i = 0; i < file.poses.size(); ++i) {
        // JSON keeps 17 significant digits; 1e-9 mm and 1e-12 leave room for the last one.
        EXPECT_NEAR(file.poses[i].t, made.poses[i].t, 1e-12);
        for (int a = 0; a < 3; ++a)
            EXPECT_NEAR(file.poses[i].position[a], made.poses[i].position[a], 1e-9);
        EXPECT_NEAR(file.poses[i].fovDeg, made.poses[i].fovDeg, 1e-12);
    }
}

}  // namespace
}  // namespace leapscope
