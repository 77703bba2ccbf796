// Findings (app/findings.h): the file's round trip and every rejection, the size categories, the
// distance from the rectum, matching against the truth.
#include "app/findings.h"
#include "app/fly/slice_views.h"
#include "app/key_image.h"
#include "app/scene.h"
#include "navigation/camera_path.h"
#include "renderer/raycaster.h"
#include "renderer/reslice.h"
#include "tests/app_test_util.h"
#include "tests/test_util.h"

#include <glm/geometric.hpp>
#include <gtest/gtest.h>
#include <nlohmann/json.hpp>

#include <filesystem>
#include <fstream>
#include <string>
#include <vector>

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

// ---- Rejections ------------------------------------------------------------------------------

// A valid file's text with `finding` (one object's members) as its only finding.
std::string fileWith(const std::string& finding,
                     const std::string& head = R"("format": "leapscope-findings", "version": 1)") {
    return "{" + head + R"(, "volume": "v", "findings": [{)" + finding + "}]}";
}
const std::string kNumber = R"("number": 2, "position_mm": [1, 2, 3])";
const std::string kMeasured =
    kNumber + R"(, "measure_mm": [[0, 0, 0], [7.4, 0, 0]], "size_mm": 7.4, "category": "small")";
const std::string kView = R"("position": [0, 0, 0], "orientation": [1, 0, 0, 0], "fov_deg": 70)";

// Refused, with a message naming the file and containing `what` (the key path and problem).
void expectRejected(const std::string& text, const std::string& what) {
    const fs::path dir = test::testDir();
    const fs::path file = dir / "bad.findings.json";
    std::ofstream(file) << text;
    try {
        readFindings(file);
        ADD_FAILURE() << "accepted: " << text;
    } catch (const FileError& e) {
        const std::string m = e.what();
        EXPECT_EQ(m.rfind(file.string() + ": ", 0), 0u) << m;
        EXPECT_NE(m.find(what), std::string::npos) << "expected '" << what << "' in: " << m;
    }
    fs::remove_all(dir);
}

TEST(AppFindings, TheValidBasesOfTheRejectionsAreAccepted) {
    // So that each rejection below is refused for its one change, not for something else.
    const fs::path dir = test::testDir();
    for (const std::string& f : {kNumber, kMeasured, kNumber + R"(, "view": {)" + kView + "}"}) {
        std::ofstream(dir / "ok.json") << fileWith(f);
        EXPECT_NO_THROW(readFindings(dir / "ok.json")) << f;
    }
    fs::remove_all(dir);
}

TEST(AppFindings, BadFormatAndVersionAreRefused) {
    expectRejected(fileWith(kNumber, R"("format": "leapscope-path", "version": 1)"),
                   "format: must be \"leapscope-findings\"");
    expectRejected(fileWith(kNumber, R"("format": "leapscope-findings", "version": 2)"),
                   "version: version 2 is not supported");
    expectRejected(fileWith(kNumber, R"("format": "leapscope-findings", "version": 1.5)"),
                   "version: must be an integer");
    expectRejected(fileWith(kNumber, R"("format": "leapscope-findings")"),
                   "missing key \"version\"");
    expectRejected("[1, 2]", "must be an object");
    expectRejected(R"({"format": "leapscope-findings", "version": 1, "findings": {}})",
                   "findings: must be an array");
    expectRejected(R"({"format": "leapscope-findings", "version": 1, "findings": [3]})",
                   "findings[0]: must be an object");
    expectRejected(R"({"format": "leapscope-findings", "version": 1, "volume": 3, "findings": []})",
                   "volume: must be a string");
    expectRejected("{\"format\": ", "not valid JSON");
}

TEST(AppFindings, UnknownAndRepeatedKeysAreRefused) {
    expectRejected(fileWith(kNumber, R"("format": "leapscope-findings", "version": 1, "x": 0)"),
                   "unknown key \"x\"");
    expectRejected(fileWith(kNumber + R"(, "size": 3)"), "findings[0]: unknown key \"size\"");
    expectRejected(fileWith(kNumber + R"(, "note": "a", "note": "b")"),
                   "findings[0]: key \"note\" appears twice");
    expectRejected(fileWith(kNumber + R"(, "view": {)" + kView + R"(, "t": 0})"),
                   "findings[0].view: unknown key \"t\"");
}

