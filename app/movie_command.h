// `leapscope movie`: a recorded flight rendered headless, frame by frame, to an H.264 MP4 or an
// image sequence (app/movie_writer.h). Frame i shows the path's pose at t0 + i / fps, for
// i = 0 .. floor(duration * fps), rendered exactly as `render` renders it with the scene's
// settings: the leap mode changes no pixel.
#pragma once

#include "app/command_line.h"
#include "navigation/recorded_path.h"
#include "renderer/image.h"
#include "renderer/util/progress.h"

#include <cstdint>
#include <functional>
#include <iosfwd>
#include <memory>
#include <string>
#include <vector>

namespace leapscope {

struct Scene;

struct MovieOptions {
    RecordedPath path;
    double fps = 30.0;
    int crf = 18;          // H.264 quality (MovieSettings::crf)
    bool overlay = false;  // time, frame number and distance flown burnt into each frame
};

// The path times of the frames: t0 + i / fps for i = 0 .. floor(duration * fps) (a product
// within 1e-9 of a whole number counts as it, so 1 s at 30 fps gives 31 frames, the last at the
// end of the path).
// Throws std::invalid_argument beyond kMaxMovieFrames.
constexpr int kMaxMovieFrames = 1000000;  // 9 hours at 30 fps
std::vector<double> movieFrameTimes(const RecordedPath& path, double fps);

struct MovieFrame {
    int index = 0;
    double t = 0.0;           // path time (s)
    double distanceMm = 0.0;  // flown along the path up to this frame (sum over the frames)
};

// Receives each finished frame, in order.
using MovieFrameSink = std::function<void(const Image& frame, const MovieFrame& info)>;

// Renders every frame of the movie at scene.width x scene.height with the scene's transfer
// function and settings (leap mode included), burns in the overlay when asked, and hands it to
// `sink`. Returns the milliseconds spent rendering (overlay included).
double renderMovieFrames(const Scene& scene, const MovieOptions& options,
                         const MovieFrameSink& sink, const ProgressCallback& progress = {});

// The overlay line of a frame, e.g. "t 1.23 s   frame 37   flown 45.6 mm".
std::string overlayText(const MovieFrame& frame);

// Draws `text` at the bottom left of `image` in white, with app/text.h's font. Returns false,
// drawing nothing, without a font.
bool burnText(Image& image, const std::string& text);

struct MovieReport {
    int frames = 0;
    double renderMsPerFrame = 0.0, encodeMsPerFrame = 0.0;
    uintmax_t bytes = 0;  // of the MP4, or of every frame of a sequence
};

// The movie of the scene along options.path into `out` (an .mp4, or a frame pattern), checked
// before the first frame, saved atomically. Progress with the time left on `err`.
MovieReport writeMovie(const Scene& scene, const MovieOptions& options, const std::string& out,
                       std::ostream& err);

std::unique_ptr<Command> makeMovieCommand();

}  // namespace leapscope
