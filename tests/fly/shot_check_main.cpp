// leapscope_shot_check FILE.png [--slices]: exit 0 when the fly-through screenshot shows the
// colon and the overlay (and with --slices the slice views; screenshot_check.h), 1 with the
// reasons otherwise, 2 when the file cannot be read.
#include "tests/fly/screenshot_check.h"

#include <OpenImageIO/imageio.h>

#include <iostream>
#include <memory>
#include <string>

int main(int argc, char** argv) {
    const bool slices = argc == 3 && std::string(argv[2]) == "--slices";
    if (argc != 2 && !slices) {
        std::cerr << "usage: leapscope_shot_check SCREENSHOT.png [--slices]\n";
        return 2;
    }
    auto in = OIIO::ImageInput::open(argv[1]);
    if (!in) {
        std::cerr << argv[1] << ": cannot read: " << OIIO::geterror() << "\n";
        return 2;
    }
    const OIIO::ImageSpec& spec = in->spec();
    std::vector<uint8_t> rgb(size_t(spec.width) * spec.height * 3);
    // Channels 0..2 whatever the file has (RGB or RGBA).
    if (spec.nchannels < 3 || !in->read_image(0, 0, 0, 3, OIIO::TypeDesc::UINT8, rgb.data())) {
        std::cerr << argv[1] << ": cannot read the RGB pixels: " << in->geterror() << "\n";
        return 2;
    }
    const leapscope::ShotSummary s = leapscope::summarizeShot(rgb, spec.width, spec.height);
    std::cout << argv[1] << ": " << spec.width << "x" << spec.height << ", " << s.distinctColours
              << " colours, commonest " << 100.0 * s.commonestShare << "%, flesh "
              << 100.0 * s.fleshShare << "%, overlay " << s.overlayBluePixels << " blue and "
              << s.textPixels << " text pixels, grey " << 100.0 * s.greyShare << "%\n";
    const std::string problems = leapscope::shotProblems(s, slices);
    if (!problems.empty()) {
        std::cerr << "FAIL: " << problems << "\n";
        return 1;
    }
    std::cout << "PASS: the colon and the overlay" << (slices ? " and the slice views" : "")
              << " are there\n";
    return 0;
}
