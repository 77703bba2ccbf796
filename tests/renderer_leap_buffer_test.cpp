#include "renderer/leap_buffer.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <random>
#include <vector>

namespace leapscope {
namespace {

TEST(LeapBuffer, ZigZagLatticeIsOneInFourInTheInterior) {
    const int w = 400, h = 400;
    int64_t interior = 0, detectors = 0;
    for (int y = 1; y < h - 1; ++y)
        for (int x = 1; x < w - 1; ++x) {
            ++interior;
            detectors += LeapBuffer::isDetector(x, y, w, h);
        }
    EXPECT_NEAR(double(detectors) / interior, 0.25, 0.005);
}

TEST(LeapBuffer, EveryBorderPixelIsADetector) {
    for (int w : {1, 2, 3, 7}) {
        for (int h : {1, 2, 5}) {
            for (int x = 0; x < w; ++x) {
                EXPECT_TRUE(LeapBuffer::isDetector(x, 0, w, h));
                EXPECT_TRUE(LeapBuffer::isDetector(x, h - 1, w, h));
            }
            for (int y = 0; y < h; ++y) {
                EXPECT_TRUE(LeapBuffer::isDetector(0, y, w, h));
                EXPECT_TRUE(LeapBuffer::isDetector(w - 1, y, w, h));
            }
        }
    }
}

TEST(LeapBuffer, EveryLeapPixelHasAnAdjacentDetector) {
    // The exactness argument (raycaster.cpp) needs a detector among the 4 edge neighbours.
    for (int w : {3, 4, 5, 17, 64}) {
        for (int h : {3, 4, 9, 33}) {
            for (int y = 0; y < h; ++y)
                for (int x = 0; x < w; ++x) {
                    if (LeapBuffer::isDetector(x, y, w, h)) continue;
                    const bool adjacent = LeapBuffer::isDetector(x - 1, y, w, h) ||
                                          LeapBuffer::isDetector(x + 1, y, w, h) ||
                                          LeapBuffer::isDetector(x, y - 1, w, h) ||
                                          LeapBuffer::isDetector(x, y + 1, w, h);
                    EXPECT_TRUE(adjacent) << x << "," << y << " in " << w << "x" << h;
                }
        }
    }
}

TEST(LeapBuffer, FillTakesTheMaximumOfAdjacentDetectors) {
    // Random counts (fixed seed) on images of every size class: odd and even sides, the
    // smallest with an interior, thin ones with none; each pixel against its definition.
    std::mt19937 rng(7);
    std::uniform_int_distribution<int> count(0, 70000);
    for (int w : {1, 2, 3, 4, 5, 8, 9, 17, 64}) {
        for (int h : {1, 2, 3, 4, 7, 10, 33}) {
            LeapBuffer lb;
            lb.resize(w, h);
            std::vector<int> stored(size_t(w) * h, 0);
            for (int y = 0; y < h; ++y)
                for (int x = 0; x < w; ++x)
                    if (LeapBuffer::isDetector(x, y, w, h)) {
                        stored[size_t(y) * w + x] =
                            std::min(count(rng), int(LeapBuffer::kSaturated));
                        lb.store(x, y, stored[size_t(y) * w + x]);
                    }
            // In two row ranges, as the renderer's parallel rows do.
            lb.fillRows(0, h / 2);
            lb.fillRows(h / 2, h);
            for (int y = 0; y < h; ++y)
                for (int x = 0; x < w; ++x) {
                    int m = -1;  // every non-detector has an adjacent detector
                    if (LeapBuffer::isDetector(x, y, w, h)) {
                        m = stored[size_t(y) * w + x];
                    } else {
                        const int nb[4][2] = {{x - 1, y}, {x + 1, y}, {x, y - 1}, {x, y + 1}};
                        for (const auto& q : nb)
                            if (LeapBuffer::isDetector(q[0], q[1], w, h))
                                m = std::max(m, stored[size_t(q[1]) * w + q[0]]);
                    }
                    EXPECT_EQ(lb.at(x, y), m) << x << "," << y << " in " << w << "x" << h;
                }
        }
    }
}

TEST(LeapBuffer, CountsSaturateInsteadOfWrapping) {
    LeapBuffer lb;
    lb.resize(1, 1);
    lb.store(0, 0, 70000);
    EXPECT_EQ(lb.at(0, 0), LeapBuffer::kSaturated);
    lb.store(0, 0, int64_t(1) << 40);
    EXPECT_EQ(lb.at(0, 0), LeapBuffer::kSaturated);
    lb.store(0, 0, -3);
    EXPECT_EQ(lb.at(0, 0), 0);
}

}  // namespace
}  // namespace leapscope
