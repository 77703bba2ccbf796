// `leapscope info`, `leapscope series` and every command's --series / the scene's volume.series,
// as a user runs them: in-process, through the executable's command line.
#include "app/command_line.h"
#include "app/commands.h"
#include "app/fly/fly_command.h"
#include "app/volume_info.h"
#include "datasets/dicom.h"
#include "datasets/volume_io.h"
#include "tests/app_test_util.h"
#include "tests/test_util.h"

#include <glm/ext/matrix_transform.hpp>
#include <glm/mat4x4.hpp>
#include <gtest/gtest.h>
#include <nlohmann/json.hpp>

#include <cmath>
#include <cstring>
#include <filesystem>
#include <limits>
#include <sstream>

namespace leapscope {
namespace {

namespace fs = std::filesystem;
// Parsed with the keys in the order written, to check that order too.
using json = nlohmann::ordered_json;

using test::Result;
using test::run;

bool contains(const std::string& text, const std::string& part) {
    return text.find(part) != std::string::npos;
}

// 100 u8 voxels holding 0..99 once each, out of order, on a 5 x 4 x 5 grid.
Volume hundredValues() {
    Volume v(VoxelType::U8, {5, 4, 5}, {0.5, 0.75, 1.25}, {-10.0, 20.5, 3.0});
    for (int i = 0; i < 100; ++i) v.data<uint8_t>()[i] = uint8_t((i * 37) % 100);
    return v;
}

void expectVec3(const json& j, const glm::dvec3& v, const char* what) {
    ASSERT_EQ(j.size(), 3u) << what;
    for (int a = 0; a < 3; ++a) EXPECT_EQ(j[a].get<double>(), v[a]) << what << "[" << a << "]";
}

// Row-major: element [r * 3 + c] is m[c][r] (column c: the world direction of index axis c).
void expectRowMajor(const json& j, const glm::dmat3& m, const char* what) {
    ASSERT_EQ(j.size(), 9u) << what;
    for (int r = 0; r < 3; ++r) {
        for (int c = 0; c < 3; ++c) {
            EXPECT_EQ(j[r * 3 + c].get<double>(), m[c][r]) << what << " row " << r << " col " << c;
        }
    }
}

TEST(AppInfo, JsonOfAnNrrdHasEveryField) {
    const fs::path dir = test::testDir(), file = dir / "v.nrrd";
    saveVolume(hundredValues(), file);
    const Result r = run({"info", file.string(), "--json"});
    ASSERT_EQ(r.code, kExitOk) << r.err;
    const json j = json::parse(r.out);
    std::vector<std::string> keys;
    for (const auto& [k, value] : j.items()) keys.push_back(k);
    EXPECT_EQ(keys,
              (std::vector<std::string>{"format", "series_uid", "dims", "type", "spacing", "origin",
                                        "direction", "range", "percentiles", "bytes", "notes"}));
    EXPECT_EQ(j["format"], "NRRD");
    EXPECT_TRUE(j["series_uid"].is_null());
    EXPECT_EQ(j["dims"], json({5, 4, 5}));
    EXPECT_EQ(j["type"], "u8");
    expectVec3(j["spacing"], {0.5, 0.75, 1.25}, "spacing");
    expectVec3(j["origin"], {-10.0, 20.5, 3.0}, "origin");
    expectRowMajor(j["direction"], glm::dmat3(1.0), "direction");
    EXPECT_EQ(j["range"], json({{"min", 0.0}, {"max", 99.0}}));
    // Nearest rank of 100 values 0..99: the p-th smallest, p - 1.
    EXPECT_EQ(j["percentiles"],
              json({{"p1", 0.0}, {"p5", 4.0}, {"p50", 49.0}, {"p95", 94.0}, {"p99", 98.0}}));
    EXPECT_EQ(j["bytes"], 100);
    EXPECT_EQ(j["notes"], json::array());
    EXPECT_TRUE(contains(r.err, "loading " + file.string())) << r.err;
}

// NaN voxels are sanitized to -1e18 on loading: they count among the lowest values, and the
// loader's note says so.
TEST(AppInfo, MetaImageWithNanVoxelsReportsTheSanitizingNote) {
    const fs::path dir = test::testDir(), file = dir / "f.mha";
    Volume v(VoxelType::F32, {10, 5, 4});
    float* x = v.data<float>();
    for (int i = 0; i < 200; ++i) x[i] = float(i) * 0.25f - 10.0f;
    x[0] = x[1] = std::numeric_limits<float>::quiet_NaN();
    saveVolume(v, file);
    const Result r = run({"info", "--json", file.string()});
    ASSERT_EQ(r.code, kExitOk) << r.err;
    const json j = json::parse(r.out);
    EXPECT_EQ(j["format"], "MetaImage");
    EXPECT_EQ(j["type"], "f32");
    EXPECT_EQ(j["bytes"], 800);
    const double lowest = -double(kMaxVoxelMagnitude);
    EXPECT_EQ(j["range"]["min"].get<double>(), lowest);
    EXPECT_EQ(j["range"]["max"].get<double>(), 39.75);
    // Sorted: two -1e18, then voxel k at position k for k >= 2, value k / 4 - 10.
    EXPECT_EQ(j["percentiles"]["p1"].get<double>(), lowest);  // position 1
    EXPECT_EQ(j["percentiles"]["p5"].get<double>(), -7.75);   // position 9
    EXPECT_EQ(j["percentiles"]["p50"].get<double>(), 14.75);  // position 99
    EXPECT_EQ(j["percentiles"]["p95"].get<double>(), 37.25);  // position 189
    EXPECT_EQ(j["percentiles"]["p99"].get<double>(), 39.25);  // position 197
    ASSERT_EQ(j["notes"].size(), 1u) << j["notes"];
    EXPECT_TRUE(contains(j["notes"][0].get<std::string>(), "2 f32 voxels were not finite"))
        << j["notes"][0];
    // The text report carries the note too.
    const Result text = run({"info", file.string()});
    EXPECT_TRUE(contains(text.out, "note         2 f32 voxels were not finite")) << text.out;
}

TEST(AppInfo, TextReportHasTheKeyLinesWithUnits) {
    const fs::path dir = test::testDir(), file = dir / "v.nhdr";
    saveVolume(hundredValues(), file);
    const Result r = run({"info", file.string()});
    ASSERT_EQ(r.code, kExitOk) << r.err;
    for (const std::string& expect : {
             "input        " + file.string() + "\n",
             std::string("format       NRRD\n"),
             std::string("dims         5 x 4 x 5 voxels (100)\n"),
             std::string("voxel type   u8\n"),
             std::string("spacing      0.5 x 0.75 x 1.25 mm\n"),
             std::string("origin       (-10, 20.5, 3) mm"),
             std::string("direction      1.000000  0.000000  0.000000   axis-aligned\n"
                         "               0.000000  1.000000  0.000000\n"
                         "               0.000000  0.000000  1.000000\n"),
             std::string("range        0 to 99\n"),
             std::string("percentiles  p1 0, p5 4, p50 49, p95 94, p99 98\n"),
             std::string("memory       100 bytes\n"),
         }) {
        EXPECT_TRUE(contains(r.out, expect)) << expect << "\nin:\n" << r.out;
    }
    EXPECT_FALSE(contains(r.out, "series")) << "not DICOM: no series line";
}

// A rotation about z: not symmetric, so a transposed (column-major) matrix would show.
glm::dmat3 rotationAboutZ(double degrees) {
    return glm::dmat3(glm::rotate(glm::dmat4(1.0), glm::radians(degrees), glm::dvec3(0, 0, 1)));
}

TEST(AppInfo, RotatedDirectionIsWrittenRowMajor) {
    Volume v(VoxelType::I16, {3, 2, 2}, {0.7, 0.7, 2.0}, {1.0, 2.0, 3.0}, rotationAboutZ(30.0));
    for (int i = 0; i < 12; ++i) v.data<int16_t>()[i] = int16_t(i * 100 - 1024);
    const LoadedVolume loaded{v, "NRRD", "", {}};
    const json j = json::parse(infoJson(loaded, voxelStatistics(v)));
    expectRowMajor(j["direction"], v.direction(), "direction");
    EXPECT_LT(j["direction"][1].get<double>(), 0.0) << "row 0, column 1: -sin 30";
    EXPECT_EQ(j["range"], json({{"min", -1024.0}, {"max", 76.0}}));
    EXPECT_EQ(j["percentiles"]["p50"].get<double>(), -524.0);  // 6th of 12: rank ceil(6)
    const std::string text = infoText("r.nrrd", loaded, voxelStatistics(v));
    EXPECT_TRUE(contains(text,
                         "direction      0.866025 -0.500000  0.000000   columns: the i, j, k "
                         "axes in the world (LPS)\n"
                         "               0.500000  0.866025  0.000000\n"))
        << text;
}

// The same through a rotated NRRD file.
TEST(AppInfo, RotatedNrrdFileGivesItsDirection) {
    const fs::path dir = test::testDir(), file = dir / "r.nrrd";
    const Volume v(VoxelType::I16, {3, 2, 2}, {0.7, 0.7, 2.0}, {1.0, 2.0, 3.0},
                   rotationAboutZ(30.0));
    saveVolume(v, file);
    const Result r = run({"info", file.string(), "--json"});
    ASSERT_EQ(r.code, kExitOk) << r.err;
    const json j = json::parse(r.out);
    for (int k = 0; k < 9; ++k) {
        EXPECT_NEAR(j["direction"][k].get<double>(), v.direction()[k % 3][k / 3], 1e-12) << k;
    }
}

TEST(AppInfo, StatisticsAreExactForEveryVoxelType) {
    // i16 values -50..49 in reverse: p50 is the 50th smallest, -1.
    Volume s(VoxelType::I16, {10, 10, 1});
    for (int i = 0; i < 100; ++i) s.data<int16_t>()[i] = int16_t(49 - i);
    VoxelStatistics st = voxelStatistics(s);
    EXPECT_EQ(st.min, -50.0);
    EXPECT_EQ(st.max, 49.0);
    EXPECT_EQ(st.percentiles, (std::array<double, 5>{-50, -46, -1, 44, 48}));
    // u16 across the whole range.
    Volume u(VoxelType::U16, {4, 1, 1});
    const uint16_t uv[] = {65535, 0, 300, 301};
    std::memcpy(u.data<uint16_t>(), uv, sizeof uv);
    st = voxelStatistics(u);
    EXPECT_EQ(st.min, 0.0);
    EXPECT_EQ(st.max, 65535.0);
    EXPECT_EQ(st.percentiles[2], 300.0);  // rank ceil(2): the 2nd smallest
    // f32 across signs and magnitudes, the order of the keys being the order of the values.
    Volume f(VoxelType::F32, {6, 1, 1});
    const float fv[] = {-0.5f, 3e10f, -2e-20f, 1e-30f, -7e8f, 0.0f};
    std::memcpy(f.data<float>(), fv, sizeof fv);
    st = voxelStatistics(f);
    EXPECT_EQ(st.min, double(-7e8f));
    EXPECT_EQ(st.max, double(3e10f));
    EXPECT_EQ(st.percentiles[2], double(-2e-20f));  // rank 3 of -7e8, -0.5, -2e-20, 0, 1e-30, 3e10
    EXPECT_EQ(st.percentiles[3], double(3e10f));    // rank ceil(5.7) = 6
}

TEST(AppInfo, OutWritesTheReportToAFile) {
    const fs::path dir = test::testDir(), file = dir / "v.nrrd", out = dir / "info.json";
    saveVolume(hundredValues(), file);
    const Result r = run({"info", file.string(), "--json", "--out", out.string()});
    ASSERT_EQ(r.code, kExitOk) << r.err;
    EXPECT_EQ(r.out, "wrote " + out.string() + "\n");
    EXPECT_EQ(json::parse(test::readFile(out))["dims"], json({5, 4, 5}));
    EXPECT_EQ(test::listing(dir), (std::set<std::string>{"v.nrrd", "info.json"}));
}

TEST(AppInfo, BadInputAndOptionsExitTwoNamingTheProblem) {
    const fs::path dir = test::testDir(), file = dir / "v.nrrd";
    saveVolume(hundredValues(), file);
    test::writeFile(dir / "junk.nrrd", "not a volume\n");
    test::writeFile(dir / "notes.txt", "hello\n");
    const std::string missing = (dir / "missing.nrrd").string();
    struct Case {
        std::vector<std::string> args;
        std::string expect;
    };
    const std::vector<Case> cases = {
        {{"info", missing}, "leapscope: " + missing + ": does not exist"},
        {{"info", (dir / "junk.nrrd").string()}, "leapscope: " + (dir / "junk.nrrd").string()},
        {{"info", (dir / "notes.txt").string()}, "leapscope: " + (dir / "notes.txt").string()},
        {{"info"}, "input is required"},
        {{"info", file.string(), "--colour"}, "--colour"},
        {{"info", file.string(), "--series"}, "--series"},
        {{"info", file.string(), "--out", (dir / "no" / "x.json").string()}, "does not exist"},
        {{"series"}, "input is required"},
        {{"series", missing}, "leapscope: " + missing + ": does not exist"},
        {{"series", dir.string(), "--series", "1.2"}, "--series"},
    };
    for (const Case& c : cases) {
        const Result r = run(c.args);
        EXPECT_EQ(r.code, kExitBadInput) << c.expect;
        EXPECT_TRUE(contains(r.err, c.expect)) << c.expect << "\nin: " << r.err;
        EXPECT_EQ(r.out, "") << c.expect;
    }
}

TEST(AppInfo, HelpSaysWhatItPrintsWithExamples) {
    const std::pair<const char*, const char*> commands[] = {{"info", "percentiles"},
                                                            {"series", "orientation"}};
    for (const auto& [command, topic] : commands) {
        const Result r = run({command, "--help"});
        EXPECT_EQ(r.code, kExitOk) << command;
        for (const char* expect : {"--json", "--out", "Examples:", topic}) {
            EXPECT_TRUE(contains(r.out, expect)) << command << ": " << expect << "\n" << r.out;
        }
    }
    EXPECT_TRUE(contains(run({"--help"}).out, "series")) << "the overview lists the commands";
}

// --series reaches the loader from every command that takes a volume: for input without series
// (NRRD) the loader's check refuses the UID, naming the file and the UID.
TEST(AppSeriesOption, EveryCommandPassesItToTheLoader) {
    const fs::path dir = test::testDir(), file = dir / "v.nrrd";
    saveVolume(hundredValues(), file);
    const fs::path scene = dir / "s.json";
    test::writeFile(scene,
                    R"({"volume": {"file": "v.nrrd"}, "transfer_function": {"preset": "colon"},
        "camera": {"eye": [0, 0, -20], "look_at": [0, 0, 0]}, "image": {"width": 8, "height": 8}})");
    const std::string s = scene.string(), out = (dir / "o").string();
    const std::vector<std::vector<std::string>> cases = {
        {"info", file.string(), "--series", "1.2.3"},
        {"render", "--scene", s, "--series", "1.2.3", "--out", out + ".png"},
        {"verify", "--scene", s, "--series", "1.2.3"},
        {"bench", "--scene", s, "--series", "1.2.3", "--frames", "1"},
        {"centerline", "--scene", s, "--series", "1.2.3", "--out", out + ".json"},
        {"tradeoff", "--scene", s, "--series", "1.2.3", "--csv", out + ".csv", "--plot",
         out + ".png"},
    };
    for (const auto& args : cases) {
        const Result r = run(args);
        EXPECT_EQ(r.code, kExitBadInput) << args[0];
        EXPECT_TRUE(contains(r.err, file.string() + ": series 1.2.3 was asked for, but this is a "
                                                    "NRRD file: only DICOM input has series"))
            << args[0] << ": " << r.err;
    }
    // fly hands it to the window's scene loader, for --volume and --scene alike.
    for (const std::string option : {"--volume", "--scene"}) {
        const FlyRunner window = [](const FlyOptions& o, std::ostream&, std::ostream& e) {
            o.loadScene(e);
            return kExitOk;
        };
        const Result r = run({"fly", option, option == "--volume" ? file.string() : s, "--series",
                              "1.2.3", "--frames", "1"},
                             window);
        EXPECT_EQ(r.code, kExitBadInput) << option;
        EXPECT_TRUE(contains(r.err, "series 1.2.3 was asked for")) << option << ": " << r.err;
    }
    EXPECT_TRUE(test::listing(dir) == (std::set<std::string>{"v.nrrd", "s.json"}));
}

TEST(AppSeriesOption, NeedsAVolumeThatCouldHaveSeries) {
    // The built-in colon is generated: --series without a scene or volume is refused at once.
    Result r = run({"render", "--series", "1.2.3", "--out", "never.png"});
    EXPECT_EQ(r.code, kExitBadInput);
    EXPECT_TRUE(contains(r.err, "--series requires --scene")) << r.err;
    r = run({"fly", "--series", "1.2.3"},
            [](const FlyOptions&, std::ostream&, std::ostream&) { return kExitOk; });
    EXPECT_EQ(r.code, kExitBadInput);
    EXPECT_TRUE(contains(r.err, "--series: needs --volume or --scene")) << r.err;
    // A scene whose volume is a generator.
    const fs::path dir = test::testDir(), scene = dir / "ball.json";
    test::writeFile(scene, R"({"volume": {"generator": "sphere", "dims": [8, 8, 8]},
        "transfer_function": {"preset": "colon"}, "camera": {"eye": [4, 4, -20], "look_at": [4, 4, 4]}})");
    r = run({"verify", "--scene", scene.string(), "--series", "1.2.3"});
    EXPECT_EQ(r.code, kExitBadInput);
    EXPECT_TRUE(contains(r.err, scene.string() + ": volume: series 1.2.3 was asked for, but this "
                                                 "scene's volume is the generator 'sphere'"))
        << r.err;
}

