// Test helper: a movie read back with libavformat and libavcodec, every frame converted to 8-bit
// RGB with libswscale (BT.601, limited range: the inverse of what app/movie_writer.cpp writes).
// Used by the movie tests and by leapscope_movie_check (the Xvfb test of `fly --movie`).
#pragma once

#include <cstdint>
#include <string>
#include <vector>

namespace leapscope::test {

struct DecodedMovie {
    int width = 0, height = 0;
    double fps = 0.0;                          // the stream's average frame rate
    std::string codec;                         // e.g. "h264"
    std::vector<std::vector<uint8_t>> frames;  // RGB, row-major, y down, in display order
};

// Throws std::runtime_error naming the file and libav's error.
DecodedMovie decodeMovie(const std::string& path);

// PSNR in dB of two 8-bit buffers of the same size (infinity when equal).
double psnr(const std::vector<uint8_t>& a, const std::vector<uint8_t>& b);

}  // namespace leapscope::test
