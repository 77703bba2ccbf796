#include "app/fly/movie_recorder.h"

#include "app/fly/numbered_file.h"

#include <algorithm>
#include <cstring>

namespace leapscope {

namespace fs = std::filesystem;

MovieRecorder::~MovieRecorder() { abandon(); }

void MovieRecorder::start(int width, int height, const fs::path& dir, const fs::path& file) {
    abandon();
    width_ = width - width % 2;
    height_ = height - height % 2;
    reserved_ = file.empty();
    file_ = reserved_ ? reserveNumberedFile(dir, "leapscope-movie", ".mp4") : file;
    try {
        MovieSettings settings;
        settings.width = width_;
        settings.height = height_;
        settings.fps = kMovieFps;
        writer_ = std::make_unique<MovieWriter>(file_.string(), settings);
    } catch (...) {
        abandon();
        throw;
    }
}

bool MovieRecorder::add(const uint8_t* rgba, int width, int height) {
    if (!writer_ || width < width_ || height < height_) return false;
    if (width == width_ && height == height_) {
        writer_->add(rgba, width, height);
        return true;
    }
    // The view's odd last column or row (or a grown view's margin) is left out.
    crop_.resize(size_t(width_) * height_ * 4);
    for (int y = 0; y < height_; ++y) {
        std::memcpy(&crop_[size_t(y) * width_ * 4], rgba + size_t(y) * width * 4,
                    size_t(width_) * 4);
    }
    writer_->add(crop_.data(), width_, height_);
    return true;
}

fs::path MovieRecorder::stop() {
    try {
        if (writer_) writer_->finish();
    } catch (...) {
        abandon();
        throw;
    }
    writer_.reset();
    reserved_ = false;  // the movie now stands where the placeholder was
    return file_;
}

void MovieRecorder::abandon() {
    writer_.reset();  // removes its temporary file
    if (reserved_) {
        std::error_code ec;
        fs::remove(file_, ec);
        reserved_ = false;
    }
}

}  // namespace leapscope