TEST(AppSeriesOption, SceneFilesTakeVolumeSeries) {
    const fs::path dir = test::testDir();
    saveVolume(hundredValues(), dir / "v.nrrd");
    const std::string rest = R"(, "transfer_function": {"preset": "colon"},
        "camera": {"eye": [0, 0, -20], "look_at": [0, 0, 0]}})";
    struct Case {
        std::string volume, expect;
    };
    const std::vector<Case> cases = {
        {R"({"file": "v.nrrd", "series": "1.2.3"})",
         "volume.file: " + (dir / "v.nrrd").string() + ": series 1.2.3 was asked for"},
        {R"({"file": "v.nrrd", "series": 5})", "volume.series: must be a string"},
        {R"({"file": "v.nrrd", "series": ""})", "volume.series: must name a DICOM series"},
        {R"({"generator": "sphere", "series": "1.2.3"})", "volume: unknown key \"series\""},
    };
    for (size_t i = 0; i < cases.size(); ++i) {
        const fs::path scene = dir / (std::to_string(i) + ".json");
        test::writeFile(scene, R"({"volume": )" + cases[i].volume + rest);
        const Result r = run({"verify", "--scene", scene.string()});
        EXPECT_EQ(r.code, kExitBadInput) << cases[i].volume;
        EXPECT_TRUE(contains(r.err, "leapscope: " + scene.string() + ": " + cases[i].expect))
            << cases[i].volume << ": " << r.err;
    }
    // --series overrides the scene's series, and is what the loader sees.
    const fs::path scene = dir / "0.json";
    const Result r = run({"verify", "--scene", scene.string(), "--series", "9.9"});
    EXPECT_TRUE(contains(r.err, "series 9.9 was asked for")) << r.err;
}

