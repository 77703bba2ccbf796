// leapscope_movie_check MOVIE FRAMES: exit 0 when MOVIE decodes (libavformat, libavcodec) to
// exactly FRAMES frames of one even size, the last not of one flat colour (the view was
// recorded, not an empty texture); prints what it found. For the Xvfb test of
// `leapscope fly --movie` (fly_headless_test.sh movie).
#include "movie_decoder.h"

#include <algorithm>
#include <cstdlib>
#include <exception>
#include <iostream>

int main(int argc, char** argv) {
    if (argc != 3) {
        std::cerr << "usage: leapscope_movie_check MOVIE FRAMES\n";
        return 2;
    }
    try {
        const leapscope::test::DecodedMovie m = leapscope::test::decodeMovie(argv[1]);
        const long expected = std::strtol(argv[2], nullptr, 10);
        std::cout << argv[1] << ": " << m.codec << ", " << m.frames.size() << " frames of "
                  << m.width << "x" << m.height << " at " << m.fps << " fps\n";
        if (long(m.frames.size()) != expected || m.width <= 0 || m.height <= 0) {
            std::cout << "FAIL: expected " << expected << " frames\n";
            return 1;
        }
        const std::vector<uint8_t>& last = m.frames.back();
        const auto [lo, hi] = std::minmax_element(last.begin(), last.end());
        if (*hi - *lo < 32) {
            std::cout << "FAIL: the last frame is flat (values " << int(*lo) << " to " << int(*hi)
                      << ")\n";
            return 1;
        }
        std::cout << "PASS\n";
        return 0;
    } catch (const std::exception& e) {
        std::cout << "FAIL: " << e.what() << "\n";
        return 1;
    }
}
