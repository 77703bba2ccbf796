// The synthetic colon, its truth JSON and its disk cache. Colons here are small (at most
// 160 x 160 x 144 voxels) to keep the suite fast; they are still full colons.
#include "datasets/colon_cache.h"
#include "datasets/synthetic.h"
#include "datasets/volume_io.h"
#include "tests/test_util.h"

#include <gtest/gtest.h>
#include <nlohmann/json.hpp>

#include <algorithm>
#include <atomic>
#include <chrono>
#include <cmath>
#include <cstdlib>
#include <cstring>
#include <fstream>
#include <optional>
#include <stdexcept>

namespace leapscope {
namespace {

namespace fs = std::filesystem;

using test::testDir;

// 256 x 256 x 192 mm at 2 mm voxels, as the brief's small test colon.
ColonParams smallColon(uint64_t seed = 1) { return {seed, {128, 128, 96}, glm::dvec3(2.0)}; }
// 200 x 200 x 180 mm at 1.25 mm: fine enough to measure a 3 mm wall.
ColonParams mediumColon() { return {7, {160, 160, 144}, glm::dvec3(1.25)}; }

bool sameBytes(const Volume& a, const Volume& b) {
    return a.byteCount() == b.byteCount() &&
           std::memcmp(a.rawData(), b.rawData(), a.byteCount()) == 0;
}

// Trilinear sample at a world point (the colon's origin is 0), or nothing outside the volume.
std::optional<double> valueAt(const Volume& v, const glm::dvec3& p) {
    const glm::dvec3 f = p / v.spacing();
    glm::i64vec3 i0;
    glm::dvec3 w;
    for (int a = 0; a < 3; ++a) {
        if (!(f[a] >= 0.0 && f[a] <= double(v.dims()[a] - 1))) return std::nullopt;
        i0[a] = std::min(int64_t(f[a]), std::max<int64_t>(v.dims()[a] - 2, 0));
        w[a] = f[a] - double(i0[a]);
    }
    double sum = 0.0;
    for (int c = 0; c < 8; ++c) {
        const glm::i64vec3 d(c & 1, (c >> 1) & 1, (c >> 2) & 1);
        double weight = 1.0;
        for (int a = 0; a < 3; ++a) weight *= d[a] ? w[a] : 1.0 - w[a];
        if (weight > 0.0) sum += weight * v.value(i0.x + d.x, i0.y + d.y, i0.z + d.z);
    }
    return sum;
}

double dist(const glm::dvec3& a, const glm::dvec3& b) {
    return std::hypot(a.x - b.x, a.y - b.y, a.z - b.z);
}
glm::dvec3 unit(const glm::dvec3& a) { return a / std::hypot(a.x, a.y, a.z); }
glm::dvec3 cross(const glm::dvec3& a, const glm::dvec3& b) {
    return {a.y * b.z - a.z * b.y, a.z * b.x - a.x * b.z, a.x * b.y - a.y * b.x};
}

// Directions perpendicular to the centreline at sample i, evenly around it.
std::vector<glm::dvec3> radialDirections(const ColonTruth& t, size_t i, int count) {
    const auto& c = t.centerlineMm;
    const glm::dvec3 tangent = unit(c[std::min(i + 1, c.size() - 1)] - c[i > 0 ? i - 1 : 0]);
    glm::dvec3 u = cross(tangent, {0, 0, 1});
    if (std::hypot(u.x, u.y, u.z) < 0.1) u = cross(tangent, {1, 0, 0});
    u = unit(u);
    const glm::dvec3 w = cross(tangent, u);
    std::vector<glm::dvec3> dirs;
    for (int k = 0; k < count; ++k) {
        const double a = 2.0 * M_PI * k / count;
        dirs.push_back(std::cos(a) * u + std::sin(a) * w);
    }
    return dirs;
}

// Distance from centreline sample i along dir to where the lumen stops being air.
double lumenRadiusAlong(const SyntheticColon& colon, size_t i, const glm::dvec3& dir) {
    const glm::dvec3 c = colon.truth.centerlineMm[i];
    for (double r = 0.0; r < 60.0; r += 0.25) {
        const auto v = valueAt(colon.volume, c + r * dir);
        if (!v || *v > -500.0) return r;
    }
    return 60.0;
}

bool nearAPolyp(const ColonTruth& t, const glm::dvec3& p, double marginMm) {
    for (const auto& q : t.polyps) {
        if (dist(p, q.centerMm) < q.radiusMm + marginMm) return true;
    }
    return false;
}

// ---- Generation ------------------------------------------------------------------------------

TEST(DatasetsColon, SmallColonGeneratesQuicklyAsHounsfieldShorts) {
    const auto t0 = std::chrono::steady_clock::now();
    const SyntheticColon colon = generateColon(smallColon());
    const double seconds =
        std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
#if defined(NDEBUG) && !defined(__SANITIZE_ADDRESS__)
    EXPECT_LT(seconds, 2.0) << "a 128 x 128 x 96 colon took " << seconds << " s";
#endif
    RecordProperty("seconds", std::to_string(seconds));
    const Volume& v = colon.volume;
    EXPECT_EQ(v.type(), VoxelType::I16);
    EXPECT_EQ(v.dims(), glm::i64vec3(128, 128, 96));
    EXPECT_EQ(v.spacing(), glm::dvec3(2.0));
    EXPECT_EQ(v.origin(), glm::dvec3(0.0));
    double lo, hi;
    v.valueRange(lo, hi);
    EXPECT_GE(lo, kAirHu - 5.0);
    EXPECT_LE(hi, kWallHu + 5.0);
}

TEST(DatasetsColon, SameSeedGivesIdenticalBytesAndOtherSeedsDiffer) {
    const SyntheticColon a = generateColon(smallColon(1));
    const SyntheticColon b = generateColon(smallColon(1));
    const SyntheticColon c = generateColon(smallColon(2));
    EXPECT_TRUE(sameBytes(a.volume, b.volume));
    EXPECT_EQ(a.truth.centerlineMm, b.truth.centerlineMm);
    ASSERT_EQ(a.truth.polyps.size(), b.truth.polyps.size());
    for (size_t i = 0; i < a.truth.polyps.size(); ++i) {
        EXPECT_EQ(a.truth.polyps[i].centerMm, b.truth.polyps[i].centerMm);
        EXPECT_EQ(a.truth.polyps[i].radiusMm, b.truth.polyps[i].radiusMm);
    }
    EXPECT_FALSE(sameBytes(a.volume, c.volume));
    EXPECT_NE(a.truth.centerlineMm, c.truth.centerlineMm);
}

TEST(DatasetsColon, BytesDoNotDependOnTheThreadCount) {
    std::vector<SyntheticColon> runs;
    for (int threads : test::kThreadCounts) {
        runs.push_back(test::withThreads(threads, [] { return generateColon(smallColon()); }));
    }
    for (size_t r = 1; r < runs.size(); ++r) {
        EXPECT_TRUE(sameBytes(runs[r].volume, runs[0].volume)) << test::kThreadCounts[r];
        EXPECT_EQ(runs[r].truth.centerlineMm, runs[0].truth.centerlineMm);
    }
}

TEST(DatasetsColon, ReportsProgressSeriallyUpToOneAndCanBeCancelled) {
    std::vector<double> calls;
    std::atomic<int> inside{0};
    bool overlapped = false;
    generateColon(smallColon(), [&](double f) {
        overlapped = overlapped || inside.fetch_add(1) != 0;
        calls.push_back(f);
        inside.fetch_sub(1);
    });
    EXPECT_FALSE(overlapped);
    ASSERT_GE(calls.size(), 2u);
    EXPECT_TRUE(std::is_sorted(calls.begin(), calls.end()));
    EXPECT_GT(calls.front(), 0.0);
    EXPECT_EQ(calls.back(), 1.0);

    struct Cancelled {};
    EXPECT_THROW(generateColon(smallColon(),
                               [](double f) {
                                   if (f > 0.2) throw Cancelled();
                               }),
                 Cancelled);
}

TEST(DatasetsColon, RejectsBadParameters) {
    EXPECT_THROW(generateColon({1, {0, 64, 64}, glm::dvec3(2.0)}), std::invalid_argument);
    EXPECT_THROW(generateColon({1, {64, 64, 64}, {2.0, -1.0, 2.0}}), std::invalid_argument);
    // 6.3 m on every axis in 512 voxels: the generator's work grows with the mm (it took minutes).
    EXPECT_THROW(generateColon({1, {8, 8, 8}, glm::dvec3(900.0)}), std::invalid_argument);
    // 40 voxels of 2 mm are below kMinColonExtentMm.
    EXPECT_THROW(generateColon({1, {64, 64, 40}, glm::dvec3(2.0)}), std::invalid_argument);
}

// ---- Anatomy ---------------------------------------------------------------------------------

TEST(DatasetsColon, CenterlineIsADenseFullCourseThatIsAirAllAlong) {
    for (const ColonParams& params :
         {smallColon(), ColonParams{3, {96, 96, 72}, glm::dvec3(2.5)}}) {
        SCOPED_TRACE(colonCacheName(params));
        const SyntheticColon colon = generateColon(params);
        const auto& c = colon.truth.centerlineMm;
        ASSERT_GT(c.size(), 500u);
        glm::dvec3 lo(1e9), hi(-1e9);
        const glm::dvec3 extent = (glm::dvec3(params.dims) - 1.0) * params.spacing;
        for (size_t i = 0; i < c.size(); ++i) {
            if (i > 0) {
                ASSERT_NEAR(dist(c[i], c[i - 1]), 1.0, 0.05) << "sample " << i;
            }
            for (int a = 0; a < 3; ++a) {
                lo[a] = std::min(lo[a], c[i][a]);
                hi[a] = std::max(hi[a], c[i][a]);
            }
            const auto v = valueAt(colon.volume, c[i]);
            ASSERT_TRUE(v.has_value()) << "sample " << i << " is outside the volume";
            ASSERT_LT(*v, -950.0) << "sample " << i << " is not air";
        }
        // A full colon spans most of the box: both sides, top and bottom.
        for (int a = 0; a < 3; ++a) EXPECT_GT(hi[a] - lo[a], 0.5 * extent[a]) << "axis " << a;
        // Caecum at the bottom of the low-x side, the course ending low in the middle.
        EXPECT_LT(c.front().x, 0.3 * extent.x);
        EXPECT_LT(c.front().z, 0.4 * extent.z);
        EXPECT_LT(c.back().z, 0.3 * extent.z);
    }
}

TEST(DatasetsColon, LumenRadiusVariesBetween10And30Mm) {
    const SyntheticColon colon = generateColon(mediumColon());
    const auto& t = colon.truth;
    double smallest = 1e9, largest = 0.0;
    for (size_t i = 20; i + 20 < t.centerlineMm.size(); i += 7) {
        if (nearAPolyp(t, t.centerlineMm[i], 25.0)) continue;
        // The widest of 24 directions misses the folds (they stop at the taeniae).
        double r = 0.0;
        for (const auto& d : radialDirections(t, i, 24))
            r = std::max(r, lumenRadiusAlong(colon, i, d));
        smallest = std::min(smallest, r);
        largest = std::max(largest, r);
        // One voxel of tolerance for the blend and nearest-voxel sampling.
        EXPECT_GE(r, 10.0 - 1.25) << "sample " << i;
        EXPECT_LE(r, 30.0 + 1.25) << "sample " << i;
    }
    // The widest lumen here is 24.0 mm (measured); 23 leaves a step of the fold-free direction
    // search (7.5 degrees from a taenia, up to 0.3 mm at this radius) and a few 0.25 mm steps.
    EXPECT_LT(smallest, 14.0);
    EXPECT_GT(largest, 23.0);
}

TEST(DatasetsColon, WallAndFatLieAroundTheLumen) {
    const SyntheticColon colon = generateColon(mediumColon());
    const auto& t = colon.truth;
    int rays = 0, wallOk = 0, fatOk = 0;
    for (size_t i = 20; i + 20 < t.centerlineMm.size(); i += 5) {
        if (nearAPolyp(t, t.centerlineMm[i], 25.0)) continue;
        for (const auto& d : radialDirections(t, i, 6)) {
            const double r = lumenRadiusAlong(colon, i, d);
            // Walk through the tissue: the wall peaks near +40 HU, then fat follows.
            double peak = -2000.0, end = -1.0;
            for (double x = r; x < r + 20.0; x += 0.25) {
                const auto v = valueAt(colon.volume, t.centerlineMm[i] + x * d);
                if (!v) break;
                peak = std::max(peak, *v);
                if (*v < -50.0 && peak > 0.0) {
                    end = x;
                    break;
                }
            }
            const auto fat = valueAt(colon.volume, t.centerlineMm[i] + (end + 2.5) * d);
            ++rays;
            // The wall is kWallHu only 1.4 to 1.6 mm beyond a plain lumen's surface (its 2.8 mm
            // blends nearly meet), and 1.25 mm voxels straddle that plateau (voxels 0.625 mm
            // either side of it hold 26 and 38 HU), so a ray's trilinear peak falls below kWallHu
            // by several HU, and the noise adds up to 4.5 HU more; the lowest peaks measured on
            // these rays are 28 to 32 HU. Rays that graze a fold's edge or another part fail.
            wallOk += peak >= kWallHu - 12.0 && peak <= kWallHu + 5.0 && end > r + 1.5;
            fatOk += fat && std::abs(*fat - kFatHu) <= 5.0;
        }
    }
    ASSERT_GT(rays, 150);
    // Rays that graze a fold's edge or another part of the colon are the few exceptions.
    EXPECT_GT(wallOk, 0.95 * rays) << wallOk << " of " << rays;
    EXPECT_GT(fatOk, 0.95 * rays) << fatOk << " of " << rays;
}

TEST(DatasetsColon, HaustralFoldsNarrowTheLumenButNotTheRectum) {
    const SyntheticColon colon = generateColon(mediumColon());
    const auto& t = colon.truth;
    const size_t n = t.centerlineMm.size();
    // Narrowest over widest direction: folds make it drop well below 1 somewhere around.
    const auto roundness = [&](size_t i) {
        double lo = 1e9, hi = 0.0;
        for (const auto& d : radialDirections(t, i, 24)) {
            const double r = lumenRadiusAlong(colon, i, d);
            lo = std::min(lo, r);
            hi = std::max(hi, r);
        }
        return lo / hi;
    };
    int samples = 0, folded = 0;
    for (size_t i = size_t(0.1 * n); i < size_t(0.6 * n); i += 3) {
        if (nearAPolyp(t, t.centerlineMm[i], 25.0)) continue;
        ++samples;
        folded += roundness(i) < 0.85;
    }
    EXPECT_GT(folded, 0.2 * samples) << folded << " of " << samples;
    EXPECT_LT(folded, 0.9 * samples) << folded << " of " << samples;
    // The last few centimetres (rectum) carry no folds and no polyps.
    for (size_t i = n - 30; i < n - 10; i += 5) EXPECT_GT(roundness(i), 0.93) << "sample " << i;
}

TEST(DatasetsColon, PolypsOf3To10MmSitOnTheLumenWall) {
    const SyntheticColon colon = generateColon(mediumColon());
    const auto& t = colon.truth;
    ASSERT_GE(t.polyps.size(), 6u);
    ASSERT_LE(t.polyps.size(), 10u);
    for (const auto& p : t.polyps) {
        SCOPED_TRACE("polyp of radius " + std::to_string(p.radiusMm));
        EXPECT_GE(p.radiusMm, 3.0);
        EXPECT_LE(p.radiusMm, 10.0);
        glm::dvec3 nearest = t.centerlineMm[0];
        for (const auto& c : t.centerlineMm) {
            if (dist(c, p.centerMm) < dist(nearest, p.centerMm)) nearest = c;
        }
        const double fromAxis = dist(nearest, p.centerMm);
        EXPECT_GE(fromAxis, 6.0);
        EXPECT_LE(fromAxis, 31.0);
        // Tissue at the centre and just behind it; air just beyond its tip, towards the axis.
        const glm::dvec3 in = unit(nearest - p.centerMm);
        EXPECT_GT(*valueAt(colon.volume, p.centerMm), 20.0);
        EXPECT_GT(*valueAt(colon.volume, p.centerMm - 1.5 * in), 20.0);
        EXPECT_LT(*valueAt(colon.volume, p.centerMm + (p.radiusMm + 2.0) * in), -900.0);
    }
}

// ---- Truth JSON ------------------------------------------------------------------------------

TEST(DatasetsColonTruth, JsonRoundTripIsExactAndHasTheDocumentedShape) {
    const fs::path file = testDir() / "t.truth.json";
    ColonTruth truth;
    truth.centerlineMm = {{0.1, 0.2, 0.3}, {1.0 / 3.0, -2.5, 1e-300}};
    truth.polyps = {{{10.5, 20.25, 30.125}, 4.75}, {{0, 0, 0}, 1.0 / 7.0}};
    writeColonTruthJson(truth, file);
    const ColonTruth back = readColonTruthJson(file);
    EXPECT_EQ(back.centerlineMm, truth.centerlineMm);
    ASSERT_EQ(back.polyps.size(), 2u);
    EXPECT_EQ(back.polyps[1].centerMm, truth.polyps[1].centerMm);
    EXPECT_EQ(back.polyps[1].radiusMm, truth.polyps[1].radiusMm);

    std::ifstream in(file);
    const nlohmann::json j = nlohmann::json::parse(in);
    ASSERT_EQ(j.size(), 2u);
    EXPECT_EQ(j["centerline_mm"][1][0].get<double>(), 1.0 / 3.0);
    EXPECT_EQ(j["polyps"][0]["center_mm"][2].get<double>(), 30.125);
    EXPECT_EQ(j["polyps"][0]["radius_mm"].get<double>(), 4.75);
    EXPECT_EQ(j["polyps"][0].size(), 2u);
}

TEST(DatasetsColonTruth, RejectsMalformedFilesNamingTheFileAndTheProblem) {
    const fs::path dir = testDir();
    const auto expectRejected = [&](const std::string& text, const std::string& problem) {
        const fs::path file = dir / "bad.json";
        std::ofstream(file) << text;
        try {
            readColonTruthJson(file);
            ADD_FAILURE() << "accepted " << text;
        } catch (const FileError& e) {
            EXPECT_EQ(std::string(e.what()).rfind(file.string() + ": ", 0), 0u) << e.what();
            EXPECT_NE(std::string(e.what()).find(problem), std::string::npos) << e.what();
        }
    };
    expectRejected("{", "not valid JSON");
    expectRejected(R"({"polyps": []})", "missing key \"centerline_mm\"");
    expectRejected(R"({"centerline_mm": {}, "polyps": []})", "centerline_mm: must be an array");
    expectRejected(R"({"centerline_mm": [[1, 2]], "polyps": []})",
                   "centerline_mm[0]: must be an array of 3 numbers");
    expectRejected(R"({"centerline_mm": [[1, 2, "3"]], "polyps": []})",
                   "centerline_mm[0][2]: must be a number");
    expectRejected(R"({"centerline_mm": [], "polyps": [{"center_mm": [1, 2, 3]}]})",
                   "polyps[0]: missing key \"radius_mm\"");
    expectRejected(R"({"centerline_mm": [], "polyps": [{"radius_mm": 2}]})",
                   "polyps[0]: missing key \"center_mm\"");
    expectRejected(
        R"({"centerline_mm": [], "polyps": [{"center_mm": [1, 2, 3], "radius_mm": -1}]})",
        "polyps[0].radius_mm: must be finite and positive");
    expectRejected(
        R"({"centerline_mm": [], "polyps": [{"center_mm": [1, 2, 3], "radius_mm": "2"}]})",
        "polyps[0].radius_mm: must be a number");
    // The one strict reader: no unknown key, no key given twice (JSON's last-wins would hide
    // the first).
    expectRejected(R"({"centerline_mm": [], "polyps": [], "seed": 1})",
                   "unknown key \"seed\" (expected one of: centerline_mm, polyps, cache_check)");
    expectRejected(R"({"centerline_mm": [[0, 0, 0]], "centerline_mm": [], "polyps": []})",
                   "key \"centerline_mm\" appears twice in one object");
    expectRejected(
        R"({"centerline_mm": [], "polyps": [{"center_mm": [1, 2, 3], "radius_mm": 2, "radius_mm": 3}]})",
        "key \"radius_mm\" appears twice in one object");
}

// ---- Cache -----------------------------------------------------------------------------------

// Sets an environment variable for one scope.
class ScopedEnv {
  public:
    ScopedEnv(const char* name, const char* value) : name_(name) {
        if (const char* old = std::getenv(name)) old_ = old;
        if (value)
            setenv(name, value, 1);
        else
            unsetenv(name);
    }
    ~ScopedEnv() {
        if (old_)
            setenv(name_, old_->c_str(), 1);
        else
            unsetenv(name_);
    }

