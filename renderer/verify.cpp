#include "renderer/verify.h"

#include <OpenImageIO/imagebuf.h>
#include <OpenImageIO/imagebufalgo.h>
#include <glm/common.hpp>

#include <algorithm>
#include <cmath>
#include <cstring>
#include <limits>
#include <stdexcept>

namespace leapscope {

namespace {
OIIO::ImageBuf wrap(const Image& img) {
    // ImageBuf over our memory, read-only use (OpenImageIO takes a non-const pointer).
    OIIO::ImageSpec spec(img.width, img.height, 4, OIIO::TypeDesc::FLOAT);
    return OIIO::ImageBuf(spec, const_cast<glm::vec4*>(img.pixels.data()));
}
}  // namespace

VerifyResult compareImages(const Image& test, const Image& reference, Image* diff, float diffGain) {
    if (test.width != reference.width || test.height != reference.height) {
        throw std::invalid_argument("cannot compare images of different sizes");
    }
    VerifyResult r;
    r.pixels = int64_t(test.width) * test.height;
    if (diff) diff->resize(test.width, test.height);
    for (int y = 0; y < test.height; ++y) {
        for (int x = 0; x < test.width; ++x) {
            const glm::vec4& a = test.at(x, y);
            const glm::vec4& b = reference.at(x, y);
            if (std::memcmp(&a, &b, sizeof(glm::vec4)) != 0) {
                if (r.differingPixels == 0) {
                    r.firstX = x;
                    r.firstY = y;
                }
                ++r.differingPixels;
            }
            if (diff) {
                const glm::vec4 d = glm::abs(a - b) * diffGain;
                diff->at(x, y) = glm::vec4(glm::min(glm::vec3(d), glm::vec3(1.0f)), 1.0f);
            }
        }
    }
    if (r.pixels > 0) {
        const OIIO::ImageBuf A = wrap(test), B = wrap(reference);
        const auto c = OIIO::ImageBufAlgo::compare(A, B, 0.0f, 0.0f);
        r.maxDifference = static_cast<float>(c.maxerror);
        r.rmsError = c.rms_error;
        r.psnr = c.rms_error > 0.0 ? c.PSNR : std::numeric_limits<double>::infinity();
    }
    return r;
}

}  // namespace leapscope
