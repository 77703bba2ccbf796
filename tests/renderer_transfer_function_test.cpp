#include "renderer/detail/classified_table.h"
#include "renderer/detail/sampler.h"
#include "renderer/transfer_function.h"
#include "tests/test_util.h"

#include <gtest/gtest.h>

#include <cmath>
#include <cstring>
#include <limits>

namespace leapscope {
namespace {

using detail::ClassifiedTable;  // the renderer's internals
using detail::VolumeView;

TEST(TransferFunction, EvaluatesPiecewiseLinearAndClampsBeyondTheEnds) {
    const TransferFunction tf({{0, {0, 0, 0, 0}}, {10, {1, 0.5f, 0, 1}}});
    EXPECT_EQ(tf.evaluate(-5), glm::vec4(0.0f));
    EXPECT_EQ(tf.evaluate(20), glm::vec4(1, 0.5f, 0, 1));
    EXPECT_NEAR(tf.evaluate(5).a, 0.5f, 1e-7);
    EXPECT_NEAR(tf.evaluate(5).g, 0.25f, 1e-7);
}

TEST(TransferFunction, RejectsBadPointsWithTheirIndex) {
    EXPECT_THROW(TransferFunction(std::vector<TfPoint>{}), std::invalid_argument);
    try {
        TransferFunction({{0, {0, 0, 0, 0}}, {-1, {0, 0, 0, 0}}});
        FAIL();
    } catch (const std::invalid_argument& e) {
        EXPECT_NE(std::string(e.what()).find("point 1"), std::string::npos) << e.what();
    }
    EXPECT_THROW(TransferFunction({{0, {0, 0, 0, 1.5f}}}), std::invalid_argument);
    EXPECT_THROW(TransferFunction({{std::nan(""), {0, 0, 0, 0}}}), std::invalid_argument);
    // Finite, but the classified table's float range (and its width) would overflow.
    EXPECT_THROW(TransferFunction({{-1e308, {0, 0, 0, 0}}, {1e308, {1, 1, 1, 1}}}),
                 std::invalid_argument);
}

TEST(ClassifiedTable, OpacityCorrectionKeepsZeroAndOneExact) {
    const TransferFunction tf({{0, {1, 1, 1, 0}}, {1, {1, 1, 1, 0.5f}}, {2, {1, 1, 1, 1}}});
    const ClassifiedTable t(tf, 0.25);
    EXPECT_EQ(t.alpha(-3.0f), 0.0f);
    EXPECT_EQ(t.alpha(0.0f), 0.0f);
    EXPECT_EQ(t.alpha(5.0f), 1.0f);
    // 1 - (1 - 0.5)^0.25, to the table's resolution.
    EXPECT_NEAR(t.alpha(1.0f), 1.0 - std::pow(0.5, 0.25), 1e-3);
}

TEST(ClassifiedTable, NarrowOpacityBandSurvivesTabulation) {
    // A band 1 HU wide in a domain 4000 wide: the table sizes itself to resolve it.
    const TransferFunction tf({{-1000, {1, 1, 1, 0}},
                               {500, {1, 1, 1, 0}},
                               {500.5, {1, 1, 1, 1}},
                               {501, {1, 1, 1, 0}},
                               {3000, {1, 1, 1, 0}}});
    const ClassifiedTable t(tf, 1.0);
    EXPECT_GT(t.alpha(500.5f), 0.9f);
    EXPECT_EQ(t.alpha(400.0f), 0.0f);
    EXPECT_FALSE(t.rangeIsEmpty(499.0f, 502.0f));
    EXPECT_TRUE(t.rangeIsEmpty(-1000.0f, 499.0f));
    // Past the 65536-entry cap a band is attenuated, but never lost to the empty test.
    const TransferFunction thin({{-1000, {1, 1, 1, 0}},
                                 {500, {1, 1, 1, 0}},
                                 {500.005, {1, 1, 1, 1}},
                                 {500.01, {1, 1, 1, 0}},
                                 {3000, {1, 1, 1, 0}}});
    const ClassifiedTable u(thin, 1.0);
    EXPECT_GT(u.alpha(500.005f), 0.0f);
    EXPECT_FALSE(u.rangeIsEmpty(500.0f, 500.01f));
}

// Open VKL-style conservativeness: whenever the range test calls a cell empty, every trilinear
// sample inside the cell has opacity exactly 0. Random cells, random transfer functions,
// random positions, including the cell's faces and corners.
TEST(ClassifiedTable, PacketPlaceAlphaAndColourEqualTheScalarOnesBitForBit) {
    // The cast classifies a packet of samples at once (placePacket, alphaPacket, rgbPacket, by
    // gathers with AVX2); each lane must give the scalar place(), alpha() and rgba(), for values
    // inside, outside and at the ends of the table, and for NaN and infinities.
    const TransferFunction tf({{-1000, {0, 0, 0, 0}},
                               {-500, {0.9f, 0.6f, 0.5f, 0}},
                               {-200, {0.85f, 0.55f, 0.45f, 0.9f}},
                               {3000, {1, 1, 1, 1}}});
    const ClassifiedTable t(tf, 0.35);
    test::Rng rng(21);
    const float special[] = {-1000.0f,
                             3000.0f,
                             -500.0f,
                             std::nanf(""),
                             std::numeric_limits<float>::infinity(),
                             -std::numeric_limits<float>::infinity(),
                             -1e30f,
                             1e30f};
    auto bits = [](float x) {
        uint32_t b;
        std::memcpy(&b, &x, 4);
        return b;
    };
    for (int trial = 0; trial < 20000; ++trial) {
        simd::Vf v;
        for (int l = 0; l < simd::kLanes; ++l) {
            v[l] = rng.chance(0.1) ? special[rng.integer(0, 7)] : float(rng.uniform(-1500, 3500));
        }
        const ClassifiedTable::PlacePacket q = t.placePacket(v);
        const simd::Vf a = t.alphaPacket(q);
        const simd::V3 c = t.rgbPacket(q);
        for (int l = 0; l < simd::kLanes; ++l) {
            const ClassifiedTable::Place p = t.place(v[l]);
            ASSERT_EQ(q.e[l], p.e) << v[l];
            ASSERT_EQ(bits(q.f[l]), bits(p.f)) << v[l];
            ASSERT_EQ(bits(a[l]), bits(t.alpha(p))) << v[l];
            const glm::vec4 s = t.rgba(p);
            ASSERT_EQ(bits(c.x[l]), bits(s.r)) << v[l];
            ASSERT_EQ(bits(c.y[l]), bits(s.g)) << v[l];
            ASSERT_EQ(bits(c.z[l]), bits(s.b)) << v[l];
        }
    }
}

TEST(ClassifiedTable, PacketRangeTestEqualsTheScalarOne) {
    // Detector lanes test eight boxes at once (rangeIsEmptyPacket);
    // each lane must answer as rangeIsEmpty, for ranges inside, across and outside the opaque band,
    // and for the infinite ranges of NaN cells.
    const TransferFunction tf({{-1000, {0, 0, 0, 0}},
                               {-500, {0.9f, 0.6f, 0.5f, 0}},
                               {-200, {0.85f, 0.55f, 0.45f, 0.9f}},
                               {100, {1, 1, 1, 0}}});
    const ClassifiedTable t(tf, 0.35);
    test::Rng rng(22);
    const float inf = std::numeric_limits<float>::infinity();
    int empty = 0, total = 0;
    for (int trial = 0; trial < 20000; ++trial) {
        simd::Vf lo, hi;
        for (int l = 0; l < simd::kLanes; ++l) {
            float a = float(rng.uniform(-1500, 500)),
                  b = a + float(rng.uniform(0, rng.chance(0.5) ? 20 : 800));
            if (rng.chance(0.05)) a = -inf, b = inf;
            if (rng.chance(0.05)) a = b = float(rng.integer(-3, 3) * 100 - 200);  // table points
            lo[l] = a, hi[l] = b;
        }
        const simd::Vi e = t.rangeIsEmptyPacket(lo, hi);
        for (int l = 0; l < simd::kLanes; ++l) {
            ASSERT_EQ(e[l] != 0, t.rangeIsEmpty(lo[l], hi[l])) << lo[l] << " " << hi[l];
            ASSERT_TRUE(e[l] == 0 || e[l] == -1);
            empty += e[l] != 0;
            ++total;
        }
    }
    EXPECT_GT(empty, total / 10);  // both answers occur often
    EXPECT_LT(empty, total * 9 / 10);
}

TEST(ClassifiedTable, EmptyRangeTestIsConservativeForTrilinearSamples) {
    test::Rng rng(7);
    int emptyCells = 0;
    for (int trial = 0; trial < 2000; ++trial) {
        Volume v(VoxelType::F32, {2, 2, 2});
        const double scale = std::pow(10.0, rng.uniform(-3, 6));
        for (int i = 0; i < 8; ++i)
            v.setValue(i & 1, (i >> 1) & 1, i >> 2, rng.uniform(-1, 1) * scale);
        std::vector<TfPoint> pts;
        double x = -scale;
        for (int i = 0; i < rng.integer(2, 6); ++i) {
            x += rng.uniform(0.0, 0.6) * scale;
            pts.push_back({x, {1, 1, 1, rng.chance(0.6) ? 0.0f : float(rng.uniform())}});
        }
        const TransferFunction tf(pts);
        const ClassifiedTable t(tf, rng.uniform(0.1, 2.0));
        const VolumeView<float> view(v);
        float lo, hi;
        view.cellRange({0, 0, 0}, lo, hi);
        if (!t.rangeIsEmpty(lo, hi)) continue;
        ++emptyCells;
        for (int s = 0; s < 200; ++s) {
            glm::vec3 p(float(rng.uniform()), float(rng.uniform()), float(rng.uniform()));
            if (s < 8) p = glm::vec3(s & 1, (s >> 1) & 1, s >> 2);
            const float val = view.sample(p);
            ASSERT_EQ(t.alpha(val), 0.0f)
                << "trial " << trial << " value " << val << " range [" << lo << ", " << hi << "]";
            ASSERT_EQ(t.lookup(val).a, 0.0f);
        }
    }
    EXPECT_GT(emptyCells, 200);  // the test must actually exercise empty cells
}

}  // namespace
}  // namespace leapscope