  private:
    const char* name_;
    std::optional<std::string> old_;
};

TEST(DatasetsColonCache, FolderFollowsTheEnvironment) {
    ScopedEnv a("LEAPSCOPE_CACHE_DIR", "/tmp/ls-cache");
    ScopedEnv b("XDG_CACHE_HOME", "/tmp/xdg");
    ScopedEnv c("HOME", "/tmp/home");
    EXPECT_EQ(colonCacheDir(), fs::path("/tmp/ls-cache"));
    {
        ScopedEnv none("LEAPSCOPE_CACHE_DIR", nullptr);
        EXPECT_EQ(colonCacheDir(), fs::path("/tmp/xdg/leapscope"));
        ScopedEnv empty("XDG_CACHE_HOME", "");
        EXPECT_EQ(colonCacheDir(), fs::path("/tmp/home/.cache/leapscope"));
    }
    EXPECT_EQ(colonCacheName({1, {512, 512, 361}, glm::dvec3(0.7)}),
              "colon-v4-seed1-512x512x361-0.7x0.7x0.7mm");
}

TEST(DatasetsColonCache, GeneratesOnceThenReusesTheFiles) {
    const fs::path dir = testDir();
    ScopedEnv env("LEAPSCOPE_CACHE_DIR", dir.c_str());
    const ColonParams params{5, {96, 96, 72}, glm::dvec3(2.5)};
    std::vector<double> first;
    const fs::path nrrd = cachedColon(params, [&](double f) { first.push_back(f); });
    EXPECT_EQ(nrrd, dir / "colon-v4-seed5-96x96x72-2.5x2.5x2.5mm.nrrd");
    EXPECT_TRUE(fs::is_regular_file(colonTruthPath(nrrd)));
    EXPECT_GT(first.size(), 2u);
    EXPECT_EQ(first.back(), 1.0);
    const auto written = fs::last_write_time(nrrd);

    std::vector<double> second;
    EXPECT_EQ(cachedColon(params, [&](double f) { second.push_back(f); }), nrrd);
    EXPECT_EQ(second, std::vector<double>{1.0});
    EXPECT_EQ(fs::last_write_time(nrrd), written);

    const SyntheticColon cached = loadCachedColon(params);
    const SyntheticColon fresh = generateColon(params);
    EXPECT_TRUE(sameBytes(cached.volume, fresh.volume));
    EXPECT_EQ(cached.volume.spacing(), fresh.volume.spacing());
    EXPECT_EQ(cached.truth.centerlineMm, fresh.truth.centerlineMm);
    EXPECT_EQ(cached.truth.polyps.size(), fresh.truth.polyps.size());
    // Only the pair: no temporary files left.
    EXPECT_EQ(std::distance(fs::directory_iterator(dir), fs::directory_iterator()), 2);
}

TEST(DatasetsColonCache, ReplacesADamagedCachedFile) {
    const fs::path dir = testDir();
    ScopedEnv env("LEAPSCOPE_CACHE_DIR", dir.c_str());
    const ColonParams params{6, {96, 96, 72}, glm::dvec3(2.5)};
    const fs::path nrrd = cachedColon(params);
    fs::resize_file(nrrd, fs::file_size(nrrd) / 2);
    EXPECT_THROW(loadVolume(nrrd), VolumeFileError);
    const SyntheticColon colon = loadCachedColon(params);
    EXPECT_TRUE(sameBytes(colon.volume, generateColon(params).volume));
    EXPECT_TRUE(sameBytes(loadVolume(nrrd), colon.volume));
}

TEST(DatasetsColonCache, ReplacesADamagedCachedTruthFile) {
    const fs::path dir = testDir();
    ScopedEnv env("LEAPSCOPE_CACHE_DIR", dir.c_str());
    const ColonParams params{6, {96, 96, 72}, glm::dvec3(2.5)};
    const fs::path truth = colonTruthPath(cachedColon(params));
    const ColonTruth fresh = generateColon(params).truth;
    for (const std::string& damage :
         {std::string("{\"centerline_mm\": ["),
          std::string(R"({"centerline_mm": [], "polyps": [], "polyps": []})")}) {
        std::ofstream(truth) << damage;
        EXPECT_THROW(readColonTruthJson(truth), FileError);
        const SyntheticColon colon = loadCachedColon(params);
        EXPECT_EQ(colon.truth.centerlineMm, fresh.centerlineMm);
        EXPECT_EQ(readColonTruthJson(truth).centerlineMm, fresh.centerlineMm);  // rewritten
    }
}

// A cache that cannot be written (no folder can be made there, or a file stands where the
// folder should be) still gives the colon, generated in memory, and says why.
TEST(DatasetsColonCache, UnwritableCacheStillGivesTheColonAndSaysWhy) {
    const ColonParams params{7, {96, 96, 72}, glm::dvec3(2.5)};
    const SyntheticColon fresh = generateColon(params);
    const fs::path file = testDir() / "a-file";
    std::ofstream(file) << "not a folder";
    for (const std::string& dir :
         {std::string("/proc/leapscope-cache"), (file / "cache").string()}) {
        ScopedEnv env("LEAPSCOPE_CACHE_DIR", dir.c_str());
        std::string problem;
        const SyntheticColon colon = loadCachedColon(params, {}, &problem);
        EXPECT_TRUE(sameBytes(colon.volume, fresh.volume)) << dir;
        EXPECT_NE(problem.find(dir), std::string::npos) << problem;
        EXPECT_THROW(cachedColon(params), VolumeFileError) << dir;  // it promises a file
    }
}

}  // namespace
}  // namespace leapscope