// A DICOM CT slice (Part 10, explicit VR little endian) with only the tags a reader needs for
// the series, the geometry and the values. Stored values are HU + 1024 (Rescale Intercept
// -1024), as many scanners write them.
struct DicomSlice {
    std::string seriesUid, description, modality = "CT";
    int instance = 1;
    int columns = 4, rows = 3;
    glm::dvec3 position{0.0};                      // Image Position (Patient), mm
    glm::dvec3 rowDir{1, 0, 0}, colDir{0, 1, 0};   // Image Orientation (Patient)
    double rowSpacing = 0.6, columnSpacing = 0.5;  // Pixel Spacing: between rows, between columns
    std::vector<int16_t> hu;                       // columns x rows, row by row
};

std::string littleEndian(uint32_t v, int bytes) {
    std::string s;
    for (int i = 0; i < bytes; ++i) s += char((v >> (8 * i)) & 0xFF);
    return s;
}

// One element: tag, VR, length (4 bytes after 2 reserved for OB and OW), value padded to even.
void putElement(std::string& out, uint16_t group, uint16_t element, const std::string& vr,
                std::string value) {
    if (value.size() % 2) value += vr == "UI" ? '\0' : ' ';
    out += littleEndian(group, 2) + littleEndian(element, 2) + vr;
    const bool longLength = vr == "OB" || vr == "OW";
    out += longLength ? littleEndian(0, 2) + littleEndian(uint32_t(value.size()), 4)
                      : littleEndian(uint32_t(value.size()), 2);
    out += value;
}

