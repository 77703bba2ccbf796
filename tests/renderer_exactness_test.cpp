// Property tests of the central promise: with the leap buffer on (and with the oracle) the image
// equals the plain image bit for bit, over many adversarial random scenes. No tolerance.
#include "renderer/detail/testing.h"
#include "renderer/gradient_volume.h"
#include "renderer/raycaster.h"
#include "renderer/verify.h"
#include "tests/test_util.h"

#include <glm/geometric.hpp>
#include <glm/vec4.hpp>
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <limits>
#include <string>
#include <tuple>
#include <vector>

namespace leapscope {
namespace {

using test::Rng;

struct Scene {
    Volume volume;
    TransferFunction tf;
    Camera camera;
    int width = 16, height = 16;
    RenderSettings settings;
    std::string what;
};

// Value written for "object" voxels and the background, per type.
double objectValue(VoxelType t) {
    return t == VoxelType::I16 ? 1200.0 : t == VoxelType::F32 ? 0.8 : 200.0;
}
double backgroundValue(VoxelType t) { return t == VoxelType::I16 ? -1000.0 : 0.0; }

Volume randomVolume(Rng& rng, std::string& what) {
    const VoxelType types[] = {VoxelType::U8, VoxelType::U16, VoxelType::I16, VoxelType::F32};
    const VoxelType type = types[rng.integer(0, 3)];
    glm::i64vec3 dims;
    for (int a = 0; a < 3; ++a) {
        // Mostly small volumes, sometimes one or two voxels thick.
        const double u = rng.uniform();
        dims[a] = u < 0.1 ? 1 : u < 0.2 ? 2 : rng.integer(3, 20);
    }
    glm::dvec3 spacing;
    for (int a = 0; a < 3; ++a) spacing[a] = rng.chance(0.5) ? 1.0 : rng.uniform(0.3, 3.0);
    if (rng.chance(0.2))
        spacing[rng.integer(0, 2)] *= 10.0 / (spacing.x + spacing.y + spacing.z) * 3;
    const glm::dvec3 origin(rng.uniform(-20, 20), rng.uniform(-20, 20), rng.uniform(-20, 20));
    Volume v(type, dims, spacing, origin);
    const double bg = backgroundValue(type), obj = objectValue(type);
    for (int64_t k = 0; k < dims.z; ++k)
        for (int64_t j = 0; j < dims.y; ++j)
            for (int64_t i = 0; i < dims.x; ++i) v.setValue(i, j, k, bg);
    auto randIndex = [&](int a) { return rng.integer(0, int(dims[a] - 1)); };
    const int kind = rng.integer(0, 6);
    switch (kind) {
        case 0: {  // single voxels at random positions
            const int n = rng.integer(1, 3);
            for (int q = 0; q < n; ++q) v.setValue(randIndex(0), randIndex(1), randIndex(2), obj);
            what = "single voxels";
            break;
        }
        case 1: {  // a one-voxel-thin sheet perpendicular to an axis
            const int a = rng.integer(0, 2);
            const int at = randIndex(a);
            for (int64_t k = 0; k < dims.z; ++k)
                for (int64_t j = 0; j < dims.y; ++j)
                    for (int64_t i = 0; i < dims.x; ++i) {
                        const int64_t c[3] = {i, j, k};
                        if (c[a] == at) v.setValue(i, j, k, obj);
                    }
            what = "thin sheet";
            break;
        }
        case 2: {  // objects only on the volume border
            for (int q = 0; q < 4; ++q) {
                int64_t c[3] = {randIndex(0), randIndex(1), randIndex(2)};
                const int a = rng.integer(0, 2);
                c[a] = rng.chance(0.5) ? 0 : dims[a] - 1;
                v.setValue(c[0], c[1], c[2], obj);
            }
            what = "border voxels";
            break;
        }
        case 3: {  // smooth random values everywhere (stress for narrow bands)
            for (int64_t k = 0; k < dims.z; ++k)
                for (int64_t j = 0; j < dims.y; ++j)
                    for (int64_t i = 0; i < dims.x; ++i) {
                        v.setValue(i, j, k, bg + (obj - bg) * rng.uniform());
                    }
            what = "random field";
            break;
        }
        case 4: {  // a ball
            const glm::dvec3 c(rng.uniform(0, dims.x - 1), rng.uniform(0, dims.y - 1),
                               rng.uniform(0, dims.z - 1));
            const double r = rng.uniform(0.3, 4.0);
            for (int64_t k = 0; k < dims.z; ++k)
                for (int64_t j = 0; j < dims.y; ++j)
                    for (int64_t i = 0; i < dims.x; ++i) {
                        const double d = glm::length(glm::dvec3(i, j, k) - c);
                        if (d < r) v.setValue(i, j, k, obj);
                    }
            what = "ball";
            break;
        }
        case 5: {  // single voxels in front of a wall: a missed voxel shows against the wall
            const int a = rng.integer(0, 2);
            const int64_t at = rng.chance(0.5) ? 0 : dims[a] - 1;
            for (int64_t k = 0; k < dims.z; ++k)
                for (int64_t j = 0; j < dims.y; ++j)
                    for (int64_t i = 0; i < dims.x; ++i) {
                        const int64_t c[3] = {i, j, k};
                        if (c[a] == at) v.setValue(i, j, k, obj);
                    }
            const int n = rng.integer(1, 6);
            for (int q = 0; q < n; ++q) v.setValue(randIndex(0), randIndex(1), randIndex(2), obj);
            what = "voxels before a wall";
            break;
        }
        default: {  // sparse salt
            const int n = rng.integer(2, 12);
            for (int q = 0; q < n; ++q) {
                v.setValue(randIndex(0), randIndex(1), randIndex(2),
                           bg + (obj - bg) * rng.uniform());
            }
            what = "sparse salt";
            break;
        }
    }
    if (type == VoxelType::F32 && rng.chance(0.3)) {  // non-finite voxels
        float* d = v.data<float>();
        const float bad[] = {std::numeric_limits<float>::quiet_NaN(),
                             std::numeric_limits<float>::infinity(),
                             -std::numeric_limits<float>::infinity()};
        d[rng.integer(0, int(v.voxelCount() - 1))] = bad[rng.integer(0, 2)];
        // Loaders sanitize; render() must stay exact for volumes nobody sanitized, too.
        const bool sanitized = rng.chance(0.5);
        if (sanitized) v.sanitize();
        what += sanitized ? " + non-finite (sanitized)" : " + non-finite (raw)";
    }
    return v;
}

TransferFunction randomTf(Rng& rng, VoxelType type, std::string& what) {
    const double bg = backgroundValue(type), obj = objectValue(type);
    std::vector<TfPoint> pts;
    auto colour = [&](float a) {
        return glm::vec4(rng.uniform(), rng.uniform(), rng.uniform(), a);
    };
    const int kind = rng.integer(0, 3);
    if (kind == 0) {  // a narrow opacity band somewhere between background and object
        const double c = bg + (obj - bg) * rng.uniform(0.05, 0.95);
        const double w = (obj - bg) * rng.uniform(0.0005, 0.02);
        pts = {{bg, colour(0)},
               {c - w, colour(0)},
               {c, colour(float(rng.uniform(0.2, 1.0)))},
               {c + w, colour(0)},
               {obj, colour(0)}};
        what = "narrow band";
    } else if (kind == 1) {  // a ramp to full opacity, sometimes exactly 1
        const double c = bg + (obj - bg) * rng.uniform(0.1, 0.9);
        const float top = rng.chance(0.5) ? 1.0f : float(rng.uniform(0.05, 1.0));
        pts = {{bg, colour(0)}, {c, colour(0)}, {obj, colour(top)}};
        what = "ramp";
    } else if (kind == 2) {  // random piecewise-linear with zero stretches
        double x = bg - 1;
        const int n = rng.integer(2, 7);
        for (int i = 0; i < n; ++i) {
            x += (obj - bg + 2) / n * rng.uniform(0.2, 1.0);
            pts.push_back({x, colour(rng.chance(0.5) ? 0.0f : float(rng.uniform()))});
        }
        what = "random";
    } else {  // a step: opaque above a threshold, opacity exactly 1
        const double c = bg + (obj - bg) * rng.uniform(0.1, 0.9);
        pts = {{c, colour(0)}, {c, colour(1)}};
        what = "step";
    }
    return TransferFunction(pts);
}

Camera randomCamera(Rng& rng, const Volume& v) {
    const glm::dvec3 lo = v.boundsMinMm(), hi = v.boundsMaxMm();
    const glm::dvec3 centre = 0.5 * (lo + hi);
    const double size = glm::length(hi - lo);
    Camera c;
    c.projection = rng.chance(0.7) ? Projection::Perspective : Projection::Orthographic;
    const double u = rng.uniform();
    auto inside = [&] {
        return glm::dvec3(rng.uniform(lo.x, hi.x), rng.uniform(lo.y, hi.y),
                          rng.uniform(lo.z, hi.z));
    };
    if (u < 0.35) {
        c.eye = inside();
    } else if (u < 0.55) {
        // Exactly on a face, edge, corner or voxel plane.
        c.eye = inside();
        const int axes = rng.integer(1, 3);
        for (int q = 0; q < axes; ++q) {
            const int a = rng.integer(0, 2);
            const int64_t n = v.dims()[a];
            const double choices[3] = {lo[a], hi[a],
                                       v.origin()[a] + rng.integer(0, int(n - 1)) * v.spacing()[a]};
            c.eye[a] = choices[rng.integer(0, 2)];
        }
    } else {
        glm::dvec3 d(rng.uniform(-1, 1), rng.uniform(-1, 1), rng.uniform(-1, 1));
        if (glm::length(d) < 1e-3) d = {0, 0, 1};
        c.eye = centre + glm::normalize(d) * size * rng.uniform(0.6, 3.0);
    }
    // Look at the volume, or exactly along an axis (zero direction components).
    if (rng.chance(0.25)) {
        glm::dvec3 dir(0.0);
        dir[rng.integer(0, 2)] = rng.chance(0.5) ? 1.0 : -1.0;
        c.lookAt = c.eye + dir;
    } else {
        c.lookAt = rng.chance(0.5) ? centre : inside();
        if (glm::length(c.lookAt - c.eye) < 1e-6) c.lookAt = c.eye + glm::dvec3(0, 0, 1);
    }
    const glm::dvec3 view = glm::normalize(c.lookAt - c.eye);
    do {
        if (rng.chance(0.5)) {
            c.up = glm::dvec3(0.0);
            c.up[rng.integer(0, 2)] = 1.0;
        } else {
            c.up = glm::dvec3(rng.uniform(-1, 1), rng.uniform(-1, 1), rng.uniform(-1, 1));
        }
    } while (glm::length(glm::cross(view, c.up)) < 1e-3 * glm::length(c.up) ||
             glm::length(c.up) < 1e-3);
    const double fovs[] = {1.0, 170.0, rng.uniform(1.0, 170.0), rng.uniform(20.0, 100.0)};
    c.fovYDeg = fovs[rng.integer(0, 3)];
    c.orthoHeightMm = size * rng.uniform(0.05, 1.5);
    return c;
}

// `realistic`: image sizes and fields of view of an interactive view (96 to 160 pixels, 30 to
// 90 degrees), where leaping reaches deep; otherwise anything, down to 1-pixel images.
Scene randomScene(uint64_t seed, bool realistic = false) {
    Rng rng(seed);
    Scene s;
    std::string vwhat, twhat;
    s.volume = randomVolume(rng, vwhat);
    s.tf = randomTf(rng, s.volume.type(), twhat);
    s.camera = randomCamera(rng, s.volume);
    const int shape = rng.integer(0, 9);
    if (shape == 0) {
        s.width = 1;
        s.height = rng.integer(1, 64);
    } else if (shape == 1) {
        s.width = rng.integer(1, 64);
        s.height = 1;
    } else {
        s.width = rng.integer(2, 40);
        s.height = rng.integer(2, 40);
        if (rng.chance(0.3)) {  // a few larger images: finer rays let leaping reach deeper
            s.width *= 3;
            s.height *= 3;
        }
    }
    if (realistic) {
        s.width = rng.integer(96, 160);
        s.height = rng.integer(96, 160);
        s.camera.fovYDeg = rng.uniform(30.0, 90.0);
    }
    const double muMin =
        std::min({s.volume.spacing().x, s.volume.spacing().y, s.volume.spacing().z});
    const double steps[] = {0.05, 4.0, rng.uniform(0.05, 4.0), rng.uniform(0.2, 1.0)};
    s.settings.stepMm = steps[rng.integer(0, 3)] * muMin;
    s.settings.referenceStepMm = muMin * rng.uniform(0.5, 2.0);
    s.settings.shading = rng.chance(0.5);
    s.settings.earlyTermination = rng.chance(0.3) ? 1.0f : 0.99f;
    s.settings.tileSize = rng.integer(1, 9);
    s.settings.maxDilationVoxels = rng.chance(0.5) ? 1.0 : rng.uniform(0.3, 4.0);
    // Shading reads voxels beyond a sample's cell (4 x 4 x 4 for the B-spline), but only at
    // visible samples, which every mode composites alike: leaping is exact for every filter.
    // (The precomputed filter takes every other scene of central differences, by the tile size
    // already drawn: no draw more, so the scenes stay the ones the suite has always drawn.)
    s.settings.gradient = rng.chance(0.5)           ? GradientFilter::BSpline
                          : s.settings.tileSize % 2 ? GradientFilter::Precomputed
                                                    : GradientFilter::Central;
    if (s.settings.gradient == GradientFilter::Precomputed) {
        s.settings.gradientVolume = GradientVolume::build(s.volume);
    }
    s.what =
        vwhat + ", " + twhat + " tf, " + test::describe(s.camera, s.width, s.height, s.settings);
    return s;
}

bool hasNaN(const Image& img) {
    for (const glm::vec4& p : img.pixels) {
        for (int c = 0; c < 4; ++c) {
            if (!std::isfinite(p[c])) return true;
        }
    }
    return false;
}

struct Outcome {
    int64_t leapedRays = 0, limited = 0, dropped = 0, samplesSaved = 0;
    int64_t allBlockLevels = 0;  // scenes whose search ran block rays at 8, 16 and 32 pixels
};

// Renders all three modes and checks exactness; returns what leaping did.
void checkScene(const Scene& s, uint64_t seed, Outcome& out) {
    RenderSettings set = s.settings;
    Image none, buf, orc;
    set.leap = LeapMode::None;
    const RenderStats a = render(s.volume, s.tf, s.camera, s.width, s.height, set, none);
    set.leap = LeapMode::Buffer;
    const RenderStats b = render(s.volume, s.tf, s.camera, s.width, s.height, set, buf);
    set.leap = LeapMode::Oracle;
    const RenderStats o = render(s.volume, s.tf, s.camera, s.width, s.height, set, orc);

    const VerifyResult vb = compareImages(buf, none);
    const VerifyResult vo = compareImages(orc, none);
    ASSERT_TRUE(vb.pass()) << "seed " << seed << ": buffer differs in " << vb.differingPixels
                           << " pixels, first at (" << vb.firstX << ", " << vb.firstY << "), max "
                           << vb.maxDifference << "; " << s.what;
    ASSERT_TRUE(vo.pass()) << "seed " << seed << ": oracle differs in " << vo.differingPixels
                           << " pixels; " << s.what;
    ASSERT_FALSE(hasNaN(none)) << "seed " << seed << ": " << s.what;
    if (b.leap == LeapMode::None) ++out.dropped;
    out.limited += b.raysLimited > 0;
    out.leapedRays += b.samplesInterpolated < a.samplesInterpolated;
    out.samplesSaved += a.samplesInterpolated - b.samplesInterpolated;
    int64_t cells = 0;  // one block ray per cell of each level
    for (int size : {8, 16, 32})
        cells += int64_t((s.width + size - 1) / size) * ((s.height + size - 1) / size);
    out.allBlockLevels += b.blockRays == cells;
    EXPECT_LE(o.samplesInterpolated, b.samplesInterpolated) << "the oracle is the ideal";
}

// The scene with cubic B-spline sampling, whose samples read 4 x 4 x 4 voxels, so every empty
// test covers the support grown by one cell each side (raycaster.cpp, point (1)).
Scene withBSplineSampling(Scene s) {
    s.settings.sampling = SampleFilter::BSpline;
    s.what += "; B-spline sampling";
    return s;
}

// (shard, B-spline sampling): the scenes, and the same scenes again sampled with the B-spline.
class LeapExactness : public ::testing::TestWithParam<std::tuple<int, bool>> {};

TEST_P(LeapExactness, BufferAndOracleEqualPlainBitForBitOnRandomScenes) {
    // 100 scenes per shard, 4 shards: 400 scenes with fixed seeds.
    Outcome out;
    const auto [shard, bspline] = GetParam();
    for (int i = 0; i < 100; ++i) {
        const uint64_t seed = 1000003ull * shard + i;
        const Scene s = bspline ? withBSplineSampling(randomScene(seed)) : randomScene(seed);
        checkScene(s, seed, out);
        if (::testing::Test::HasFatalFailure()) return;
    }
    // The scenes must exercise leaping, not only fall back to plain casting (many are built to
    // defeat it: 1-pixel images are all border detectors, fields of view of 170 degrees on a
    // few pixels drop leaping).
    EXPECT_GE(out.leapedRays, 15) << "too few scenes leaped at all";
    EXPECT_GT(out.samplesSaved, 0);
    std::printf("shard %d%s: %d scenes leaped, %d limited, %d dropped, %d with all block levels\n",
                shard, bspline ? " (B-spline sampling)" : "", int(out.leapedRays), int(out.limited),
                int(out.dropped), int(out.allBlockLevels));
    RecordProperty("dropped", int(out.dropped));
    RecordProperty("limited", int(out.limited));
}

INSTANTIATE_TEST_SUITE_P(Shards, LeapExactness,
                         ::testing::Combine(::testing::Range(0, 4), ::testing::Bool()));

TEST(LeapExactnessBSplineSampling, SamplesAVoxelBeyondTheTrilinearReachStayVisible) {
    // A sheet of voxels at x = 12 (255 on 0) seen face on, with a transfer function that shows
    // any value above 1. Trilinear samples are 0 outside the cells touching the sheet (x in
    // (11, 13)); the B-spline reaches a voxel further: at x = 10.5 it is 255 (0.5)^3 / 6 = 5.3.
    // So the plain B-spline image's first hits lie in cell 10, which only an empty test grown to
    // the cubic support knows is not empty; leaping must find them too. (With the support's
    // growth removed this test fails: the leap rays start in cell 11, past those hits.)
    Volume v(VoxelType::U8, {24, 24, 24});
    for (int64_t k = 0; k < 24; ++k)
        for (int64_t j = 0; j < 24; ++j) v.setValue(12, j, k, 255.0);
    const TransferFunction tf({{1.0, glm::vec4(0.0f)}, {20.0, glm::vec4(0.9f, 0.6f, 0.5f, 1.0f)}});
    Camera cam;
    cam.eye = {2.3, 11.6, 12.3};
    cam.lookAt = {20.0, 11.9, 11.8};
    cam.fovYDeg = 30.0;
    RenderSettings set;
    set.stepMm = 0.1;
    set.sampling = SampleFilter::BSpline;
    const int w = 32, h = 32;
    for (const bool shading : {false, true}) {
        set.shading = shading;
        Image none, buf, orc;
        DepthImage depth;
        set.leap = LeapMode::None;
        render(v, tf, cam, w, h, set, none, &depth);
        int64_t beyond = 0;  // pixels whose first hit lies before x = 11 (in cell 10)
        for (int y = 0; y < h; ++y) {
            for (int x = 0; x < w; ++x) {
                const glm::dvec3 p = CameraFrame(cam, w, h).pointOnRay(x, y, depth.at(x, y));
                beyond += std::isfinite(depth.at(x, y)) && p.x < 11.0;
            }
        }
        EXPECT_GT(beyond, int64_t(w) * h * 9 / 10) << "the B-spline's reach should be seen";
        set.leap = LeapMode::Buffer;
        const RenderStats b = render(v, tf, cam, w, h, set, buf);
        set.leap = LeapMode::Oracle;
        render(v, tf, cam, w, h, set, orc);
        EXPECT_GT(b.samplesLeaped, 0);
        const VerifyResult vb = compareImages(buf, none), vo = compareImages(orc, none);
        EXPECT_TRUE(vb.pass()) << vb.differingPixels << " pixels differ, shading " << shading;
        EXPECT_TRUE(vo.pass()) << vo.differingPixels << " pixels differ, shading " << shading;
    }
}

// Trilinear, and B-spline sampling.
class LeapExactnessRealistic : public ::testing::TestWithParam<bool> {};

TEST_P(LeapExactnessRealistic, BufferEqualsPlainOnInteractiveSizedViews) {
    Outcome out;
    for (int i = 0; i < 60; ++i) {
        const uint64_t seed = 77000 + i;
        const Scene s = randomScene(seed, true);
        checkScene(GetParam() ? withBSplineSampling(s) : s, seed, out);
        if (::testing::Test::HasFatalFailure()) return;
    }
    EXPECT_GE(out.leapedRays, 30) << "leaping should run on most interactive-sized views";
    // The coarse block levels' proofs are what these views must test, not just the finest.
    EXPECT_GE(out.allBlockLevels, 20) << "too few views ran all three block levels";
    std::printf("realistic: %d scenes leaped, %d limited, %d dropped, %d with all block levels\n",
                int(out.leapedRays), int(out.limited), int(out.dropped), int(out.allBlockLevels));
}

INSTANTIATE_TEST_SUITE_P(Sampling, LeapExactnessRealistic, ::testing::Bool());

// A random rotation: sometimes an exact axis permutation with signs (0 and +-1 entries, as most
// scans have), else from a random unit quaternion.
glm::dmat3 randomRotation(Rng& rng) {
    if (rng.chance(0.3)) {
        int p[3] = {0, 1, 2};
        for (int a = 2; a > 0; --a) std::swap(p[a], p[rng.integer(0, a)]);
        glm::dmat3 m(0.0);
        for (int c = 0; c < 2; ++c) m[c][p[c]] = rng.chance(0.5) ? 1.0 : -1.0;
        m[2] = glm::cross(m[0], m[1]);
        return m;
    }
    glm::dvec4 q;
    do {
        q = {rng.uniform(-1, 1), rng.uniform(-1, 1), rng.uniform(-1, 1), rng.uniform(-1, 1)};
    } while (glm::length(q) < 0.1 || glm::length(q) > 1.0);
    q = glm::normalize(q);
    const double w = q.w, x = q.x, y = q.y, z = q.z;
    return glm::dmat3(
        glm::dvec3(1 - 2 * (y * y + z * z), 2 * (x * y + w * z), 2 * (x * z - w * y)),
        glm::dvec3(2 * (x * y - w * z), 1 - 2 * (x * x + z * z), 2 * (y * z + w * x)),
        glm::dvec3(2 * (x * z + w * y), 2 * (y * z - w * x), 1 - 2 * (x * x + y * y)));
}

// Rotated volumes (patient orientation): the same random scenes with the volume given a random
// direction and the camera carried along rigidly about the origin. The renderer turns the camera
// into the volume's axes once per frame; leaping must stay exact for it.
TEST(LeapExactnessRotated, BufferAndOracleEqualPlainOnRotatedVolumes) {
    Outcome out;
    for (int i = 0; i < 120; ++i) {
        const uint64_t seed = 510000 + i;
        Scene s = randomScene(seed, i % 2 == 0);
        if (i % 3 == 0) s = withBSplineSampling(std::move(s));  // no draw: the scenes stay
        Rng rng(seed * 31 + 7);
        const glm::dmat3 r = randomRotation(rng);
        Volume rotated(s.volume.type(), s.volume.dims(), s.volume.spacing(), s.volume.origin(), r);
        std::memcpy(rotated.rawData(), s.volume.rawData(), s.volume.byteCount());
        const glm::dvec3 o = s.volume.origin();
        s.camera.eye = o + r * (s.camera.eye - o);
        s.camera.lookAt = o + r * (s.camera.lookAt - o);
        s.camera.up = r * s.camera.up;
        s.volume = std::move(rotated);
        s.what += "; rotated";
        checkScene(s, seed, out);
        if (::testing::Test::HasFatalFailure()) return;
    }
    EXPECT_GE(out.leapedRays, 30);
    std::printf("rotated: %d scenes leaped, %d limited, %d dropped\n", int(out.leapedRays),
                int(out.limited), int(out.dropped));
}

// The camera's move into the grid's axes, checked on its own: for a signed axis permutation and
// the origin at 0, turning the camera there and back is exact in floating point, so a rotated
// volume seen from the camera carried along must give the axis-aligned image bit for bit.
TEST(LeapExactnessRotated, SignedPermutationsRenderAsTheAxisAlignedVolume) {
    int compared = 0;
    for (int i = 0; i < 40; ++i) {
        const uint64_t seed = 520000 + i;
        Scene s = randomScene(seed, true);
        Rng rng(seed * 17 + 3);
        glm::dmat3 r;
        do {
            r = randomRotation(rng);
        } while (r[0][0] != 0.0 && r[0][0] != 1.0 && r[0][0] != -1.0);
        bool permutation = true;
        for (int c = 0; c < 3; ++c)
            for (int k = 0; k < 3; ++k)
                permutation &= std::abs(r[c][k]) == 0.0 || std::abs(r[c][k]) == 1.0;
        if (!permutation) continue;
        const glm::dvec3 o = s.volume.origin();
        Volume aligned(s.volume.type(), s.volume.dims(), s.volume.spacing(), glm::dvec3(0.0));
        Volume rotated(s.volume.type(), s.volume.dims(), s.volume.spacing(), glm::dvec3(0.0), r);
        std::memcpy(aligned.rawData(), s.volume.rawData(), s.volume.byteCount());
        std::memcpy(rotated.rawData(), s.volume.rawData(), s.volume.byteCount());
        Camera a = s.camera;
        a.eye -= o;
        a.lookAt -= o;
        Camera b = a;
        b.eye = r * a.eye;
        b.lookAt = r * a.lookAt;
        b.up = r * a.up;
        for (LeapMode mode : {LeapMode::None, LeapMode::Buffer}) {
            RenderSettings set = s.settings;
            set.leap = mode;
            Image ia, ib;
            render(aligned, s.tf, a, s.width, s.height, set, ia);
            render(rotated, s.tf, b, s.width, s.height, set, ib);
            const VerifyResult v = compareImages(ib, ia);
            ASSERT_TRUE(v.pass()) << "seed " << seed << ", " << leapModeName(mode) << ": "
                                  << v.differingPixels << " pixels differ; " << s.what;
        }
        ++compared;
    }
    EXPECT_GE(compared, 30);
}

// The index of the first pixel whose depths differ in bits (-1: none). A depth is a float or
// +infinity, never NaN, so == compares the bits.
int64_t firstDepthDifference(const DepthImage& a, const DepthImage& b) {
    for (size_t i = 0; i < a.t.size(); ++i) {
        if (!(a.t[i] == b.t[i])) return int64_t(i);
    }
    return -1;
}

// Renders `s` as `set` says with and without the first-hit depth into `depth`: asking for it
// must change neither the image nor the work, and it must be finite exactly where the pixel has
// opacity (a pixel has opacity iff its ray has a visible sample).
void renderDepth(const Scene& s, const RenderSettings& set, const std::string& what,
                 DepthImage& depth, RenderStats& st) {
    Image without, with;
    const RenderStats a = render(s.volume, s.tf, s.camera, s.width, s.height, set, without);
    st = render(s.volume, s.tf, s.camera, s.width, s.height, set, with, &depth);
    ASSERT_TRUE(compareImages(with, without).pass()) << what;
    ASSERT_EQ(st.samplesInterpolated, a.samplesInterpolated) << what;
    ASSERT_EQ(st.shadedSamples, a.shadedSamples) << what;
    ASSERT_EQ(depth.width, s.width);
    ASSERT_EQ(depth.height, s.height);
    ASSERT_EQ(depth.t.size(), with.pixels.size());
    for (size_t p = 0; p < depth.t.size(); ++p) {
        ASSERT_EQ(std::isfinite(depth.t[p]), with.pixels[p].a > 0.0f)
            << "pixel " << p << ", " << what;
        ASSERT_GE(depth.t[p], 0.0f) << "pixel " << p << ", " << what;
    }
}

// The first-hit depth over the random scenes. A leaped ray starts past samples of opacity 0
// only, so its first visible sample is the plain ray's: depths are bit-identical in every mode,
// shaded (where visible samples wait for the shading) or not.
TEST(LeapExactnessDepth, FirstHitDepthIsEqualInEveryModeOnRandomScenes) {
    int hitScenes[2] = {0, 0};  // scenes with a finite depth, orthographic and perspective
    int leapedScenes = 0;       // scenes whose buffer mode leaped
    for (int i = 0; i < 160; ++i) {
        const uint64_t seed = 530000 + i;
        const Scene s = i % 3 == 1 ? withBSplineSampling(randomScene(seed, i % 4 == 0))
                                   : randomScene(seed, i % 4 == 0);
        for (const bool shading : {false, true}) {
            RenderSettings set = s.settings;
            set.shading = shading;
            DepthImage plain;
            for (LeapMode mode : {LeapMode::None, LeapMode::Buffer, LeapMode::Oracle}) {
                set.leap = mode;
                const std::string what = "seed " + std::to_string(seed) + ", " +
                                         leapModeName(mode) + ", shading " +
                                         std::to_string(shading) + "; " + s.what;
                DepthImage depth;
                RenderStats st;
                renderDepth(s, set, what, depth, st);
                if (::testing::Test::HasFatalFailure()) return;
                if (mode == LeapMode::None) {
                    plain = depth;
                    continue;
                }
                const int64_t d = firstDepthDifference(depth, plain);
                ASSERT_EQ(d, -1) << "depth " << depth.t[d] << " instead of " << plain.t[d]
                                 << " at pixel (" << d % s.width << ", " << d / s.width << "), "
                                 << what;
                leapedScenes += mode == LeapMode::Buffer && !shading && st.samplesLeaped > 0;
            }
            const bool hit = std::any_of(plain.t.begin(), plain.t.end(),
                                         [](float t) { return std::isfinite(t); });
            hitScenes[s.camera.projection == Projection::Perspective] += hit && shading;  // once
        }
    }
    EXPECT_GE(hitScenes[0], 20) << "too few orthographic scenes saw anything";
    EXPECT_GE(hitScenes[1], 40) << "too few perspective scenes saw anything";
    EXPECT_GE(leapedScenes, 40) << "too few scenes leaped at all";
    std::printf("depth: %d orthographic and %d perspective scenes hit, %d leaped\n", hitScenes[0],
                hitScenes[1], leapedScenes);
}

TEST(LeapStart, OneSampleLateChangesExactlyThePixelsWhoseCountIsTheirFirstVisibleSample) {
    // Leap rays start at their count (raycaster.cpp, point (4)), the first sample the detectors
    // could not prove empty. The leaped image equals the plain one bit for bit. Then, on purpose,
    // they start one sample later (their leap-buffer counts raised by 1 between the fill and the
    // cast, testing::renderWithEditedLeapBuffer), onto the face of a slab 20 voxels thick that
    // fills the view, 9 voxels from the eye. Its opacity ramps over the values the face's cells
    // interpolate, from just above 0 (exact 0 is empty) up to the slab's value, so each sample
    // there adds its own share. The skipped sample changes a pixel exactly when it is the
    // pixel's first visible sample (the plain first-hit depth): that pixel must differ and every
    // other must stay bit-identical. The first kind must be the rule, so the start is where the
    // proof ends, not a sample before it.
    Volume v(VoxelType::U8, {40, 24, 24});
    for (int64_t k = 0; k < 24; ++k)
        for (int64_t j = 0; j < 24; ++j)
            for (int64_t i = 14; i < 34; ++i) v.setValue(i, j, k, 200.0);
    const TransferFunction tf({{2.0, glm::vec4(0.0f)}, {200.0, glm::vec4(0.9f, 0.6f, 0.5f, 0.8f)}});
    Camera cam;
    cam.eye = {4.25, 11.7, 12.2};
    cam.lookAt = {20.0, 11.9, 11.6};
    cam.fovYDeg = 20.0;
    RenderSettings set;
    set.stepMm = 0.5;
    const int w = 24, h = 24;
    std::vector<int> count(size_t(w) * h, -1);  // leap pixels' counts as filled (-1: detector)
    const auto late1 = [&](LeapBuffer& lb) {
        for (int y = 0; y < h; ++y) {
            for (int x = 0; x < w; ++x) {
                if (!LeapBuffer::isDetector(x, y, w, h)) {
                    count[size_t(y) * w + x] = lb.at(x, y);
                    lb.store(x, y, lb.at(x, y) + 1);
                }
            }
        }
    };
    for (const bool shading : {false, true}) {
        set.shading = shading;
        Image none, late, onTime;
        DepthImage depth;
        set.leap = LeapMode::None;
        render(v, tf, cam, w, h, set, none, &depth);
        set.leap = LeapMode::Buffer;
        render(v, tf, cam, w, h, set, onTime);
        EXPECT_TRUE(compareImages(onTime, none).pass()) << "shading " << shading;
        const RenderStats b =
            testing::renderWithEditedLeapBuffer(v, tf, cam, w, h, set, late, late1);
        ASSERT_GT(b.leapRays, 0);
        int64_t atFirstVisible = 0;
        for (int y = 0; y < h; ++y) {
            for (int x = 0; x < w; ++x) {
                const int c = count[size_t(y) * w + x];
                // The sample index of the plain first hit: t = j * step exactly (DepthImage).
                const bool skipsVisible =
                    c >= 0 && std::isfinite(depth.at(x, y)) &&
                    c == static_cast<int>(std::lround(depth.at(x, y) / set.stepMm));
                atFirstVisible += skipsVisible;
                EXPECT_EQ(late.at(x, y) != none.at(x, y), skipsVisible)
                    << "pixel " << x << " " << y << ", count " << c << ", shading " << shading;
            }
        }
        EXPECT_GT(atFirstVisible, b.leapRays * 9 / 10) << "shading " << shading;
    }
}

}  // namespace
}  // namespace leapscope
