// The fly-through window's parts that need no window: key mapping, numbered files, the render
// worker, the screenshot rule and the `fly` command's behaviour without the window linked.
#include "app/command_line.h"
#include "app/fly/fly_command.h"
#include "app/fly/keys.h"
#include "app/fly/numbered_file.h"
#include "app/fly/render_worker.h"
#include "datasets/synthetic.h"
#include "tests/fly/screenshot_check.h"

#include <gtest/gtest.h>

#include <unistd.h>

#include <filesystem>
#include <fstream>
#include <set>
#include <sstream>

namespace leapscope {
namespace {

namespace fs = std::filesystem;

TEST(FlyKeys, EveryActionHasAKeyAndEveryKeyIsInTheHelp) {
    std::set<FlyAction> reached;
    for (int k = 0; k < int(Key::Count); ++k) reached.insert(actionForKey(Key(k)));
    for (FlyAction a : {FlyAction::ToggleAutopilot, FlyAction::ReverseDirection, FlyAction::SpeedUp,
                        FlyAction::SpeedDown, FlyAction::CycleLeapMode,
                        FlyAction::ToggleVerification, FlyAction::ToggleRecording,
                        FlyAction::PlayPath, FlyAction::Screenshot, FlyAction::ToggleHelp,
                        FlyAction::ToggleSlices, FlyAction::FocusOnCamera,
                        FlyAction::NextMissedRegion, FlyAction::ToggleTint, FlyAction::Quit}) {
        EXPECT_TRUE(reached.count(a)) << "action " << int(a) << " has no key";
    }
    std::string help;
    for (const KeyHelp& h : keyHelp()) help += std::string(h.keys) + "\n";
    for (const char* k :
         {"W", "S",  "A",   "D",   "Q", "E",     "Arrows",       "mouse",     "Space",
          "R", "+",  "-",   "L",   "V", "F5",    "F6",           "F12",       "P",
          "H", "F1", "Esc", "Tab", "C", "N",     "T",            "Wheel",     "Double-click",
          "Right drag"}) {
        EXPECT_NE(help.find(k), std::string::npos) << "help does not list " << k;
    }
    EXPECT_EQ(actionForKey(Key::F12), FlyAction::Screenshot);
    EXPECT_EQ(actionForKey(Key::P), FlyAction::Screenshot);
    EXPECT_EQ(actionForKey(Key::W), FlyAction::None) << "movement keys act while held";
    EXPECT_EQ(actionForKey(Key::N), FlyAction::NextMissedRegion);
    EXPECT_EQ(actionForKey(Key::T), FlyAction::ToggleTint);
}

TEST(FlyKeys, HeldKeysMapToTheFlightAxes) {
    PilotState pilot;
    pilot.autopilot = false;
    HeldKeys k;
    k.set(Key::W, true);
    k.set(Key::A, true);
    k.set(Key::Left, true);
    k.set(Key::Up, true);
    k.set(Key::E, true);
    const FlightInput in = flightInputFromKeys(k, 0, 0, 1.0 / 60, 60, pilot);
    EXPECT_EQ(in.forward, 1.0f);
    EXPECT_EQ(in.strafe, -1.0f);
    EXPECT_EQ(in.yaw, 1.0f) << "left arrow turns left (yaw > 0)";
    EXPECT_EQ(in.pitch, 1.0f);
    EXPECT_EQ(in.roll, 1.0f);
    k.set(Key::S, true);  // W and S cancel
    EXPECT_EQ(flightInputFromKeys(k, 0, 0, 1.0 / 60, 60, pilot).forward, 0.0f);
}

TEST(FlyKeys, ManualInputTakesOverFromTheAutopilot) {
    PilotState pilot;  // autopilot on
    const FlightInput idle = flightInputFromKeys(HeldKeys{}, 0, 0, 1.0 / 60, 60, pilot);
    EXPECT_TRUE(idle.autopilot);
    HeldKeys k;
    k.set(Key::D, true);
    const FlightInput manual = flightInputFromKeys(k, 0, 0, 1.0 / 60, 60, pilot);
    EXPECT_FALSE(manual.autopilot);
    EXPECT_FALSE(pilot.autopilot);
}

TEST(FlyKeys, MouseDragTurnsByItsAngleAndIsClamped) {
    PilotState pilot;
    pilot.autopilot = false;
    // 4 px right at 0.25 deg/px = 1 deg; at 60 deg/s over 1/30 s full axis is 2 deg -> -0.5.
    const FlightInput in = flightInputFromKeys(HeldKeys{}, 4.0, 0.0, 1.0 / 30, 60, pilot);
    EXPECT_NEAR(in.yaw, -0.5f, 1e-5) << "dragging right turns right";
    const FlightInput big = flightInputFromKeys(HeldKeys{}, 0.0, 1000.0, 1.0 / 30, 60, pilot);
    EXPECT_EQ(big.pitch, -1.0f) << "dragging down looks down, clamped to the axis range";
}

TEST(FlyKeys, PilotActionsToggleAndClampTheSpeed) {
    PilotState p;
    EXPECT_TRUE(applyPilotAction(p, FlyAction::ToggleAutopilot));
    EXPECT_FALSE(p.autopilot);
    applyPilotAction(p, FlyAction::ReverseDirection);
    EXPECT_TRUE(p.reverse);
    for (int i = 0; i < 100; ++i) applyPilotAction(p, FlyAction::SpeedUp);
    EXPECT_EQ(p.speedScale, kMaxSpeedScale);
    for (int i = 0; i < 100; ++i) applyPilotAction(p, FlyAction::SpeedDown);
    EXPECT_EQ(p.speedScale, kMinSpeedScale);
    EXPECT_FALSE(applyPilotAction(p, FlyAction::Screenshot));
    EXPECT_EQ(nextLeapMode(LeapMode::None), LeapMode::Buffer);
    EXPECT_EQ(nextLeapMode(LeapMode::Buffer), LeapMode::Oracle);
    EXPECT_EQ(nextLeapMode(LeapMode::Oracle), LeapMode::None);
}

class TempDir {
  public:
    TempDir()
        : path_(fs::temp_directory_path() / ("leapscope-fly-test-" + std::to_string(::getpid()))) {
        fs::remove_all(path_);
        fs::create_directories(path_);
    }
    ~TempDir() { fs::remove_all(path_); }
    const fs::path& path() const { return path_; }