std::string decimals(const std::vector<double>& values) {
    std::ostringstream s;
    for (size_t i = 0; i < values.size(); ++i) s << (i ? "\\" : "") << values[i];
    return s.str();
}

std::string dicomSlice(const DicomSlice& d) {
    const std::string ctImageStorage = "1.2.840.10008.5.1.4.1.1.2";
    const std::string sop = d.seriesUid + "." + std::to_string(d.instance);
    std::string meta;
    putElement(meta, 0x0002, 0x0001, "OB", std::string{'\0', '\1'});
    putElement(meta, 0x0002, 0x0002, "UI", ctImageStorage);
    putElement(meta, 0x0002, 0x0003, "UI", sop);
    putElement(meta, 0x0002, 0x0010, "UI", "1.2.840.10008.1.2.1");  // explicit VR little endian
    putElement(meta, 0x0002, 0x0012, "UI", "1.2.826.0.1.3680043.2.1125.9");
    std::string out = std::string(128, '\0') + "DICM";
    putElement(out, 0x0002, 0x0000, "UL", littleEndian(uint32_t(meta.size()), 4));
    out += meta;
    putElement(out, 0x0008, 0x0016, "UI", ctImageStorage);
    putElement(out, 0x0008, 0x0018, "UI", sop);
    putElement(out, 0x0008, 0x0060, "CS", d.modality);
    putElement(out, 0x0008, 0x103E, "LO", d.description);
    putElement(out, 0x0020, 0x000D, "UI", "1.2.826.0.1.3680043.2.1125.1");
    putElement(out, 0x0020, 0x000E, "UI", d.seriesUid);
    putElement(out, 0x0020, 0x0013, "IS", std::to_string(d.instance));
    putElement(out, 0x0020, 0x0032, "DS", decimals({d.position.x, d.position.y, d.position.z}));
    putElement(out, 0x0020, 0x0037, "DS",
               decimals({d.rowDir.x, d.rowDir.y, d.rowDir.z, d.colDir.x, d.colDir.y, d.colDir.z}));
    putElement(out, 0x0028, 0x0002, "US", littleEndian(1, 2));
    putElement(out, 0x0028, 0x0004, "CS", "MONOCHROME2");
    putElement(out, 0x0028, 0x0010, "US", littleEndian(d.rows, 2));
    putElement(out, 0x0028, 0x0011, "US", littleEndian(d.columns, 2));
    putElement(out, 0x0028, 0x0030, "DS", decimals({d.rowSpacing, d.columnSpacing}));
    putElement(out, 0x0028, 0x0100, "US", littleEndian(16, 2));  // bits allocated
    putElement(out, 0x0028, 0x0101, "US", littleEndian(16, 2));  // bits stored
    putElement(out, 0x0028, 0x0102, "US", littleEndian(15, 2));  // high bit
    putElement(out, 0x0028, 0x0103, "US", littleEndian(0, 2));   // unsigned
    putElement(out, 0x0028, 0x1052, "DS", "-1024");
    putElement(out, 0x0028, 0x1053, "DS", "1");
    std::string pixels;
    for (int16_t v : d.hu) pixels += littleEndian(uint32_t(v + 1024), 2);
    putElement(out, 0x7FE0, 0x0010, "OW", pixels);
    return out;
}