TEST(AppFindings, NumbersMustBeUniqueAndInRange) {
    expectRejected(R"({"format": "leapscope-findings", "version": 1, "findings": [{)" + kNumber +
                       "}, {" + kNumber + "}]}",
                   "findings[1].number: 2 is also findings[0]'s number");
    expectRejected(fileWith(R"("number": 0, "position_mm": [1, 2, 3])"),
                   "findings[0].number: must be in [1, 99999]");
    expectRejected(fileWith(R"("number": 100000, "position_mm": [1, 2, 3])"),
                   "findings[0].number: must be in [1, 99999]");
    expectRejected(fileWith(R"("number": 2.5, "position_mm": [1, 2, 3])"),
                   "findings[0].number: must be an integer");
    expectRejected(fileWith(R"("position_mm": [1, 2, 3])"), "findings[0]: missing key \"number\"");
}

TEST(AppFindings, SizeAndCategoryMustComeWithTheMeasurementAndAgree) {
    expectRejected(fileWith(kNumber + R"(, "size_mm": 7.4)"),
                   "findings[0].size_mm: is given without measure_mm");
    expectRejected(fileWith(kNumber + R"(, "category": "small")"),
                   "findings[0].category: is given without measure_mm");
    expectRejected(fileWith(kNumber + R"(, "measure_mm": [[0, 0, 0], [7.4, 0, 0]])"),
                   "findings[0]: measure_mm needs \"size_mm\"");
    expectRejected(
        fileWith(kNumber + R"(, "measure_mm": [[0, 0, 0], [7.4, 0, 0]], "size_mm": 7.4)"),
        "findings[0]: measure_mm needs \"category\"");
    expectRejected(fileWith(kNumber + R"(, "measure_mm": [[0, 0, 0], [7.4, 0, 0]], )" +
                            R"("size_mm": 7.46, "category": "small")"),
                   "findings[0].size_mm: is 7.46 mm, but the ends of measure_mm are 7.40 mm apart");
    expectRejected(fileWith(kNumber + R"(, "measure_mm": [[0, 0, 0], [7.4, 0, 0]], )" +
                            R"("size_mm": 7.4, "category": "large")"),
                   "findings[0].category: must be \"small\"");
    expectRejected(fileWith(kNumber + R"(, "measure_mm": [[0, 0, 0], [7.4, 0, 0]], )" +
                            R"("size_mm": 7.4, "category": "medium")"),
                   "findings[0].category: must be \"small\"");
    expectRejected(fileWith(kNumber + R"(, "measure_mm": [[0, 0, 0]], "size_mm": 0, )" +
                            R"("category": "diminutive")"),
                   "findings[0].measure_mm: must be two points");
}

TEST(AppFindings, AViewMustHaveAUnitOrientationAndAFieldOfView) {
    expectRejected(fileWith(kNumber + R"(, "view": {"position": [0, 0, 0], )" +
                            R"("orientation": [2, 0, 0, 0], "fov_deg": 70})"),
                   "findings[0].view.orientation: must be a unit quaternion (its norm is 2");
    expectRejected(fileWith(kNumber + R"(, "view": {"position": [0, 0, 0], )" +
                            R"("orientation": [1, 0, 0, 0], "fov_deg": 180})"),
                   "findings[0].view.fov_deg: must be in (0, 180)");
    expectRejected(fileWith(kNumber + R"(, "view": {"position": [0, 0, 0], "fov_deg": 70})"),
                   "findings[0].view: missing key \"orientation\"");
}

