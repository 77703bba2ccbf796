// Volume files that must load: round trips through every format and layout, hand-made files in
// the variants other writers produce, VTK's files, and atomic saving. Rejections are in
// datasets_io_rejects_test.cpp.
#include "datasets/detail/io_common.h"
#include "datasets/volume_io.h"
#include "tests/test_util.h"
#include "tests/test_zlib.h"

#include <gtest/gtest.h>

#include <cmath>
#include <cstring>
#include <limits>
#include <set>
#include <string>

namespace leapscope {
namespace {

namespace fs = std::filesystem;

// A fresh, empty folder for the running test.
using test::testDir;

using test::writeFile;

using test::compress;

std::string bytesOf(const Volume& v) {
    return std::string(static_cast<const char*>(v.rawData()), v.byteCount());
}

// A small volume whose voxels cover each type's extremes and distinct values, with a spacing
// and origin that are not round in binary.
Volume patternVolume(VoxelType type) {
    Volume v(type, {5, 4, 3}, {0.5, 0.75, 1.1}, {-10.3, 3.25, 100.125});
    const int64_t n = v.voxelCount();
    for (int64_t i = 0; i < n; ++i) {
        switch (type) {
            case VoxelType::U8:
                v.data<uint8_t>()[i] = uint8_t(i == 0 ? 255 : (i * 37 + 11) & 255);
                break;
            case VoxelType::U16:
                v.data<uint16_t>()[i] = uint16_t(i == 0 ? 65535 : i * 2731 + 258);
                break;
            case VoxelType::I16:
                v.data<int16_t>()[i] = int16_t(i == 0   ? -32768
                                               : i == 1 ? 32767
                                                        : (i % 2 ? -1 : 1) * (i * 517 + 3));
                break;
            case VoxelType::F32: {
                const float special[] = {-0.0f, 1e-40f, 1e17f, -1e17f, 0.1f, 3.0e-8f};
                v.data<float>()[i] = i < 6 ? special[i] : float(i - 30) * 0.37f;
                break;
            }
        }
    }
    return v;
}

void expectSameVolume(const Volume& a, const Volume& b) {
    EXPECT_EQ(a.type(), b.type());
    EXPECT_EQ(a.dims(), b.dims());
    EXPECT_EQ(a.spacing(), b.spacing());
    EXPECT_EQ(a.origin(), b.origin());
    EXPECT_EQ(bytesOf(a), bytesOf(b)) << "voxel bytes differ";
}

using test::listing;  // the files a save produced, hidden temporaries included

// ---- Round trips -----------------------------------------------------------------------------

// One test per format (each ctest entry is a process start); inside, every voxel type, byte
// order and encoding.
class DatasetsRoundTrip : public ::testing::TestWithParam<std::string> {};

TEST_P(DatasetsRoundTrip, LoadsExactlyWhatItSavedForEveryTypeOrderAndEncoding) {
    const std::string ext = GetParam();
    for (VoxelType type : {VoxelType::U8, VoxelType::U16, VoxelType::I16, VoxelType::F32}) {
        for (ByteOrder order : {ByteOrder::Little, ByteOrder::Big}) {
            for (bool compress : {false, true}) {
                SCOPED_TRACE(std::string(voxelTypeName(type)) +
                             (order == ByteOrder::Big ? " big endian" : " little endian") +
                             (compress ? " compressed" : " raw"));
                const fs::path dir = testDir();
                const fs::path file = dir / ("v" + ext);
                const Volume original = patternVolume(type);
                VolumeSaveOptions options;
                options.compress = compress;
                options.byteOrder = order;
                saveVolume(original, file, options);

                const Volume loaded = loadVolume(file);
                expectSameVolume(loaded, original);
                EXPECT_EQ(loaded.sanitizedVoxels(), 0);
                // Detached formats write exactly one data file beside the header.
                std::set<std::string> expected = {file.filename().string()};
                if (ext == ".nhdr") expected.insert(compress ? "v.raw.gz" : "v.raw");
                if (ext == ".mhd") expected.insert(compress ? "v.zraw" : "v.raw");
                EXPECT_EQ(listing(dir), expected);
            }
        }
    }
}

INSTANTIATE_TEST_SUITE_P(EveryFormat, DatasetsRoundTrip,
                         ::testing::Values(".nrrd", ".nhdr", ".mha", ".mhd"),
                         [](const ::testing::TestParamInfo<std::string>& p) {
                             return p.param.substr(1);
                         });

TEST(DatasetsRoundTrip, SaveNrrdWithGzipFlagCompresses) {
    const fs::path dir = testDir();
    const Volume zeros(VoxelType::U16, {64, 64, 16});
    saveNrrd(zeros, dir / "raw.nrrd", false);
    saveNrrd(zeros, dir / "gz.nrrd", true);
    EXPECT_GT(fs::file_size(dir / "raw.nrrd"), zeros.byteCount());
    EXPECT_LT(fs::file_size(dir / "gz.nrrd"), zeros.byteCount() / 20);
    expectSameVolume(loadVolume(dir / "gz.nrrd"), zeros);
}

// ---- Files as other writers make them --------------------------------------------------------

TEST(DatasetsNrrd, ReadsBigEndianVoxelsWrittenByHand) {
    const fs::path dir = testDir();
    writeFile(dir / "be.nrrd", std::string("NRRD0005\ntype: ushort\ndimension: 3\nsizes: 2 1 1\n"
                                           "endian: big\nencoding: raw\n\n") +
                                   std::string("\x01\x02\xA0\xB0", 4));
    const Volume v = loadVolume(dir / "be.nrrd");
    ASSERT_EQ(v.type(), VoxelType::U16);
    EXPECT_EQ(v.data<uint16_t>()[0], 0x0102);
    EXPECT_EQ(v.data<uint16_t>()[1], 0xA0B0);
}

TEST(DatasetsNrrd, AcceptsEveryNrrdSpellingOfTheSupportedTypes) {
    const fs::path dir = testDir();
    const std::pair<const char*, VoxelType> aliases[] = {
        {"uchar", VoxelType::U8},
        {"unsigned char", VoxelType::U8},
        {"uint8", VoxelType::U8},
        {"uint8_t", VoxelType::U8},
        {"ushort", VoxelType::U16},
        {"unsigned short", VoxelType::U16},
        {"unsigned short int", VoxelType::U16},
        {"uint16", VoxelType::U16},
        {"uint16_t", VoxelType::U16},
        {"short", VoxelType::I16},
        {"short int", VoxelType::I16},
        {"signed short", VoxelType::I16},
        {"signed short int", VoxelType::I16},
        {"int16", VoxelType::I16},
        {"int16_t", VoxelType::I16},
        {"float", VoxelType::F32},
        {"Unsigned  Char", VoxelType::U8},
    };
    for (const auto& [name, type] : aliases) {
        const std::string data(voxelTypeSize(type), '\0');
        writeFile(dir / "t.nrrd", std::string("NRRD0004\ntype: ") + name +
                                      "\ndimension: 3\nsizes: 1 1 1\nendian: little\n"
                                      "encoding: raw\n\n" +
                                      data);
        EXPECT_EQ(loadVolume(dir / "t.nrrd").type(), type) << name;
    }
}

TEST(DatasetsNrrd, ReadsDiagonalSpaceDirectionsAsSpacingAndSpaceOrigin) {
    const fs::path dir = testDir();
    writeFile(dir / "sd.nrrd",
              "NRRD0004\n# comment\ntype: uint8\ndimension: 3\nspace: left-posterior-superior\n"
              "sizes: 2 2 2\nspace directions: (0.7,0,0) (0,0.7,0) (0,0,2.5)\n"
              "space origin: (-12.5,4,100)\nkinds: domain domain domain\nmodality:=CT\n"
              "encoding: raw\n\n" +
                  std::string(8, '\x07'));
    const Volume v = loadVolume(dir / "sd.nrrd");
    EXPECT_EQ(v.spacing(), glm::dvec3(0.7, 0.7, 2.5));
    EXPECT_EQ(v.origin(), glm::dvec3(-12.5, 4, 100));
}

TEST(DatasetsNrrd, ReadsSpacingsAxisMinsCrLfAndOldMagic) {
    const fs::path dir = testDir();
    writeFile(dir / "old.nrrd",
              "NRRD0001\r\ntype: uchar\r\ndimension: 3\r\nsizes: 1 1 2\r\n"
              "spacings: 1.5 2 3\r\naxis mins: 1 2 3\r\nencoding: raw\r\n\r\n"
              "\x05\x06");
    const Volume v = loadVolume(dir / "old.nrrd");
    EXPECT_EQ(v.spacing(), glm::dvec3(1.5, 2, 3));
    EXPECT_EQ(v.origin(), glm::dvec3(1, 2, 3));
    EXPECT_EQ(v.value(0, 0, 1), 6.0);
}

TEST(DatasetsNrrd, ReversesAxesWhoseSpaceDirectionIsNegative) {
    // RAS-style files step backwards along x; the loader keeps every voxel's world position.
    const fs::path dir = testDir();
    writeFile(dir / "flip.nrrd",
              "NRRD0004\ntype: uint8\ndimension: 3\nsizes: 3 1 1\n"
              "space directions: (-2,0,0) (0,1,0) (0,0,1)\n"
              "space origin: (10,0,0)\nencoding: raw\n\n\x01\x02\x03");
    const Volume v = loadVolume(dir / "flip.nrrd");
    EXPECT_EQ(v.spacing(), glm::dvec3(2, 1, 1));
    EXPECT_EQ(v.origin(), glm::dvec3(6, 0, 0));  // the file's last voxel, at 10 - 2 * 2
    EXPECT_EQ(v.value(0, 0, 0), 3.0);
    EXPECT_EQ(v.value(2, 0, 0), 1.0);  // the file's first voxel, still at x = 10
}

TEST(DatasetsNrrd, ReadsDetachedDataInASubfolderWithEitherFieldSpelling) {
    const fs::path dir = testDir();
    fs::create_directories(dir / "data");
    writeFile(dir / "data" / "v.raw", "\x01\x02");
    for (const char* field : {"data file", "datafile"}) {
        writeFile(dir / "v.nhdr", std::string("NRRD0004\ntype: uint8\ndimension: 3\nsizes: 2 1 1\n"
                                              "encoding: raw\n") +
                                      field + ": data/v.raw\n");
        EXPECT_EQ(loadVolume(dir / "v.nhdr").value(1, 0, 0), 2.0) << field;
    }
    // An absolute name is fine while it stays inside the header's folder.
    writeFile(dir / "abs.nhdr",
              "NRRD0004\ntype: uint8\ndimension: 3\nsizes: 2 1 1\n"
              "encoding: raw\ndata file: " +
                  (dir / "data" / "v.raw").string() + "\n");
    EXPECT_EQ(loadVolume(dir / "abs.nhdr").value(0, 0, 0), 1.0);
}

TEST(DatasetsNrrd, ReadsAHeaderReachedThroughASymlinkedFolder) {
    const fs::path dir = testDir();
    fs::create_directories(dir / "real");
    writeFile(dir / "real" / "v.raw", "\x09");
    writeFile(dir / "real" / "v.nhdr",
              "NRRD0004\ntype: uint8\ndimension: 3\nsizes: 1 1 1\n"
              "encoding: raw\ndata file: v.raw\n");
    fs::create_directory_symlink(dir / "real", dir / "link");
    EXPECT_EQ(loadVolume(dir / "link" / "v.nhdr").value(0, 0, 0), 9.0);
}

TEST(DatasetsNrrd, HonoursLineSkipAndByteSkip) {
    const fs::path dir = testDir();
    writeFile(dir / "d.raw", "junk line\nmore\nXY\x01\x02");
    writeFile(dir / "skip.nhdr",
              "NRRD0004\ntype: uint8\ndimension: 3\nsizes: 2 1 1\n"
              "encoding: raw\nline skip: 2\nbyte skip: 2\ndata file: d.raw\n");
    const Volume a = loadVolume(dir / "skip.nhdr");
    EXPECT_EQ(a.value(0, 0, 0), 1.0);
    EXPECT_EQ(a.value(1, 0, 0), 2.0);
    // byte skip -1: the data are the file's last bytes, whatever precedes them.
    writeFile(dir / "end.nhdr",
              "NRRD0004\ntype: uint8\ndimension: 3\nsizes: 1 1 1\n"
              "encoding: raw\nbyte skip: -1\ndata file: d.raw\n");
    EXPECT_EQ(loadVolume(dir / "end.nhdr").value(0, 0, 0), 2.0);
    // With gzip, NRRD skips bytes of the inflated stream.
    writeFile(dir / "g.gz", compress("XYZ\x05", true));
    writeFile(dir / "gz.nhdr",
              "NRRD0004\ntype: uint8\ndimension: 3\nsizes: 1 1 1\n"
              "encoding: gz\nbyte skip: 3\ndata file: g.gz\n");
    EXPECT_EQ(loadVolume(dir / "gz.nhdr").value(0, 0, 0), 5.0);
}

TEST(DatasetsNrrd, ReadsGzipFromAnotherCompressorIncludingConcatenatedMembers) {
    const fs::path dir = testDir();
    std::string data;
    for (int i = 0; i < 4096; ++i) data += char(i * 7);
    const std::string header =
        "NRRD0004\ntype: int16\ndimension: 3\nsizes: 32 32 2\n"
        "endian: little\nencoding: gzip\n\n";
    writeFile(dir / "one.nrrd", header + compress(data, true));
    EXPECT_EQ(bytesOf(loadVolume(dir / "one.nrrd")), data);
    // pigz and `cat a.gz b.gz` produce several gzip members in a row.
    writeFile(dir / "two.nrrd",
              header + compress(data.substr(0, 1000), true) + compress(data.substr(1000), true));
    EXPECT_EQ(bytesOf(loadVolume(dir / "two.nrrd")), data);
}

TEST(DatasetsNrrd, SanitizesNonFiniteFloatVoxels) {
    const fs::path dir = testDir();
    const float values[2] = {std::numeric_limits<float>::quiet_NaN(), 2.5f};
    writeFile(dir / "nan.nrrd",
              "NRRD0004\ntype: float\ndimension: 3\nsizes: 2 1 1\n"
              "endian: little\nencoding: raw\n\n" +
                  std::string(reinterpret_cast<const char*>(values), 8));
    const Volume v = loadVolume(dir / "nan.nrrd");
    EXPECT_EQ(v.sanitizedVoxels(), 1);
    EXPECT_EQ(v.value(0, 0, 0), -double(kMaxVoxelMagnitude));
    EXPECT_EQ(v.value(1, 0, 0), 2.5);
}

TEST(DatasetsMetaImage, ReadsMsbShortsWithElementSizeAndOrigin) {
    const fs::path dir = testDir();
    writeFile(dir / "v.raw", std::string("\xFF\xFE\x00\x05", 4));
    writeFile(dir / "v.mhd",
              "ObjectType = Image\nNDims = 3\nDimSize = 2 1 1\n"
              "ElementSize = 0.5 0.5 2\nOrigin = 1 2 3\n"
              "ElementByteOrderMSB = True\nElementType = MET_SHORT\n"
              "ElementDataFile = v.raw\n");
    const Volume v = loadVolume(dir / "v.mhd");
    ASSERT_EQ(v.type(), VoxelType::I16);
    EXPECT_EQ(v.value(0, 0, 0), -2.0);
    EXPECT_EQ(v.value(1, 0, 0), 5.0);
    EXPECT_EQ(v.spacing(), glm::dvec3(0.5, 0.5, 2));
    EXPECT_EQ(v.origin(), glm::dvec3(1, 2, 3));
}

TEST(DatasetsMetaImage, ReadsLocalDataInAnMhdAndExternalDataForAnMha) {
    const fs::path dir = testDir();
    const std::string header = "NDims = 3\nDimSize = 2 1 1\nElementType = MET_UCHAR\n";
    writeFile(dir / "local.mhd", header + "ElementDataFile = LOCAL\n\x03\x04");
    EXPECT_EQ(loadVolume(dir / "local.mhd").value(1, 0, 0), 4.0);
    writeFile(dir / "d.raw", "hdr!\x07\x08");
    writeFile(dir / "ext.mha", header + "HeaderSize = 4\nElementDataFile = d.raw\n");
    EXPECT_EQ(loadVolume(dir / "ext.mha").value(0, 0, 0), 7.0);
}

TEST(DatasetsMetaImage, ReadsZlibDataFromAnotherCompressor) {
    const fs::path dir = testDir();
    std::string data;
    for (int i = 0; i < 3 * 4 * 10 * 2; ++i) data += char(i);
    const std::string z = compress(data, false);
    writeFile(dir / "z.mha",
              "ObjectType = Image\nNDims = 3\nBinaryData = True\n"
              "CompressedData = True\nCompressedDataSize = " +
                  std::to_string(z.size()) +
                  "\nTransformMatrix = 1 0 0 0 1 0 0 0 1\nDimSize = 3 4 10\n"
                  "ElementSpacing = 1 1 1\nElementType = MET_USHORT\n"
                  "ElementDataFile = LOCAL\n" +
                  z);
    const Volume v = loadVolume(dir / "z.mha");
    EXPECT_EQ(bytesOf(v), data);
}

// ---- Real files from VTK ---------------------------------------------------------------------

uint32_t crc32Of(const Volume& v) {
    return uint32_t(crc32(0, static_cast<const Bytef*>(v.rawData()), uInt(v.byteCount())));
}

// Expected values computed from the files' bytes with an independent script.
TEST(DatasetsRealFiles, LoadsVtkNeghip) {
    const Volume v = loadVolume(fs::path(LEAPSCOPE_TEST_DATA_DIR) / "neghip.nrrd");
    ASSERT_EQ(v.type(), VoxelType::U8);
    EXPECT_EQ(v.dims(), glm::i64vec3(66, 66, 66));
    EXPECT_EQ(v.spacing(), glm::dvec3(1.0));
    EXPECT_EQ(v.origin(), glm::dvec3(0.0));
    double lo, hi;
    v.valueRange(lo, hi);
    EXPECT_EQ(lo, 0.0);
    EXPECT_EQ(hi, 255.0);
    uint64_t sum = 0;
    for (int64_t i = 0; i < v.voxelCount(); ++i) sum += v.data<uint8_t>()[i];
    EXPECT_EQ(sum, 4824177u);
    EXPECT_EQ(crc32Of(v), 3492879076u);
    EXPECT_EQ(v.value(10, 20, 30), 211.0);
}

TEST(DatasetsRealFiles, LoadsVtkHydrogen) {
    const Volume v = loadVolume(fs::path(LEAPSCOPE_TEST_DATA_DIR) / "hydrogen.nrrd");
    ASSERT_EQ(v.type(), VoxelType::F32);
    EXPECT_EQ(v.dims(), glm::i64vec3(64, 64, 64));
    EXPECT_EQ(v.sanitizedVoxels(), 0);
    double lo, hi;
    v.valueRange(lo, hi);
    EXPECT_EQ(lo, 0.0);
    EXPECT_EQ(hi, 1.0);
    double sum = 0.0;
    for (int64_t i = 0; i < v.voxelCount(); ++i) sum += v.data<float>()[i];
    EXPECT_NEAR(sum, 4856.008970333924, 1e-6);
    EXPECT_EQ(crc32Of(v), 817721623u);
    EXPECT_NEAR(v.value(10, 20, 30), 0.015506000258028507, 1e-12);
}

TEST(DatasetsRealFiles, SurviveConversionToEveryFormat) {
    const fs::path dir = testDir();
    const Volume original = loadVolume(fs::path(LEAPSCOPE_TEST_DATA_DIR) / "hydrogen.nrrd");
    for (const char* name : {"h.nrrd", "h.nhdr", "h.mha", "h.mhd"}) {
        VolumeSaveOptions options;
        options.compress = true;
        saveVolume(original, dir / name, options);
        SCOPED_TRACE(name);
        expectSameVolume(loadVolume(dir / name), original);
    }
}

// ---- Atomic saving ---------------------------------------------------------------------------

TEST(DatasetsSave, ReplacesAnExistingFileAndLeavesNoTemporaryFiles) {
    const fs::path dir = testDir();
    saveNrrd(patternVolume(VoxelType::U8), dir / "v.nrrd", false);
    const Volume second = patternVolume(VoxelType::F32);
    saveNrrd(second, dir / "v.nrrd", true);
    expectSameVolume(loadVolume(dir / "v.nrrd"), second);
    EXPECT_EQ(listing(dir), std::set<std::string>{"v.nrrd"});
}

TEST(DatasetsSave, AFailedSaveLeavesNothingBehind) {
    const fs::path dir = testDir();
    // The target names a folder, so the final rename fails after all data are written.
    fs::create_directory(dir / "busy.nrrd");
    fs::create_directory(dir / "busy.nhdr");
    const Volume v = patternVolume(VoxelType::I16);
    EXPECT_THROW(saveNrrd(v, dir / "busy.nrrd", false), FileError);
    EXPECT_THROW(saveNrrd(v, dir / "busy.nhdr", false), FileError);
    EXPECT_THROW(saveMetaImage(v, dir / "missing" / "v.mha"), FileError);
    EXPECT_EQ(listing(dir), (std::set<std::string>{"busy.nhdr", "busy.nrrd"}));
    EXPECT_TRUE(fs::is_empty(dir / "busy.nrrd"));
}

// A detached header and its data file are two renames: each save writes the data name the old
// header does not use, renames it, then the header, then removes the old data file, so that a
// kill between the two renames leaves the old header with its own data (tests/
// util_save_kill_test.cpp kills such saves).
TEST(DatasetsSave, ADetachedVolumeAlternatesItsDataFileAndRemovesTheOldOne) {
    const fs::path dir = testDir();
    const struct {
        const char* header;
        bool compress;
        std::set<std::string> files;
    } saves[] = {{"v.nhdr", false, {"v.nhdr", "v.raw"}},
                 {"v.nhdr", false, {"v.nhdr", "v.1.raw"}},
                 {"v.nhdr", false, {"v.nhdr", "v.raw"}},
                 {"v.nhdr", true, {"v.nhdr", "v.raw.gz"}},
                 {"v.nhdr", true, {"v.nhdr", "v.1.raw.gz"}},
                 {"v.nhdr", false, {"v.nhdr", "v.raw"}},
                 {"w.mhd", true, {"v.nhdr", "v.raw", "w.mhd", "w.zraw"}},
                 {"w.mhd", true, {"v.nhdr", "v.raw", "w.mhd", "w.1.zraw"}},
                 {"w.mhd", false, {"v.nhdr", "v.raw", "w.mhd", "w.raw"}}};
    int n = 0;
    for (const auto& save : saves) {
        SCOPED_TRACE("save " + std::to_string(n));
        VolumeSaveOptions options;
        options.compress = save.compress;
        const Volume v = patternVolume(n++ % 2 ? VoxelType::I16 : VoxelType::F32);
        saveVolume(v, dir / save.header, options);
        expectSameVolume(loadVolume(dir / save.header), v);
        EXPECT_EQ(listing(dir), save.files);
    }
}

TEST(DatasetsSave, ADetachedSaveReplacesWhatAnInterruptedSaveLeftButNoOtherVolumesData) {
    const fs::path dir = testDir();
    const Volume v = patternVolume(VoxelType::U16);
    saveVolume(v, dir / "v.nhdr");
    // A save killed after its data rename: v.1.raw, which no header names, is overwritten.
    test::writeFile(dir / "v.1.raw", "left over");
    saveVolume(v, dir / "v.nhdr");
    expectSameVolume(loadVolume(dir / "v.nhdr"), v);
    EXPECT_EQ(listing(dir), (std::set<std::string>{"v.nhdr", "v.1.raw"}));

    // A new header's data name that exists belongs to another volume: v.1.nhdr's would be
    // v.1.raw, v.nhdr's data now. Refused, nothing written.
    EXPECT_THROW(saveVolume(patternVolume(VoxelType::U8), dir / "v.1.nhdr"), VolumeFileError);
    EXPECT_EQ(listing(dir), (std::set<std::string>{"v.nhdr", "v.1.raw"}));
    expectSameVolume(loadVolume(dir / "v.nhdr"), v);
}

TEST(DatasetsSave, ADetachedSaveNeverReplacesOrRemovesDataAnotherHeaderNames) {
    const fs::path dir = testDir();
    const Volume first = patternVolume(VoxelType::U8), second = patternVolume(VoxelType::I16);
    // v.1.nhdr names v.1.raw, the name a second save of v.nhdr would write: refused.
    saveVolume(first, dir / "v.1.nhdr");
    saveVolume(first, dir / "v.nhdr");
    const std::set<std::string> four = {"v.1.nhdr", "v.1.raw", "v.nhdr", "v.raw"};
    ASSERT_EQ(listing(dir), four);
    try {
        saveVolume(second, dir / "v.nhdr");
        FAIL() << "no exception";
    } catch (const VolumeFileError& e) {
        EXPECT_NE(
            std::string(e.what()).find("v.1.raw' belongs to '" + (dir / "v.1.nhdr").string() + "'"),
            std::string::npos)
            << e.what();
    }
    EXPECT_EQ(listing(dir), four);
    expectSameVolume(loadVolume(dir / "v.nhdr"), first);
    expectSameVolume(loadVolume(dir / "v.1.nhdr"), first);

    // w.mhd names w.nhdr's data file w.raw too: a save of w.nhdr writes w.1.raw and keeps w.raw.
    saveVolume(first, dir / "w.nhdr");
    test::writeFile(dir / "w.mhd",
                    "ObjectType = Image\nNDims = 3\nDimSize = 5 4 3\nElementType = MET_UCHAR\n"
                    "ElementDataFile = w.raw\n");
    saveVolume(second, dir / "w.nhdr");
    expectSameVolume(loadVolume(dir / "w.nhdr"), second);
    EXPECT_EQ(test::readFile(dir / "w.raw"), bytesOf(first));
    // A header naming a file of the user's own (not NAME.raw or NAME.1.raw) keeps it too.
    test::writeFile(dir / "x.nhdr",
                    "NRRD0004\ntype: uint8\ndimension: 3\nsizes: 5 4 3\n"
                    "encoding: raw\ndata file: mine.raw\n\n");
    test::writeFile(dir / "mine.raw", bytesOf(first));
    saveVolume(second, dir / "x.nhdr");
    expectSameVolume(loadVolume(dir / "x.nhdr"), second);
    EXPECT_EQ(test::readFile(dir / "mine.raw"), bytesOf(first));
    EXPECT_TRUE(fs::exists(dir / "x.raw"));
}

TEST(DatasetsSave, ErrorsNameTheFile) {
    const fs::path dir = testDir();
    try {
        saveNrrd(patternVolume(VoxelType::U8), dir / "no" / "such" / "v.nrrd", false);
        FAIL() << "no exception";
    } catch (const FileError& e) {
        EXPECT_EQ(e.file(), dir / "no" / "such" / "v.nrrd");
        EXPECT_NE(std::string(e.what()).find((dir / "no" / "such" / "v.nrrd").string() + ": "),
                  std::string::npos)
            << e.what();
    }
}

}  // namespace
}  // namespace leapscope