constexpr const char* kAxialUid = "1.2.826.0.1.3680043.2.1125.7";
constexpr const char* kScoutUid = "1.2.826.0.1.3680043.2.1125.8";

// A folder as a scanner's export leaves it: an axial CT series of 5 slices 2 mm apart (files
// named against their order), a one-image scout in a nested folder, and a file that is not
// DICOM. Axial voxel (i, j, k) holds -1000 + 100 k + 10 j + i HU.
fs::path writeDicomFolder(const fs::path& dir) {
    const fs::path ct = dir / "ct";
    fs::create_directories(ct / "scout");
    for (int k = 0; k < 5; ++k) {
        DicomSlice d;
        d.seriesUid = kAxialUid;
        d.description = "Axial 2.0";
        d.instance = k + 1;
        d.position = {-10.0, 20.0, 7.0 + 2.0 * k};
        for (int j = 0; j < d.rows; ++j) {
            for (int i = 0; i < d.columns; ++i)
                d.hu.push_back(int16_t(-1000 + 100 * k + 10 * j + i));
        }
        test::writeFile(ct / ("IM" + std::to_string(5 - k)), dicomSlice(d));
    }
    DicomSlice scout;
    scout.seriesUid = kScoutUid;
    scout.description = "Scout";
    scout.hu.assign(12, 0);
    test::writeFile(ct / "scout" / "IM1", dicomSlice(scout));
    test::writeFile(ct / "README.txt", "exported by a test\n");
    return ct;
}

