// F7 in the window (and `fly --movie`): the 3-D view recorded to an H.264 MP4, frame by frame.
// While it records, the window's loop advances the flight by exactly 1 / kMovieFps per step,
// asks for every frame at full resolution and waits for it, and hands it here: the movie plays
// at the speed the camera flew, however long each frame took to render.
//
// Without a file given, the movie gets the next free number in the folder,
// leapscope-movie-NNN.mp4 (reserveNumberedFile, never overwriting); the MP4 is written beside
// it and renamed over the reserved placeholder when the recording stops. A recording that
// fails, or is abandoned, removes the placeholder and leaves nothing behind.
#pragma once

#include "app/movie_writer.h"

#include <cstdint>
#include <filesystem>
#include <memory>
#include <string>
#include <vector>

namespace leapscope {

constexpr double kMovieFps = 30.0;

class MovieRecorder {
  public:
    MovieRecorder() = default;
    ~MovieRecorder();  // abandons a recording in progress
    MovieRecorder(const MovieRecorder&) = delete;
    MovieRecorder& operator=(const MovieRecorder&) = delete;

    bool recording() const { return writer_ != nullptr; }
    int frames() const { return writer_ ? writer_->frames() : 0; }
    const std::filesystem::path& file() const { return file_; }

    // Starts a movie of frames of width x height (cut to even numbers: the last column or row
    // of an odd-sized view is left out) at `file`, or when it is empty at the next numbered
    // file in `dir`. Throws FileError (or std::runtime_error from the numbering) when it cannot.
    void start(int width, int height, const std::filesystem::path& dir,
               const std::filesystem::path& file = {});

    // One frame, 8-bit RGBA rows of width x height. Returns false, adding nothing, when the
    // frame is smaller than the movie (the view shrank: the caller stops the recording).
    bool add(const uint8_t* rgba, int width, int height);

    // Finishes the movie and returns its file; the recorder is then idle. On failure throws,
    // with nothing left behind.
    std::filesystem::path stop();

    // Drops the recording in progress: no file, no placeholder.
    void abandon();

  private:
    std::unique_ptr<MovieWriter> writer_;
    std::filesystem::path file_;
    bool reserved_ = false;  // file_ is a placeholder of ours, to remove on failure
    int width_ = 0, height_ = 0;
    std::vector<uint8_t> crop_;
};

}  // namespace leapscope
