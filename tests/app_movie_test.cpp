// Movies (app/movie_writer.h, app/movie_command.h, app/fly/movie_recorder.h) on a small
// generated colon: the MP4 decoded back with libavformat/libavcodec (tests/movie_decoder.h) is
// the rendered frames within a PSNR bound, an image sequence is them exactly, leaping changes
// no frame, and every bad output is refused before the first frame with nothing overwritten.
#include "app/command_options.h"
#include "app/fly/keys.h"
#include "app/fly/movie_recorder.h"
#include "app/movie_command.h"
#include "app/movie_writer.h"
#include "app/scene.h"
#include "app/text.h"
#include "navigation/default_path.h"
#include "renderer/raycaster.h"
#include "renderer/util/file_error.h"
#include "tests/app_test_util.h"
#include "tests/movie_decoder.h"
#include "tests/test_util.h"

#include <OpenImageIO/imageio.h>
#include <gtest/gtest.h>

#include <unistd.h>

#include <algorithm>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <sstream>

namespace leapscope {
namespace {

namespace fs = std::filesystem;
using test::Result;
using test::run;

// The bound for an H.264 frame against the frame rendered. The MP4 loses twice: yuv420p keeps
// colour at half the resolution in each direction (edges of the reddish wall against the black
// lumen blur in chroma), and x264 quantises (CRF 18 keeps the error small but not zero). 35 dB
// is an RMS error of about 4.5 of 255: a visible defect, or a wrong or shifted frame, falls far
// below it (two neighbouring frames of the flight differ by much more).
constexpr double kMinPsnrDb = 35.0;

// A 128 x 128 x 96 colon at 2.8 mm (the smallest the generator makes at full radii): seconds.
fs::path writeSmallColonScene(const fs::path& dir) {
    const fs::path scene = dir / "colon.json";
    std::ofstream(scene) << R"({"volume": {"generator": "colon", "seed": 1, "dims": [128, 128, 96],
        "spacing": [2.8, 2.8, 2.8]}, "transfer_function": {"preset": "colon"},
        "camera": {"eye": [180, 180, 130], "look_at": [181, 180, 130], "up": [0, 0, 1]},
        "image": {"width": 64, "height": 64},
        "render": {"step_mm": 1.4, "shading": true, "leap": "buffer"}})";
    return scene;
}

// The scene once for the suite; its folder outlives the tests (in the gtest temp folder). One
// folder per process: CTest runs each test in a process of its own, two at a time, and a shared
// file would be truncated by one while the other reads it.
const Scene& smallColon() {
    static const Scene scene = [] {
        const fs::path dir = fs::path(::testing::TempDir()) / "leapscope_tests" /
                             ("movie_scene_" + std::to_string(::getpid()));
        fs::create_directories(dir);
        return loadScene(writeSmallColonScene(dir));
    }();
    return scene;
}

// 0.3 s of the colon's default flight, from a tenth of the way in (inside the lumen, with wall
// in view), as four poses.
RecordedPath shortPath(const Scene& s) {
    const RecordedPath flight = defaultColonFlightPath(s.truth->centerlineMm);
    const double t0 = flight.poses.front().t + 0.1 * flight.durationSeconds();
    RecordedPath p;
    for (int k = 0; k < 4; ++k) {
        PathPose pose = samplePath(flight, t0 + 0.1 * k);
        pose.t = 0.1 * k;
        appendPose(p, pose);
    }
    return p;
}

// The frame `render` gives at path time t, as 8-bit RGB over black (writeImage's rounding).
std::vector<uint8_t> renderedRgb(const Scene& s, const RecordedPath& path, double t,
                                 LeapMode leap = LeapMode::None) {
    RenderSettings rs = s.settings;
    rs.leap = leap;
    Image img;
    render(s.volume, s.tf, cameraFromPose(samplePath(path, t)), s.width, s.height, rs, img);
    std::vector<uint8_t> rgb;
    for (const glm::vec4& p : img.pixels) {
        for (int c = 0; c < 3; ++c) {
            rgb.push_back(toByte(p[c]));
        }
    }
    return rgb;
}