TEST(AppDicom, SeriesListsEverySeriesOfAFolder) {
    const fs::path ct = writeDicomFolder(test::testDir());
    const Result r = run({"series", ct.string(), "--json"});
    ASSERT_EQ(r.code, kExitOk) << r.err;
    const json j = json::parse(r.out);
    ASSERT_EQ(j.size(), 2u) << j;
    const json& axial = j[0];  // CT first, most images first
    EXPECT_EQ(axial["series_uid"], kAxialUid);
    EXPECT_EQ(axial["modality"], "CT");
    EXPECT_EQ(axial["description"], "Axial 2.0");
    EXPECT_EQ(axial["images"], 5);
    EXPECT_EQ(axial["dims"], json({4, 3, 5}));
    const double spacing[] = {0.5, 0.6, 2.0};
    for (int a = 0; a < 3; ++a) EXPECT_NEAR(axial["spacing"][a].get<double>(), spacing[a], 1e-9);
    for (int k = 0; k < 9; ++k) {
        EXPECT_NEAR(axial["orientation"][k].get<double>(), k % 4 == 0 ? 1.0 : 0.0, 1e-9) << k;
    }
    EXPECT_FALSE(axial.contains("problem")) << axial;
    EXPECT_EQ(j[1]["series_uid"], kScoutUid);
    EXPECT_EQ(j[1]["images"], 1);
    EXPECT_TRUE(j[1].contains("problem")) << j[1];
    EXPECT_TRUE(contains(r.err, "leapscope: note: " + ct.string() + ": 1 of ")) << r.err;
    const Result text = run({"series", ct.string()});
    EXPECT_EQ(text.code, kExitOk) << text.err;
    EXPECT_TRUE(contains(text.out, "1 ignored")) << text.out;
    EXPECT_TRUE(contains(text.out, std::string("series       ") + kScoutUid)) << text.out;
}

