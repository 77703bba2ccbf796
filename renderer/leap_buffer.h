// The leap buffer of Lakare & Kaufman (section 3.2): one saturating 16-bit sample count per pixel.
//
// Detector pixels (section 3.1, figure 2, and every border pixel, section 4.3) hold the lattice
// index of the first sample their ray could not prove empty. Filling (section 3.2, figure 3)
// gives every other pixel a count from the detectors whose influence area contains it: the
// paper takes their minimum; leapscope takes their maximum, which its guarantee allows.
//
// Influence area. The paper derives its influence area (figure 7b) from the shapes a cell
// group's projection can take. leapscope's guarantee (raycaster.cpp, "Why leaping is exact")
// instead bounds the distance between same-index samples of two rays, and is tightest for the
// nearest detectors. In the zig-zag lattice every non-detector pixel has a detector among its
// four edge neighbours, so the influence area of a detector is its four edge neighbours. Each
// adjacent detector's count proves on its own that the pixel's samples before it are empty
// (raycaster.cpp, point (3)), so every leap pixel takes the maximum over the (one to three)
// detectors adjacent to it: the latest start any of them proves.
#pragma once

#include <cstddef>
#include <cstdint>
#include <vector>

namespace leapscope {

class LeapBuffer {
  public:
    static constexpr uint16_t kSaturated = 0xFFFF;  // "at least 65535 samples"

    // Zig-zag 1-in-4 lattice (every other row, every other column, alternate rows shifted by
    // one: the lattice spanned by (2, 0) and (1, 2)) plus the whole image border.
    static bool isDetector(int x, int y, int width, int height) {
        if (x == 0 || y == 0 || x == width - 1 || y == height - 1) return true;
        return (y & 1) == 0 && ((x + (y >> 1)) & 1) == 0;
    }

    void resize(int width, int height);
    int width() const { return width_; }
    int height() const { return height_; }
    size_t bytes() const { return counts_.size() * sizeof(uint16_t); }

    // Stores a count (a detector's, before the fill), saturating at kSaturated (never wrapping).
    void store(int x, int y, int64_t count) {
        counts_[index(x, y)] = count >= kSaturated ? kSaturated
                               : count <= 0        ? 0
                                                   : static_cast<uint16_t>(count);
    }
    uint16_t at(int x, int y) const { return counts_[index(x, y)]; }

    // Fills the non-detector pixels of rows [y0, y1) from their influencing detectors (maximum).
    // Reads only detector pixels, so rows can be filled in parallel.
    void fillRows(int y0, int y1);

  private:
    size_t index(int x, int y) const { return static_cast<size_t>(y) * width_ + x; }
    int width_ = 0, height_ = 0;
    std::vector<uint16_t> counts_;
};

}  // namespace leapscope
