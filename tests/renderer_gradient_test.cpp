// The shading's gradient filters (raycaster.h, GradientFilter) against analytic gradients.
//
// Both filters reproduce polynomials of low degree exactly, and miss cubics by a known amount:
//   Central  trilinear interpolation of the grid's central differences (v[i+1] - v[i-1]) / 2.
//            For v = x^2 that is 2i, interpolated linearly: 2x, exact. For v = x^3 it is
//            3i^2 + 1, interpolated between i = c and c + 1: 3x^2 + 1 + 3f(1 - f) at x = c + f.
//   BSpline  the derivative of sum_i B(x - i) v[i] with the cubic B-spline B. Its moments are
//            sum_i B(x - i) (i - x)^k = 1, 0, 1/3, 0 for k = 0..3, so v = x^2 gives x^2 + 1/3
//            (gradient 2x, exact) and v = x^3 gives x^3 + x (gradient 3x^2 + 1).
//   Precomputed  the B-spline gradient at the voxels, interpolated trilinearly: exact where
//            the B-spline's is linear (polynomials to degree 2); for v = x^3 the voxels hold
//            3i^2 + 1, interpolated linearly, as central differences: 3x^2 + 1 + 3f(1 - f).
// The volumes are float and the values small, so float rounding (relative 2^-24 per operation,
// a few dozen operations) is far below the tolerances used.
#include "datasets/synthetic.h"
#include "renderer/gradient_volume.h"
#include "renderer/raycaster.h"
#include "tests/test_util.h"

#include <gtest/gtest.h>

#include <cmath>
#include <functional>

