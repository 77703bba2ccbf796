#include "renderer/detail/classified_table.h"
#include "renderer/detail/sampler.h"
#include "renderer/gradient_volume.h"
#include "tests/test_util.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <array>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <string>

namespace leapscope {
namespace {

using namespace detail;  // the sampler and its packet kernels are the renderer's internals

Volume randomVolume(glm::i64vec3 dims, uint64_t seed) {
    Volume v(VoxelType::F32, dims);
    test::Rng rng(seed);
    for (int64_t k = 0; k < dims.z; ++k)
        for (int64_t j = 0; j < dims.y; ++j)
            for (int64_t i = 0; i < dims.x; ++i) v.setValue(i, j, k, rng.uniform(0, 100));
    return v;
}

TEST(Sampler, TrilinearReproducesVoxelsAndClampsToTheEdge) {
    const Volume v = randomVolume({5, 4, 3}, 1);
    const VolumeView<float> s(v);
    for (int k = 0; k < 3; ++k)
        for (int j = 0; j < 4; ++j)
            for (int i = 0; i < 5; ++i) {
                // Exact where the fraction is 0; on the upper border voxel the fraction is 1
                // and a + 1 * (b - a) may round by an ulp, so compare to 4 ulps there.
                const bool upper = i == 4 || j == 3 || k == 2;
                if (upper)
                    EXPECT_FLOAT_EQ(s.sample(glm::vec3(i, j, k)), float(v.value(i, j, k)));
                else
                    EXPECT_EQ(s.sample(glm::vec3(i, j, k)), float(v.value(i, j, k)));
            }
    // Outside [0, n-1] the border voxel repeats (the volume's outer half voxel).
    EXPECT_EQ(s.sample(glm::vec3(-0.5f, 0, 0)), float(v.value(0, 0, 0)));
    EXPECT_FLOAT_EQ(s.sample(glm::vec3(4.5f, 3.4f, 2.5f)), float(v.value(4, 3, 2)));
}

TEST(Sampler, LinearFieldIsInterpolatedExactlyEnough) {
    // Trilinear interpolation reproduces a linear function (up to float rounding).
    Volume v(VoxelType::F32, {6, 6, 6});
    for (int k = 0; k < 6; ++k)
        for (int j = 0; j < 6; ++j)
            for (int i = 0; i < 6; ++i) v.setValue(i, j, k, 2.0 * i - 3.0 * j + 0.5 * k);
    const VolumeView<float> s(v);
    test::Rng rng(2);
    for (int t = 0; t < 1000; ++t) {
        const glm::vec3 p(rng.uniform(0, 5), rng.uniform(0, 5), rng.uniform(0, 5));
        EXPECT_NEAR(s.sample(p), 2.0 * p.x - 3.0 * p.y + 0.5 * p.z, 1e-4);
    }
}

TEST(Sampler, FastCentralDifferenceAgreesWithSixFullSamples) {
    // The shared-weight gradient and the plain one differ only by float rounding: a few ulps
    // of the values (<= 100 here, ulp 7.6e-6), so 1e-4 is a generous bound.
    const Volume v = randomVolume({9, 8, 7}, 3);
    const VolumeView<float> s(v);
    test::Rng rng(4);
    const glm::vec3 ex(1, 0, 0), ey(0, 1, 0), ez(0, 0, 1);
    for (int t = 0; t < 20000; ++t) {
        const glm::vec3 p(rng.uniform(-0.5, 8.5), rng.uniform(-0.5, 7.5), rng.uniform(-0.5, 6.5));
        const glm::vec3 g = s.centralDifference(p);
        EXPECT_NEAR(g.x, s.sample(p + ex) - s.sample(p - ex), 1e-4)
            << p.x << " " << p.y << " " << p.z;
        EXPECT_NEAR(g.y, s.sample(p + ey) - s.sample(p - ey), 1e-4);
        EXPECT_NEAR(g.z, s.sample(p + ez) - s.sample(p - ez), 1e-4);
    }
}

constexpr std::array<VoxelType, 4> kAllTypes{VoxelType::U8, VoxelType::U16, VoxelType::I16,
                                             VoxelType::F32};

// A volume of random voxels over the type's whole range.
Volume randomTypedVolume(VoxelType type, glm::i64vec3 dims, test::Rng& rng) {
    Volume v(type, dims, glm::dvec3(1.0));
    double lo = 0, hi = 255;
    if (type == VoxelType::U16) hi = 65535;
    if (type == VoxelType::I16) lo = -32768, hi = 32767;
    if (type == VoxelType::F32) lo = -1e6, hi = 1e6;
    for (int64_t k = 0; k < dims.z; ++k)
        for (int64_t j = 0; j < dims.y; ++j)
            for (int64_t i = 0; i < dims.x; ++i) {
                const double x = rng.uniform(lo, hi);
                v.setValue(i, j, k, type == VoxelType::F32 ? x : std::floor(x));
            }
    return v;
}

template <typename T>
void expectPacketsMatchScalar(const Volume& vol, bool gather, bool pairGathers, test::Rng& rng) {
    // The packet kernels promise the scalar result bit for bit, lane by lane (simd.h), for any
    // position: inside, on the border, outside (clamped) and NaN; with voxel loads by gathers
    // (AVX2 builds, 16-bit voxels), by per-lane loads at 32-bit indices (the default on
    // processors other than Intel's) and by per-lane pointers (what volumes past 2^31 voxels use).
    VolumeView<T> s(vol, gather, pairGathers);
    const std::shared_ptr<const GradientVolume> gradients = GradientVolume::build(vol);
    s.useGradients(gradients->data());
    const glm::dvec3 n(vol.dims());
    auto coordinate = [&](int a) -> float {
        switch (rng.integer(0, 9)) {
            case 0:
                return float(rng.integer(-1, int(n[a])));  // on a voxel plane
            case 1:
                return std::nanf("");
            case 2:
                return float(rng.uniform(-3, n[a] + 2));  // well outside
            default:
                return float(rng.uniform(-0.5, n[a] - 0.5));
        }
    };
    for (int t = 0; t < 4000; ++t) {
        simd::V3 p;
        for (int l = 0; l < simd::kLanes; ++l)
            p.x[l] = coordinate(0), p.y[l] = coordinate(1), p.z[l] = coordinate(2);
        // Half the packets keep every lane inside, so the all-interior gradient path runs too.
        if (t % 2) {
            for (int l = 0; l < simd::kLanes; ++l) {
                p.x[l] = float(rng.uniform(1, std::max(1.0, n.x - 2))),
                p.y[l] = float(rng.uniform(1, std::max(1.0, n.y - 2)));
                p.z[l] = float(rng.uniform(1, std::max(1.0, n.z - 2)));
            }
        }
        const simd::Vf v = s.samplePacket(p);
        const simd::Vf vb = s.bsplineSamplePacket(p);
        const simd::V3 g = s.centralDifferencePacket(p);
        const simd::V3 gb = s.bsplineGradientPacket(p);
        const simd::V3 gp = s.precomputedGradientPacket(p);
        for (int l = 0; l < simd::kLanes; ++l) {
            const glm::vec3 q(p.x[l], p.y[l], p.z[l]);
            const float v1 = s.sample(q);
            const glm::vec3 g1 = s.centralDifference(q);
            // Compare bits (NaN == NaN is false, and -0 == +0 hides a sign).
            auto bits = [](float x) {
                uint32_t b;
                std::memcpy(&b, &x, 4);
                return b;
            };
            ASSERT_EQ(bits(v[l]), bits(v1)) << "sample at " << q.x << " " << q.y << " " << q.z;
            ASSERT_EQ(bits(vb[l]), bits(s.bsplineSample(q)))
                << "B-spline sample at " << q.x << " " << q.y << " " << q.z;
            ASSERT_EQ(bits(g.x[l]), bits(g1.x))
                << "gradient at " << q.x << " " << q.y << " " << q.z;
            ASSERT_EQ(bits(g.y[l]), bits(g1.y));
            ASSERT_EQ(bits(g.z[l]), bits(g1.z));
            const glm::vec3 b1 = s.bsplineGradient(q);
            ASSERT_EQ(bits(gb.x[l]), bits(b1.x))
                << "B-spline gradient at " << q.x << " " << q.y << " " << q.z;
            ASSERT_EQ(bits(gb.y[l]), bits(b1.y));
            ASSERT_EQ(bits(gb.z[l]), bits(b1.z));
            const glm::vec3 p1 = s.precomputedGradient(q);
            ASSERT_EQ(bits(gp.x[l]), bits(p1.x))
                << "precomputed gradient at " << q.x << " " << q.y << " " << q.z;
            ASSERT_EQ(bits(gp.y[l]), bits(p1.y));
            ASSERT_EQ(bits(gp.z[l]), bits(p1.z));
        }
    }
}

TEST(Sampler, PacketKernelsEqualTheScalarOnesBitForBit) {
    test::Rng rng(11);
    for (int c = 0; c < 40; ++c) {
        const glm::i64vec3 dims(rng.integer(1, 9), rng.integer(1, 9), rng.integer(1, 9));
        const VoxelType type = kAllTypes[c % kAllTypes.size()];
        Volume v = randomTypedVolume(type, dims, rng);
        if (type == VoxelType::F32 && c % 2) v.setValue(0, 0, 0, std::nan(""));  // the NaN rule
        SCOPED_TRACE(std::string(voxelTypeName(type)) + " " + std::to_string(dims.x) + "x" +
                     std::to_string(dims.y) + "x" + std::to_string(dims.z));
        dispatchVoxelType(type, [&](auto* tag) {
            for (bool gather : {true, false}) {
                for (bool pairGathers : {true, false}) {
                    using T = std::remove_pointer_t<decltype(tag)>;
                    expectPacketsMatchScalar<T>(v, gather, pairGathers, rng);
                }
            }
        });
    }
}

TEST(Sampler, BSplineSampleReproducesLinearFieldsAndSmoothsAQuadraticByAThird) {
    // The uniform cubic B-spline reproduces linear functions, and its kernel has variance 1/3
    // voxel^2 per axis, so on x^2 + y^2 + z^2 it gives the field plus 3 * 1/3 = 1 exactly
    // (away from the clamped border), up to float rounding of values up to ~300.
    Volume ramp(VoxelType::F32, {9, 8, 7}), bowl(VoxelType::F32, {9, 8, 7});
    for (int k = 0; k < 7; ++k)
        for (int j = 0; j < 8; ++j)
            for (int i = 0; i < 9; ++i) {
                ramp.setValue(i, j, k, 3.0 * i - 2.0 * j + 0.5 * k + 10.0);
                bowl.setValue(i, j, k, double(i * i + j * j + k * k));
            }
    const VolumeView<float> r(ramp), b(bowl);
    test::Rng rng(21);
    for (int t = 0; t < 500; ++t) {
        const glm::vec3 p(rng.uniform(1, 6.999), rng.uniform(1, 5.999), rng.uniform(1, 4.999));
        EXPECT_NEAR(r.bsplineSample(p), 3.0 * p.x - 2.0 * p.y + 0.5 * p.z + 10.0, 1e-4);
        EXPECT_NEAR(b.bsplineSample(p), glm::dot(glm::dvec3(p), glm::dvec3(p)) + 1.0, 1e-3);
    }
}

TEST(Sampler, BSplineSampleStaysWithinItsSupportsRange) {
    // What the empty tests rely on (raycaster.cpp, point (1)): a B-spline sample in cell c lies
    // within the range of the voxels of cubicSupport({c, c}), widened by kBSplineRelError of the
    // largest magnitude. Random voxels of every type, constant volumes at extreme values (where
    // the weights' rounding shows undiluted), random positions including the border; the
    // largest error seen must also stay under a quarter of the bound, the headroom it claims.
    test::Rng rng(22);
    double worst = 0.0;
    for (int c = 0; c < 60; ++c) {
        const glm::i64vec3 dims(rng.integer(1, 9), rng.integer(1, 9), rng.integer(1, 9));
        const VoxelType type = kAllTypes[c % kAllTypes.size()];
        Volume v = randomTypedVolume(type, dims, rng);
        if (c % 3 == 0) {  // constant at the type's extreme
            const double x = type == VoxelType::U8    ? 255.0
                             : type == VoxelType::U16 ? 65535.0
                             : type == VoxelType::I16 ? -32768.0
                                                      : 3.0e38;
            for (int64_t k = 0; k < dims.z; ++k)
                for (int64_t j = 0; j < dims.y; ++j)
                    for (int64_t i = 0; i < dims.x; ++i) v.setValue(i, j, k, x);
        }
        dispatchVoxelType(type, [&](auto* tag) {
            using T = std::remove_pointer_t<decltype(tag)>;
            const VolumeView<T> s(v);
            for (int t = 0; t < 400; ++t) {
                const glm::vec3 p(rng.uniform(-0.5, dims.x - 0.5), rng.uniform(-0.5, dims.y - 0.5),
                                  rng.uniform(-0.5, dims.z - 0.5));
                const glm::ivec3 cell = s.cellAt(p);
                float lo, hi;
                s.boxRange(s.cubicSupport(CellBox{cell, cell}), lo, hi);
                const double mag = std::max(std::abs(double(lo)), std::abs(double(hi)));
                const double x = s.bsplineSample(p);
                const double out = std::max({0.0, double(lo) - x, x - double(hi)});
                worst = std::max(worst, out / mag);
                ASSERT_LE(out, ClassifiedTable::kBSplineRelError * mag)
                    << voxelTypeName(type) << " at " << p.x << " " << p.y << " " << p.z;
            }
        });
    }
    std::printf("largest excess over the support's range: %.3g of the magnitude (bound %.3g)\n",
                worst, double(ClassifiedTable::kBSplineRelError));
    EXPECT_LE(worst, 0.25 * ClassifiedTable::kBSplineRelError);
}

TEST(Sampler, CubicSupportGrowsABoxByOneCellClampedToTheVolume) {
    const VolumeView<float> s(Volume(VoxelType::F32, {6, 1, 3}));  // cells 0..4, 0..0, 0..1
    const CellBox g = s.cubicSupport(CellBox{{2, 0, 0}, {4, 0, 1}});
    EXPECT_EQ(g.lo, glm::ivec3(1, 0, 0));
    EXPECT_EQ(g.hi, glm::ivec3(4, 0, 1));
    const CellBox h = s.cubicSupport(CellBox{{0, 0, 1}, {0, 0, 1}});
    EXPECT_EQ(h.lo, glm::ivec3(0, 0, 0));
    EXPECT_EQ(h.hi, glm::ivec3(1, 0, 1));
}

TEST(Sampler, BoxRangeIsTheExactMinAndMaxOfItsVoxels) {
    // boxRange reads 16-bit rows eight voxels at a time (masking the tail, declining near the
    // array's end); every type and box shape must give the brute-force answer.
    test::Rng rng(12);
    for (int c = 0; c < 200; ++c) {
        const glm::i64vec3 dims(rng.integer(1, 20), rng.integer(1, 6), rng.integer(1, 6));
        const VoxelType type = kAllTypes[c % kAllTypes.size()];
        const Volume v = randomTypedVolume(type, dims, rng);
        const glm::ivec3 cells(std::max<int64_t>(1, dims.x - 1), std::max<int64_t>(1, dims.y - 1),
                               std::max<int64_t>(1, dims.z - 1));
        for (int t = 0; t < 50; ++t) {
            CellBox b;
            for (int a = 0; a < 3; ++a) {
                const int p = rng.integer(0, cells[a] - 1), q = rng.integer(0, cells[a] - 1);
                b.lo[a] = std::min(p, q);
                b.hi[a] = std::max(p, q);
            }
            if (t == 0) b = {{0, 0, 0}, cells - 1};  // the whole volume
            if (t == 1) b = {cells - 1, cells - 1};  // the last cell
            double lo = INFINITY, hi = -INFINITY;
            for (int64_t k = b.lo.z; k <= std::min<int64_t>(b.hi.z + 1, dims.z - 1); ++k)
                for (int64_t j = b.lo.y; j <= std::min<int64_t>(b.hi.y + 1, dims.y - 1); ++j)
                    for (int64_t i = b.lo.x; i <= std::min<int64_t>(b.hi.x + 1, dims.x - 1); ++i) {
                        lo = std::min(lo, v.value(i, j, k));
                        hi = std::max(hi, v.value(i, j, k));
                    }
            float flo = 0, fhi = 0;
            dispatchVoxelType(type, [&](auto* tag) {
                VolumeView<std::remove_pointer_t<decltype(tag)>>(v).boxRange(b, flo, fhi);
            });
            ASSERT_EQ(flo, float(lo)) << voxelTypeName(type) << " case " << c << " box " << t;
            ASSERT_EQ(fhi, float(hi)) << voxelTypeName(type) << " case " << c << " box " << t;
        }
    }
}

template <typename T>
void expectSmallBoxesMatchBoxRange(const Volume& v, test::Rng& rng) {
    const VolumeView<T> s(v);
    if (!s.gathersBoxes()) return;  // non-AVX2 builds, other voxel types, 1-voxel axes
    const glm::i64vec3 dims = v.dims();
    for (int t = 0; t < 200; ++t) {
        simd::Vi lo[3], hi[3];
        for (int l = 0; l < simd::kLanes; ++l) {
            for (int a = 0; a < 3; ++a) {
                const int last = int(dims[a]) - 2;  // the last cell
                lo[a][l] = rng.integer(0, last);
                hi[a][l] = std::min(last, lo[a][l] + rng.integer(0, 1));  // 1 or 2 cells
            }
        }
        simd::Vf mn, mx;
        s.smallBoxRangePacket(lo, hi, mn, mx);
        for (int l = 0; l < simd::kLanes; ++l) {
            float a, b;
            s.boxRange(CellBox{{lo[0][l], lo[1][l], lo[2][l]}, {hi[0][l], hi[1][l], hi[2][l]}}, a,
                       b);
            ASSERT_EQ(mn[l], a) << "lane " << l;
            ASSERT_EQ(mx[l], b) << "lane " << l;
        }
    }
}

TEST(Sampler, GatheredSmallBoxRangesEqualBoxRange) {
    // The detectors test boxes of up to 2 cells per axis eight lanes at a time by gathers
    // (smallBoxRangePacket, AVX2 builds, 16-bit voxels; with AVX-512 four voxels per lane and row,
    // which declines for packets that reach the array's last voxels: the small volumes here
    // take both ways); each lane must equal boxRange, which the test above checks against
    // brute force.
    if (!VolumeView<int16_t>(Volume(VoxelType::I16, {2, 2, 2})).gathersBoxes()) {
        GTEST_SKIP() << "this build has no AVX2 gathers (LEAPSCOPE_NATIVE off or an older CPU)";
    }
    test::Rng rng(13);
    for (int c = 0; c < 60; ++c) {
        const glm::i64vec3 dims(rng.integer(2, 12), rng.integer(2, 6), rng.integer(2, 6));
        const VoxelType type = c % 2 ? VoxelType::I16 : VoxelType::U16;
        const Volume v = randomTypedVolume(type, dims, rng);
        dispatchVoxelType(type, [&](auto* tag) {
            expectSmallBoxesMatchBoxRange<std::remove_pointer_t<decltype(tag)>>(v, rng);
        });
    }
}

TEST(Sampler, CellOfIsMonotonic) {
    // The leap guarantee needs: a <= b implies cellOf(a) <= cellOf(b), clamps included.
    const Volume v(VoxelType::U8, {7, 1, 2});
    const VolumeView<uint8_t> s(v);
    for (int a = 0; a < 3; ++a) {
        int last = -1;
        for (float x = -3.0f; x < 10.0f; x += 0.01f) {
            const int c = s.cellOf(a, x);
            EXPECT_GE(c, last);
            last = c;
        }
        EXPECT_LE(last, std::max<int>(0, int(v.dims()[a]) - 2));
    }
}

}  // namespace
}  // namespace leapscope