TEST(AppFindings, AKeyImageMustBeAPlainFileName) {
    expectRejected(fileWith(kNumber + R"(, "key_image": "../secret.png")"),
                   "findings[0].key_image: must be a file name in the findings file's folder");
    expectRejected(fileWith(kNumber + R"(, "key_image": "/tmp/a.png")"),
                   "findings[0].key_image: must be a file name");
    expectRejected(fileWith(kNumber + R"(, "key_image": "sub\\a.png")"),
                   "findings[0].key_image: must be a file name");
    expectRejected(fileWith(kNumber + R"(, "key_image": "..")"),
                   "findings[0].key_image: must not contain \"..\"");
    expectRejected(fileWith(kNumber + R"(, "key_image": "")"),
                   "findings[0].key_image: must name a file");
    expectRejected(fileWith(kNumber + R"(, "key_image": 3)"),
                   "findings[0].key_image: must be a string");
}

TEST(AppFindings, NonFiniteAndHugeNumbersAreRefused) {
    expectRejected(fileWith(R"("number": 2, "position_mm": [1, 2, 1e400])"), "not valid JSON");
    expectRejected(fileWith(R"("number": 2, "position_mm": [1, 2, 1e12])"),
                   "findings[0].position_mm[2]: must be in");
    expectRejected(fileWith(R"("number": 2, "position_mm": [1, 2])"),
                   "findings[0].position_mm: must be an array of 3 numbers");
    expectRejected(fileWith(kNumber + R"(, "measure_mm": [[0, 0, 0], [7.4, 0, -2e9]], )" +
                            R"("size_mm": 7.4, "category": "small")"),
                   "findings[0].measure_mm[1][2]: must be in");
    expectRejected(fileWith(kNumber + R"(, "centerline_mm": -1)"),
                   "findings[0].centerline_mm: must be in");
    expectRejected(fileWith(kNumber + R"(, "centerline_mm": "412")"),
                   "findings[0].centerline_mm: must be a number");
    expectRejected(fileWith(kNumber + R"(, "view": {"position": [0, 0, 1e10], )" +
                            R"("orientation": [1, 0, 0, 0], "fov_deg": 70})"),
                   "findings[0].view.position: must be numbers within +-1e9 mm");
}

TEST(AppFindings, WritingRefusesWhatReadingWouldAndLeavesTheOldFile) {
    const fs::path dir = test::testDir();
    const fs::path file = dir / "f.json";
    Findings ok;
    ok.findings.push_back(fullFinding(1));
    writeFindings(ok, file);
    const auto refused = [&](Findings bad, const std::string& what) {
        try {
            writeFindings(bad, file);
            ADD_FAILURE() << "written: " << what;
        } catch (const FileError& e) {
            EXPECT_NE(std::string(e.what()).find(what), std::string::npos) << e.what();
        }
        EXPECT_EQ(readFindings(file).findings.size(), 1u) << "the old file stays";
    };
    Findings twice = ok;
    twice.findings.push_back(fullFinding(1));
    refused(twice, "findings[1].number: cannot write: 1 is also findings[0]'s number");
    Findings bad = ok;
    bad.findings[0].keyImage = "../x.png";
    refused(bad, "findings[0].key_image: cannot write");
    bad = ok;
    bad.findings[0].positionMm.x = std::nan("");
    refused(bad, "findings[0].position_mm: cannot write");
    bad = ok;
    bad.findings[0].view->fovDeg = 0.0;
    refused(bad, "findings[0].view.fov_deg: cannot write");
    bad = ok;
    bad.findings[0].number = 0;
    refused(bad, "findings[0].number: cannot write");
    fs::remove_all(dir);
}

// ---- Names, categories, distances ---------------------------------------------------------

TEST(AppFindings, SizeCategoriesFollowTheRoundedSize) {
    EXPECT_EQ(sizeCategory(std::nullopt), SizeCategory::Unmeasured);
    EXPECT_EQ(sizeCategory(0.0), SizeCategory::Diminutive);
    EXPECT_EQ(sizeCategory(5.94), SizeCategory::Diminutive);  // shown as 5.9
    EXPECT_EQ(sizeCategory(5.96), SizeCategory::Small);       // shown as 6.0
    EXPECT_EQ(sizeCategory(9.94), SizeCategory::Small);
    EXPECT_EQ(sizeCategory(9.96), SizeCategory::Large);
    EXPECT_EQ(sizeCategory(10.0), SizeCategory::Large);
    EXPECT_EQ(sizeCategory(35.0), SizeCategory::Large);
    EXPECT_STREQ(sizeCategoryName(SizeCategory::Small), "small");
    EXPECT_STREQ(sizeCategoryText(SizeCategory::Large), "10 mm or more");
    EXPECT_STREQ(sizeCategoryText(SizeCategory::Unmeasured), "not measured");
}

