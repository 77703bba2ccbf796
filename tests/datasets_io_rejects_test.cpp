// Volume files that must be refused, each with a message naming the file and the problem, and
// without allocating what a lying header asks for.
#include "datasets/volume_io.h"
#include "tests/datasets_test_util.h"
#include "tests/test_util.h"
#include "tests/test_zlib.h"

#include <gtest/gtest.h>

#include <string>
#include <vector>

namespace leapscope {
namespace {

namespace fs = std::filesystem;
using test::expectRejected;

using test::testDir;

using test::writeFile;

std::string gzip(const std::string& data) { return test::compress(data, true); }

// Writes an attached NRRD from fields and data and expects it to be rejected.
void expectNrrdRejected(const std::string& fields, const std::string& data,
                        const std::string& problem) {
    const fs::path file = testDir() / "bad.nrrd";
    writeFile(file, "NRRD0004\n" + fields + "\n" + data);
    SCOPED_TRACE(fields);
    expectRejected(file, problem);
}

const std::string kU8 = "type: uint8\ndimension: 3\nsizes: 2 2 2\nencoding: raw\n";

// ---- NRRD ------------------------------------------------------------------------------------

TEST(DatasetsNrrd, RejectsAFileWithoutTheMagic) {
    const fs::path file = testDir() / "x.nrrd";
    writeFile(file, "P5 64 64 255\n");
    expectRejected(file, "not a NRRD file: the first line is 'P5 64 64 255'");
    writeFile(file, "NRRD0006\n");
    expectRejected(file, "expected NRRD0001 to NRRD0005");
}

TEST(DatasetsNrrd, RejectsUnsupportedAndUnknownTypes) {
    expectNrrdRejected("type: int64\ndimension: 3\nsizes: 1 1 1\nencoding: raw\n", "",
                       "unsupported type 'int64' (leapscope reads uint8, uint16, int16 and float)");
    expectNrrdRejected("type: double\ndimension: 3\nsizes: 1 1 1\nencoding: raw\n", "",
                       "unsupported type 'double'");
    expectNrrdRejected("type: quaternion\ndimension: 3\nsizes: 1 1 1\nencoding: raw\n", "",
                       "unknown type 'quaternion'");
}

TEST(DatasetsNrrd, RejectsOtherDimensionsAndWrongSizeCounts) {
    expectNrrdRejected("type: uint8\ndimension: 2\nsizes: 64 64\nencoding: raw\n", "",
                       "dimension 2 is not supported");
    expectNrrdRejected("type: uint8\ndimension: 3\nsizes: 64 64\nencoding: raw\n", "",
                       "sizes 64 64 needs 3 values");
    expectNrrdRejected("type: uint8\ndimension: 3\nsizes: 64 0 64\nencoding: raw\n", "",
                       "sizes 64 0 64 must all be positive");
    expectNrrdRejected("type: uint8\ndimension: 3\nsizes: 64 -2 64\nencoding: raw\n", "",
                       "sizes 64 -2 64 must all be positive");
    expectNrrdRejected("type: uint8\ndimension: 3\nsizes: 64 6.5 64\nencoding: raw\n", "",
                       "sizes value '6.5' is not an integer");
    expectNrrdRejected(
        "type: uint8\ndimension: 3\nsizes: 1 1 99999999999999999999\n"
        "encoding: raw\n",
        "", "sizes value '99999999999999999999' is too large");
}

TEST(DatasetsNrrd, RejectsMissingRequiredFields) {
    expectNrrdRejected("dimension: 3\nsizes: 1 1 1\nencoding: raw\n", "x",
                       "required field 'type' is missing");
    expectNrrdRejected("type: uint8\nsizes: 1 1 1\nencoding: raw\n", "x",
                       "required field 'dimension' is missing");
    expectNrrdRejected("type: uint8\ndimension: 3\nencoding: raw\n", "x",
                       "required field 'sizes' is missing");
    expectNrrdRejected("type: uint8\ndimension: 3\nsizes: 1 1 1\n", "x",
                       "required field 'encoding' is missing");
    expectNrrdRejected("type: short\ndimension: 3\nsizes: 1 1 1\nencoding: raw\n", "xx",
                       "required field 'endian' is missing");
}

TEST(DatasetsNrrd, RejectsUnsupportedEncodingsAndEndians) {
    expectNrrdRejected("type: uint8\ndimension: 3\nsizes: 1 1 1\nencoding: ascii\n", "1",
                       "encoding 'ascii' is not supported (leapscope reads raw and gzip)");
    expectNrrdRejected("type: uint8\ndimension: 3\nsizes: 1 1 1\nencoding: bzip2\n", "1",
                       "encoding 'bzip2' is not supported");
    expectNrrdRejected("type: uint8\ndimension: 3\nsizes: 1 1 1\nencoding: lzma\n", "1",
                       "unknown encoding 'lzma'");
    expectNrrdRejected("type: short\ndimension: 3\nsizes: 1 1 1\nendian: middle\nencoding: raw\n",
                       "11", "endian 'middle' must be 'little' or 'big'");
}

TEST(DatasetsNrrd, RejectsBadSpacing) {
    const std::string data(8, '\0');
    expectNrrdRejected(kU8 + "spacings: 1 0 1\n", data,
                       "spacings 1 0 1 must be between 1e-06 and 1e+06 mm");
    expectNrrdRejected(kU8 + "spacings: 1 -2 1\n", data, "spacings 1 -2 1 must be between");
    expectNrrdRejected(kU8 + "spacings: nan 1 1\n", data, "spacings nan 1 1 must be between");
    expectNrrdRejected(kU8 + "spacings: 1 inf 1\n", data, "spacings 1 inf 1 must be between");
    // Finite and positive, but squared distances (the centreline's distance transform) would
    // underflow or overflow: these crashed `leapscope centerline` before they were refused.
    expectNrrdRejected(kU8 + "spacings: 1e-170 1 1\n", data, "spacings 1e-170 1 1 must be between");
    expectNrrdRejected(kU8 + "spacings: 1 1 1e160\n", data, "spacings 1 1 1e+160 must be between");
    expectNrrdRejected(kU8 + "spacings: 1 1\n", data, "spacings 1 1 needs 3 values");
    expectNrrdRejected(kU8 + "spacings: 1 one 1\n", data, "spacings value 'one' is not a number");
    expectNrrdRejected(kU8 + "space directions: (0,0,0) (0,1,0) (0,0,1)\n", data,
                       "space directions 0 1 1 must be between");
}

// Rotated, mirrored and sheared space directions load or are refused in
// datasets_formats_test.cpp.
TEST(DatasetsNrrd, RejectsIncompleteSpaceDirections) {
    expectNrrdRejected(kU8 + "space directions: (1,0,0) none (0,0,1)\n", std::string(8, '\0'),
                       "space directions is 'none' for axis 1");
    expectNrrdRejected(kU8 + "space directions: (1,0,0) (0,1,0)\n", std::string(8, '\0'),
                       "needs 3 vectors");
    expectNrrdRejected(kU8 + "spacings: 1 1 1\nspace directions: (1,0,0) (0,1,0) (0,0,1)\n",
                       std::string(8, '\0'), "both 'spacings' and 'space directions' are given");
}

TEST(DatasetsNrrd, RejectsMalformedHeaders) {
    expectNrrdRejected(kU8 + "sizes: 2 2 2\n", std::string(8, '\0'), "field 'sizes' appears twice");
    expectNrrdRejected(kU8 + "this line has no colon\n", std::string(8, '\0'),
                       "line 6 'this line has no colon' is not 'field: value'");
    const fs::path file = testDir() / "noblank.nrrd";
    writeFile(file, "NRRD0004\n" + kU8);
    expectRejected(file, "the header has no blank line before the data and no 'data file' field");
}

TEST(DatasetsNrrd, RejectsATruncatedFile) {
    // A 128 x 64 x 32 float header needs 1 MiB of data; the file ends after 1000 bytes.
    expectNrrdRejected(
        "type: float\ndimension: 3\nsizes: 128 64 16\nendian: little\n"
        "encoding: raw\n",
        std::string(1000, '\0'), "data needs 524288 bytes but the file has 1000 after the header");
}

TEST(DatasetsNrrd, RejectsExtraBytesAfterRawData) {
    expectNrrdRejected(kU8, std::string(9, '\0'),
                       "data needs 8 bytes but the file has 9 after the header");
}

TEST(DatasetsNrrd, RejectsHugeSizesInATinyHeaderWithoutAllocating) {
    // 2048 x 2048 x 1024 floats would be a 17 GB allocation; the header is under 100 bytes.
    const std::string huge = "type: float\ndimension: 3\nsizes: 2048 2048 1024\nendian: little\n";
    expectNrrdRejected(huge + "encoding: raw\n", "12345678",
                       "data needs 17179869184 bytes but the file has 8 after the header");
    expectNrrdRejected(huge + "encoding: gzip\n", gzip("12345678"),
                       "bytes of compressed data cannot inflate to the 17179869184 bytes the "
                       "header describes");
    expectNrrdRejected(
        "type: float\ndimension: 3\nsizes: 4000000000 4000000000 4000000000\n"
        "endian: little\nencoding: raw\n",
        "",
        "sizes 4000000000 4000000000 4000000000 of 4-byte voxels overflow a "
        "64-bit byte count");
}

TEST(DatasetsNrrd, RejectsGzipDataThatIsShortLongOrCorrupt) {
    const std::string fields =
        "type: uint16\ndimension: 3\nsizes: 16 16 8\nendian: little\n"
        "encoding: gzip\n";  // 4096 bytes
    expectNrrdRejected(fields, gzip(std::string(1000, 'a')),
                       "compressed data end after 1000 of 4096 bytes (too short)");
    expectNrrdRejected(fields, gzip(std::string(5000, 'a')),
                       "compressed data hold more than the 4096 bytes the header describes");
    const std::string whole = gzip(std::string(4096, 'a'));
    expectNrrdRejected(fields, whole.substr(0, whole.size() / 2),
                       "compressed data are truncated after");
    expectNrrdRejected(fields, std::string(200, '\x55'), "compressed data are corrupt");
    expectNrrdRejected(fields, "", "compressed data are missing");
}

TEST(DatasetsNrrd, RejectsDataFileOutsideHeaderFolder) {
    const fs::path dir = testDir();
    fs::create_directories(dir / "h");
    writeFile(dir / "x.raw", std::string(8, '\0'));
    const auto header = [&](const std::string& name) {
        writeFile(dir / "h" / "v.nhdr", "NRRD0004\n" + kU8 + "data file: " + name + "\n");
        return dir / "h" / "v.nhdr";
    };
    expectRejected(header("../x.raw"), "data file '../x.raw' is outside the header's folder");
    expectRejected(header("sub/../../x.raw"), "data file 'sub/../../x.raw' is outside");
    const std::string absolute = (dir / "x.raw").string();
    expectRejected(header(absolute), "data file '" + absolute + "' is outside the header's folder");
    expectRejected(header("/etc/passwd"), "data file '/etc/passwd' is outside the header's folder");
}

TEST(DatasetsNrrd, RejectsASymlinkThatLeavesTheHeaderFolder) {
    const fs::path dir = testDir();
    fs::create_directories(dir / "h");
    writeFile(dir / "x.raw", std::string(8, '\0'));
    fs::create_symlink(dir / "x.raw", dir / "h" / "link.raw");
    writeFile(dir / "h" / "v.nhdr", "NRRD0004\n" + kU8 + "data file: link.raw\n");
    expectRejected(dir / "h" / "v.nhdr", "data file 'link.raw' is outside the header's folder");
}

// Lists and patterns of data files are in datasets_formats_test.cpp.
TEST(DatasetsNrrd, RejectsMissingAndIrregularDataFiles) {
    const fs::path dir = testDir();
    const fs::path file = dir / "v.nhdr";
    writeFile(file, "NRRD0004\n" + kU8 + "data file: gone.raw\n");
    expectRejected(file, "data file 'gone.raw' does not exist");
    fs::create_directory(dir / "folder.raw");
    writeFile(file, "NRRD0004\n" + kU8 + "data file: folder.raw\n");
    expectRejected(file, "data file 'folder.raw' is not a regular file");
}

TEST(DatasetsNrrd, RejectsDetachedDataOfTheWrongSize) {
    const fs::path dir = testDir();
    writeFile(dir / "d.raw", std::string(5, '\0'));
    writeFile(dir / "v.nhdr", "NRRD0004\n" + kU8 + "data file: d.raw\n");
    expectRejected(dir / "v.nhdr", "data needs 8 bytes but data file '" +
                                       fs::weakly_canonical(dir / "d.raw").string() + "' has 5");
    writeFile(dir / "v.nhdr", "NRRD0004\n" + kU8 + "byte skip: -1\ndata file: d.raw\n");
    expectRejected(dir / "v.nhdr", "data needs 8 bytes");
    writeFile(dir / "v.nhdr", "NRRD0004\n" + kU8 + "line skip: 3\ndata file: d.raw\n");
    expectRejected(dir / "v.nhdr", "line skip passes the end of the data");
}

// ---- MetaImage -------------------------------------------------------------------------------

void expectMetaRejected(const std::string& fields, const std::string& data,
                        const std::string& problem) {
    const fs::path file = testDir() / "bad.mha";
    writeFile(file, fields + data);
    SCOPED_TRACE(fields);
    expectRejected(file, problem);
}

const std::string kMetaU8 =
    "ObjectType = Image\nNDims = 3\nDimSize = 2 2 2\n"
    "ElementType = MET_UCHAR\n";

// A data file name with a NUL byte: the system would read it only up to the NUL, so every name
// of a numbered pattern would be the one file before it (as a fuzzed header once made 444,444
// names of one 12-byte file, for 12 s). Refused at once, in both formats.
TEST(DatasetsMetaImage, RejectsADataFileNameWithANulByte) {
    const fs::path dir = testDir();
    writeFile(dir / "data.raw", std::string(12, '\x01'));
    writeFile(dir / "v.mhd", std::string("ObjectType = Image\nNDims = 3\nDimSize = 2 2 3\n"
                                         "ElementType = MET_UCHAR\nElementDataFile = data.raw") +
                                 std::string(1, '\0') + "%d\n");
    expectRejected(dir / "v.mhd", "holds a NUL byte");
    writeFile(dir / "v.nhdr", "NRRD0004\n" + kU8 + "data file: data.raw" + std::string(1, '\0') +
                                  "x\n");
    expectRejected(dir / "v.nhdr", "holds a NUL byte");
}

TEST(DatasetsMetaImage, RejectsUnsupportedTypesAndDimensions) {
    expectMetaRejected(
        "NDims = 3\nDimSize = 1 1 1\nElementType = MET_DOUBLE\n"
        "ElementDataFile = LOCAL\n",
        std::string(8, '\0'),
        "unsupported ElementType 'MET_DOUBLE' (leapscope reads MET_UCHAR, "
        "MET_USHORT, MET_SHORT and MET_FLOAT)");
    expectMetaRejected("NDims = 3\nDimSize = 1 1 1\nElementType = float\nElementDataFile = LOCAL\n",
                       "0000", "unknown ElementType 'float'");
    expectMetaRejected(
        "NDims = 2\nDimSize = 4 4\nElementType = MET_UCHAR\n"
        "ElementDataFile = LOCAL\n",
        std::string(16, '\0'), "NDims 2 is not supported");
    expectMetaRejected(
        "NDims = 3\nDimSize = 4 4\nElementType = MET_UCHAR\n"
        "ElementDataFile = LOCAL\n",
        std::string(16, '\0'), "DimSize 4 4 needs 3 values");
    expectMetaRejected(kMetaU8 + "ElementNumberOfChannels = 3\nElementDataFile = LOCAL\n",
                       std::string(24, '\0'), "ElementNumberOfChannels 3 is not supported");
    expectMetaRejected("ObjectType = Mesh\n" + kMetaU8.substr(19) + "ElementDataFile = LOCAL\n", "",
                       "ObjectType 'Mesh' is not supported");
    expectMetaRejected(kMetaU8 + "BinaryData = False\nElementDataFile = LOCAL\n", "1 2 3 4 5 6 7 8",
                       "BinaryData = False (ASCII voxels) is not supported");
}

TEST(DatasetsMetaImage, RejectsBadSpacingAndByteOrder) {
    const std::string data(8, '\0');
    expectMetaRejected(kMetaU8 + "ElementSpacing = 1 0 1\nElementDataFile = LOCAL\n", data,
                       "ElementSpacing 1 0 1 must be between");
    expectMetaRejected(kMetaU8 + "ElementSize = 1 -1 1\nElementDataFile = LOCAL\n", data,
                       "ElementSize 1 -1 1 must be between");
    expectMetaRejected(kMetaU8 + "BinaryDataByteOrderMSB = maybe\nElementDataFile = LOCAL\n", data,
                       "BinaryDataByteOrderMSB value 'maybe' must be True or False");
}

TEST(DatasetsMetaImage, RejectsMissingFieldsAndMalformedLines) {
    expectMetaRejected(kMetaU8, "", "required field 'ElementDataFile' is missing");
    expectMetaRejected("NDims = 3\nElementType = MET_UCHAR\nElementDataFile = LOCAL\n", "",
                       "required field 'DimSize' is missing");
    expectMetaRejected("NDims = 3\nDimSize 2 2 2\n", "",
                       "line 2 'DimSize 2 2 2' is not 'Key = Value'");
    expectMetaRejected(kMetaU8 + "NDims = 3\nElementDataFile = LOCAL\n", "",
                       "field 'NDims' appears twice");
    // Synonyms that disagree: readers differ in which one they take.
    expectMetaRejected(kMetaU8 + "Offset = 0 0 0\nOrigin = 1 2 3\nElementDataFile = LOCAL\n",
                       std::string(8, '\0'),
                       "fields 'Offset' and 'Origin' mean the same but differ");
    // A detached header's fields after ElementDataFile would be ignored (this spacing, say).
    const fs::path dir = testDir();
    writeFile(dir / "d.raw", std::string(8, '\0'));
    writeFile(dir / "d.mhd", kMetaU8 + "ElementDataFile = d.raw\nElementSpacing = 2 2 2\n");
    expectRejected(dir / "d.mhd", "line 6 'ElementSpacing = 2 2 2' follows ElementDataFile");
}

TEST(DatasetsMetaImage, AcceptsAgreeingSynonymsAndBothSpacingAndSize) {
    const fs::path file = testDir() / "syn.mha";
    writeFile(file, kMetaU8 +
                        "Offset = 1 2 3\nOrigin = 1 2 3\nElementSpacing = 2 2 2\n"
                        "ElementSize = 1.5 1.5 1.5\nElementDataFile = LOCAL\n" +
                        std::string(8, '\0'));
    const Volume v = loadVolume(file);
    EXPECT_EQ(v.origin(), glm::dvec3(1, 2, 3));
    EXPECT_EQ(v.spacing(), glm::dvec3(2.0));  // the spacing, not the voxel size
}

TEST(DatasetsMetaImage, RejectsTruncatedShortAndHugeData) {
    expectMetaRejected(kMetaU8 + "ElementDataFile = LOCAL\n", "abc",
                       "data needs 8 bytes but the file has 3 after the header");
    expectMetaRejected(kMetaU8 + "CompressedData = True\nElementDataFile = LOCAL\n", gzip("abc"),
                       "compressed data end after 3 of 8 bytes (too short)");
    expectMetaRejected(kMetaU8 +
                           "CompressedData = True\nCompressedDataSize = 5000\n"
                           "ElementDataFile = LOCAL\n",
                       gzip("abcdefgh"), "compressed data size 5000 exceeds the");
    expectMetaRejected(
        "NDims = 3\nDimSize = 100000 100000 100000\nElementType = MET_FLOAT\n"
        "ElementDataFile = LOCAL\n",
        "tiny", "data needs 4000000000000000 bytes but the file has 4");
}

TEST(DatasetsMetaImage, RejectsDataFileOutsideHeaderFolder) {
    const fs::path dir = testDir();
    fs::create_directories(dir / "h");
    writeFile(dir / "x.raw", std::string(8, '\0'));
    const fs::path file = dir / "h" / "v.mhd";
    writeFile(file, kMetaU8 + "ElementDataFile = ../x.raw\n");
    expectRejected(file, "data file '../x.raw' is outside the header's folder");
    const std::string absolute = (dir / "x.raw").string();
    writeFile(file, kMetaU8 + "ElementDataFile = " + absolute + "\n");
    expectRejected(file, "data file '" + absolute + "' is outside the header's folder");
}

// ---- Dispatch --------------------------------------------------------------------------------

TEST(DatasetsLoadVolume, RejectsUnknownExtensionsAndMissingFiles) {
    const fs::path dir = testDir();
    writeFile(dir / "v.vti", "<VTKFile/>");
    expectRejected(dir / "v.vti",
                   "unknown volume file extension '.vti' (leapscope reads .nrrd, .nhdr, .mhd, "
                   ".mha, .nii and .nii.gz files, and DICOM files and folders)");
    expectRejected(dir / "absent.nrrd", "file does not exist");
    fs::create_directory(dir / "folder.mha");
    expectRejected(dir / "folder.mha", "file is a folder, not a file");
    // Without a volume file's extension a folder is a DICOM input.
    fs::create_directory(dir / "scan");
    expectRejected(dir / "scan", "no DICOM image found (0 files looked at)");
}

}  // namespace
}  // namespace leapscope
