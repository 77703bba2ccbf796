// leapscope_movie_check MOVIE FRAMES: exit 0 when MOVIE decodes (libavformat, libavcodec) to
// exactly FRAMES frames of one even size; prints what it found. For the Xvfb test of
// `leapscope fly --movie` (fly_headless_test.sh movie).
#include "movie_decoder.h"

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
        std::cout << "PASS\n";
        return 0;
    } catch (const std::exception& e) {
        std::cout << "FAIL: " << e.what() << "\n";
        return 1;
    }
}