TEST(AppFindings, DefaultFileAndKeyImageNames) {
    EXPECT_EQ(defaultFindingsFile(""), fs::path("leapscope-colon.findings.json"));
    EXPECT_EQ(defaultFindingsFile("data/ct.nrrd"), fs::path("data/ct.findings.json"));
    EXPECT_EQ(defaultFindingsFile("ct.nii.gz"), fs::path("ct.findings.json"));
    EXPECT_EQ(defaultFindingsFile("scenes/colon.json"), fs::path("scenes/colon.findings.json"));
    const fs::path dir = test::testDir();
    fs::create_directories(dir / "ct.v2");
    EXPECT_EQ(defaultFindingsFile(dir / "ct.v2"), dir / "ct.v2.findings.json") << "a DICOM folder";
    EXPECT_EQ(defaultFindingsFile((dir / "ct.v2").string() + "/"), dir / "ct.v2.findings.json");
    fs::remove_all(dir);
    EXPECT_EQ(keyImageName("out/colon.findings.json", 1), "colon.findings-001.png");
    EXPECT_EQ(keyImageName("colon.findings.json", 12345), "colon.findings-12345.png");
}

TEST(AppFindings, DistanceFromTheRectumFollowsTheLineFromItsLowerEnd) {
    // An L: down from (0, 0, 100) to (0, 0, 0), then along x to (50, 0, 0); the lower end is
    // (50, 0, 0) (z 0 at both the corner and it: ties go to the last point, as the synthetic
    // colon's). Lengths: 100 then 50.
    std::vector<glm::dvec3> line = {{0, 0, 100}, {0, 0, 40}, {0, 0, 0}, {50, 0, 0}};
    // Beside the middle of the last segment: 25 mm from the end.
    EXPECT_NEAR(*distanceFromRectumMm(line, {25, 7, 0}), 25.0, 1e-12);
    // Beside the first segment, 70 mm above the corner: 50 + 70.
    EXPECT_NEAR(*distanceFromRectumMm(line, {-3, 4, 70}), 120.0, 1e-12);
    // Beyond the top end: the end itself, 150.
    EXPECT_NEAR(*distanceFromRectumMm(line, {0, 0, 130}), 150.0, 1e-12);
    // The other orientation: the lower end first.
    std::vector<glm::dvec3> up = {{0, 0, -10}, {0, 0, 0}, {0, 30, 0}};  // 10 then 30
    EXPECT_NEAR(*distanceFromRectumMm(up, {0, 15, 2}), 25.0, 1e-12);
    EXPECT_NEAR(*distanceFromRectumMm(up, {1, 0, -4}), 6.0, 1e-12);
    EXPECT_FALSE(distanceFromRectumMm({{0, 0, 0}}, {0, 0, 0}));
    EXPECT_FALSE(distanceFromRectumMm({}, {0, 0, 0}));
}

// ---- Matching against the truth -----------------------------------------------------------

Finding at(int number, const glm::dvec3& p) {
    Finding f;
    f.number = number;
    f.positionMm = p;
    return f;
}