  private:
    fs::path path_;
};

TEST(NumberedFile, NamesCountUpAndNeverReuseAnExistingFile) {
    EXPECT_EQ(numberedName("leapscope-shot", 7, ".png"), "leapscope-shot-007.png");
    EXPECT_EQ(numberedName("leapscope-shot", 1234, ".png"), "leapscope-shot-1234.png");
    TempDir dir;
    const fs::path a = reserveNumberedFile(dir.path(), "leapscope-shot", ".png");
    const fs::path b = reserveNumberedFile(dir.path(), "leapscope-shot", ".png");
    EXPECT_EQ(a.filename(), "leapscope-shot-001.png");
    EXPECT_EQ(b.filename(), "leapscope-shot-002.png");
    EXPECT_TRUE(fs::exists(a)) << "the name is reserved by creating the file";
    // After a gap the numbers keep rising; other names do not count.
    std::ofstream(dir.path() / "leapscope-shot-041.png") << "x";
    std::ofstream(dir.path() / "leapscope-shot-999x.png") << "x";
    std::ofstream(dir.path() / "leapscope-path-500.json") << "x";
    fs::remove(a);
    EXPECT_EQ(reserveNumberedFile(dir.path(), "leapscope-shot", ".png").filename(),
              "leapscope-shot-042.png");
    std::ifstream kept(dir.path() / "leapscope-shot-041.png");
    std::string content;
    kept >> content;
    EXPECT_EQ(content, "x") << "an existing file is never touched";
}

TEST(RenderWorker, ChoosesTheScaleFromTheEstimate) {
    EXPECT_EQ(chooseScale(0.0, 50.0), 1) << "no estimate yet";
    EXPECT_EQ(chooseScale(40.0, 50.0), 1);
    EXPECT_EQ(chooseScale(150.0, 50.0), 2);
    EXPECT_EQ(chooseScale(1000.0, 50.0), 4);
}

TEST(RenderWorker, ConvertsLikeWriteImage) {
    Image img;
    img.resize(2, 1);
    img.at(0, 0) = glm::vec4(0.5f, 1.5f, -1.0f, 0.5f);
    std::vector<uint8_t> px;
    toRgba8(img, px);
    ASSERT_EQ(px.size(), 8u);
    EXPECT_EQ(px[0], 128);  // lround(127.5)
    EXPECT_EQ(px[1], 255);
    EXPECT_EQ(px[2], 0);
    EXPECT_EQ(px[3], 255);
}

FrameRequest sphereRequest() {
    FrameRequest r;
    r.tf = TransferFunction({{0.0, glm::vec4(0.0f)},
                             {0.5, glm::vec4(0.9f, 0.6f, 0.5f, 0.0f)},
                             {1.0, glm::vec4(0.9f, 0.6f, 0.5f, 1.0f)}});
    r.camera.eye = {16, 16, -40};
    r.camera.lookAt = {16, 16, 16};
    r.width = 64;
    r.height = 48;
    return r;
}

TEST(RenderWorker, RendersRequestsOffTheCallingThread) {
    const Volume v = makeSphere({32, 32, 32}, {16, 16, 16}, 10, 1.0);
    RenderWorker worker(v);
    FrameResult f;
    EXPECT_FALSE(worker.takeFrame(f)) << "nothing before a request";
    const uint64_t id = worker.submit(sphereRequest());
    ASSERT_TRUE(worker.waitForFrame(id, f, std::chrono::seconds(60)));
    EXPECT_TRUE(f.error.empty()) << f.error;
    EXPECT_EQ(f.requestId, id);
    EXPECT_EQ(f.width, 64);
    EXPECT_EQ(f.height, 48);
    EXPECT_EQ(f.scale, 1);
    EXPECT_EQ(f.rgba.size(), size_t(64 * 48 * 4));
    EXPECT_GT(f.stats.samplesInterpolated, 0);
}

TEST(RenderWorker, MovingWithATightTargetRendersSmallerAndAtRestFullSize) {
    const Volume v = makeSphere({32, 32, 32}, {16, 16, 16}, 10, 1.0);
    RenderWorker worker(v);
    FrameRequest r = sphereRequest();
    r.moving = true;
    r.targetMs = 1e-9;  // any estimate misses it
    FrameResult f;
    ASSERT_TRUE(worker.waitForFrame(worker.submit(r), f, std::chrono::seconds(60)));
    EXPECT_EQ(f.scale, 1) << "the first frame has no estimate";
    ASSERT_TRUE(worker.waitForFrame(worker.submit(r), f, std::chrono::seconds(60)));
    EXPECT_EQ(f.scale, 4);
    EXPECT_EQ(f.width, 16);
    r.moving = false;
    ASSERT_TRUE(worker.waitForFrame(worker.submit(r), f, std::chrono::seconds(60)));
    EXPECT_EQ(f.scale, 1);
    r.moving = true;
    r.verify = true;
    ASSERT_TRUE(worker.waitForFrame(worker.submit(r), f, std::chrono::seconds(60)));
    EXPECT_EQ(f.scale, 1) << "verification is always full size";
}

TEST(RenderWorker, VerificationShowsBothSidesAndFindsNoDifference) {
    const Volume v = makeSphere({32, 32, 32}, {16, 16, 16}, 10, 1.0);
    RenderWorker worker(v);
    FrameRequest r = sphereRequest();
    r.verify = true;
    r.settings.leap = LeapMode::None;  // the left side then uses the leap buffer
    FrameResult f;
    for (int i = 0; i < 3; ++i) {
        r.camera.eye.x += 1.0;
        r.showDiff = i == 2;
        ASSERT_TRUE(worker.waitForFrame(worker.submit(r), f, std::chrono::seconds(60)));
    }
    EXPECT_TRUE(f.verified);
    EXPECT_EQ(f.stats.leap, LeapMode::Buffer);
    EXPECT_EQ(f.plainStats.leap, LeapMode::None);
    EXPECT_EQ(f.width, 64);
    EXPECT_EQ(f.height, 48);
    EXPECT_EQ(f.differingPixels, 0);
    EXPECT_EQ(f.totalDifferingPixels, 0);
    EXPECT_EQ(f.verifiedFrames, 3);
    // With the difference shown the right half is black.
    for (int y = 0; y < f.height; ++y) {
        for (int x = f.width / 2; x < f.width; ++x) {
            const uint8_t* p = &f.rgba[(size_t(y) * f.width + x) * 4];
            ASSERT_EQ(p[0] + p[1] + p[2], 0) << "difference at (" << x << ", " << y << ")";
        }
    }
}

TEST(ScreenshotCheck, RejectsABlankWindowAndAcceptsColonWithOverlay) {
    const int w = 100, h = 100;
    std::vector<uint8_t> rgb(size_t(w) * h * 3, 0);
    EXPECT_NE(shotProblems(summarizeShot(rgb, w, h)), "");
    for (int y = 0; y < h; ++y) {
        for (int x = 0; x < w; ++x) {
            uint8_t* p = &rgb[(size_t(y) * w + x) * 3];
            if (y < 10) {  // a title bar in ImGui's blue with white text
                const bool text = x % 3 == 0;
                p[0] = text ? 255 : 41, p[1] = text ? 255 : 74, p[2] = text ? 255 : 122;
            } else {  // mucosa shades
                p[0] = uint8_t(120 + x), p[1] = uint8_t(70 + y / 2),
                p[2] = uint8_t(50 + (x + y) % 20);
            }
        }
    }
    const ShotSummary s = summarizeShot(rgb, w, h);
    EXPECT_EQ(shotProblems(s), "") << s.distinctColours << " colours, flesh " << s.fleshShare;
    EXPECT_NE(shotProblems(s, true).find("no slice views"), std::string::npos);
    // The right fifth in slice greys.
    for (int y = 10; y < h; ++y) {
        for (int x = 80; x < w; ++x) {
            uint8_t* p = &rgb[(size_t(y) * w + x) * 3];
            p[0] = p[1] = p[2] = uint8_t(60 + x);
        }
    }
    const ShotSummary withSlices = summarizeShot(rgb, w, h);
    EXPECT_EQ(shotProblems(withSlices, true), "") << "grey " << withSlices.greyShare;
}

// A command line with only `fly`, its runner `window` (none: built without the window).
int runFly(const std::vector<std::string>& args, std::ostream& out, std::ostream& err,
           FlyRunner window = {}) {
    CommandLine commandLine;
    commandLine.add(std::make_unique<FlyCommand>(std::move(window)));
    return commandLine.run(args, out, err);
}

TEST(FlyCommand, WithoutTheWindowLinkedSaysSoAndExits2) {
    std::ostringstream out, err;
    EXPECT_EQ(runFly({"fly", "--size", "64x64"}, out, err), kExitBadInput);
    EXPECT_NE(err.str().find("without the window"), std::string::npos) << err.str();
    EXPECT_NE(err.str().find("render"), std::string::npos) << err.str();
}

TEST(FlyCommand, HelpListsTheOptionsAndEveryKey) {
    std::ostringstream out, err;
    EXPECT_EQ(runFly({"fly", "--help"}, out, err), kExitOk);
    for (const char* s : {"--scene", "--volume", "--path", "--size", "--threads", "--frames",
                          "--screenshot", "F12", "Esc", "autopilot"}) {
        EXPECT_NE(out.str().find(s), std::string::npos) << s << " missing in:\n" << out.str();
    }
}

TEST(FlyCommand, BadOptionsAreRefusedBeforeTheWindowOpens) {
    int calls = 0;
    const FlyRunner window = [&](const FlyOptions&, std::ostream&, std::ostream&) {
        ++calls;
        return kExitOk;
    };
    const std::pair<std::vector<std::string>, std::string> cases[] = {
        {{"fly", "--size", "0x5"}, "--size: expected WxH with 1..16384, got '0x5'"},
        {{"fly", "--screenshot", "shot.png"}, "--screenshot: needs --frames N (batch mode)"},
        {{"fly", "--frames", "2", "--screenshot", "no-such-folder/shot.png"},
         "no-such-folder/shot.png: cannot write here: folder 'no-such-folder' does not exist"},
        {{"fly", "--leap", "fast"}, "--leap"},
        {{"fly", "--click", "10,20"}, "--click: needs --frames N (batch mode)"},
        {{"fly", "--frames", "2", "--click", "10"}, "--click"},
    };
    for (const auto& [args, expect] : cases) {
        std::ostringstream out, err;
        EXPECT_EQ(runFly(args, out, err, window), kExitBadInput) << expect;
        EXPECT_NE(err.str().find(expect), std::string::npos) << err.str();
    }
    EXPECT_EQ(calls, 0);
}

TEST(FlyCommand, HandsTheOptionsAndTheSceneToTheWindow) {
    FlyOptions seen;
    Scene scene;
    const FlyRunner window = [&](const FlyOptions& o, std::ostream&, std::ostream& e) {
        seen = o;
        scene = o.loadScene(e);  // the window loads the scene once it has a display
        return kExitVerifyFailed;
    };
    const fs::path dir =
        fs::temp_directory_path() / ("leapscope-fly-cmd-" + std::to_string(::getpid()));
    fs::create_directories(dir);
    const fs::path file = dir / "ball.json";
    std::ofstream(file) << R"({"volume": {"generator": "sphere", "dims": [16, 16, 16]},
        "transfer_function": {"preset": "colon"}, "camera": {"eye": [8, 8, -20], "look_at": [8, 8, 8]}})";
    std::ostringstream out, err;
    EXPECT_EQ(runFly({"fly", "--scene", file.string(), "--size", "320x200", "--frames", "3",
                      "--verify", "--step", "0.25", "--shading", "on", "--leap", "oracle",
                      "--no-slices", "--click", "100,50.5"},
                     out, err, window),
              kExitVerifyFailed)
        << err.str();
    fs::remove_all(dir);
    EXPECT_EQ(seen.width, 320);
    EXPECT_EQ(seen.height, 200);
    EXPECT_EQ(seen.frames, 3);
    EXPECT_TRUE(seen.verify);
    EXPECT_TRUE(seen.adaptive);
    EXPECT_FALSE(seen.slices);
    EXPECT_TRUE(seen.click);
    EXPECT_EQ(seen.clickX, 100.0);
    EXPECT_EQ(seen.clickY, 50.5);
    EXPECT_FALSE(seen.builtInColon);
    EXPECT_EQ(scene.settings.stepMm, 0.25);
    EXPECT_TRUE(scene.settings.shading);
    EXPECT_EQ(scene.settings.leap, LeapMode::Oracle);
    EXPECT_EQ(scene.volume.dims().x, 16);
}

}  // namespace
}  // namespace leapscope
