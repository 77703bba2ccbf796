// The findings of the fly-through window without a window (app/fly/findings_session.h): the
// marking and measuring clicks, notes and deletion, keeping a finding (key image, then the
// file), the view a finding is looked at from, and the fly command's findings options.
#include "app/fly/findings_session.h"
#include "app_test_util.h"
#include "datasets/synthetic.h"
#include "test_util.h"

#include <glm/geometric.hpp>
#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>

namespace leapscope {
namespace {

namespace fs = std::filesystem;

// A centreline along z from z = 100 (the caecum's end) down to z = 0 (the rectum), 1 mm apart.
std::vector<glm::dvec3> straightLine() {
    std::vector<glm::dvec3> line;
    for (int z = 100; z >= 0; --z) line.emplace_back(20.0, 20.0, double(z));
    return line;
}

Camera cameraAt(const glm::dvec3& eye, const glm::dvec3& lookAt) {
    Camera c;
    c.eye = eye;
    c.lookAt = lookAt;
    c.up = {0.0, 0.0, 1.0};
    c.fovYDeg = 70.0;
    return c;
}

TEST(FindingsSession, MarkThenTwoClicksMeasure) {
    const fs::path dir = test::testDir();
    FindingsSession s(dir / "f.findings.json", "tube", straightLine());
    EXPECT_FALSE(s.armed());
    EXPECT_EQ(s.click({1.0, 2.0, 3.0}, cameraAt({20, 20, 30}, {30, 20, 30})), 0);  // idle
    s.startMarking();
    EXPECT_EQ(s.step(), FindingsSession::Step::Mark);
    const Camera cam = cameraAt({20, 20, 30}, {30, 20, 30});
    EXPECT_EQ(s.click({30.0, 20.0, 30.0}, cam), 1);
    ASSERT_NE(s.finding(1), nullptr);
    EXPECT_EQ(s.selected(), 1);
    EXPECT_EQ(s.step(), FindingsSession::Step::FirstEnd);
    EXPECT_FALSE(s.finding(1)->sizeMm());
    // 30 mm above the rectal end, 10 mm beside the line.
    ASSERT_TRUE(s.finding(1)->centerlineMm);
    EXPECT_NEAR(*s.finding(1)->centerlineMm, 30.0, 1e-9);
    ASSERT_TRUE(s.finding(1)->view);
    EXPECT_NEAR(glm::length(s.finding(1)->view->position - cam.eye), 0.0, 1e-12);

    EXPECT_EQ(s.click({30.0, 17.0, 30.0}, cam), 0);  // the first end
    ASSERT_TRUE(s.pendingEnd());
    EXPECT_EQ(s.step(), FindingsSession::Step::SecondEnd);
    EXPECT_EQ(s.click({30.0, 23.0, 34.0}, cam), 1);  // the second: 6 mm and 4 mm away
    EXPECT_FALSE(s.armed());
    ASSERT_TRUE(s.finding(1)->sizeMm());
    EXPECT_NEAR(*s.finding(1)->sizeMm(), std::sqrt(36.0 + 16.0), 1e-12);
    EXPECT_TRUE(s.unsaved());
}

TEST(FindingsSession, EscLeavesTheMarkUnmeasuredAndMeasureNeedsAFinding) {
    const fs::path dir = test::testDir();
    FindingsSession s(dir / "f.json", "tube", {});
    EXPECT_FALSE(s.startMeasuring(1));
    s.startMarking();
    s.cancel();
    EXPECT_TRUE(s.findings().findings.empty());  // cancelled before the mark: nothing
    s.startMarking();
    s.click({1, 2, 3}, cameraAt({0, 0, 0}, {1, 2, 3}));
    s.cancel();
    ASSERT_EQ(s.findings().findings.size(), 1u);
    EXPECT_FALSE(s.finding(1)->sizeMm());
    EXPECT_FALSE(s.finding(1)->centerlineMm);  // no centreline
    EXPECT_TRUE(s.startMeasuring(1));
    EXPECT_EQ(s.step(), FindingsSession::Step::FirstEnd);
    s.cancel();
    // A degenerate camera (up along the view) marks the finding without a view to go back to.
    s.startMarking();
    EXPECT_EQ(s.click({5, 5, 5}, cameraAt({5, 5, 0}, {5, 5, 10})), 2);
    EXPECT_FALSE(s.finding(2)->view);
    s.cancel();
    EXPECT_TRUE(s.startMeasuring(1));
    s.click({0, 0, 0}, cameraAt({5, 5, 5}, {0, 0, 0}));
    s.click({0, 0, 10}, cameraAt({5, 5, 5}, {0, 0, 0}));
    EXPECT_NEAR(*s.finding(1)->sizeMm(), 10.0, 1e-12);
    // The mark's view is kept from the mark, not the measurement.
    EXPECT_NEAR(glm::length(s.finding(1)->view->position), 0.0, 1e-12);
}

// Keeping a finding writes its key image, then the file, which reads back; a load reads it.
TEST(FindingsSession, KeepWritesKeyImageAndFileThenLoadReadsThem) {
    const fs::path dir = test::testDir();
    const fs::path file = dir / "ct.findings.json";
    const Volume volume = makeSphere({32, 32, 32}, {16, 16, 16}, 8.0);
    Image view;
    view.resize(40, 30);
    {
        FindingsSession s(file, "sphere", straightLine());
        EXPECT_EQ(s.load(), 0u);  // no file yet, and none made by loading
        EXPECT_FALSE(fs::exists(file));
        s.startMarking();
        Camera cam = cameraAt({16, 16, -20}, {16, 16, 16});
        cam.up = {0.0, -1.0, 0.0};
        s.click({16, 16, 8}, cam);
        bool ok = false;
        const std::string said = keepFinding(s, 1, view, cam, volume, ok);
        EXPECT_TRUE(ok) << said;
        EXPECT_FALSE(s.unsaved());
        ASSERT_TRUE(fs::exists(file));
        EXPECT_EQ(s.finding(1)->keyImage, "ct.findings-001.png");
        EXPECT_TRUE(fs::exists(dir / "ct.findings-001.png"));
        EXPECT_TRUE(s.setNote(1, "sessile"));
        EXPECT_FALSE(s.setNote(1, "sessile"));  // unchanged: nothing to save
        EXPECT_EQ(saveIfUnsaved(s), "");
    }
    FindingsSession again(file, "sphere", {});
    EXPECT_EQ(again.load(), 1u);
    EXPECT_EQ(again.finding(1)->note, "sessile");
    EXPECT_EQ(again.findings().nextNumber(), 2);
    // Deleting takes the key image too, once the file no longer names it.
    EXPECT_TRUE(again.remove(1));
    EXPECT_TRUE(fs::exists(dir / "ct.findings-001.png"));
    again.save();
    EXPECT_FALSE(fs::exists(dir / "ct.findings-001.png"));
    EXPECT_FALSE(again.remove(1));
}

// A key_image edited by hand to name another file of the folder: deleting the finding leaves
// that file alone.
TEST(FindingsSession, DeletingNeverRemovesAFileOfAnotherName) {
    const fs::path dir = test::testDir();
    const fs::path file = dir / "ct.findings.json";
    test::writeFile(dir / "ct.nrrd", "the user's volume");
    Findings f;
    Finding one;
    one.number = 1;
    one.keyImage = "ct.nrrd";
    f.findings.push_back(one);
    writeFindings(f, file);
    FindingsSession s(file, "ct", {});
    ASSERT_EQ(s.load(), 1u);
    EXPECT_TRUE(s.remove(1));
    s.save();
    EXPECT_TRUE(fs::exists(dir / "ct.nrrd"));
    EXPECT_TRUE(s.findings().findings.empty());
}

// A save that cannot happen says why and keeps the finding in memory, unsaved.
TEST(FindingsSession, AFailedSaveKeepsTheFindingUnsaved) {
    const fs::path dir = test::testDir();
    const fs::path blocked = dir / "not-a-folder";
    std::ofstream(blocked) << "a file where the findings' folder should be";
    FindingsSession s(blocked / "f.json", "tube", {});
    s.startMarking();
    s.click({1, 2, 3}, cameraAt({0, 0, 0}, {1, 2, 3}));
    bool ok = true;
    const Volume volume = makeSphere({8, 8, 8}, {4, 4, 4}, 2.0);
    const std::string said = keepFinding(s, 1, Image{}, cameraAt({0, 0, 0}, {1, 2, 3}), volume, ok);
    EXPECT_FALSE(ok);
    EXPECT_NE(said.find("not saved"), std::string::npos) << said;
    EXPECT_NE(said.find("f.json"), std::string::npos) << said;
    EXPECT_TRUE(s.unsaved());
    EXPECT_EQ(s.findings().findings.size(), 1u);
    EXPECT_NE(saveIfUnsaved(s), "");
}

TEST(FindingsSession, ViewOfAFinding) {
    Finding f;
    f.positionMm = {30.0, 20.0, 40.0};
    // Without a view: from the nearest centreline point, looking at it, head up.
    const std::optional<Camera> c = viewOfFinding(f, straightLine(), 60.0);
    ASSERT_TRUE(c);
    EXPECT_NEAR(glm::length(c->eye - glm::dvec3(20.0, 20.0, 40.0)), 0.0, 1e-12);
    EXPECT_EQ(c->lookAt, f.positionMm);
    EXPECT_EQ(c->fovYDeg, 60.0);
    EXPECT_EQ(c->up, glm::dvec3(0.0, 0.0, 1.0));
    EXPECT_FALSE(viewOfFinding(f, {}, 60.0));
    // With one: that camera.
    f.view = poseFromCamera(0.0, cameraAt({1, 2, 3}, {4, 5, 6}));
    const std::optional<Camera> v = viewOfFinding(f, straightLine(), 60.0);
    ASSERT_TRUE(v);
    EXPECT_NEAR(glm::length(v->eye - glm::dvec3(1, 2, 3)), 0.0, 1e-9);
    const glm::dvec3 dir = glm::normalize(v->lookAt - v->eye);
    EXPECT_NEAR(glm::dot(dir, glm::normalize(glm::dvec3(3, 3, 3))), 1.0, 1e-9);
}

// The fly command checks the findings options and file before the window opens.
TEST(FlyFindingsOptions, BadInputStopsBeforeTheWindow) {
    const fs::path dir = test::testDir();
    bool opened = false;
    const FlyRunner runner = [&](const FlyOptions&, std::ostream&, std::ostream&) {
        opened = true;
        return 0;
    };
    const fs::path bad = dir / "bad.findings.json";
    std::ofstream(bad) << R"({"format": "leapscope-findings", "version": 99, "findings": []})";
    test::Result r = test::run({"fly", "--frames", "2", "--findings", bad.string()}, runner);
    EXPECT_EQ(r.code, kExitBadInput);
    EXPECT_NE(r.err.find("bad.findings.json"), std::string::npos) << r.err;
    EXPECT_FALSE(opened);
    r = test::run({"fly", "--mark", "10,20"}, runner);  // not batch mode
    EXPECT_EQ(r.code, kExitBadInput);
    EXPECT_NE(r.err.find("--mark"), std::string::npos) << r.err;
    r = test::run({"fly", "--frames", "2", "--mark", "10,20,30"}, runner);  // not pairs
    EXPECT_EQ(r.code, kExitBadInput);
    r = test::run({"fly", "--frames", "2", "--findings", (dir / "no/such/f.json").string()},
                  runner);
    EXPECT_EQ(r.code, kExitBadInput);
    EXPECT_FALSE(opened);
    // A good one reaches the window with the file and the points.
    FlyOptions got;
    const FlyRunner keep = [&](const FlyOptions& o, std::ostream&, std::ostream&) {
        got = o;
        return 0;
    };
    r = test::run({"fly", "--frames", "2", "--findings", (dir / "new.json").string(), "--mark",
                   "10,20,30,40"},
                  keep);
    EXPECT_EQ(r.code, 0) << r.err;
    EXPECT_EQ(got.findingsFile, (dir / "new.json").string());
    ASSERT_EQ(got.mark.size(), 2u);
    EXPECT_EQ(got.mark[1].first, 30.0);
    EXPECT_FALSE(fs::exists(dir / "new.json"));  // nothing written before a finding
}

}  // namespace
}  // namespace leapscope