TEST(AppDicom, InfoReadsTheDefaultSeriesOrTheOneAskedFor) {
    const fs::path ct = writeDicomFolder(test::testDir());
    for (const bool named : {false, true}) {
        std::vector<std::string> args = {"info", ct.string(), "--json"};
        if (named) args.insert(args.end(), {"--series", kAxialUid});
        const Result r = run(args);
        ASSERT_EQ(r.code, kExitOk) << r.err;
        const json j = json::parse(r.out);
        EXPECT_EQ(j["format"], "DICOM");
        EXPECT_EQ(j["series_uid"], kAxialUid);
        EXPECT_EQ(j["dims"], json({4, 3, 5}));
        EXPECT_EQ(j["type"], "i16");
        const double spacing[] = {0.5, 0.6, 2.0}, origin[] = {-10.0, 20.0, 7.0};
        for (int a = 0; a < 3; ++a) {
            EXPECT_NEAR(j["spacing"][a].get<double>(), spacing[a], 1e-9) << a;
            EXPECT_NEAR(j["origin"][a].get<double>(), origin[a], 1e-9) << a;
        }
        EXPECT_EQ(j["range"], json({{"min", -1000.0}, {"max", -577.0}}));
        EXPECT_EQ(j["bytes"], 120);
    }
    // A series that is no volume, and one that is not there: exit 2, naming the input and UID.
    for (const std::string uid : {kScoutUid, "9.9.9"}) {
        const Result r = run({"info", ct.string(), "--series", uid});
        EXPECT_EQ(r.code, kExitBadInput) << uid;
        EXPECT_TRUE(contains(r.err, uid) && contains(r.err, ct.string())) << r.err;
    }
}

