// Writes the frames of a movie: an H.264 MP4 through FFmpeg's libraries (libavcodec's libx264,
// libswscale to yuv420p, libavformat's MP4 muxer), or, when the output names a frame pattern
// such as "frames/%04d.png", one image per frame written with writeImage (renderer/image.h).
//
//   checkMovieOutput(path, w, h);     before the long work: everything a write could fail on
//   MovieWriter movie(path, {w, h, 30.0});
//   for (...) movie.add(image);
//   movie.finish();                   the movie appears only now, whole
//
// Saves are atomic (renderer/util/atomic_file.h). The MP4 is written to a temporary file beside
// the target and renamed over it by finish(). An image sequence is staged frame by frame and
// every frame published together by finish(); it refuses to start when the pattern's first
// frame (number 0) already exists, so a second movie never silently mixes its frames into an
// earlier one's. A writer destroyed before finish() (an exception on the way) leaves the old
// files untouched and no temporary file behind. Every failure throws FileError naming the file,
// with libav's own words (av_strerror) where libav failed.
#pragma once

#include "renderer/image.h"

#include <cstdint>
#include <filesystem>
#include <memory>
#include <string>

namespace leapscope {

struct MovieSettings {
    int width = 0, height = 0;  // every frame's size; even for an MP4 (yuv420p halves chroma)
    double fps = 30.0;          // constant frame rate, in (0, 1000]
    int crf = 18;               // x264's constant rate factor: 0 lossless .. 51 worst; 18 is
                                // visually lossless for most content
};

// Whether `path` names an image sequence: it holds a '%' ("%%" is a literal percent sign).
bool isFramePattern(const std::string& path);

// The file of frame `index` of a valid pattern (exactly one conversion %d, %Nd or %0Nd).
std::string framePath(const std::string& pattern, int index);

// Throws FileError naming the output when a movie of this size could not be written: the folder
// is missing or not writable; MP4: a name not ending in .mp4, no H.264 encoder in this
// libavcodec, or an odd width or height; image sequence: not exactly one %d-style conversion, no
// image writer for its extension, or its first frame exists.
void checkMovieOutput(const std::string& path, int width, int height);

class MovieWriter {
  public:
    // Checks as checkMovieOutput, then opens the encoder and the temporary file.
    MovieWriter(const std::string& path, const MovieSettings& settings);
    ~MovieWriter();  // unfinished: removes what it wrote, leaves the target as it was
    MovieWriter(const MovieWriter&) = delete;
    MovieWriter& operator=(const MovieWriter&) = delete;

    // One frame of the settings' size: premultiplied float RGBA composited over black and
    // rounded as writeImage rounds, or 8-bit RGBA rows (alpha ignored). Throws FileError for a
    // frame of another size.
    void add(const Image& frame);
    void add(const uint8_t* rgba, int width, int height);

    // Flushes the encoder, completes the file(s) and renames them over the target(s).
    void finish();

    int frames() const { return frames_; }
    const std::string& path() const { return path_; }

  private:
    class Encoder;   // MP4
    class Sequence;  // image files
    std::string path_;
    MovieSettings settings_;
    std::unique_ptr<Encoder> encoder_;
    std::unique_ptr<Sequence> sequence_;
    int frames_ = 0;
    bool finished_ = false;
};

}  // namespace leapscope
