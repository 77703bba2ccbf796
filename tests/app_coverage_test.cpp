// `leapscope coverage` as a user runs it, on a small generated colon: the passes, the review,
// the polyps, the JSON and the map, and bad input refused before any work.
#include "tests/app_test_util.h"
#include "tests/test_util.h"

#include <gtest/gtest.h>
#include <nlohmann/json.hpp>

#include <filesystem>
#include <fstream>

namespace leapscope {
namespace {

namespace fs = std::filesystem;
using test::Result;
using test::run;

// A 128 x 128 x 96 colon at 2.8 mm (the smallest the generator makes at full radii): seconds.
fs::path smallColonScene(const fs::path& dir) {
    const fs::path scene = dir / "colon.json";
    std::ofstream(scene) << R"({"volume": {"generator": "colon", "seed": 1, "dims": [128, 128, 96],
        "spacing": [2.8, 2.8, 2.8]}, "transfer_function": {"preset": "colon"},
        "camera": {"eye": [180, 180, 130], "look_at": [181, 180, 130], "up": [0, 0, 1]},
        "render": {"step_mm": 1.4, "shading": false, "leap": "buffer"}})";
    return scene;
}

TEST(AppCoverage, BothWaysAndReviewSeeMoreAndWriteTheReport) {
    const fs::path dir = test::testDir();
    const fs::path json = dir / "cov.json", map = dir / "unseen.png";
    const Result r = run({"coverage", "--scene", smallColonScene(dir).string(), "--size", "64x64",
                          "--rate", "2", "--fov", "90", "--reverse", "--review", "--json",
                          json.string(), "--map", map.string()});
    ASSERT_EQ(r.code, 0) << r.err;
    EXPECT_NE(r.out.find("after pass 2"), std::string::npos) << r.out;
    EXPECT_NE(r.out.find("after review"), std::string::npos) << r.out;
    EXPECT_TRUE(fs::exists(map));
    const nlohmann::json j = nlohmann::json::parse(std::ifstream(json));
    EXPECT_GT(j["total_area_mm2"].get<double>(), 0.0);
    ASSERT_EQ(j["passes"].size(), 2u);
    const double one = j["passes"][0]["coverage"], both = j["passes"][1]["coverage"];
    const double reviewed = j["after_review"]["coverage"];
    EXPECT_GT(one, 0.2);
    EXPECT_GT(both, one) << "the way back sees what the way there did not";
    EXPECT_GE(reviewed, both);
    EXPECT_LE(reviewed, 1.0);
    EXPECT_EQ(j["passes"][1]["path"], "the centreline, reversed");
    double lastArea = 1e300;
    for (const auto& m : j["missed_regions"]) {
        EXPECT_GE(m["area_mm2"].get<double>(), 100.0);
        EXPECT_LE(m["area_mm2"].get<double>(), lastArea) << "largest first";
        lastArea = m["area_mm2"];
    }
    ASSERT_FALSE(j["polyps"].empty()) << "the generated colon has polyps";
    for (const auto& p : j["polyps"]) {
        ASSERT_EQ(p["seen_shares"].size(), 3u) << "after each pass and after review";
        const double s = p["seen_share"];
        EXPECT_GE(s, 0.0);
        EXPECT_LE(s, 1.0);
        EXPECT_EQ(p["seen"].get<bool>(), s >= 0.5);
        EXPECT_GE(p["seen_shares"][1].get<double>(), p["seen_shares"][0].get<double>());
    }
    fs::remove_all(dir);
}

TEST(AppCoverage, BadInputIsRefusedBeforeTheWork) {
    const fs::path dir = test::testDir();
    const fs::path scene = smallColonScene(dir);
    const Result missing = run({"coverage", "--scene", scene.string(), "--path", "no-such.json"});
    EXPECT_EQ(missing.code, 2);
    EXPECT_NE(missing.err.find("no-such.json"), std::string::npos) << missing.err;
    const Result folder =
        run({"coverage", "--scene", scene.string(), "--json", "no-such-folder/c.json"});
    EXPECT_EQ(folder.code, 2);
    EXPECT_NE(folder.err.find("no-such-folder"), std::string::npos) << folder.err;
    EXPECT_EQ(folder.err.find("segmenting"), std::string::npos) << "refused before the work";
    const Result badMap = run({"coverage", "--scene", scene.string(), "--map", (dir / "m.xyz").string()});
    EXPECT_EQ(badMap.code, 2);
    const Result rate = run({"coverage", "--scene", scene.string(), "--rate", "0"});
    EXPECT_EQ(rate.code, 2);
    fs::remove_all(dir);
}

}  // namespace
}  // namespace leapscope
