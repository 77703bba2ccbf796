#include "app/movie_command.h"

#include "app/command_options.h"
#include "app/movie_writer.h"
#include "app/scene.h"
#include "app/text.h"
#include "renderer/raycaster.h"

#include <glm/geometric.hpp>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <ostream>

namespace leapscope {

namespace {

using Clock = std::chrono::steady_clock;
double msSince(Clock::time_point t0) {
    return std::chrono::duration<double, std::milli>(Clock::now() - t0).count();
}

}  // namespace

std::vector<double> movieFrameTimes(const RecordedPath& path, double fps) {
    if (path.poses.empty() || !(fps > 0.0)) return {};
    const double t0 = path.poses.front().t;
    const double lastFrame = std::floor(path.durationSeconds() * fps + 1e-9);
    if (lastFrame >= kMaxMovieFrames) {
        throw std::invalid_argument("a movie of " + std::to_string(lastFrame + 1.0) +
                                    " frames: at most " + std::to_string(kMaxMovieFrames) +
                                    " (a shorter path or a lower --fps)");
    }
    const int last = int(lastFrame);
    std::vector<double> times;
    for (int i = 0; i <= last; ++i) times.push_back(t0 + i / fps);
    return times;
}

std::string overlayText(const MovieFrame& f) {
    char text[128];
    std::snprintf(text, sizeof text, "t %.2f s   frame %d   flown %.1f mm", f.t, f.index,
                  f.distanceMm);
    return text;
}

bool burnText(Image& image, const std::string& text) {
    static const bool haveFont = !fontPath().empty();
    if (!haveFont || image.width <= 0) return false;
    const int size = std::max(10, image.height / 24);
    drawText(image, size / 2, image.height - size / 2, text, size, glm::vec3(1.0f));
    return true;
}

double renderMovieFrames(const Scene& scene, const MovieOptions& o, const MovieFrameSink& sink,
                         const ProgressCallback& progress) {
    const std::vector<double> times = movieFrameTimes(o.path, o.fps);
    Image image;
    double renderMs = 0.0, distance = 0.0;
    glm::dvec3 previous = o.path.poses.front().position;
    for (size_t i = 0; i < times.size(); ++i) {
        const PathPose pose = samplePath(o.path, times[i]);
        distance += glm::length(pose.position - previous);
        previous = pose.position;
        const MovieFrame info{int(i), times[i], distance};
        const Clock::time_point t0 = Clock::now();
        render(scene.volume, scene.tf, cameraFromPose(pose), scene.width, scene.height,
               scene.settings, image);
        if (o.overlay) burnText(image, overlayText(info));
        renderMs += msSince(t0);
        sink(image, info);
        if (progress) progress(double(i + 1) / times.size());
    }
    return renderMs;
}

namespace {

uintmax_t bytesWritten(const std::string& out, int frames) {
    std::error_code ec;
    if (!isFramePattern(out)) return std::filesystem::file_size(out, ec);
    uintmax_t total = 0;
    for (int i = 0; i < frames; ++i) {
        const uintmax_t n = std::filesystem::file_size(framePath(out, i), ec);
        if (!ec) total += n;
    }
    return total;
}

}  // namespace

MovieReport writeMovie(const Scene& scene, const MovieOptions& o, const std::string& out,
                       std::ostream& err) {
    MovieSettings settings;
    settings.width = scene.width;
    settings.height = scene.height;
    settings.fps = o.fps;
    settings.crf = o.crf;
    const size_t frames = movieFrameTimes(o.path, o.fps).size();  // too many: before the file
    MovieWriter movie(out, settings);
    if (o.overlay && fontPath().empty()) {
        err << "leapscope: note: no TrueType font (install fonts-dejavu-core or set "
               "LEAPSCOPE_FONT): the overlay has no text\n";
    }
    double encodeMs = 0.0;
    double renderMs = 0.0;
    {
        Progress progress(err, "rendering " + std::to_string(frames) + " frames to " + out, true);
        renderMs = renderMovieFrames(
            scene, o,
            [&](const Image& frame, const MovieFrame&) {
                const Clock::time_point t0 = Clock::now();
                movie.add(frame);
                encodeMs += msSince(t0);
            },
            progress.callback());
    }
    const Clock::time_point t0 = Clock::now();
    movie.finish();
    encodeMs += msSince(t0);
    MovieReport r;
    r.frames = movie.frames();
    r.renderMsPerFrame = renderMs / std::max(1, r.frames);
    r.encodeMsPerFrame = encodeMs / std::max(1, r.frames);
    r.bytes = bytesWritten(out, r.frames);
    return r;
}

namespace {

struct MovieCommand : Command {
    SceneOptions scene;
    std::string pathFile, outPath, leap;
    double fps = 30.0;
    int crf = 18;
    bool overlay = false;

