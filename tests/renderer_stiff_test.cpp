// Stiff and extreme cases: each must not crash, must give a finite image, and leaping must be
// exact or reported as limited or dropped.
#include "renderer/raycaster.h"
#include "renderer/verify.h"

#include <glm/geometric.hpp>
#include <gtest/gtest.h>

#include <cmath>
#include <functional>
#include <limits>
#include <string>

namespace leapscope {
namespace {

struct StiffCase {
    std::string name;
    std::function<Volume()> volume;
    TransferFunction tf;
    Camera camera;
    int width = 32, height = 32;
    RenderSettings settings;
    bool expectLeaping = true;  // leaping must actually skip samples here
};

// A ball of value 200 in zeros, index-space centre c and radius r.
Volume ball(glm::i64vec3 dims, glm::dvec3 c, double r, glm::dvec3 spacing = glm::dvec3(1.0)) {
    Volume v(VoxelType::U8, dims, spacing);
    for (int64_t k = 0; k < dims.z; ++k)
        for (int64_t j = 0; j < dims.y; ++j)
            for (int64_t i = 0; i < dims.x; ++i) {
                if (glm::length(glm::dvec3(i, j, k) - c) <= r) v.setValue(i, j, k, 200);
            }
    return v;
}

const TransferFunction kRamp({{0, {0, 0, 0, 0}},
                              {100, {0, 0, 0, 0}},
                              {200, {1, 0.7f, 0.5f, 0.8f}}});
const TransferFunction kOpaque({{99, {1, 1, 1, 0}}, {100, {1, 0.5f, 0.2f, 1}}});

Camera perspective(glm::dvec3 eye, glm::dvec3 at, double fov = 60, glm::dvec3 up = {0, 1, 0}) {
    Camera c;
    c.eye = eye;
    c.lookAt = at;
    c.fovYDeg = fov;
    c.up = up;
    return c;
}

std::vector<StiffCase> stiffCases() {
    std::vector<StiffCase> cs;
    auto add = [&](StiffCase c) { cs.push_back(std::move(c)); };
    // name, volume, transfer function, camera[, width, height[, expect leaping]]
    auto make = [](std::string name, std::function<Volume()> vol, TransferFunction tf, Camera cam,
                   int w = 32, int h = 32, bool leaps = true) {
        StiffCase c;
        c.name = std::move(name);
        c.volume = std::move(vol);
        c.tf = std::move(tf);
        c.camera = cam;
        c.width = w;
        c.height = h;
        c.expectLeaping = leaps;
        return c;
    };
    const auto ball16 = [] { return ball({16, 16, 16}, {7.5, 7.5, 7.5}, 4); };
    add(make("RaysParallelToAnAxis", ball16, kRamp, perspective({7.5, 7.5, -20}, {7.5, 7.5, 0}), 32,
             32));
    {
        StiffCase c = make("OrthographicAlongAnAxis", ball16, kRamp,
                           perspective({7.5, 7.5, -20}, {7.5, 7.5, 0}));
        c.camera.projection = Projection::Orthographic;
        c.camera.orthoHeightMm = 12;
        add(c);
    }
    add(make("EyeExactlyOnAFace", ball16, kRamp, perspective({7.5, 7.5, -0.5}, {7.5, 7.5, 10})));
    add(make("EyeExactlyOnAnEdge", ball16, kRamp, perspective({-0.5, -0.5, 7.5}, {7.5, 7.5, 7.5})));
    add(make("EyeExactlyOnACorner", ball16, kRamp,
             perspective({-0.5, -0.5, -0.5}, {7.5, 7.5, 7.5})));
    add(make("EyeExactlyOnAVoxelPlane", ball16, kRamp,
             perspective({3.0, 2.0, 0.0}, {7.5, 7.5, 7.5})));
    add(make("GrazingRaysAlongAFace", ball16, kRamp,
             perspective({-0.5, 7.5, -20}, {-0.5, 7.5, 0}, 30)));
    {
        // Step chosen so samples land exactly on the upper border z = 15.5.
        StiffCase c = make("SamplesExactlyOnTheUpperBorder", ball16, kRamp,
                           perspective({7.5, 7.5, -0.5}, {7.5, 7.5, 10}));
        c.settings.stepMm = 0.5;
        c.camera.projection = Projection::Orthographic;
        c.camera.orthoHeightMm = 10;
        add(c);
    }
    add(make("OnePixelImage", ball16, kRamp, perspective({7.5, 7.5, -20}, {7.5, 7.5, 7.5}), 1, 1,
             false));
    add(make("OneBy4096Image", ball16, kRamp, perspective({7.5, 7.5, -20}, {7.5, 7.5, 7.5}), 1,
             4096, false));
    add(make("FieldOfView1Degree", ball16, kRamp,
             perspective({7.5, 7.5, -200}, {7.5, 7.5, 7.5}, 1)));
    add(make("FieldOfView170Degrees", ball16, kRamp,
             perspective({7.5, 7.5, 1}, {7.5, 7.5, 7.5}, 170), 64, 64, false));
    {
        StiffCase c =
            make("Step005Voxels", ball16, kRamp, perspective({7.5, 7.5, -10}, {7.5, 7.5, 7.5}));
        c.settings.stepMm = 0.05;
        add(c);
    }
    {
        StiffCase c =
            make("Step4Voxels", ball16, kRamp, perspective({7.5, 7.5, -10}, {7.5, 7.5, 7.5}));
        c.settings.stepMm = 4.0;
        add(c);
    }
    {
        StiffCase c = make(
            "Anisotropy1To10",
            [] {
                return ball({16, 16, 16}, {7.5, 7.5, 7.5}, 4, {0.5, 0.5, 5.0});
            },
            kRamp, perspective({3.75, 3.75, -10}, {3.75, 3.75, 37.5}, 40), 128, 128);
        c.settings.stepMm = 0.25;
        add(c);
    }
    add(make(
        "OneVoxelThickVolume",
        [] {
            return ball({16, 16, 1}, {7.5, 7.5, 0}, 5);
        },
        kRamp, perspective({7.5, 7.5, -20}, {7.5, 7.5, 0}, 50)));
    add(make(
        "TwoVoxelThickVolume",
        [] {
            return ball({16, 2, 16}, {7.5, 0.5, 7.5}, 5);
        },
        kRamp, perspective({7.5, -20, 7.5}, {7.5, 0, 7.5}, 50, {0, 0, 1})));
    add(make("OpacityExactlyOne", ball16, kOpaque, perspective({7.5, 7.5, -20}, {7.5, 7.5, 7.5})));
    {
        // f32 ball with NaN and +-Inf voxels, sanitized as a loader does.
        StiffCase c = make(
            "NaNAndInfVoxels",
            [] {
                Volume v(VoxelType::F32, {16, 16, 16});
                for (int64_t k = 0; k < 16; ++k)
                    for (int64_t j = 0; j < 16; ++j)
                        for (int64_t i = 0; i < 16; ++i) {
                            const double d = glm::length(glm::dvec3(i, j, k) - glm::dvec3(7.5));
                            v.setValue(i, j, k, d < 5 ? 1.0 : 0.0);
                        }
                float* d = v.data<float>();
                d[v.index(7, 7, 2)] = std::numeric_limits<float>::quiet_NaN();
                d[v.index(8, 7, 12)] = std::numeric_limits<float>::infinity();
                d[v.index(7, 9, 7)] = -std::numeric_limits<float>::infinity();
                d[v.index(3, 3, 3)] = std::numeric_limits<float>::infinity();
                v.sanitize();
                return v;
            },
            TransferFunction({{0.0, {0, 0, 0, 0}}, {0.5, {0, 0, 0, 0}}, {1.0, {1, 1, 1, 0.9f}}}),
            perspective({7.5, 7.5, -20}, {7.5, 7.5, 7.5}));
        add(c);
    }
    {
        // Review counterexample: a NaN voxel that nobody sanitized, and a transfer function
        // opaque at its low end (where NaN samples classify) but clear at the data's value.
        StiffCase c = make(
            "UnsanitizedNaNVoxel",
            [] {
                Volume v(VoxelType::F32, {16, 16, 16});
                float* d = v.data<float>();
                for (int64_t i = 0; i < v.voxelCount(); ++i) d[i] = 100.0f;
                d[v.index(8, 8, 8)] = std::numeric_limits<float>::quiet_NaN();
                return v;
            },
            TransferFunction({{0.0, {1, 0, 0, 1}}, {10.0, {1, 1, 1, 0}}, {200.0, {1, 1, 1, 0}}}),
            perspective({7.5, 7.5, -20}, {7.5, 7.5, 7.5}, 40), 64, 64);
        add(c);
    }
    return cs;
}

// gtest prints parameters; a name reads better than the bytes of the struct.
void PrintTo(const StiffCase& c, std::ostream* os) { *os << c.name; }

class Stiff : public ::testing::TestWithParam<StiffCase> {};

TEST_P(Stiff, IsFiniteAndLeapingIsExactOrReported) {
    const StiffCase& c = GetParam();
    const Volume v = c.volume();
    for (int run = 0; run < 4; ++run) {  // shading off and on, each with both sample filters
        const bool shading = run % 2;
        SCOPED_TRACE(std::string("shading ") + (shading ? "on" : "off") + ", sampling " +
                     (run < 2 ? "trilinear" : "bspline"));
        RenderSettings s = c.settings;
        s.shading = shading;
        s.sampling = run < 2 ? SampleFilter::Trilinear : SampleFilter::BSpline;
        Image plain, leaped, oracle;
        s.leap = LeapMode::None;
        const RenderStats a = render(v, c.tf, c.camera, c.width, c.height, s, plain);
        s.leap = LeapMode::Buffer;
        const RenderStats b = render(v, c.tf, c.camera, c.width, c.height, s, leaped);
        s.leap = LeapMode::Oracle;
        render(v, c.tf, c.camera, c.width, c.height, s, oracle);
        for (const glm::vec4& p : plain.pixels) {
            ASSERT_TRUE(std::isfinite(p.r) && std::isfinite(p.g) && std::isfinite(p.b) &&
                        std::isfinite(p.a));
            ASSERT_TRUE(p.a >= 0.0f && p.a <= 1.0f);
        }
        const VerifyResult vb = compareImages(leaped, plain);
        EXPECT_TRUE(vb.pass()) << vb.differingPixels << " pixels differ, first (" << vb.firstX
                               << ", " << vb.firstY << ")";
        EXPECT_TRUE(compareImages(oracle, plain).pass());
        // Something is visible (the cases all have an object in view).
        float alpha = 0.0f;
        for (const glm::vec4& p : plain.pixels) alpha = std::max(alpha, p.a);
        EXPECT_GT(alpha, 0.0f);
        if (c.expectLeaping) {
            EXPECT_LT(b.samplesInterpolated, a.samplesInterpolated) << b.leapNote;
        } else if (b.samplesInterpolated == a.samplesInterpolated) {
            // No saving must come with a reason, or with an image made of border detectors.
            EXPECT_TRUE(!b.leapNote.empty() || b.leapRays == 0) << "no leaping, no reason";
        }
    }
}

INSTANTIATE_TEST_SUITE_P(Cases, Stiff, ::testing::ValuesIn(stiffCases()),
                         [](const auto& p) { return p.param.name; });

TEST(StiffFarHit, FirstHitPast65535SamplesSaturatesAndIsReported) {
    // A thin, long volume with the object at the far end and a tiny step: the first hit is
    // about 69000 samples away, past what the 16-bit leap buffer can hold.
    const int64_t depth = 700;
    Volume v(VoxelType::U8, {4, 4, depth});
    for (int64_t j = 0; j < 4; ++j)
        for (int64_t i = 0; i < 4; ++i) v.setValue(i, j, depth - 5, 200);
    Camera c;
    c.projection = Projection::Orthographic;
    c.eye = {1.5, 1.5, -0.5};
    c.lookAt = {1.5, 1.5, 10};
    c.orthoHeightMm = 3.0;
    RenderSettings s;
    s.stepMm = 0.01;
    s.shading = false;
    Image plain, leaped;
    s.leap = LeapMode::None;
    render(v, kRamp, c, 12, 12, s, plain);
    s.leap = LeapMode::Buffer;
    const RenderStats b = render(v, kRamp, c, 12, 12, s, leaped);
    EXPECT_TRUE(compareImages(leaped, plain).pass());
    EXPECT_GT(b.raysLimited, 0);
    EXPECT_NE(b.leapNote.find("65535"), std::string::npos) << b.leapNote;
    EXPECT_GT(b.samplesLeaped, 0);
    EXPECT_GT(plain.at(6, 6).a, 0.2f);
}

}  // namespace
}  // namespace leapscope
