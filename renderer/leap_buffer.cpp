#include "renderer/leap_buffer.h"

#include <algorithm>

namespace leapscope {

void LeapBuffer::resize(int width, int height) {
    width_ = width;
    height_ = height;
    counts_.assign(static_cast<size_t>(width) * height, 0);
}

// The lattice makes each interior row one of two kinds, so the neighbour tests reduce to a
// fixed pattern (isDetector() gives the same answer for every case below):
// - even row y = 2m: the non-detectors are the x with x + m odd, and both horizontal
//   neighbours are detectors; the rows above and below hold detectors only if they are the
//   image border.
// - odd row: no detector inside the row; at each x exactly one of the rows above and below
//   (their shifts (y - 1) / 2 and (y + 1) / 2 differ by one) has a lattice detector, either may
//   be the border (all detectors), and x = 1 and x = w - 2 touch the side borders.
void LeapBuffer::fillRows(int y0, int y1) {
    const int w = width_, h = height_;
    for (int y = std::max(y0, 1); y < std::min(y1, h - 1); ++y) {
        uint16_t* row = counts_.data() + index(0, y);
        const uint16_t* up = row - w;
        const uint16_t* down = row + w;
        const bool upBorder = y - 1 == 0, downBorder = y + 1 == h - 1;
        if ((y & 1) == 0) {
            for (int x = 1 + ((y >> 1) & 1); x < w - 1; x += 2) {  // x + y/2 odd
                uint16_t m = std::max(row[x - 1], row[x + 1]);
                if (upBorder) m = std::max(m, up[x]);
                if (downBorder) m = std::max(m, down[x]);
                row[x] = m;
            }
        } else {
            const int upShift = (y - 1) >> 1;
            for (int x = 1; x < w - 1; ++x) {
                // The lattice detector above when x + (y - 1) / 2 is even, else the one below.
                uint16_t m = ((x + upShift) & 1) == 0 ? up[x] : down[x];
                if (upBorder) m = std::max(m, up[x]);
                if (downBorder) m = std::max(m, down[x]);
                row[x] = m;
            }
            if (w > 2) {  // the side borders' detectors
                row[1] = std::max(row[1], row[0]);
                row[w - 2] = std::max(row[w - 2], row[w - 1]);
            }
        }
    }
}

}  // namespace leapscope
