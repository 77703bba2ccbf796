// DICOM series in (datasets/dicom.h): series written by GDCM's writer from a synthetic colon
// load back to the same Hounsfield units and world geometry (exactly where nothing is
// resampled), render, and verify with the leap buffer bit for bit; bad input fails with the file
// or series and the problem named.
#include "datasets/dicom.h"
#include "datasets/synthetic.h"
#include "datasets/volume_io.h"
#include "renderer/raycaster.h"
#include "renderer/transfer_function.h"
#include "renderer/verify.h"
#include "tests/datasets_test_util.h"
#include "tests/dicom_writer.h"
#include "tests/test_util.h"

#include <glm/geometric.hpp>
#include <gtest/gtest.h>
#include <tbb/global_control.h>

#include <cmath>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <numeric>
#include <string>

namespace leapscope {
namespace {

namespace fs = std::filesystem;
using test::DicomEncoding;
using test::DicomWriteOptions;
using test::hasNote;

// A small CT colon (air, wall, fat; i16 HU), 44 x 36 x 30 voxels of 2.5 / 3 mm, placed at a
// patient-like origin with the axial orientation.
const SyntheticColon& colon() {
    static const SyntheticColon c = [] {
        ColonParams p;
        p.seed = 7;
        p.dims = {44, 36, 30};
        p.spacing = {2.5, 3.0, 3.5};
        return generateColon(p);
    }();
    return c;
}

Volume placed(const Volume& v, glm::dvec3 origin, const glm::dmat3& direction) {
    Volume out(v.type(), v.dims(), v.spacing(), origin, direction);
    std::memcpy(out.rawData(), v.rawData(), v.byteCount());
    return out;
}

const glm::dvec3 kOrigin(-50.0, -54.5, 120.25);

Volume axialColon() { return placed(colon().volume, kOrigin, glm::dmat3(1.0)); }

// Every voxel equal; geometry equal to 1e-9 mm (positions are written as decimal strings).
void expectSameVolume(const Volume& got, const Volume& want) {
    ASSERT_EQ(got.dims(), want.dims());
    for (int a = 0; a < 3; ++a) {
        EXPECT_NEAR(got.spacing()[a], want.spacing()[a], 1e-9) << a;
        EXPECT_NEAR(got.origin()[a], want.origin()[a], 1e-9) << a;
        for (int b = 0; b < 3; ++b)
            EXPECT_NEAR(got.direction()[a][b], want.direction()[a][b], 1e-9);
    }
    int64_t differing = 0;
    for (int64_t k = 0; k < want.dims().z; ++k)
        for (int64_t j = 0; j < want.dims().y; ++j)
            for (int64_t i = 0; i < want.dims().x; ++i)
                differing += got.value(i, j, k) != want.value(i, j, k);
    EXPECT_EQ(differing, 0);
}

// Leap buffer against plain rendering from inside the lumen (a point of the colon's truth
// centreline, carried into the volume's world): 0 differing pixels.
void expectRendersExactly(const Volume& v, const glm::dmat3& direction, glm::dvec3 origin) {
    const auto& line = colon().truth.centerlineMm;
    const glm::dvec3 o = colon().volume.origin();
    const auto toWorld = [&](glm::dvec3 p) { return origin + direction * (p - o); };
    Camera cam;
    cam.eye = toWorld(line[line.size() / 3]);
    cam.lookAt = toWorld(line[line.size() / 3 + 8]);
    cam.up = direction * glm::dvec3(0.0, 0.0, 1.0);
    if (glm::length(glm::cross(cam.lookAt - cam.eye, cam.up)) < 1e-6) cam.up = direction[0];
    cam.fovYDeg = 80.0;
    RenderSettings s;
    s.stepMm = 0.5;
    const TransferFunction tf = transferFunctionPreset("colon");
    Image plain, leaped;
    s.leap = LeapMode::None;
    render(v, tf, cam, 96, 80, s, plain);
    s.leap = LeapMode::Buffer;
    const RenderStats stats = render(v, tf, cam, 96, 80, s, leaped);
    EXPECT_EQ(compareImages(leaped, plain).differingPixels, 0);
    EXPECT_GT(stats.samplesLeaped, 0);
}

TEST(DatasetsDicom, ShuffledUnsignedSeriesWithInterceptLoadsExactly) {
    const fs::path dir = test::testDir() / "series";
    DicomWriteOptions o;
    o.unsignedPixels = true;
    o.intercept = -1024.0;
    o.bitsStored = 12;
    test::writeDicomSeries(axialColon(), dir, o);
    const LoadedVolume got = readVolume(dir);
    EXPECT_EQ(got.format, "DICOM");
    EXPECT_EQ(got.seriesUid, o.seriesUid);
    EXPECT_EQ(got.volume.type(), VoxelType::I16);
    expectSameVolume(got.volume, axialColon());
    EXPECT_TRUE(hasNote(got, "the CT series with the most images")) << got.notes.front();
    expectRendersExactly(got.volume, glm::dmat3(1.0), kOrigin);
}

TEST(DatasetsDicom, SlopeOneHalfGivesFloatHu) {
    const fs::path dir = test::testDir() / "series";
    DicomWriteOptions o;
    o.slope = 0.5;
    o.intercept = -1024.0;
    o.unsignedPixels = true;
    test::writeDicomSeries(axialColon(), dir, o);
    const LoadedVolume got = readVolume(dir);
    EXPECT_EQ(got.volume.type(), VoxelType::F32);  // 0.5 steps need not be integers
    expectSameVolume(got.volume, axialColon());
}

TEST(DatasetsDicom, CompressedEncodingsDecodeToTheSameValues) {
    for (DicomEncoding e : {DicomEncoding::Rle, DicomEncoding::JpegLossless,
                            DicomEncoding::ImplicitLittle, DicomEncoding::ExplicitBig}) {
        SCOPED_TRACE(int(e));
        const fs::path dir = test::testDir() / ("series" + std::to_string(int(e)));
        DicomWriteOptions o;
        o.encoding = e;
        test::writeDicomSeries(axialColon(), dir, o);
        expectSameVolume(readVolume(dir).volume, axialColon());
    }
}

TEST(DatasetsDicom, NonAxialOrientationKeepsTheWorldGeometry) {
    // Coronal slices: rows along patient x, columns towards the feet, the normal posterior.
    const glm::dmat3 coronal(glm::dvec3(1, 0, 0), glm::dvec3(0, 0, -1), glm::dvec3(0, 1, 0));
    const Volume want = placed(colon().volume, kOrigin, coronal);
    const fs::path dir = test::testDir() / "series";
    test::writeDicomSeries(want, dir);
    const LoadedVolume got = readVolume(dir);
    expectSameVolume(got.volume, want);
    const glm::dvec3 corner = got.volume.placement().indexToWorld(glm::dvec3(0, 1, 0));
    EXPECT_NEAR(corner.z, kOrigin.z - 3.0, 1e-9);  // one row down is 3 mm towards the feet
    expectRendersExactly(got.volume, coronal, kOrigin);
}

TEST(DatasetsDicom, TwoSeriesAndJunkFilesTakeTheLargerSeriesOrTheNamedOne) {
    const fs::path dir = test::testDir();
    DicomWriteOptions big, small;
    big.seriesUid = "1.2.3.100";
    small.seriesUid = "1.2.3.200";
    small.description = "scout";
    test::writeDicomSeries(axialColon(), dir / "a" / "b", big);
    const Volume part =
        placed(generateColon({3, {44, 36, 31}, {2.5, 3.0, 3.4}}).volume, kOrigin, glm::dmat3(1.0));
    test::writeDicomSeries(part, dir / "c", small);
    test::writeFile(dir / "README.txt", "not a DICOM file\n");
    test::writeFile(dir / "a" / "junk.dcm", std::string(300, 'x'));
    LoadedVolume got = readVolume(dir);
    EXPECT_EQ(got.seriesUid, small.seriesUid);  // 31 images against 30
    EXPECT_TRUE(hasNote(got, "2 of 63 files ignored"));
    got = readVolume(dir, VolumeLoadOptions{big.seriesUid, {}});
    EXPECT_EQ(got.seriesUid, big.seriesUid);
    expectSameVolume(got.volume, axialColon());
    const DicomScan scan = scanDicom(dir);
    ASSERT_EQ(scan.series.size(), 2u);
    EXPECT_EQ(scan.series[0].uid, small.seriesUid);
    EXPECT_EQ(scan.series[0].images, 31);
    EXPECT_EQ(scan.series[0].description, "scout");
    EXPECT_EQ(scan.series[1].dims, glm::i64vec3(44, 36, 30));
    EXPECT_NEAR(scan.series[1].spacing.z, 3.5, 1e-9);
    EXPECT_EQ(scan.ignoredFiles, 2);
    try {
        readVolume(dir, VolumeLoadOptions{"9.9.9", {}});
        ADD_FAILURE() << "an unknown series loaded";
    } catch (const VolumeFileError& e) {
        EXPECT_NE(std::string(e.what()).find("no series 9.9.9"), std::string::npos) << e.what();
        EXPECT_NE(std::string(e.what()).find(big.seriesUid), std::string::npos) << e.what();
    }
}

TEST(DatasetsDicom, EquallyGoodSeriesAreAnErrorThatListsThem) {
    const fs::path dir = test::testDir();
    DicomWriteOptions a, b;
    a.seriesUid = "1.2.3.1";
    b.seriesUid = "1.2.3.2";
    test::writeDicomSeries(axialColon(), dir / "a", a);
    test::writeDicomSeries(axialColon(), dir / "b", b);
    try {
        readVolume(dir);
        ADD_FAILURE() << "an ambiguous folder loaded";
    } catch (const VolumeFileError& e) {
        const std::string m = e.what();
        EXPECT_NE(m.find("--series"), std::string::npos) << m;
        EXPECT_NE(m.find("1.2.3.1"), std::string::npos) << m;
        EXPECT_NE(m.find("1.2.3.2"), std::string::npos) << m;
    }
}

// A tilted gantry: slice k is shifted by k pixels along the rows, and so is its content, so the
// anatomy stays where it was. Resampling lands on the original voxel positions: exact values
// wherever the two bracketing slices both reach.
TEST(DatasetsDicom, TiltedSeriesIsResampledOntoTheOriginalGrid) {
    const Volume want = axialColon();
    DicomWriteOptions o;
    o.tiltShiftMm = glm::dvec3(want.spacing().x, 0.0, 0.0);
    o.shiftPixels = [](int k) { return k; };
    const fs::path dir = test::testDir() / "series";
    test::writeDicomSeries(want, dir, o);
    const LoadedVolume got = readVolume(dir);
    EXPECT_TRUE(hasNote(got, "resampled onto a regular grid")) << got.notes.back();
    EXPECT_TRUE(hasNote(got, "gantry tilt"));
    const Volume& v = got.volume;
    ASSERT_EQ(v.dims(), want.dims() + glm::i64vec3(want.dims().z - 1, 0, 0));
    for (int a = 0; a < 3; ++a) EXPECT_NEAR(v.origin()[a], want.origin()[a], 1e-9);
    int64_t compared = 0, differing = 0;
    for (int64_t k = 0; k < want.dims().z; ++k)
        for (int64_t j = 0; j < want.dims().y; ++j)
            for (int64_t i = k + 1; i < want.dims().x; ++i, ++compared)
                differing += v.value(i, j, k) != want.value(i, j, k);
    EXPECT_GT(compared, 20000);
    EXPECT_EQ(differing, 0);
    expectRendersExactly(v, glm::dmat3(1.0), kOrigin);
}

// Unequal steps (2.5 / 3.5 / 4 mm) through a volume linear along the normal: linear
// interpolation between slices is exact, on a grid of the typical step.
TEST(DatasetsDicom, UnequalSpacingIsResampledAtTheTypicalStep) {
    const int n = 12;
    Volume v(VoxelType::I16, {8, 6, n}, {1.0, 1.0, 1.0}, kOrigin);
    std::vector<double> along(n, 0.0);
    for (int k = 1; k < n; ++k)
        along[size_t(k)] = along[size_t(k - 1)] + (k % 4 == 0 ? 4.0 : k % 3 == 0 ? 2.5 : 3.5);
    for (int k = 0; k < n; ++k)
        for (int j = 0; j < 6; ++j)
            for (int i = 0; i < 8; ++i) v.setValue(i, j, k, 10.0 * along[size_t(k)] - 500.0);
    DicomWriteOptions o;
    o.along = along;
    const fs::path dir = test::testDir() / "series";
    test::writeDicomSeries(v, dir, o);
    const LoadedVolume got = readVolume(dir);
    EXPECT_TRUE(hasNote(got, "the steps between slices differ"));
    const double step = got.volume.spacing().z;
    EXPECT_EQ(step, 3.5);  // the median step
    // Layers reach past the last slice (38.5 mm: 12 layers to 38.5 mm), the one past it is air.
    ASSERT_EQ(got.volume.dims().z, int64_t(std::ceil(along.back() / step - 1e-6)) + 1);
    for (int64_t m = 0; m < got.volume.dims().z; ++m) {
        const double want = step * double(m) <= along.back()
                                ? std::round(10.0 * step * double(m) - 500.0)
                                : -1024.0;
        EXPECT_EQ(got.volume.value(3, 2, m), want) << m;
    }
}

TEST(DatasetsDicom, AMissingSliceIsInterpolatedWithANoteAndAGapIsAnError) {
    DicomWriteOptions o;
    o.skipSlices = {10};
    const fs::path dir = test::testDir();
    test::writeDicomSeries(axialColon(), dir / "one", o);
    const LoadedVolume got = readVolume(dir / "one");
    EXPECT_TRUE(hasNote(got, "a slice is missing"));
    EXPECT_EQ(got.volume.dims(), axialColon().dims());
    o.skipSlices = {10, 11, 12};
    test::writeDicomSeries(axialColon(), dir / "three", o);
    try {
        readVolume(dir / "three");
        ADD_FAILURE() << "a series with a gap loaded";
    } catch (const VolumeFileError& e) {
        EXPECT_NE(std::string(e.what()).find("slices missing"), std::string::npos) << e.what();
    }
}

TEST(DatasetsDicom, PaddingAndOutsideFieldFillBecomeAir) {
    Volume v = axialColon();
    v.setValue(0, 0, 0, -3024.0);  // outside the field of view
    v.setValue(1, 0, 0, -2000.0);
    v.setValue(2, 0, 0, -1999.0);  // padding value below
    DicomWriteOptions o;
    o.hasPadding = true;
    o.paddingValue = -1999;
    const fs::path dir = test::testDir() / "series";
    test::writeDicomSeries(v, dir, o);
    const LoadedVolume got = readVolume(dir);
    EXPECT_EQ(got.volume.value(0, 0, 0), -1024.0);
    EXPECT_EQ(got.volume.value(1, 0, 0), -1024.0);
    EXPECT_EQ(got.volume.value(2, 0, 0), -1024.0);
    EXPECT_TRUE(hasNote(got, "1 voxel held the Pixel Padding Value"));
    EXPECT_TRUE(hasNote(got, "2 voxels were below -1500 HU"));
}

// Bad input: the message names the file or the series and the problem.
void expectLoadFails(const fs::path& input, const std::string& part) {
    try {
        readVolume(input);
        ADD_FAILURE() << input << " loaded";
    } catch (const VolumeFileError& e) {
        EXPECT_NE(std::string(e.what()).find(part), std::string::npos) << e.what();
    }
}

TEST(DatasetsDicom, RejectsFoldersWithoutImagesSingleImagesAndTruncatedData) {
    const fs::path dir = test::testDir();
    fs::create_directories(dir / "empty");
    test::writeFile(dir / "empty" / "notes.txt", "nothing here\n");
    expectLoadFails(dir / "empty", "no DICOM image found (1 files looked at");
    const Volume one = placed(axialColon(), kOrigin, glm::dmat3(1.0));
    Volume slice(VoxelType::I16, {8, 8, 1});
    test::writeDicomSeries(slice, dir / "single");
    expectLoadFails(dir / "single", "one image: not a volume");
    const auto files = test::writeDicomSeries(one, dir / "truncated");
    fs::resize_file(files[4], fs::file_size(files[4]) - 100);
    expectLoadFails(dir / "truncated", files[4].filename().string() + ": truncated");
}

// Files GDCM's reader cannot get through, as the DICOM fuzz target found them: one cut inside its
// file meta information, on which Debian's GDCM (assertions on) aborts the process, and one of
// 636 bytes with a lying length, for which it allocates and fills 870 MB for 9 s. Beside a
// series both are left out with a note (without the check, the second would count as merely
// not an image, after those 9 s); alone each is refused with a message.
TEST(DatasetsDicom, FilesThatAbortGdcmOrBlowItUpAreLeftOutOrRefused) {
    const fs::path dir = test::testDir();
    const Volume want = axialColon();
    test::writeDicomSeries(want, dir / "series");
    const fs::path corpus = fs::path(LEAPSCOPE_TEST_DATA_DIR) / "../fuzz/corpus/dicom";
    for (const char* name :
         {"crash-gdcm-assert-file-meta", "crash-gdcm-lying-length-fills-870mb"}) {
        // The fuzz target's input is a variant byte, then the file.
        const std::string input = test::readFile(corpus / name);
        ASSERT_GT(input.size(), 1u);
        test::writeFile(dir / "series" / (std::string("zz-") + name + ".dcm"), input.substr(1));
        test::writeFile(dir / (std::string(name) + ".dcm"), input.substr(1));
        expectLoadFails(dir / (std::string(name) + ".dcm"), "GDCM's reader stops on this file");
    }
    const LoadedVolume got = readVolume(dir / "series");
    expectSameVolume(got.volume, want);
    EXPECT_TRUE(hasNote(got, "2 of 32 files ignored: GDCM's reader stops on them"));
}

TEST(DatasetsDicom, RejectsImagesOfDifferentSizesOrAtTheSamePosition) {
    const fs::path dir = test::testDir();
    test::writeDicomSeries(axialColon(), dir / "sizes" / "a");
    Volume other(VoxelType::I16, {20, 36, 30}, axialColon().spacing(), kOrigin);
    DicomWriteOptions o;
    o.skipSlices.resize(29);
    std::iota(o.skipSlices.begin(), o.skipSlices.end(), 1);  // one image, same series
    test::writeDicomSeries(other, dir / "sizes" / "b", o);
    expectLoadFails(dir / "sizes", "images of different sizes");
    test::writeDicomSeries(axialColon(), dir / "twice" / "a");
    test::writeDicomSeries(axialColon(), dir / "twice" / "b");
    expectLoadFails(dir / "twice", "two images at the same position");
}

TEST(DatasetsDicom, ADicomdirReadsItsFolderAndFilesWithoutPixelsAreIgnored) {
    const fs::path dir = test::testDir();
    test::writeDicomSeries(axialColon(), dir / "DICOM" / "S1");
    test::writeDicomWithoutPixels(dir / "DICOMDIR");
    test::writeDicomWithoutPixels(dir / "DICOM" / "report");
    ASSERT_TRUE(isDicomInput(dir / "DICOMDIR"));
    const LoadedVolume got = readVolume(dir / "DICOMDIR");
    expectSameVolume(got.volume, axialColon());
    EXPECT_TRUE(hasNote(got, "2 of 32 files ignored"));
    fs::remove_all(dir / "DICOM");
    expectLoadFails(dir / "DICOMDIR", "no DICOM image found (1 files looked at");
}

TEST(DatasetsDicom, AMultiFrameFileLoadsAsOneSeries) {
    const fs::path dir = test::testDir();
    const glm::dmat3 coronal(glm::dvec3(1, 0, 0), glm::dvec3(0, 0, -1), glm::dvec3(0, 1, 0));
    for (const glm::dmat3& d : {glm::dmat3(1.0), coronal}) {
        const Volume want = placed(colon().volume, kOrigin, d);
        test::writeDicomMultiFrame(want, dir / "enhanced.dcm");
        const LoadedVolume got = readVolume(dir / "enhanced.dcm");
        EXPECT_TRUE(hasNote(got, "one multi-frame file: its 30 frames placed by their own"));
        expectSameVolume(got.volume, want);
    }
}

TEST(DatasetsDicom, RejectsColourImages) {
    const fs::path dir = test::testDir();
    test::writeDicomColourSeries(dir / "rgb", "1.2.3.77");
    expectLoadFails(dir / "rgb", "colour images (RGB)");
}

// A file that grows between the scan and its reading (a copy still arriving): refused. One
// thread reads the files in slice order; the first progress report comes after the first file.
TEST(DatasetsDicom, RejectsAFileThatChangesWhileTheSeriesIsRead) {
    const fs::path dir = test::testDir() / "series";
    DicomWriteOptions o;
    o.shuffleNames = false;
    o.reverseInstances = false;
    const auto files = test::writeDicomSeries(axialColon(), dir, o);
    const fs::path last = files.back();
    tbb::global_control one(tbb::global_control::max_allowed_parallelism, 1);
    bool grown = false;
    VolumeLoadOptions options;
    options.progress = [&](double) {
        if (grown) return;
        std::ofstream(last, std::ios::app | std::ios::binary) << "0123456789";
        grown = true;
    };
    try {
        readVolume(dir, options);
        ADD_FAILURE() << "a changing series loaded";
    } catch (const VolumeFileError& e) {
        EXPECT_NE(
            std::string(e.what()).find(last.filename().string() + ": changed while being read"),
            std::string::npos)
            << e.what();
    }
    EXPECT_TRUE(grown);
}

// Bytes after the pixel data (padding some writers add, junk) are not part of the image: the
// series loads exactly (Debian's GDCM would abort on them if it read that far).
TEST(DatasetsDicom, BytesAfterThePixelDataAreIgnored) {
    const fs::path dir = test::testDir() / "series";
    const auto files = test::writeDicomSeries(axialColon(), dir);
    std::ofstream(files[3], std::ios::app | std::ios::binary) << "0123456789";
    expectSameVolume(readVolume(dir).volume, axialColon());
}

// Files without the 128-byte preamble and "DICM" (older writers): read as well.
TEST(DatasetsDicom, FilesWithoutAPreambleLoad) {
    const fs::path dir = test::testDir() / "series";
    for (const fs::path& f : test::writeDicomSeries(axialColon(), dir)) {
        const std::string bytes = test::readFile(f);
        ASSERT_EQ(bytes.substr(128, 4), "DICM");
        test::writeFile(f, bytes.substr(132));
    }
    expectSameVolume(readVolume(dir).volume, axialColon());
}

}  // namespace
}  // namespace leapscope