// Every command that loads a volume says which series it read.
TEST(AppDicom, CommandsSayWhichSeriesTheyRead) {
    const fs::path dir = test::testDir(), ct = writeDicomFolder(dir);
    const fs::path scene = dir / "ct.json";
    test::writeFile(scene, R"({"volume": {"file": "ct", "series": ")" + std::string(kAxialUid) +
                               R"("}, "transfer_function": {"preset": "colon"},
        "camera": {"eye": [-9, 20.6, -20], "look_at": [-9, 20.6, 11]}, "image": {"width": 8, "height": 8}})");
    const std::string reading = std::string("leapscope: reading series ") + kAxialUid + " from ";
    const Result r = run({"verify", "--scene", scene.string()});
    EXPECT_EQ(r.code, kExitOk) << r.err;
    EXPECT_TRUE(contains(r.err, reading + ct.string())) << r.err;
    const FlyRunner window = [](const FlyOptions& o, std::ostream&, std::ostream& e) {
        o.loadScene(e);
        return kExitOk;
    };
    const Result fly = run({"fly", "--volume", ct.string(), "--frames", "1"}, window);
    EXPECT_EQ(fly.code, kExitOk) << fly.err;
    EXPECT_TRUE(contains(fly.err, reading + ct.string())) << fly.err;
}

// A folder with nothing usable: exit 2, naming the folder and saying what was looked at.
TEST(AppSeries, AFolderWithoutDicomFilesExitsTwoNamingIt) {
    const fs::path dir = test::testDir();
    test::writeFile(dir / "notes.txt", "no images here\n");
    for (const char* command : {"series", "info"}) {
        const Result r = run({command, dir.string()});
        EXPECT_EQ(r.code, kExitBadInput) << command;
        EXPECT_TRUE(
            contains(r.err, "leapscope: " + dir.string() + ": no DICOM image found (1 files"))
            << command << ": " << r.err;
    }
}

TEST(AppSeries, JsonAndTextListEverySeries) {
    DicomScan scan;
    scan.files = 7;
    scan.ignoredFiles = 2;
    DicomSeriesSummary axial;
    axial.uid = "1.2.3.4";
    axial.modality = "CT";
    axial.description = "Axial 1.25";
    axial.images = 4;
    axial.dims = {512, 400, 4};
    axial.spacing = {0.7, 0.75, 1.25};
    axial.orientation = rotationAboutZ(90.0);
    DicomSeriesSummary scout = axial;
    scout.uid = "1.2.3.5";
    scout.description = "";
    scout.images = 1;
    scout.dims = {512, 512, 1};
    scout.problem = "one image";
    scan.series = {axial, scout};

    const json j = json::parse(seriesJson(scan));
    ASSERT_TRUE(j.is_array());
    ASSERT_EQ(j.size(), 2u);
    std::vector<std::string> keys;
    for (const auto& [k, value] : j[0].items()) keys.push_back(k);
    EXPECT_EQ(keys, (std::vector<std::string>{"series_uid", "modality", "description", "images",
                                              "dims", "spacing", "orientation"}))
        << "no \"problem\" for a series that forms a volume";
    EXPECT_EQ(j[0]["series_uid"], "1.2.3.4");
    EXPECT_EQ(j[0]["modality"], "CT");
    EXPECT_EQ(j[0]["description"], "Axial 1.25");
    EXPECT_EQ(j[0]["images"], 4);
    EXPECT_EQ(j[0]["dims"], json({512, 400, 4}));
    expectVec3(j[0]["spacing"], {0.7, 0.75, 1.25}, "spacing");
    expectRowMajor(j[0]["orientation"], axial.orientation, "orientation");
    EXPECT_EQ(j[1]["problem"], "one image");

    const std::string text = seriesText("scans/ct", scan);
    for (const char* expect :
         {"scans/ct: 2 series in 7 files looked at, 2 ignored (not DICOM, or DICOM without an "
          "image)\n",
          "series       1.2.3.4\n", "modality     CT\n", "description  Axial 1.25\n",
          "images       4\n", "dims         512 x 400 x 4 (columns x rows x slices)\n",
          "spacing      0.7 x 0.75 x 1.25 mm\n", "series       1.2.3.5\n", "description  (none)\n",
          "problem      not a volume: one image\n"}) {
        EXPECT_TRUE(contains(text, expect)) << expect << "\nin:\n" << text;
    }
}

}  // namespace
}  // namespace leapscope
