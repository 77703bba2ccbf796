// The continuous fields the synthetic scenes sample (datasets/fields.h): each against its
// generator's voxels, its gradient against finite differences, its Lipschitz bound against the
// steepest slopes sampled. Colons are small (at most 128 x 128 x 96 voxels), as in
// datasets_colon_test.cpp.
#include "datasets/fields.h"

#include <glm/geometric.hpp>
#include <gtest/gtest.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <functional>
#include <numbers>
#include <stdexcept>
#include <string>
#include <vector>

namespace leapscope {
namespace {

ColonParams smallColon(uint64_t seed = 1) { return {seed, {128, 128, 96}, glm::dvec3(2.0)}; }

// Central differences of any field's value, with step h on each axis.
glm::dvec3 differences(const ScalarField& f, const glm::dvec3& p, double h) {
    glm::dvec3 g;
    for (int a = 0; a < 3; ++a) {
        glm::dvec3 hi = p, lo = p;
        hi[a] += h;
        lo[a] -= h;
        g[a] = (f.value(hi) - f.value(lo)) / (hi[a] - lo[a]);
    }
    return g;
}

glm::dvec3 randomIn(SplitMix64& rng, const glm::dvec3& lo, const glm::dvec3& hi) {
    return {rng.uniform(lo.x, hi.x), rng.uniform(lo.y, hi.y), rng.uniform(lo.z, hi.z)};
}

glm::dvec3 randomDirection(SplitMix64& rng) {
    for (;;) {
        const glm::dvec3 d = randomIn(rng, glm::dvec3(-1.0), glm::dvec3(1.0));
        const double n = glm::length(d);
        if (n > 0.1 && n <= 1.0) return d / n;
    }
}

// Calls f(i, j, k) for every voxel of v.
void forEachVoxel(const Volume& v, const std::function<void(int64_t, int64_t, int64_t)>& f) {
    const glm::i64vec3 n = v.dims();
    for (int64_t k = 0; k < n.z; ++k)
        for (int64_t j = 0; j < n.y; ++j)
            for (int64_t i = 0; i < n.x; ++i) f(i, j, k);
}

// ---- ColonField ------------------------------------------------------------------------------

// Where the colon's field is steepest: around the lumen's wall, folds included, found from the
// centreline outwards along random directions (where a ray crosses -500 HU), and beyond it to
// the wall's outer edge; on and around the polyps; and anywhere in the volume.
std::vector<glm::dvec3> colonProbes(const ColonField& f, const glm::dvec3& extent, int count) {
    SplitMix64 rng(20240601);
    const ColonTruth& t = f.truth();
    std::vector<glm::dvec3> probes;
    while (int(probes.size()) < count) {
        const glm::dvec3 c = t.centerlineMm[rng.next() % t.centerlineMm.size()];
        const glm::dvec3 d = randomDirection(rng);
        glm::dvec3 air = c, wall = c;
        for (double r = 0.5; r < 60.0 && f.value(wall) < -500.0; r += 0.5) {
            air = wall;
            wall = c + r * d;
        }
        if (f.value(air) < -500.0 && f.value(wall) >= -500.0) {
            for (int i = 0; i < 40; ++i) {
                const glm::dvec3 m = 0.5 * (air + wall);
                (f.value(m) < -500.0 ? air : wall) = m;
            }
            // Within a blend or so of the lumen's surface, where the slope peaks, and out to
            // the wall's outer edge (kColonWallMm beyond the plain radius).
            probes.push_back(air + rng.uniform(-2.0, 2.0) * d);
            probes.push_back(air + rng.uniform(2.0, 8.0) * d);
        }
        const auto& polyp = t.polyps[rng.next() % t.polyps.size()];
        probes.push_back(polyp.centerMm +
                         (polyp.radiusMm + rng.uniform(-2.0, 2.0)) * randomDirection(rng));
        probes.push_back(randomIn(rng, glm::dvec3(0.0), extent));
    }
    return probes;
}

// Whether p lies inside a bend of the centreline, farther from it towards the bend's centre than
// 0.45 of the bend's curvature radius: the field's Lipschitz bound covers only 0.5 of it there
// (kBendShare in colon.cpp). The radius is the circle's through the nearest sample and those 3 mm
// either side, which comes within 5% of the bound's per-piece radius at the tightest bends.
bool insideATightBend(const std::vector<glm::dvec3>& c, const glm::dvec3& p) {
    size_t j = 0;
    for (size_t i = 1; i < c.size(); ++i) {
        if (glm::length(c[i] - p) < glm::length(c[j] - p)) j = i;
    }
    if (j < 3 || j + 3 >= c.size()) return false;
    const glm::dvec3 a = c[j - 3] - c[j], b = c[j + 3] - c[j], axb = glm::cross(a, b);
    if (glm::dot(axb, axb) == 0.0) return false;  // straight
    const glm::dvec3 centre =
        glm::cross(glm::dot(a, a) * b - glm::dot(b, b) * a, axb) / (2.0 * glm::dot(axb, axb));
    const double rc = glm::length(centre);
    return glm::dot(p - c[j], centre) / rc > 0.45 * rc;
}

TEST(DatasetsColonField, VoxelsAreTheFieldPlusNoiseRounded) {
    for (const ColonParams& params :
         {smallColon(), ColonParams{3, {100, 120, 90}, {1.5, 1.2, 1.7}}}) {
        const SyntheticColon colon = generateColon(params);
        const ColonField field(params);
        double worst = 0.0, sum = 0.0;
        forEachVoxel(colon.volume, [&](int64_t i, int64_t j, int64_t k) {
            const glm::dvec3 p = glm::dvec3(double(i), double(j), double(k)) * params.spacing;
            const double residual = colon.volume.value(i, j, k) - field.value(p);
            worst = std::max(worst, std::abs(residual));
            sum += residual;
        });
        // Noise within +-4 HU, then rounding to whole HU.
        EXPECT_LE(worst, 4.5);
        EXPECT_GT(worst, 3.5) << "the noise is missing";
        EXPECT_NEAR(sum / double(colon.volume.voxelCount()), 0.0, 0.01) << "the noise is biased";
    }
}

TEST(DatasetsColonField, TruthIsGenerateColonsAndConstructionIsDeterministic) {
    const SyntheticColon colon = generateColon(smallColon());
    const ColonField a(smallColon()), b(smallColon()), other(smallColon(2));
    EXPECT_EQ(a.truth().centerlineMm, colon.truth.centerlineMm);
    ASSERT_EQ(a.truth().polyps.size(), colon.truth.polyps.size());
    for (size_t i = 0; i < colon.truth.polyps.size(); ++i) {
        EXPECT_EQ(a.truth().polyps[i].centerMm, colon.truth.polyps[i].centerMm);
        EXPECT_EQ(a.truth().polyps[i].radiusMm, colon.truth.polyps[i].radiusMm);
    }
    EXPECT_EQ(a.lipschitz(), b.lipschitz());
    const glm::dvec3 extent = glm::dvec3(127, 127, 95) * 2.0;
    SplitMix64 rng(3);
    int differing = 0;
    for (int i = 0; i < 10000; ++i) {
        const glm::dvec3 p = randomIn(rng, glm::dvec3(-10.0), extent + 10.0);
        ASSERT_EQ(a.value(p), b.value(p));
        differing += a.value(p) != other.value(p);
    }
    EXPECT_GT(differing, 200) << "another seed is another colon (most of the box is fat in both)";
}

TEST(DatasetsColonField, IsFatFarFromTheColonAndOutsideTheVolume) {
    const ColonField f(smallColon());
    const glm::dvec3 extent = glm::dvec3(127, 127, 95) * 2.0;
    for (const glm::dvec3& p : {glm::dvec3(-50.0), glm::dvec3(-1.0, 100.0, 100.0), extent + 1.0,
                                glm::dvec3(1e4, -1e4, 50.0), glm::dvec3(0.0), extent}) {
        EXPECT_EQ(f.value(p), kFatHu) << p.x << " " << p.y << " " << p.z;
        EXPECT_EQ(f.gradient(p), glm::dvec3(0.0));
    }
    // Inside the lumen: air.
    EXPECT_EQ(f.value(f.truth().centerlineMm[300]), kAirHu);
}

TEST(DatasetsColonField, RejectsWhatGenerateColonRejects) {
    for (const ColonParams& bad : {ColonParams{1, {0, 64, 64}, glm::dvec3(2.0)},
                                   ColonParams{1, {64, 64, 64}, {2.0, -1.0, 2.0}},
                                   ColonParams{1, {8, 8, 8}, glm::dvec3(900.0)},
                                   ColonParams{1, {64, 64, 40}, glm::dvec3(2.0)},
                                   ColonParams{1, {-64, 64, 64}, {-2.0, 2.0, 2.0}},
                                   ColonParams{1, {64, 64, 64}, {2.0, std::nan(""), 2.0}}}) {
        EXPECT_THROW(ColonField{bad}, std::invalid_argument);
        EXPECT_THROW(generateColon(bad), std::invalid_argument);
    }
}

// The gradient's central differences (h = 1e-4 mm) against a step of 1e-5 mm, which has more
// rounding (about 1e-10 HU over 1e-5 mm: 1e-5 HU/mm) and less truncation, so the two agree to
// 1e-4 HU/mm plus a millionth. They do not where a kink or step of the field lies within
// 1e-4 mm of the point: a knot of the radius every 1 mm, the steps (colon.cpp); the probes
// find few of those.
TEST(DatasetsColonField, GradientIsTheFieldsSlope) {
    const ColonField f(smallColon());
    const std::vector<glm::dvec3> probes = colonProbes(f, glm::dvec3(127, 127, 95) * 2.0, 3000);
    int agreeing = 0;
    double steepest = 0.0;
    for (const glm::dvec3& p : probes) {
        const glm::dvec3 g = f.gradient(p), fine = differences(f, p, 1e-5);
        if (glm::length(g - fine) <= 1e-6 * glm::length(fine) + 1e-4) ++agreeing;
        steepest = std::max(steepest, glm::length(g));
    }
    EXPECT_GT(agreeing, int(0.99 * double(probes.size())));
    EXPECT_GT(steepest, 500.0) << "the probes missed the walls";
}

// The bound holds at every probe but inside the tightest bends (insideATightBend), which it
// does not cover (colon.cpp), and at steps: a difference quotient there is the step over the
// width it straddles, so it grows tenfold from h to h / 10, or falls back to the slope beside
// the step: either way it changes with h, which tells a step from a slope above the bound.
TEST(DatasetsColonField, LipschitzBoundsTheGradient) {
    // The last is the built-in colon's 0.7 mm in the smallest box (what README figures use).
    for (const ColonParams& params : {smallColon(), ColonParams{3, {100, 120, 90}, {1.5, 1.2, 1.7}},
                                      ColonParams{2, {128, 128, 96}, glm::dvec3(2.8)},
                                      ColonParams{1, {144, 144, 144}, glm::dvec3(0.7)}}) {
        const ColonField f(params);
        const double bound = f.lipschitz();
        ASSERT_TRUE(std::isfinite(bound));
        const glm::dvec3 extent = (glm::dvec3(params.dims) - 1.0) * params.spacing;
        const std::vector<glm::dvec3> probes = colonProbes(f, extent, 20000);
        double steepest = 0.0;
        int steps = 0, uncovered = 0;
        for (const glm::dvec3& p : probes) {
            const double slope = glm::length(f.gradient(p));
            if (slope <= bound) {
                steepest = std::max(steepest, slope);
                continue;
            }
            if (insideATightBend(f.truth().centerlineMm, p)) {
                ++uncovered;
                continue;
            }
            const double narrower = glm::length(differences(f, p, 1e-5));
            EXPECT_TRUE(narrower > 5.0 * slope || narrower <= bound)
                << "slope " << slope << " > bound " << bound << " at " << p.x << " " << p.y << " "
                << p.z;
            ++steps;
        }
        EXPECT_LT(steps, int(probes.size()) / 500);
        EXPECT_LT(uncovered, int(probes.size()) / 500);
        // Honest, and not so loose that the truth renderer crawls. It is 3.6 to 11.6 times the
        // steepest slope here: its worst case is inside the tightest bends, at half their
        // curvature radius, where the arc length runs twice as fast and a fold's flank is
        // steepest, which these probes seldom reach; the 144-voxel box squeezes the course into
        // the tightest bends of the four. (Generator version 3's was 3.3 to 4.9 times.)
        EXPECT_GT(steepest, bound / 12.0);
        const std::string seed = std::to_string(params.seed);
        RecordProperty("bound_" + seed, std::to_string(bound));
        RecordProperty("steepest_" + seed, std::to_string(steepest));
        RecordProperty("steps_" + seed, std::to_string(steps));
        RecordProperty("uncovered_" + seed, std::to_string(uncovered));
    }
}

// No steps where the colon is: along lines from the centreline out through the wall and fat
// (40 mm, past every lumen's wall), each 0.01 mm the value moves by at most the bound times
// 0.01 mm (a Lipschitz field's), but inside the tightest bends, which the bound does not cover
// (one jump there on these lines). A step smaller than the bound times 0.01 mm (about 25 HU)
// passes unseen. Generator version 3 fails this: its nearest point on the 4 mm polyline jumped
// across every vertex's inner side, by up to 1040 HU where a fold's flank crossed, 14 times on
// these lines outside the tight bends (counted without the stop after six). The default colon's
// field (its voxels are not needed).
TEST(DatasetsColonField, IsContinuousAcrossTheWall) {
    const ColonField f{ColonParams()};
    const double bound = f.lipschitz();
    ASSERT_TRUE(std::isfinite(bound));
    const std::vector<glm::dvec3>& centerline = f.truth().centerlineMm;
    SplitMix64 rng(2026);
    constexpr double kStep = 0.01, kLength = 40.0;
    int jumps = 0, inBends = 0;
    double steepest = 0.0;
    for (int line = 0; line < 250; ++line) {
        const glm::dvec3 c = centerline[rng.next() % centerline.size()];
        const glm::dvec3 d = randomDirection(rng);
        double previous = f.value(c);
        for (int i = 1; i <= int(kLength / kStep); ++i) {
            const glm::dvec3 p = c + (i * kStep) * d;
            const double v = f.value(p);
            const double slope = std::abs(v - previous) / kStep;
            steepest = std::max(steepest, slope);
            if (slope > bound && insideATightBend(centerline, p)) {
                ++inBends;
            } else if (slope > bound) {
                ++jumps;
                ADD_FAILURE() << "jump of " << v - previous << " HU at " << i * kStep
                              << " mm from centreline sample at " << c.x << " " << c.y << " "
                              << c.z;
            }
            previous = v;
        }
        if (jumps > 5) break;
    }
    EXPECT_GT(steepest, 100.0) << "the lines missed the walls";
    RecordProperty("steepest_along_lines", std::to_string(steepest));
    RecordProperty("jumps_inside_tight_bends", std::to_string(inBends));
}

TEST(DatasetsColonField, BuildsTheDefaultColonWithoutItsVoxels) {
    const auto t0 = std::chrono::steady_clock::now();
    const ColonField f{ColonParams()};
    const double seconds =
        std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
#if defined(NDEBUG) && !defined(__SANITIZE_ADDRESS__)
    EXPECT_LT(seconds, 1.0) << "the 512 x 512 x 361 colon's field took " << seconds << " s";
#endif
    RecordProperty("seconds", std::to_string(seconds));
    EXPECT_TRUE(std::isfinite(f.lipschitz()));
    EXPECT_EQ(f.value(f.truth().centerlineMm[500]), kAirHu);
}

// ---- The analytic scenes ---------------------------------------------------------------------

// The steepest |gradient| of f at `count` random points of the box.
double steepestSlope(const ScalarField& f, const glm::dvec3& lo, const glm::dvec3& hi, int count) {
    SplitMix64 rng(77);
    double steepest = 0.0;
    for (int i = 0; i < count; ++i) {
        steepest = std::max(steepest, glm::length(f.gradient(randomIn(rng, lo, hi))));
    }
    return steepest;
}

TEST(DatasetsSphereField, IsTheSpheresVoxels) {
    for (double radius : {9.0, 0.3}) {
        const glm::dvec3 c(15.5, 16.0, 14.25);
        const Volume v = makeSphere({32, 32, 30}, c, radius, 2.5);
        const SphereField f(c, radius, 2.5);
        forEachVoxel(v, [&](int64_t i, int64_t j, int64_t k) {
            ASSERT_EQ(v.value(i, j, k),
                      float(f.value(glm::dvec3(double(i), double(j), double(k)))));
        });
    }
}

// Central differences with h = 1e-5 are good to h^2 |f'''| / 6, about 1e-9 of the value, where
// the smoothstep is smooth, and to about h |f''| = 6e-5 of it within h of a clamp, where f''
// steps: 1e-4 of the value covers both.
TEST(DatasetsSphereField, GradientAndLipschitz) {
    const glm::dvec3 c(15.5, 16.0, 14.25);
    const SphereField f(c, 9.0, -2.5);
    SplitMix64 rng(5);
    for (int i = 0; i < 20000; ++i) {
        // Mostly in the one-voxel shell where the value changes.
        const glm::dvec3 p = c + rng.uniform(7.5, 10.5) * randomDirection(rng);
        const glm::dvec3 g = f.gradient(p);
        ASSERT_NEAR(glm::length(g - differences(f, p, 1e-5)), 0.0, 1e-4 * 2.5);
        ASSERT_LE(glm::length(g), f.lipschitz());
    }
    EXPECT_EQ(f.lipschitz(), 2.5 * 1.5);
    // Attained on the surface, where the smoothstep is at its midpoint.
    EXPECT_NEAR(glm::length(f.gradient(c + glm::dvec3(9.0, 0.0, 0.0))), f.lipschitz(), 1e-12);
    EXPECT_EQ(f.gradient(c), glm::dvec3(0.0));
    EXPECT_EQ(f.gradient(c + glm::dvec3(0.0, 0.0, 20.0)), glm::dvec3(0.0));
}

TEST(DatasetsLinearRampField, IsTheRampsVoxelsWithItsGradient) {
    const glm::dvec3 g(0.5, -0.25, 2.0);
    const Volume v = makeLinearRamp({5, 6, 7}, g, 10.0);
    const LinearRampField f(g, 10.0);
    forEachVoxel(v, [&](int64_t i, int64_t j, int64_t k) {
        ASSERT_EQ(v.value(i, j, k), float(f.value(glm::dvec3(double(i), double(j), double(k)))));
    });
    EXPECT_EQ(f.gradient({100.0, -3.0, 0.5}), g);
    // Linear: differences are exact up to rounding of values near 100.
    EXPECT_NEAR(glm::length(differences(f, {30.0, 20.0, 10.0}, 1e-3) - g), 0.0, 1e-9);
    EXPECT_DOUBLE_EQ(f.lipschitz(), std::sqrt(0.25 + 0.0625 + 4.0));
}

TEST(DatasetsMarschnerLobbField, IsTheSignalsVoxels) {
    const MarschnerLobbParams params{{17, 33, 9}, 4.5, 0.6};
    const Volume v = makeMarschnerLobb(params);
    const MarschnerLobbField f(params);
    const auto coord = [](int64_t i, int64_t n) { return -1.0 + 2.0 * double(i) / double(n - 1); };
    forEachVoxel(v, [&](int64_t i, int64_t j, int64_t k) {
        const glm::dvec3 p(coord(i, 17), coord(j, 33), coord(k, 9));
        ASSERT_EQ(v.value(i, j, k), float(f.value(p)));
        // The volume's own world positions: the same up to the last bit of p.
        ASSERT_NEAR(v.value(i, j, k), f.value(v.origin() + glm::dvec3(i, j, k) * v.spacing()),
                    1e-6);
    });
}

// Central differences with h = 1e-5: truncation h^2 |f'''| / 6 with |f'''| up to about
// alpha (pi^2 fM)^3 / (2 (1 + alpha)), 2e4 at fM = 6, so 3e-7; rounding 1e-16 / h = 1e-11. The
// tolerance is 1e-6 of the bound (about 6 per unit), whatever the point.
TEST(DatasetsMarschnerLobbField, GradientAndLipschitz) {
    for (const MarschnerLobbParams& params :
         {MarschnerLobbParams(), MarschnerLobbParams{{41, 41, 41}, 4.5, 0.6}}) {
        const MarschnerLobbField f(params);
        const double bound = f.lipschitz();
        SplitMix64 rng(9);
        for (int i = 0; i < 20000; ++i) {
            const glm::dvec3 p = randomIn(rng, glm::dvec3(-1.2), glm::dvec3(1.2));
            const glm::dvec3 g = f.gradient(p);
            ASSERT_NEAR(glm::length(g - differences(f, p, 1e-5)), 0.0, 1e-6 * bound)
                << p.x << " " << p.y << " " << p.z;
            ASSERT_LE(glm::length(g), bound);
        }
        // Smooth on the axis, where x / r is undefined.
        EXPECT_NEAR(
            glm::length(f.gradient({0.0, 0.0, 0.3}) - differences(f, {0.0, 0.0, 0.3}, 1e-5)), 0.0,
            1e-6 * bound);
        // Nearly attained where cos(pi r / 2) = 1 / (4 fM), at z = 0.
        const double r = 2.0 / std::numbers::pi * std::acos(1.0 / (4.0 * params.fM));
        EXPECT_GT(glm::length(f.gradient({r, 0.0, 0.0})), 0.995 * bound);
        EXPECT_GT(steepestSlope(f, glm::dvec3(-1.0), glm::dvec3(1.0), 20000), 0.9 * bound);
    }
}

}  // namespace
}  // namespace leapscope
