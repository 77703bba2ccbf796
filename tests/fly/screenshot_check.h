// What the headless screenshot test checks: the window shows the colon and the overlay, not a
// blank or one-colour window. Plain functions on 8-bit RGB so the rule itself is unit-tested.
#pragma once

#include <cstdint>
#include <string>
#include <vector>

namespace leapscope {

struct ShotSummary {
    int64_t pixels = 0;
    int64_t distinctColours = 0;    // after quantising each channel to 5 bits
    double commonestShare = 0.0;    // share of the most frequent quantised colour
    double fleshShare = 0.0;        // warm mucosa colours of the colon preset (r > g > b)
    int64_t overlayBluePixels = 0;  // ImGui's dark style: title bars, frames (blue > red)
    int64_t textPixels = 0;         // near-white: ImGui's text
    double greyShare = 0.0;         // mid greys (r = g = b to 2 levels): the slice views' tissue
};

// `rgb` holds width * height * 3 bytes, row-major.
ShotSummary summarizeShot(const std::vector<uint8_t>& rgb, int width, int height);

// Empty when the shot passes; else what is missing, e.g. "no flesh-coloured pixels (0.0%)".
// Pass: >= 64 distinct colours, commonest < 90%, flesh >= 2%, >= 100 overlay-blue and >= 30
// text pixels; with `slices` also >= 5% mid-grey pixels (the slice views).
std::string shotProblems(const ShotSummary& s, bool slices = false);

}  // namespace leapscope