namespace leapscope {
namespace {

constexpr GradientFilter kFilters[] = {GradientFilter::Central, GradientFilter::BSpline,
                                       GradientFilter::Precomputed};

// A float volume of f at the voxel positions (index units), with the given spacing.
Volume sampled(glm::i64vec3 dims, glm::dvec3 spacing,
               const std::function<double(const glm::dvec3&)>& f) {
    Volume v(VoxelType::F32, dims, spacing);
    for (int64_t k = 0; k < dims.z; ++k)
        for (int64_t j = 0; j < dims.y; ++j)
            for (int64_t i = 0; i < dims.x; ++i) v.setValue(i, j, k, f(glm::dvec3(i, j, k)));
    return v;
}

// A position whose 4 x 4 x 4 neighbourhood lies inside a volume of `dims`.
glm::dvec3 interiorPoint(test::Rng& rng, glm::i64vec3 dims) {
    return {rng.uniform(1.0, dims.x - 2.001), rng.uniform(1.0, dims.y - 2.001),
            rng.uniform(1.0, dims.z - 2.001)};
}

TEST(Gradient, FiltersHaveNamesAndRejectOthers) {
    for (GradientFilter f : kFilters) EXPECT_EQ(parseGradientFilter(gradientFilterName(f)), f);
    EXPECT_THROW(parseGradientFilter("sobel"), std::invalid_argument);
}

TEST(Gradient, BothFiltersAreExactOnALinearRampWithAnisotropicSpacing) {
    const glm::dvec3 spacing(0.7, 1.1, 2.5), slope(3.0, -5.0, 7.0);  // value per mm
    const Volume v = sampled({12, 11, 10}, spacing, [&](const glm::dvec3& i) {
        return 20.0 + glm::dot(slope, i * spacing);
    });
    const std::shared_ptr<const GradientVolume> gv = GradientVolume::build(v);
    test::Rng rng(5);
    for (GradientFilter f : kFilters) {
        for (int t = 0; t < 200; ++t) {
            const glm::dvec3 p = interiorPoint(rng, v.dims());
            const glm::dvec3 g = shadingGradient(v, f, p, gv.get());
            for (int a = 0; a < 3; ++a) {
                // Values up to ~150 in float: rounding well under 1e-3 of the slope.
                EXPECT_NEAR(g[a], slope[a], 2e-3 * std::abs(slope[a]))
                    << gradientFilterName(f) << " axis " << a << " at " << p.x << " " << p.y << " "
                    << p.z;
            }
        }
    }
}

TEST(Gradient, BothFiltersAreExactOnAQuadratic) {
    // v = x^2 + x y - 2 z^2 (index units, spacing 1): gradient (2x + y, x, -4z).
    const Volume v = sampled({14, 14, 14}, glm::dvec3(1.0), [](const glm::dvec3& i) {
        return i.x * i.x + i.x * i.y - 2.0 * i.z * i.z;
    });
    const std::shared_ptr<const GradientVolume> gv = GradientVolume::build(v);
    test::Rng rng(6);
    for (GradientFilter f : kFilters) {
        for (int t = 0; t < 200; ++t) {
            const glm::dvec3 p = interiorPoint(rng, v.dims());
            const glm::dvec3 g = shadingGradient(v, f, p, gv.get()),
                             want(2 * p.x + p.y, p.x, -4 * p.z);
            for (int a = 0; a < 3; ++a) EXPECT_NEAR(g[a], want[a], 1e-3) << gradientFilterName(f);
        }
    }
}

TEST(Gradient, CubicTruncationErrorsAreTheKnownOnes) {
    const Volume v =
        sampled({16, 6, 6}, glm::dvec3(1.0), [](const glm::dvec3& i) { return i.x * i.x * i.x; });
    const std::shared_ptr<const GradientVolume> gv = GradientVolume::build(v);
    test::Rng rng(7);
    for (int t = 0; t < 200; ++t) {
        const glm::dvec3 p = interiorPoint(rng, v.dims());
        const double f = p.x - std::floor(p.x), exact = 3.0 * p.x * p.x;
        // Values up to 3400 in float: rounding under 0.01.
        EXPECT_NEAR(shadingGradient(v, GradientFilter::Central, p).x,
                    exact + 1.0 + 3.0 * f * (1.0 - f), 0.01);
        EXPECT_NEAR(shadingGradient(v, GradientFilter::BSpline, p).x, exact + 1.0, 0.01);
        EXPECT_NEAR(shadingGradient(v, GradientFilter::BSpline, p).y, 0.0, 1e-3);
        EXPECT_NEAR(shadingGradient(v, GradientFilter::Precomputed, p, gv.get()).x,
                    exact + 1.0 + 3.0 * f * (1.0 - f), 0.01);
    }
}

TEST(Gradient, PrecomputedIsTheBSplineAtEveryVoxelAndNeedsItsVolume) {
    test::Rng rng(10);
    const Volume v = sampled({7, 6, 5}, glm::dvec3(0.5, 1.0, 2.0),
                             [&](const glm::dvec3&) { return rng.uniform(-100.0, 100.0); });
    const std::shared_ptr<const GradientVolume> gv = GradientVolume::build(v);
    EXPECT_EQ(gv->byteCount(), size_t(7 * 6 * 5 * 12));
    EXPECT_EQ(GradientVolume::bytesFor({512, 512, 700}), uint64_t(512) * 512 * 700 * 12);
    for (int64_t k = 0; k < 5; ++k)
        for (int64_t j = 0; j < 6; ++j)
            for (int64_t i = 0; i < 7; ++i) {  // the border voxels too: both clamp alike
                const glm::dvec3 p(i, j, k);
                const glm::dvec3 pre = shadingGradient(v, GradientFilter::Precomputed, p, gv.get()),
                                 bs = shadingGradient(v, GradientFilter::BSpline, p);
                // The build sums the same 27 weighted voxels separably, in another order: equal
                // up to float rounding (values ~100, a few dozen operations).
                for (int a = 0; a < 3; ++a) EXPECT_NEAR(pre[a], bs[a], 1e-4) << i << " " << j;
            }
    EXPECT_THROW(shadingGradient(v, GradientFilter::Precomputed, glm::dvec3(1.0)),
                 std::invalid_argument);
    const Volume other = sampled({7, 6, 6}, glm::dvec3(1.0), [](const glm::dvec3&) { return 0.0; });
    EXPECT_THROW(shadingGradient(other, GradientFilter::Precomputed, glm::dvec3(1.0), gv.get()),
                 std::invalid_argument);
}

TEST(Gradient, RenderingWithThePrecomputedFilterNeedsAGradientVolumeThatFits) {
    const Volume v = makeSphere({16, 16, 16}, glm::dvec3(7.5), 5.0);
    const TransferFunction tf(
        {{0.0, {0, 0, 0, 0}}, {0.3, {0, 0, 0, 0}}, {1.0, {1, 0.8f, 0.6f, 0.9f}}});
    Camera c;
    c.eye = {7.5, 7.5, -20.0};
    c.lookAt = {7.5, 7.5, 7.5};
    RenderSettings s;
    s.shading = true;
    s.gradient = GradientFilter::Precomputed;
    Image img;
    EXPECT_THROW(render(v, tf, c, 16, 16, s, img), std::invalid_argument);
    s.gradientVolume = GradientVolume::build(makeSphere({16, 16, 17}, glm::dvec3(7.5), 5.0));
    EXPECT_THROW(render(v, tf, c, 16, 16, s, img), std::invalid_argument);
    s.gradientVolume = GradientVolume::build(v);
    EXPECT_NO_THROW(render(v, tf, c, 16, 16, s, img));
    s.shading = false;  // unshaded frames need no gradient at all
    s.gradientVolume.reset();
    EXPECT_NO_THROW(render(v, tf, c, 16, 16, s, img));
}

// The build's values are the same for any thread count (each voxel its own computation).
TEST(Gradient, TheGradientVolumeIsTheSameForAnyThreadCount) {
    test::Rng rng(12);
    const Volume v = sampled({23, 19, 17}, glm::dvec3(1.0),
                             [&](const glm::dvec3&) { return rng.uniform(-100.0, 100.0); });
    std::vector<std::vector<float>> built;
    for (int threads : test::kThreadCounts) {
        test::withThreads(threads, [&] {
            const auto gv = GradientVolume::build(v);
            built.emplace_back(gv->data(), gv->data() + gv->byteCount() / sizeof(float));
        });
    }
    for (size_t r = 1; r < built.size(); ++r) EXPECT_EQ(built[r], built[0]);
}

TEST(Gradient, CentralIsTheTrilinearInterpolationOfTheGridsCentralDifferences) {
    // The estimator the literature calls "central differences on the grid, interpolated
    // trilinearly" is today's filter itself: shifting the trilinear field by one voxel keeps
    // its weights, so the two differ by rounding only.
    test::Rng rng(8);
    const Volume v = sampled({9, 8, 7}, glm::dvec3(1.0),
                             [&](const glm::dvec3&) { return rng.uniform(-100.0, 100.0); });
    auto gridDifference = [&](glm::i64vec3 i, int a) {
        glm::i64vec3 lo = i, hi = i;
        lo[a] -= 1;
        hi[a] += 1;
        return 0.5 * (v.value(hi.x, hi.y, hi.z) - v.value(lo.x, lo.y, lo.z));
    };
    for (int t = 0; t < 200; ++t) {
        const glm::dvec3 p = interiorPoint(rng, v.dims());
        const glm::i64vec3 c(glm::floor(p));
        const glm::dvec3 w = p - glm::dvec3(c);
        const glm::dvec3 g = shadingGradient(v, GradientFilter::Central, p);
        for (int a = 0; a < 3; ++a) {
            double sum = 0.0;
            for (int corner = 0; corner < 8; ++corner) {
                const glm::i64vec3 d(corner & 1, (corner >> 1) & 1, corner >> 2);
                double weight = 1.0;
                for (int b = 0; b < 3; ++b) weight *= d[b] ? w[b] : 1.0 - w[b];
                sum += weight * gridDifference(c + d, a);
            }
            EXPECT_NEAR(g[a], sum, 1e-4);
        }
    }
}

TEST(Gradient, BSplineIsContinuousAcrossVoxelPlanesWhereCentralKinks) {
    // The ripple on shaded walls: central differences of the trilinear field change slope at
    // every voxel plane, the B-spline's gradient does not (it is C1). On random data, compare
    // the gradient's slope just before and just after the plane x = 4.
    test::Rng rng(9);
    const Volume v = sampled({9, 9, 9}, glm::dvec3(1.0),
                             [&](const glm::dvec3&) { return rng.uniform(-100.0, 100.0); });
    double kinkCentral = 0.0, kinkBSpline = 0.0;
    const double h = 1e-2;
    for (int t = 0; t < 50; ++t) {
        const glm::dvec3 p(4.0, rng.uniform(2.0, 6.0), rng.uniform(2.0, 6.0));
        for (GradientFilter f : kFilters) {
            if (f == GradientFilter::Precomputed) continue;  // trilinear: kinks like central
            auto gy = [&](double dx) { return shadingGradient(v, f, p + glm::dvec3(dx, 0, 0)).y; };
            const double before = (gy(-h) - gy(-2 * h)) / h, after = (gy(2 * h) - gy(h)) / h;
            (f == GradientFilter::Central ? kinkCentral : kinkBSpline) += std::abs(after - before);
        }
    }
    // Central: a jump of the order of the data's differences (tens per voxel); the B-spline's
    // slope changes only by the 3h between the two slopes times its third derivative (here
    // about a thirtieth of the central jump).
    EXPECT_GT(kinkCentral, 10.0 * kinkBSpline) << kinkCentral << " vs " << kinkBSpline;
}

}  // namespace
}  // namespace leapscope