std::vector<uint8_t> readRgb(const fs::path& file) {
    auto in = OIIO::ImageInput::open(file.string());
    if (!in) return {};
    const OIIO::ImageSpec& spec = in->spec();
    std::vector<uint8_t> px(size_t(spec.width) * spec.height * spec.nchannels);
    in->read_image(0, 0, 0, spec.nchannels, OIIO::TypeDesc::UINT8, px.data());
    if (spec.nchannels == 3) return px;
    std::vector<uint8_t> rgb;
    for (size_t i = 0; i < px.size(); i += spec.nchannels) {
        rgb.insert(rgb.end(), px.begin() + i, px.begin() + i + 3);
    }
    return rgb;
}

std::set<std::string> files(const fs::path& dir) { return test::listing(dir); }

TEST(AppMovie, FrameTimesCoverThePathAtTheFrameRate) {
    RecordedPath p;
    appendPose(p, PathPose{});
    PathPose end;
    end.t = 1.0;
    end.position = glm::dvec3(10, 0, 0);
    appendPose(p, end);
    const std::vector<double> at30 = movieFrameTimes(p, 30.0);
    ASSERT_EQ(at30.size(), 31u) << "frames 0 .. floor(1 s * 30)";
    EXPECT_DOUBLE_EQ(at30[1], 1.0 / 30.0);
    EXPECT_DOUBLE_EQ(at30.back(), 1.0);
    EXPECT_EQ(movieFrameTimes(p, 2.5).size(), 3u);  // 0, 0.4, 0.8
}

TEST(AppMovie, Mp4DecodesToTheRenderedFramesWithinPsnr) {
    const Scene& s = smallColon();
    const fs::path dir = test::testDir();
    MovieOptions o;
    o.path = shortPath(s);
    o.fps = 20.0;
    std::ostringstream err;
    const MovieReport r = writeMovie(s, o, (dir / "flight.mp4").string(), err);
    const std::vector<double> times = movieFrameTimes(o.path, o.fps);
    ASSERT_EQ(times.size(), 7u);
    EXPECT_EQ(r.frames, 7);
    EXPECT_GT(r.bytes, 0u);
    const test::DecodedMovie m = test::decodeMovie((dir / "flight.mp4").string());
    EXPECT_EQ(m.codec, "h264");
    EXPECT_EQ(m.width, 64);
    EXPECT_EQ(m.height, 64);
    EXPECT_NEAR(m.fps, 20.0, 1e-6);
    ASSERT_EQ(m.frames.size(), times.size());
    double worst = 1e9;
    for (size_t i = 0; i < times.size(); ++i) {
        const double db = test::psnr(m.frames[i], renderedRgb(s, o.path, times[i]));
        EXPECT_GE(db, kMinPsnrDb) << "frame " << i;
        worst = std::min(worst, db);
    }
    // The bound can fail: the frame three steps on is below it (29.6 dB when measured).
    EXPECT_LT(test::psnr(m.frames[0], renderedRgb(s, o.path, times[3])), kMinPsnrDb);
    EXPECT_GE(worst, kMinPsnrDb);
    EXPECT_EQ(files(dir), std::set<std::string>{"flight.mp4"}) << "no temporary left";
    fs::remove_all(dir);
}

TEST(AppMovie, ImageSequenceHoldsTheExactFrames) {
    const Scene& s = smallColon();
    const fs::path dir = test::testDir();
    fs::create_directories(dir / "frames");
    MovieOptions o;
    o.path = shortPath(s);
    o.fps = 10.0;
    std::ostringstream err;
    const MovieReport r = writeMovie(s, o, (dir / "frames" / "f%03d.png").string(), err);
    EXPECT_EQ(r.frames, 4);
    EXPECT_EQ(files(dir / "frames"),
              (std::set<std::string>{"f000.png", "f001.png", "f002.png", "f003.png"}));
    const std::vector<double> times = movieFrameTimes(o.path, o.fps);
    for (size_t i = 0; i < times.size(); ++i) {
        EXPECT_EQ(readRgb(dir / "frames" / framePath("f%03d.png", int(i))),
                  renderedRgb(s, o.path, times[i]))
            << "frame " << i << " bit for bit";
    }
    fs::remove_all(dir);
}