TEST(AppFindings, MatchingFindsMissesAndFalseMarks) {
    ColonTruth truth;
    truth.polyps = {{{0, 0, 0}, 8.0},     // reach 10
                    {{12, 0, 0}, 2.0},    // reach 4, beside the first
                    {{0, 50, 0}, 5.0},    // reach 7
                    {{100, 0, 0}, 3.0}};  // nothing near: missed
    Findings f;
    f.findings = {
        at(1, {0, -9.9, 0}),   // within the first's reach
        at(2, {0, 50, 6.9}),   // within the third's
        at(3, {0, -10.1, 0}),  // just outside the first's, near nothing else: a false mark
        // Within reach of both the first (8.5 from its centre, 0.5 from its surface) and the
        // second (3.5 from its centre, 1.5 from its surface): on the first's wall, so the first.
        at(4, {8.5, 0, 0}),
        at(5, {13, 0, 3.5}),  // 3.64 from the second's centre, 13.5 from the first's
        at(6, {-60, 0, 0}),   // far from everything: a false mark
    };
    const FindingsCheck c = checkFindings(f, truth);
    ASSERT_EQ(c.polyps.size(), 4u);
    EXPECT_EQ(c.polyps[0].findings, (std::vector<int>{1, 4}));
    EXPECT_EQ(c.polyps[1].findings, (std::vector<int>{5}));
    EXPECT_EQ(c.polyps[2].findings, (std::vector<int>{2}));
    EXPECT_TRUE(c.polyps[3].findings.empty());
    EXPECT_EQ(c.polyps[3].polyp.radiusMm, 3.0) << "in the truth's order";
    EXPECT_EQ(c.falseMarks, (std::vector<int>{3, 6}));
    EXPECT_EQ(c.found(), 3);
    EXPECT_EQ(c.missed(), 1);
}

// ---- A measurement on a sphere -------------------------------------------------------------

// Opaque from the value 0.5 on, which is where makeSphere's one-voxel blend crosses the sphere's
// radius: the first-hit surface is the sphere's.
TransferFunction isoHalf() {
    return TransferFunction({{0.0, glm::vec4(0.0f)},
                             {0.5, glm::vec4(1.0f, 1.0f, 1.0f, 0.0f)},
                             {0.51, glm::vec4(1.0f)}});
}

RenderSettings exactSettings() {
    RenderSettings rs;
    rs.stepMm = 0.02;
    rs.leap = LeapMode::None;
    rs.shading = false;
    return rs;
}

struct SphereCase {
    glm::i64vec3 dims;
    glm::dvec3 center;  // voxels = mm (spacing 1)
    double radius;
    SizeCategory category;
};

// The measurement a reader takes with two clicks (the window's surfacePointAt on the frame's
// depth) across the widest extent of a sphere, seen orthographically: the leftmost and the
// rightmost pixel with a hit on the middle row.
class AppFindingsSphere : public ::testing::TestWithParam<SphereCase> {};

TEST_P(AppFindingsSphere, AMeasurementAcrossASphereIsItsDiameterWithinOneVoxel) {
    const SphereCase sc = GetParam();
    const Volume v = makeSphere(sc.dims, sc.center, sc.radius);
    Camera c;
    c.projection = Projection::Orthographic;
    c.eye = sc.center - glm::dvec3(0.0, 0.0, 40.0);
    c.lookAt = sc.center;
    c.up = {0.0, -1.0, 0.0};
    c.orthoHeightMm = 2.0 * sc.radius + 4.0;
    const int size = 256;  // pixels of under 0.1 mm
    Image image;
    DepthImage depth;
    render(v, isoHalf(), c, size, size, exactSettings(), image, &depth);
    const int row = size / 2;
    int left = -1, right = -1;
    for (int x = 0; x < size; ++x) {
        if (!std::isfinite(depth.at(x, row))) continue;
        if (left < 0) left = x;
        right = x;
    }
    ASSERT_GE(left, 0) << "the sphere is in view";
    const std::optional<glm::dvec3> a = surfacePointAt(c, depth, {left, row});
    const std::optional<glm::dvec3> b = surfacePointAt(c, depth, {right, row});
    ASSERT_TRUE(a && b);
    Finding f;
    f.measureMm = std::make_pair(*a, *b);
    // One voxel (1 mm): each click falls up to a pixel (under 0.1 mm) inside the silhouette and
    // the middle row passes half a pixel off the centre; the 0.5 iso-surface of the trilinearly
    // interpolated blend lies within about 0.1 voxel of the sphere; the first hit is the first
    // sample past it, 0.02 mm steps along rays that graze the sphere there, so it moves the
    // point in depth rather than across. Well under a voxel together, which is the promise.
    EXPECT_NEAR(*f.sizeMm(), 2.0 * sc.radius, 1.0) << "radius " << sc.radius;
    EXPECT_EQ(f.category(), sc.category) << *f.sizeMm();
}

