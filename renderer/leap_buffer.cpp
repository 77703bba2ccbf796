#include "renderer/leap_buffer.h"

#include <algorithm>

namespace leapscope {

void LeapBuffer::resize(int width, int height) {
    width_ = width;
    height_ = height;
    counts_.assign(static_cast<size_t>(width) * height, 0);
}

void LeapBuffer::fillRows(int y0, int y1) {
    for (int y = y0; y < y1; ++y) {
        for (int x = 0; x < width_; ++x) {
            if (isDetector(x, y, width_, height_)) continue;
            // Not on the border, so all four neighbours exist; at least one is a detector.
            uint16_t m = kSaturated;
            if (isDetector(x - 1, y, width_, height_)) m = std::min(m, at(x - 1, y));
            if (isDetector(x + 1, y, width_, height_)) m = std::min(m, at(x + 1, y));
            if (isDetector(x, y - 1, width_, height_)) m = std::min(m, at(x, y - 1));
            if (isDetector(x, y + 1, width_, height_)) m = std::min(m, at(x, y + 1));
            counts_[index(x, y)] = m;
        }
    }
}

}  // namespace leapscope