TEST(AppMovie, LeapingChangesNoFrame) {
    const Scene& s = smallColon();
    MovieOptions o;
    o.path = shortPath(s);
    o.fps = 20.0;
    const auto frames = [&](LeapMode leap) {
        Scene copy = s;
        copy.settings.leap = leap;
        std::vector<Image> out;
        renderMovieFrames(copy, o, [&](const Image& f, const MovieFrame&) { out.push_back(f); });
        return out;
    };
    const std::vector<Image> plain = frames(LeapMode::None), leaped = frames(LeapMode::Buffer);
    ASSERT_EQ(plain.size(), 7u);
    ASSERT_EQ(leaped.size(), plain.size());
    for (size_t i = 0; i < plain.size(); ++i) {
        EXPECT_TRUE(plain[i].pixels == leaped[i].pixels) << "frame " << i;
    }
    // And the frames are not all alike (a movie of one image would pass trivially).
    EXPECT_FALSE(plain.front().pixels == plain.back().pixels);
}

TEST(AppMovie, CommandWritesTheMovieAndSaysWhat) {
    const fs::path dir = test::testDir();
    const fs::path scene = writeSmallColonScene(dir), path = dir / "path.json";
    writeRecordedPath(shortPath(smallColon()), path);
    const fs::path out = dir / "c.mp4";
    const Result r = run({"movie", "--scene", scene.string(), "--path", path.string(), "--fps",
                          "10", "--overlay", "--leap", "none", "--out", out.string()});
    ASSERT_EQ(r.code, 0) << r.err;
    EXPECT_NE(r.out.find("wrote " + out.string() + ": 4 frames of 64x64 at 10 fps"),
              std::string::npos)
        << r.out;
    EXPECT_NE(r.out.find("per frame: render"), std::string::npos) << r.out;
    EXPECT_NE(r.err.find("left"), std::string::npos) << "progress with the time left: " << r.err;
    EXPECT_EQ(test::decodeMovie(out.string()).frames.size(), 4u);
    fs::remove_all(dir);
}

TEST(AppMovie, HelpExplainsEveryOption) {
    const Result r = run({"movie", "--help"});
    EXPECT_EQ(r.code, 0);
    for (const char* o : {"--scene", "--path", "--out", "--fps", "--size", "--overlay", "--leap",
                          "--crf", "--threads", "%04d"}) {
        EXPECT_NE(r.out.find(o), std::string::npos) << o << " in\n" << r.out;
    }
}

TEST(AppMovie, OverlayBurnsTheTextIn) {
    if (fontPath().empty()) GTEST_SKIP() << "no TrueType font (fonts-dejavu-core)";
    Image img;
    img.resize(96, 64);
    const Image before = img;
    EXPECT_TRUE(burnText(img, overlayText(MovieFrame{3, 0.1, 12.5})));
    EXPECT_FALSE(img.pixels == before.pixels);
    EXPECT_EQ(overlayText(MovieFrame{3, 0.1, 12.5}), "t 0.10 s   frame 3   flown 12.5 mm");
}

TEST(AppMovie, FramePatterns) {
    EXPECT_TRUE(isFramePattern("f/%04d.png"));
    EXPECT_FALSE(isFramePattern("f/movie.mp4"));
    EXPECT_EQ(framePath("f/%04d.png", 7), "f/0007.png");
    EXPECT_EQ(framePath("100%%_%d.png", 3), "100%_3.png");
    EXPECT_EQ(framePath("%3d.png", 12), " 12.png");
    EXPECT_THROW(framePath("%d_%d.png", 1), FileError);
    EXPECT_THROW(framePath("%s.png", 1), FileError);
    EXPECT_THROW(framePath("%100d.png", 1), FileError);
    EXPECT_THROW(framePath("%%.png", 1), FileError) << "no conversion at all";
}