INSTANTIATE_TEST_SUITE_P(
    Radii, AppFindingsSphere,
    ::testing::Values(SphereCase{{18, 18, 18}, {8.3, 8.6, 7.9}, 4.2, SizeCategory::Small},
                      SphereCase{{26, 26, 26}, {12.6, 11.3, 12.2}, 7.3, SizeCategory::Large}));

// ---- The key image --------------------------------------------------------------------------

struct KeyImageScene {
    Volume volume = makeSphere({24, 24, 24}, {12.0, 12.0, 12.0}, 6.0);
    Camera camera;
    Image view;
    KeyImageScene() {
        camera.eye = {12.0, 12.0, -30.0};
        camera.lookAt = {12.0, 12.0, 12.0};
        camera.fovYDeg = 30.0;
        render(volume, isoHalf(), camera, 96, 64, exactSettings(), view);
    }
};

bool isMeasureColour(const glm::vec4& p) { return p == kMeasureColour; }

TEST(AppFindingsKeyImage, HasTheViewTheSliceAndTheCaptionAndTheMeasurementInYellow) {
    const KeyImageScene s;
    Finding f;
    f.number = 2;
    f.positionMm = {12.0, 12.0, 6.0};
    f.measureMm = std::make_pair(glm::dvec3(8.0, 9.0, 7.0), glm::dvec3(16.0, 15.0, 7.5));
    f.centerlineMm = 412.0;
    const Image k = keyImage(s.view, s.camera, f, s.volume);
    ASSERT_EQ(k.width, 96 + 64);
    ASSERT_EQ(k.height, 64 + kKeyImageCaptionHeight);
    for (const glm::vec4& p : k.pixels) ASSERT_EQ(p.a, 1.0f) << "opaque";

    const CameraFrame frame(s.camera, 96, 64);
    const glm::dvec2 a = *frame.imagePosition(f.measureMm->first);
    const glm::dvec2 b = *frame.imagePosition(f.measureMm->second);
    ASSERT_GT(glm::length(b - a), 20.0) << "long enough to test its middle";
    for (double u = 0.1; u <= 0.9; u += 0.05) {
        const glm::dvec2 p = a + u * (b - a);
        EXPECT_TRUE(isMeasureColour(k.at(int(p.x), int(p.y)))) << "3-D view, u " << u;
    }
    // Away from the line the view is the render's own.
    EXPECT_EQ(k.at(2, 2), glm::vec4(glm::vec3(s.view.at(2, 2)), 1.0f));

    const SlicePlane plane =
        standardPlane(SliceOrientation::Axial, f.positionMm, kKeyImageSliceMm / 64);
    const glm::dvec2 sa = sliceImagePosition(plane, 64, 64, f.measureMm->first);
    const glm::dvec2 sb = sliceImagePosition(plane, 64, 64, f.measureMm->second);
    for (double u = 0.1; u <= 0.9; u += 0.1) {
        const glm::dvec2 p = sa + u * (sb - sa);
        EXPECT_TRUE(isMeasureColour(k.at(96 + int(p.x), int(p.y)))) << "slice, u " << u;
    }
    EXPECT_EQ(keyImageCaption(f), "Finding 2: 10.0 mm (10 mm or more), 412 mm from the rectum")
        << "|(8, 6, 0.5)| = 10.01";
}

