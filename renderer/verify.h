// Verification: a leaped image against the plain image, pixel by pixel.
//
// Pass rule: the two float RGBA images are identical, bit for bit, in every channel of every
// pixel. No tolerance: leaping must skip only samples that contribute nothing, so any
// difference at all is a bug (or a condition of the guarantee that was not checked).
//
// The error measures (largest difference, RMS, PSNR) come from OpenImageIO's
// ImageBufAlgo::compare and are there to tell how wrong a failing image is.
#pragma once

#include "renderer/image.h"

#include <cstdint>

namespace leapscope {

struct VerifyResult {
    int64_t pixels = 0;            // pixels compared
    int64_t differingPixels = 0;   // pixels with any channel not bit-identical
    float maxDifference = 0.0f;    // largest absolute channel difference
    int firstX = -1, firstY = -1;  // first differing pixel in row-major order (-1: none)
    double rmsError = 0.0;         // over all channels
    double psnr = 0.0;             // dB (infinite when identical)

    bool pass() const { return differingPixels == 0; }
};

// Compares `test` against `reference` (same size, else std::invalid_argument). When `diff` is
// given it receives |test - reference| per channel with alpha 1, scaled by `diffGain` so that
// small differences show; all black when the images agree.
VerifyResult compareImages(const Image& test, const Image& reference, Image* diff = nullptr,
                           float diffGain = 1.0f);

}  // namespace leapscope