TEST(AppMovie, BadOutputsAreRefusedBeforeAnyRendering) {
    const fs::path dir = test::testDir();
    const std::string scene = writeSmallColonScene(dir).string();
    const auto refused = [&](std::vector<std::string> args, const std::string& named) {
        std::vector<std::string> full{"movie", "--scene", scene};
        full.insert(full.end(), args.begin(), args.end());
        const Result r = run(full);
        EXPECT_EQ(r.code, 2) << r.err;
        EXPECT_NE(r.err.find(named), std::string::npos) << named << " in: " << r.err;
        EXPECT_EQ(r.err.find("rendering"), std::string::npos) << "refused before: " << r.err;
    };
    refused({"--size", "63x64", "--out", (dir / "odd.mp4").string()}, "even width and height");
    refused({"--size", "64x64", "--out", (dir / "none" / "a.mp4").string()}, "none");
    refused({"--out", (dir / "%d_%d.png").string()}, "exactly one");
    refused({"--out", (dir / "%s.png").string()}, "not a frame pattern");
    refused({"--out", (dir / "%04d.xyz").string()}, "xyz");
    refused({"--out", (dir / "frame.png").string()}, "frame pattern");
    refused({"--out", (dir / "a.mp4").string(), "--fps", "0"}, "--fps");
    refused({"--out", (dir / "a.mp4").string(), "--crf", "52"}, "--crf");
    refused({"--out", (dir / "a.mp4").string(), "--leap", "fast"}, "--leap");
    refused({"--out", (dir / "a.mp4").string(), "--path", (dir / "no.json").string()}, "no.json");
    refused({"--fps", "10"}, "--out");
    // An existing first frame: refused, and left as it was.
    fs::create_directories(dir / "seq");
    test::writeFile(dir / "seq" / "000.png", "old frame");
    refused({"--out", (dir / "seq" / "%03d.png").string()}, "000.png");
    EXPECT_EQ(test::readFile(dir / "seq" / "000.png"), "old frame");
    EXPECT_EQ(files(dir / "seq"), std::set<std::string>{"000.png"});
    fs::remove_all(dir);
}

TEST(AppMovie, AFailedMovieLeavesTheOldFileAndNoTemporary) {
    const fs::path dir = test::testDir();
    const fs::path target = dir / "keep.mp4";
    test::writeFile(target, "old movie");
    Image frame, wrong;
    frame.resize(64, 64);
    wrong.resize(32, 32);
    {
        MovieWriter movie(target.string(), MovieSettings{64, 64, 30.0, 18});
        movie.add(frame);
        EXPECT_THROW(movie.add(wrong), FileError);
    }  // destroyed unfinished
    EXPECT_EQ(test::readFile(target), "old movie");
    EXPECT_EQ(files(dir), std::set<std::string>{"keep.mp4"});
    {
        MovieWriter empty(target.string(), MovieSettings{64, 64, 30.0, 18});
        EXPECT_THROW(empty.finish(), FileError) << "a movie needs a frame";
    }
    EXPECT_EQ(test::readFile(target), "old movie");
    EXPECT_EQ(files(dir), std::set<std::string>{"keep.mp4"});
    // An image sequence that fails halfway publishes none of its frames.
    {
        MovieWriter seq((dir / "%02d.png").string(), MovieSettings{64, 64, 30.0, 18});
        seq.add(frame);
        EXPECT_THROW(seq.add(wrong), FileError);
    }
    EXPECT_EQ(files(dir), std::set<std::string>{"keep.mp4"});
    EXPECT_THROW(MovieWriter((dir / "odd.mp4").string(), MovieSettings{65, 64, 30.0, 18}),
                 FileError);
    EXPECT_EQ(files(dir), std::set<std::string>{"keep.mp4"});
    fs::remove_all(dir);
}