TEST(AppFindingsKeyImage, AnUnmeasuredFindingGetsARing) {
    const KeyImageScene s;
    Finding f;
    f.number = 7;
    f.positionMm = {12.0, 12.0, 6.0};
    const Image k = keyImage(s.view, s.camera, f, s.volume);
    const glm::dvec2 c = *CameraFrame(s.camera, 96, 64).imagePosition(f.positionMm);
    EXPECT_TRUE(isMeasureColour(k.at(int(c.x + 8.0), int(c.y)))) << "on the ring";
    EXPECT_TRUE(isMeasureColour(k.at(int(c.x), int(c.y - 8.0)))) << "on the ring";
    EXPECT_FALSE(isMeasureColour(k.at(int(c.x), int(c.y)))) << "the centre stays visible";
    EXPECT_EQ(keyImageCaption(f), "Finding 7: not measured");
}

// ---- leapscope findings ---------------------------------------------------------------------

std::string readText(const fs::path& p) {
    std::ifstream in(p);
    return std::string(std::istreambuf_iterator<char>(in), {});
}

TEST(AppFindingsCommand, ListsEachFinding) {
    const fs::path dir = test::testDir();
    Findings all;
    all.volume = "colon (synthetic, seed 1)";
    all.findings.push_back(fullFinding(3));
    all.findings.push_back(at(5, {1, 2, 3}));
    const fs::path file = dir / "colon.findings.json";
    writeFindings(all, file);
    const test::Result r = test::run({"findings", file.string()});
    ASSERT_EQ(r.code, 0) << r.err;
    EXPECT_NE(r.out.find("2 findings in colon (synthetic, seed 1)"), std::string::npos) << r.out;
    EXPECT_NE(r.out.find("3: at (101.2, -3.5, 0.0) mm, 412 mm from the rectum, 7.4 mm (6 to 9 "
                         "mm), note \"sessile, fold 12 \\\"quoted\\\", naïve\\n\", key image "
                         "colon.findings-001.png (missing)"),
              std::string::npos)
        << r.out;
    EXPECT_NE(r.out.find("5: at (1.0, 2.0, 3.0) mm, not measured\n"), std::string::npos) << r.out;
    std::ofstream(dir / "colon.findings-001.png") << "png";
    const test::Result present = test::run({"findings", file.string()});
    EXPECT_NE(present.out.find("colon.findings-001.png\n"), std::string::npos) << present.out;
    fs::remove_all(dir);
}

TEST(AppFindingsCommand, HelpExplainsEachOption) {
    const test::Result r = test::run({"findings", "--help"});
    EXPECT_EQ(r.code, 0);
    for (const char* option : {"--check", "--scene", "--json", "radius plus 2 mm"}) {
        EXPECT_NE(r.out.find(option), std::string::npos) << option << " in " << r.out;
    }
}

TEST(AppFindingsCommand, ABadFileIsRefusedByNameAndNothingIsWritten) {
    const fs::path dir = test::testDir();
    const fs::path bad = dir / "bad.findings.json", out = dir / "check.json";
    std::ofstream(bad) << fileWith(R"("number": 0, "position_mm": [1, 2, 3])");
    std::ofstream(out) << "keep";
    const test::Result r = test::run({"findings", "--check", bad.string(), "--json", out.string()});
    EXPECT_EQ(r.code, 2);
    EXPECT_NE(r.err.find(bad.string() + ": findings[0].number: must be in [1, 99999]"),
              std::string::npos)
        << r.err;
    EXPECT_EQ(readText(out), "keep");
    const test::Result missing = test::run({"findings", (dir / "none.json").string()});
    EXPECT_EQ(missing.code, 2);
    EXPECT_NE(missing.err.find("none.json: cannot read"), std::string::npos) << missing.err;
    const test::Result json = test::run({"findings", bad.string(), "--json", out.string()});
    EXPECT_EQ(json.code, 2) << "--json needs --check";
    fs::remove_all(dir);
}

// --json naming the findings file itself (by another spelling of its path) would replace it.
TEST(AppFindingsCommand, CheckNeverWritesOverItsInput) {
    const fs::path dir = test::testDir();
    const fs::path file = dir / "f.findings.json";
    writeFindings(Findings{}, file);
    const std::string before = readText(file);
    const test::Result r = test::run(
        {"findings", "--check", file.string(), "--json", (dir / "." / "f.findings.json").string()});
    EXPECT_EQ(r.code, 2);
    EXPECT_NE(r.err.find("would be overwritten"), std::string::npos) << r.err;
    EXPECT_EQ(readText(file), before);
    fs::remove_all(dir);
}

