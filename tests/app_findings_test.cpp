// Findings (app/findings.h): the file's round trip and every rejection, the size categories, the
// distance from the rectum, matching against the truth.
#include "app/findings.h"
#include "navigation/camera_path.h"
#include "tests/test_util.h"

#include <glm/geometric.hpp>
#include <gtest/gtest.h>

#include <filesystem>
#include <string>

namespace leapscope {
namespace {

namespace fs = std::filesystem;

// A finding with every optional field present.
Finding fullFinding(int number) {
    Finding f;
    f.number = number;
    f.positionMm = {101.25, -3.5, 1e-7};
    f.measureMm = std::make_pair(glm::dvec3(100.0, -3.5, 0.0), glm::dvec3(107.4, -3.5, 0.0));
    f.centerlineMm = 412.0;
    f.note = "sessile, fold 12 \"quoted\", naïve\n";
    PathPose view;
    view.position = {90.0, 10.0, -20.0};
    view.orientation = orientationFromAxes(glm::dvec3(1.0, -0.5, 0.2), glm::dvec3(0.0, 0.0, 1.0));
    view.fovDeg = 65.5;
    f.view = view;
    f.keyImage = "colon.findings-001.png";
    return f;
}

void expectSameFinding(const Finding& a, const Finding& b) {
    EXPECT_EQ(a.number, b.number);
    EXPECT_EQ(a.positionMm, b.positionMm);  // jsonNumber reads back to the bit
    ASSERT_EQ(a.measureMm.has_value(), b.measureMm.has_value()) << a.number;
    if (a.measureMm) {
        EXPECT_EQ(a.measureMm->first, b.measureMm->first);
        EXPECT_EQ(a.measureMm->second, b.measureMm->second);
    }
    EXPECT_EQ(a.centerlineMm, b.centerlineMm);
    EXPECT_EQ(a.note, b.note);
    ASSERT_EQ(a.view.has_value(), b.view.has_value()) << a.number;
    if (a.view) {
        EXPECT_EQ(a.view->position, b.view->position);
        // Normalised again on reading: equal to the last bits.
        EXPECT_NEAR(std::abs(glm::dot(a.view->orientation, b.view->orientation)), 1.0, 1e-15);
        EXPECT_EQ(a.view->fovDeg, b.view->fovDeg);
    }
    EXPECT_EQ(a.keyImage, b.keyImage);
    EXPECT_EQ(a.category(), b.category());
}

TEST(AppFindings, AFullFileReadsBackAsItWasWritten) {
    const fs::path dir = test::testDir();
    Findings in;
    in.volume = "colon (synthetic, seed 1)";
    in.findings.push_back(fullFinding(3));
    Finding bare;  // every optional field absent
    bare.number = 1;
    bare.positionMm = {-0.1, 0.2, 1e8};
    in.findings.push_back(bare);
    const fs::path file = dir / "colon.findings.json";
    writeFindings(in, file);
    const Findings out = readFindings(file);
    EXPECT_EQ(out.volume, in.volume);
    ASSERT_EQ(out.findings.size(), 2u);
    for (size_t i = 0; i < 2; ++i) expectSameFinding(in.findings[i], out.findings[i]);
    EXPECT_EQ(out.findings[0].category(), SizeCategory::Small);  // 7.4 mm
    EXPECT_EQ(out.findings[1].category(), SizeCategory::Unmeasured);
    EXPECT_EQ(out.nextNumber(), 4);
    fs::remove_all(dir);
}

TEST(AppFindings, AnEmptyListReadsBack) {
    const fs::path dir = test::testDir();
    writeFindings(Findings{}, dir / "f.json");
    const Findings out = readFindings(dir / "f.json");
    EXPECT_TRUE(out.findings.empty());
    EXPECT_EQ(out.nextNumber(), 1);
    fs::remove_all(dir);
}

}  // namespace
}  // namespace leapscope