TEST(AppMovie, RecorderNumbersMoviesAndCutsOddViewsToEven) {
    const fs::path dir = test::testDir();
    // Smooth ramps that move from frame to frame, so that a wrong row stride or a wrong crop
    // shows: the movie must hold the top left 64 x 48 of each 65 x 49 view.
    const auto value = [](int x, int y, int c, int i) {
        return uint8_t(std::min(255, 2 * x + 3 * y + 20 * c + 10 * i));
    };
    std::vector<uint8_t> rgba(size_t(65) * 49 * 4);
    std::vector<std::vector<uint8_t>> expected;
    MovieRecorder rec;
    rec.start(65, 49, dir);
    EXPECT_TRUE(rec.recording());
    EXPECT_EQ(rec.file(), dir / "leapscope-movie-001.mp4");
    for (int i = 0; i < 5; ++i) {
        std::vector<uint8_t> rgb;
        for (int y = 0; y < 49; ++y)
            for (int x = 0; x < 65; ++x)
                for (int c = 0; c < 4; ++c) {
                    rgba[(size_t(y) * 65 + x) * 4 + c] = c == 3 ? 255 : value(x, y, c, i);
                    if (c < 3 && x < 64 && y < 48) rgb.push_back(value(x, y, c, i));
                }
        expected.push_back(rgb);
        ASSERT_TRUE(rec.add(rgba.data(), 65, 49));
    }
    EXPECT_FALSE(rec.add(rgba.data(), 40, 40)) << "a smaller view stops the movie";
    EXPECT_EQ(rec.frames(), 5);
    EXPECT_EQ(rec.stop(), dir / "leapscope-movie-001.mp4");
    EXPECT_FALSE(rec.recording());
    const test::DecodedMovie m = test::decodeMovie((dir / "leapscope-movie-001.mp4").string());
    EXPECT_EQ(m.frames.size(), 5u);
    EXPECT_EQ(m.width, 64);
    EXPECT_EQ(m.height, 48);
    EXPECT_NEAR(m.fps, kMovieFps, 1e-6);
    for (size_t i = 0; i < m.frames.size(); ++i) {
        EXPECT_GE(test::psnr(m.frames[i], expected[i]), kMinPsnrDb) << "frame " << i;
    }
    // The next takes the next number; one abandoned, or stopped with no frame, leaves nothing.
    rec.start(64, 48, dir);
    EXPECT_EQ(rec.file(), dir / "leapscope-movie-002.mp4");
    rec.abandon();
    rec.start(64, 48, dir);
    EXPECT_THROW(rec.stop(), FileError);
    EXPECT_EQ(files(dir), std::set<std::string>{"leapscope-movie-001.mp4"});
    fs::remove_all(dir);
}

TEST(AppMovie, FlyMovieOptionsAreBatchOnlyAndChecked) {
    const fs::path dir = test::testDir();
    FlyOptions seen;
    const FlyRunner window = [&](const FlyOptions& o, std::ostream&, std::ostream&) {
        seen = o;
        return 0;
    };
    const Result notBatch = run({"fly", "--movie"}, window);
    EXPECT_EQ(notBatch.code, 2);
    EXPECT_NE(notBatch.err.find("--movie"), std::string::npos) << notBatch.err;
    const Result folder =
        run({"fly", "--frames", "3", "--movie-out", (dir / "none" / "m.mp4").string()}, window);
    EXPECT_EQ(folder.code, 2);
    EXPECT_NE(folder.err.find("none"), std::string::npos) << folder.err;
    const Result ok =
        run({"fly", "--frames", "3", "--movie-out", (dir / "m.mp4").string()}, window);
    EXPECT_EQ(ok.code, 0) << ok.err;
    EXPECT_TRUE(seen.movie) << "--movie-out implies --movie";
    EXPECT_EQ(seen.movieOut, (dir / "m.mp4").string());
    EXPECT_EQ(actionForKey(Key::F7), FlyAction::ToggleMovie);
    fs::remove_all(dir);
}

TEST(AppMovie, TimeLeftIsEstimatedFromThePaceSoFar) {
    EXPECT_EQ(timeLeftText(10.0, 0.5), "about 10 s left");
    EXPECT_EQ(timeLeftText(30.0, 0.25), "about 1 min 30 s left");
    EXPECT_EQ(timeLeftText(5.0, 1.0), "about 0 s left");
    EXPECT_EQ(timeLeftText(5.0, 0.0), "");
}

}  // namespace
}  // namespace leapscope