// A 128 x 128 x 96 colon at 2.8 mm, as in app_coverage_test.cpp: generated in seconds.
fs::path smallColonScene(const fs::path& dir) {
    const fs::path scene = dir / "colon.json";
    std::ofstream(scene) << R"({"volume": {"generator": "colon", "seed": 1, "dims": [128, 128, 96],
        "spacing": [2.8, 2.8, 2.8]}, "transfer_function": {"preset": "colon"},
        "camera": {"eye": [180, 180, 130], "look_at": [181, 180, 130], "up": [0, 0, 1]}})";
    return scene;
}

TEST(AppFindingsCommand, CheckReportsFoundMissedAndFalseMarks) {
    const fs::path dir = test::testDir();
    const fs::path scene = smallColonScene(dir);
    const std::vector<ColonTruth::Polyp> polyps = loadScene(scene).truth->polyps;
    ASSERT_GE(polyps.size(), 2u);
    Findings all;
    Finding on = at(1, polyps[0].centerMm + glm::dvec3(0.0, 0.0, polyps[0].radiusMm));
    on.measureMm = std::make_pair(on.positionMm, on.positionMm + glm::dvec3(7.4, 0.0, 0.0));
    all.findings = {on, at(2, {-500.0, 0.0, 0.0})};
    const fs::path file = dir / "f.json", json = dir / "check.json";
    writeFindings(all, file);
    const test::Result r = test::run(
        {"findings", "--check", file.string(), "--scene", scene.string(), "--json", json.string()});
    ASSERT_EQ(r.code, 0) << r.err;
    const std::string n = std::to_string(polyps.size());
    EXPECT_NE(r.out.find("found 1 of " + n + " polyps:\n  polyp 1 at"), std::string::npos) << r.out;
    EXPECT_NE(r.out.find("across: finding 1, 7.4 mm (6 to 9 mm)"), std::string::npos) << r.out;
    const std::string missed = std::to_string(polyps.size() - 1);
    EXPECT_NE(r.out.find("missed " + missed + (polyps.size() == 2 ? " polyp" : " polyps") +
                         ":\n  polyp 2"),
              std::string::npos)
        << r.out;
    EXPECT_NE(r.out.find("1 false mark:\n  finding 2 at (-500.0, 0.0, 0.0) mm, not measured"),
              std::string::npos)
        << r.out;
    EXPECT_NE(
        r.out.find("summary: 1 of " + n + " polyps found, " + missed + " missed, 1 false mark\n"),
        std::string::npos)
        << r.out;
    const nlohmann::json j = nlohmann::json::parse(readText(json));
    EXPECT_EQ(j["summary"]["found"], 1);
    EXPECT_EQ(j["summary"]["false_marks"], 1);
    EXPECT_EQ(j["polyps"][0]["findings"][0]["number"], 1);
    EXPECT_NEAR(j["polyps"][0]["diameter_mm"].get<double>(), 2.0 * polyps[0].radiusMm, 1e-12);
    EXPECT_EQ(j["false_marks"][0]["number"], 2);
    fs::remove_all(dir);
}

TEST(AppFindingsCommand, CheckRefusesASceneWithoutTruth) {
    const fs::path dir = test::testDir();
    const fs::path scene = dir / "sphere.json", file = dir / "f.json";
    std::ofstream(scene) << R"({"volume": {"generator": "sphere", "dims": [8, 8, 8]},
        "transfer_function": {"preset": "colon"},
        "camera": {"eye": [4, 4, -20], "look_at": [4, 4, 4], "up": [0, 1, 0]}})";
    writeFindings(Findings{}, file);
    const test::Result r =
        test::run({"findings", "--check", file.string(), "--scene", scene.string()});
    EXPECT_EQ(r.code, 2);
    EXPECT_NE(r.err.find(scene.string() + " has no ground truth"), std::string::npos) << r.err;
    fs::remove_all(dir);
}

}  // namespace
}  // namespace leapscope