    CLI::App* add(CLI::App& root) override {
        CLI::App* app = root.add_subcommand(
            "movie",
            "Render a flight along a recorded path to an H.264 MP4 or an image sequence "
            "(headless)");
        scene.add(app);
        app->add_option("--path", pathFile,
                        "Recorded path to fly (JSON, see 'leapscope make-path' and F5 in the "
                        "window); default: the built-in colon's shipped path, else the scene's "
                        "centreline")
            ->check(CLI::ExistingFile);
        app->add_option("--out", outPath,
                        "The movie: an H.264 MP4 (yuv420p: even width and height), or an image "
                        "sequence pattern with one %d, e.g. frames/%04d.png (frames numbered from "
                        "0; refused when frame 0 exists, all published together at the end)")
            ->required();
        app->add_option("--fps", fps,
                        "Frames per second (default 30): frame i shows the path at t0 + i / fps")
            ->check(numberIn(1.0, 240.0));
        app->add_option("--crf", crf,
                        "MP4 quality, x264's constant rate factor: 0 lossless .. 51 worst "
                        "(default 18, visually lossless)")
            ->check(CLI::Range(0, 51));
        app->add_flag("--overlay", overlay,
                      "Burn the path time, frame number and distance flown into each frame");
        addLeapOption(app, leap,
                      "Leap mode, overriding the scene: none, buffer or oracle (the frames are "
                      "the same in each, only the time differs)");
        app->footer(
            "Examples:\n"
            "  leapscope movie --out flight.mp4\n"
            "  leapscope movie --path path.json --size 640x480 --fps 25 --overlay --out f.mp4\n"
            "  leapscope movie --scene scene.json --out frames/%04d.png");
        return app;
    }

    int threads() const override { return scene.threads; }

    int run(std::ostream& out, std::ostream& err) override {
        // Everything known before the scene loads is checked before it loads.
        if (!scene.size.empty()) {
            int w = 0, h = 0;
            parseSize(scene.size, "--size", w, h);
            checkMovieOutput(outPath, w, h);
        } else {
            checkMovieOutput(outPath, 2, 2);  // the folder, the encoder, the pattern
        }
        MovieOptions o;
        if (!pathFile.empty()) o.path = readRecordedPath(pathFile);
        o.fps = fps;
        o.crf = crf;
        o.overlay = overlay;
        Scene s = scene.load(err);
        if (!leap.empty()) s.settings.leap = parseLeapMode(leap);
        checkMovieOutput(outPath, s.width, s.height);  // the scene's size
        if (pathFile.empty()) o.path = defaultScenePath(scene, s, err);
        const MovieReport r = writeMovie(s, o, outPath, err);
        printReport(r, s, out);
        return kExitOk;
    }

    void printReport(const MovieReport& r, const Scene& s, std::ostream& out) const {
        char line[256];
        std::snprintf(line, sizeof line,
                      "wrote %s: %d frames of %dx%d at %g fps (%.2f s), %.2f MB\n", outPath.c_str(),
                      r.frames, s.width, s.height, fps, r.frames / fps, double(r.bytes) / 1e6);
        out << line;
        std::snprintf(
            line, sizeof line, "per frame: render %.1f ms (%s, %d threads), encode %.1f ms\n",
            r.renderMsPerFrame, leapModeName(s.settings.leap), threadsInUse(), r.encodeMsPerFrame);
        out << line;
    }
};

}  // namespace

std::unique_ptr<Command> makeMovieCommand() { return std::make_unique<MovieCommand>(); }

}  // namespace leapscope
