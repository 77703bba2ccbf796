// Volume files in the layouts other tools write: rotated, mirrored and sheared grids in every
// NRRD space and in MetaImage's TransformMatrix, data split over lists and numbered patterns of
// files, skipped bytes and lines in each, compressed sizes that disagree with their stream; and
// exact round trips of rotated volumes. Each test writes its files into test::testDir().
#include "datasets/detail/io_common.h"
#include "datasets/volume_io.h"
#include "tests/datasets_test_util.h"
#include "tests/test_util.h"
#include "tests/test_zlib.h"

#include <glm/geometric.hpp>
#include <glm/gtc/quaternion.hpp>
#include <glm/matrix.hpp>
#include <gtest/gtest.h>

#include <cstdio>
#include <functional>
#include <string>
#include <vector>

namespace leapscope {
namespace {

namespace fs = std::filesystem;
using test::expectRejected;
using test::hasNote;
using test::notesOf;

using test::testDir;
using test::writeFile;

std::string f(double v) { return detail::formatDouble(v); }

std::string vec(const glm::dvec3& v) {
    std::string out = "(";
    out += f(v.x) + "," + f(v.y) + "," + f(v.z) + ")";
    return out;
}

std::string bytesOf(const Volume& v) {
    return std::string(static_cast<const char*>(v.rawData()), v.byteCount());
}

// An i16 volume whose every voxel holds its own index, i + 16 j + 256 k (sizes up to 16), so
// that a loaded voxel tells which voxel of the file it came from.
Volume rampVolume(glm::i64vec3 dims) {
    Volume v(VoxelType::I16, dims);
    for (int64_t k = 0; k < dims.z; ++k) {
        for (int64_t j = 0; j < dims.y; ++j) {
            for (int64_t i = 0; i < dims.x; ++i) v.setValue(i, j, k, double(i + 16 * j + 256 * k));
        }
    }
    return v;
}

// Bytes of `count` consecutive slices (or rows, with rowsOf) starting at `first`.
std::string slicesOf(const Volume& v, int64_t first, int64_t count = 1) {
    const size_t slice = size_t(v.dims().x * v.dims().y) * 2;
    return bytesOf(v).substr(size_t(first) * slice, size_t(count) * slice);
}
std::string rowOf(const Volume& v, int64_t row) {
    const size_t bytes = size_t(v.dims().x) * 2;
    return bytesOf(v).substr(size_t(row) * bytes, bytes);
}

// Each voxel of `loaded` holds the index of the file's voxel it came from (rampVolume); it must
// sit where the file put that voxel in the world.
void expectWorldPositions(const Volume& loaded,
                          const std::function<glm::dvec3(const glm::dvec3&)>& fileWorld) {
    const glm::i64vec3 n = loaded.dims();
    int bad = 0;
    for (int64_t k = 0; k < n.z; ++k) {
        for (int64_t j = 0; j < n.y; ++j) {
            for (int64_t i = 0; i < n.x; ++i) {
                const int v = int(loaded.value(i, j, k));
                const glm::dvec3 fileIndex(v % 16, (v / 16) % 16, v / 256);
                const glm::dvec3 at = loaded.placement().indexToWorld(glm::dvec3(i, j, k));
                const glm::dvec3 want = fileWorld(fileIndex);
                if (glm::length(at - want) > 1e-9 && ++bad <= 3) {
                    ADD_FAILURE() << "voxel (" << i << "," << j << "," << k << ") from file voxel "
                                  << vec(fileIndex) << " is at " << vec(at) << ", expected "
                                  << vec(want);
                }
            }
        }
    }
    EXPECT_EQ(bad, 0);
}

glm::dmat3 randomRotation(test::Rng& rng) {
    glm::dquat q;
    do {
        q = glm::dquat(rng.uniform(-1, 1), rng.uniform(-1, 1), rng.uniform(-1, 1),
                       rng.uniform(-1, 1));
    } while (glm::length(q) > 1.0 || glm::length(q) < 0.1);
    return glm::mat3_cast(glm::normalize(q));
}

// An attached i16 NRRD of `v`'s voxels with `fields` for the geometry.
fs::path writeNrrd(const fs::path& file, const Volume& v, const std::string& fields) {
    const glm::i64vec3 n = v.dims();
    writeFile(file, "NRRD0004\ntype: int16\ndimension: 3\nsizes: " + std::to_string(n.x) + " " +
                        std::to_string(n.y) + " " + std::to_string(n.z) +
                        "\nendian: little\nencoding: raw\n" + fields + "\n" + bytesOf(v));
    return file;
}

// The space directions of axes `m` (columns) times `spacing`.
std::string spaceDirections(const glm::dmat3& m, const glm::dvec3& spacing) {
    return "space directions: " + vec(m[0] * spacing.x) + " " + vec(m[1] * spacing.y) + " " +
           vec(m[2] * spacing.z) + "\n";
}

const glm::i64vec3 kDims(4, 3, 5);
const glm::dvec3 kSpacing(0.7, 0.9, 1.3);
const glm::dvec3 kOrigin(-12.5, 40.25, 7.0);

// ---- NRRD orientation ------------------------------------------------------------------------

TEST(DatasetsOrientation, NrrdRotatedSpaceDirectionsLoadAsTheirRotation) {
    test::Rng rng(11);
    const Volume ramp = rampVolume(kDims);
    for (int trial = 0; trial < 5; ++trial) {
        const glm::dmat3 r = randomRotation(rng);
        const fs::path file =
            writeNrrd(testDir() / "r.nrrd", ramp,
                      "space: left-posterior-superior\n" + spaceDirections(r, kSpacing) +
                          "space origin: " + vec(kOrigin) + "\n");
        const LoadedVolume loaded = readVolume(file);
        EXPECT_TRUE(loaded.notes.empty()) << notesOf(loaded);
        EXPECT_EQ(bytesOf(loaded.volume), bytesOf(ramp)) << "a rotation keeps the voxel order";
        for (int a = 0; a < 3; ++a) {
            EXPECT_NEAR(loaded.volume.spacing()[a], kSpacing[a], 1e-12);
            EXPECT_LT(glm::length(loaded.volume.direction()[a] - r[a]), 1e-12);
        }
        expectWorldPositions(loaded.volume,
                             [&](const glm::dvec3& ijk) { return kOrigin + r * (ijk * kSpacing); });
    }
}

TEST(DatasetsOrientation, NrrdRasAndLasSpacesAreConvertedToLps) {
    test::Rng rng(12);
    const Volume ramp = rampVolume(kDims);
    const glm::dmat3 r = randomRotation(rng);
    struct Case {
        const char* space;
        glm::dvec3 toLps;
    };
    for (const Case& c : {Case{"right-anterior-superior", {-1, -1, 1}}, Case{"RAS", {-1, -1, 1}},
                          Case{"left-anterior-superior", {1, -1, 1}}, Case{"LAS", {1, -1, 1}}}) {
        SCOPED_TRACE(c.space);
        for (const glm::dmat3& axes : {glm::dmat3(1.0), r}) {
            const fs::path file = writeNrrd(testDir() / "s.nrrd", ramp,
                                            std::string("space: ") + c.space + "\n" +
                                                spaceDirections(axes, kSpacing) +
                                                "space origin: " + vec(kOrigin) + "\n");
            const LoadedVolume loaded = readVolume(file);
            expectWorldPositions(loaded.volume, [&](const glm::dvec3& ijk) {
                return c.toLps * (kOrigin + axes * (ijk * kSpacing));
            });
            EXPECT_NEAR(glm::determinant(loaded.volume.direction()), 1.0, 1e-12);
        }
    }
}

TEST(DatasetsOrientation, NrrdAxisAlignedRasBecomesAxisAlignedWithReversedAxes) {
    const Volume ramp = rampVolume(kDims);
    const LoadedVolume loaded = readVolume(writeNrrd(
        testDir() / "ras.nrrd", ramp,
        "space: RAS\n" + spaceDirections(glm::dmat3(1.0), kSpacing) + "space origin: (1,2,3)\n"));
    EXPECT_TRUE(loaded.volume.placement().axisAligned());
    EXPECT_EQ(loaded.volume.spacing(), kSpacing);
    EXPECT_TRUE(hasNote(loaded,
                        "index axis i and j run against the LPS world's axes in the file and were "
                        "reversed"))
        << notesOf(loaded);
    // The file's voxel (3, 2, 0) is at RAS (1 + 3 * 0.7, 2 + 2 * 0.9, 3): LPS (-3.1, -3.8, 3).
    EXPECT_EQ(loaded.volume.value(0, 0, 0), 3 + 16 * 2);
    EXPECT_NEAR(loaded.volume.origin().x, -3.1, 1e-12);
    EXPECT_NEAR(loaded.volume.origin().y, -3.8, 1e-12);
    EXPECT_EQ(loaded.volume.origin().z, 3.0);
}

TEST(DatasetsOrientation, NrrdThreeDLeftHandedNegatesZWithANote) {
    const Volume ramp = rampVolume(kDims);
    const LoadedVolume loaded = readVolume(
        writeNrrd(testDir() / "lh.nrrd", ramp,
                  "space: 3D-left-handed\n" + spaceDirections(glm::dmat3(1.0), kSpacing) +
                      "space origin: " + vec(kOrigin) + "\n"));
    EXPECT_TRUE(hasNote(loaded,
                        "3D-left-handed; it was read as the right-handed world with z "
                        "negated"))
        << notesOf(loaded);
    EXPECT_TRUE(hasNote(loaded, "index axis k runs against the LPS world's axes"))
        << notesOf(loaded);
    expectWorldPositions(loaded.volume, [&](const glm::dvec3& ijk) {
        return glm::dvec3(1, 1, -1) * (kOrigin + ijk * kSpacing);
    });
    // 3D-right-handed is the world as it is.
    const LoadedVolume rh = readVolume(
        writeNrrd(testDir() / "rh.nrrd", ramp,
                  "space: 3D-right-handed\n" + spaceDirections(glm::dmat3(1.0), kSpacing)));
    EXPECT_TRUE(rh.notes.empty()) << notesOf(rh);
    EXPECT_EQ(bytesOf(rh.volume), bytesOf(ramp));
}

TEST(DatasetsOrientation, NrrdMirroredGridReversesAxisKWithANote) {
    test::Rng rng(13);
    const Volume ramp = rampVolume(kDims);
    glm::dmat3 m = randomRotation(rng);
    m[2] = -m[2];  // determinant -1
    const LoadedVolume loaded = readVolume(writeNrrd(
        testDir() / "m.nrrd", ramp,
        "space: LPS\n" + spaceDirections(m, kSpacing) + "space origin: " + vec(kOrigin) + "\n"));
    EXPECT_TRUE(hasNote(loaded,
                        "the file's grid is mirrored (its direction matrix has "
                        "determinant -1): index axis k was reversed on load"))
        << notesOf(loaded);
    EXPECT_NEAR(glm::determinant(loaded.volume.direction()), 1.0, 1e-12);
    EXPECT_EQ(loaded.volume.value(0, 0, 0), 256 * (kDims.z - 1));
    expectWorldPositions(loaded.volume,
                         [&](const glm::dvec3& ijk) { return kOrigin + m * (ijk * kSpacing); });
}

TEST(DatasetsOrientation, NrrdSwappedAxesAreARotationOnceMirrored) {
    // (0,1,0) (1,0,0) (0,0,1): i and j swapped, a reflection, read as a rotation with k reversed.
    const Volume ramp = rampVolume(kDims);
    const glm::dmat3 swap(glm::dvec3(0, 1, 0), glm::dvec3(1, 0, 0), glm::dvec3(0, 0, 1));
    const LoadedVolume loaded = readVolume(
        writeNrrd(testDir() / "swap.nrrd", ramp, spaceDirections(swap, glm::dvec3(1.0))));
    EXPECT_TRUE(hasNote(loaded, "determinant -1")) << notesOf(loaded);
    expectWorldPositions(loaded.volume, [&](const glm::dvec3& ijk) { return swap * ijk; });
}

TEST(DatasetsOrientation, NrrdRejectsSpacesItCannotPlaceInThePatient) {
    const Volume ramp = rampVolume({2, 2, 2});
    const std::string sd = spaceDirections(glm::dmat3(1.0), glm::dvec3(1.0));
    expectRejected(writeNrrd(testDir() / "x.nrrd", ramp, "space: scanner-xyz\n" + sd),
                   {"space 'scanner-xyz' (scanner coordinates) is not supported"});
    expectRejected(
        writeNrrd(testDir() / "x.nrrd", ramp, "space: right-anterior-superior-time\n" + sd),
        {"space 'right-anterior-superior-time' has a time axis"});
    expectRejected(writeNrrd(testDir() / "x.nrrd", ramp, "space: up-down-sideways\n" + sd),
                   {"unknown space 'up-down-sideways'"});
    expectRejected(writeNrrd(testDir() / "x.nrrd", ramp, "space: RAS\nspacings: 1 1 1\n"),
                   {"'spacings' cannot place a grid in a named space"});
}

// ---- Sheared and degenerate grids ------------------------------------------------------------

TEST(DatasetsOrientation, ShearedGridWithRectangularSlices) {
    // A tilted gantry: k steps along (0, 0.3, 1), oblique to the slices of i and j.
    const Volume ramp = rampVolume(kDims);
    const fs::path file =
        writeNrrd(testDir() / "shear.nrrd", ramp,
                  "space: LPS\nspace directions: (0.7,0,0) (0,0.9,0) (0,0.3,1)\n");
    const LoadedVolume loaded = readVolume(file);
    ASSERT_FALSE(loaded.notes.empty());
    EXPECT_LT(glm::length(loaded.volume.direction()[0] - glm::dvec3(1, 0, 0)), 1e-12);
    EXPECT_LT(glm::length(loaded.volume.direction()[1] - glm::dvec3(0, 1, 0)), 1e-12);
}

TEST(DatasetsOrientation, RejectsSlicesThatAreNotRectangularAndDegenerateGrids) {
    const Volume ramp = rampVolume({2, 2, 2});
    expectRejected(
        writeNrrd(testDir() / "x.nrrd", ramp, "space directions: (1,0,0) (1,1,0) (0,0,1)\n"),
        {"axes i and j are 45 degrees apart, not orthogonal; leapscope cannot "
         "resample such a grid"});
    expectRejected(
        writeNrrd(testDir() / "x.nrrd", ramp, "space directions: (1,0,0) (0,1,0) (1,1,0)\n"),
        {"is degenerate: axis k lies in the plane of axes i and j"});
    expectRejected(
        writeNrrd(testDir() / "x.nrrd", ramp, "space directions: (1,0,0) (0,1,0) (0,nan,1)\n"),
        {"space directions 1 1 nan must be between"});
}

// ---- MetaImage orientation -------------------------------------------------------------------

fs::path writeMha(const fs::path& file, const Volume& v, const std::string& fields) {
    const glm::i64vec3 n = v.dims();
    writeFile(file, "ObjectType = Image\nNDims = 3\nBinaryData = True\n" + fields +
                        "DimSize = " + std::to_string(n.x) + " " + std::to_string(n.y) + " " +
                        std::to_string(n.z) +
                        "\nElementType = MET_SHORT\nElementDataFile = LOCAL\n" + bytesOf(v));
    return file;
}

// ITK's order: the direction of index axis i, then j's, then k's.
std::string transformMatrix(const glm::dmat3& m) {
    std::string out = "TransformMatrix =";
    for (int c = 0; c < 3; ++c) {
        for (int r = 0; r < 3; ++r) {
            out += ' ';
            out += f(m[c][r]);
        }
    }
    return out + "\n";
}

std::string spacingAndOffset() {
    return "Offset = " + f(kOrigin.x) + " " + f(kOrigin.y) + " " + f(kOrigin.z) +
           "\nElementSpacing = " + f(kSpacing.x) + " " + f(kSpacing.y) + " " + f(kSpacing.z) + "\n";
}

TEST(DatasetsOrientation, MetaImageTransformMatrixHoldsTheAxesOneAfterAnother) {
    test::Rng rng(21);
    const Volume ramp = rampVolume(kDims);
    for (const char* key : {"TransformMatrix", "Rotation", "Orientation"}) {
        const glm::dmat3 r = randomRotation(rng);
        std::string m = transformMatrix(r);
        m.replace(0, std::string("TransformMatrix").size(), key);
        const LoadedVolume loaded =
            readVolume(writeMha(testDir() / "r.mha", ramp, m + spacingAndOffset()));
        EXPECT_TRUE(loaded.notes.empty()) << notesOf(loaded);
        EXPECT_EQ(loaded.volume.spacing(), kSpacing);
        EXPECT_EQ(loaded.volume.origin(), kOrigin);
        expectWorldPositions(loaded.volume,
                             [&](const glm::dvec3& ijk) { return kOrigin + r * (ijk * kSpacing); });
    }
}

TEST(DatasetsOrientation, MetaImageReadsVtksFullHeadOrientation) {
    // VTK's FullHead.mhd: TransformMatrix = -1 0 0 0 1 0 0 0 -1 with AnatomicalOrientation LAS.
    const Volume ramp = rampVolume(kDims);
    const glm::dmat3 m(glm::dvec3(-1, 0, 0), glm::dvec3(0, 1, 0), glm::dvec3(0, 0, -1));
    const LoadedVolume loaded = readVolume(
        writeMha(testDir() / "head.mha", ramp,
                 transformMatrix(m) + "AnatomicalOrientation = LAS\n" + spacingAndOffset()));
    EXPECT_TRUE(loaded.volume.placement().axisAligned());
    EXPECT_TRUE(hasNote(loaded, "index axis i and k run against")) << notesOf(loaded);
    expectWorldPositions(loaded.volume,
                         [&](const glm::dvec3& ijk) { return kOrigin + m * (ijk * kSpacing); });
}

TEST(DatasetsOrientation, MetaImageMirroredMatrixReversesAxisK) {
    const Volume ramp = rampVolume(kDims);
    const glm::dmat3 swap(glm::dvec3(0, 1, 0), glm::dvec3(1, 0, 0), glm::dvec3(0, 0, 1));
    const LoadedVolume loaded =
        readVolume(writeMha(testDir() / "swap.mha", ramp,
                            "TransformMatrix = 0 1 0 1 0 0 0 0 1\n" + spacingAndOffset()));
    EXPECT_TRUE(hasNote(loaded, "determinant -1): index axis k was reversed")) << notesOf(loaded);
    expectWorldPositions(loaded.volume,
                         [&](const glm::dvec3& ijk) { return kOrigin + swap * (ijk * kSpacing); });
}

TEST(DatasetsOrientation, MetaImageAnatomicalOrientationMustAgreeWithTheMatrix) {
    const Volume ramp = rampVolume({2, 2, 2});
    const fs::path file = testDir() / "o.mha";
    // RAI is ITK's code for the identity: LPS.
    EXPECT_NO_THROW(readVolume(writeMha(file, ramp, "AnatomicalOrientation = RAI\n")));
    EXPECT_NO_THROW(readVolume(writeMha(file, ramp, "AnatomicalOrientation = R?I\n")));
    expectRejected(writeMha(file, ramp, "AnatomicalOrientation = RAS\n"),
                   {"AnatomicalOrientation 'RAS' disagrees with the identity direction (there is "
                    "no TransformMatrix) (ITK writes RAI for it)"});
    expectRejected(
        writeMha(file, ramp,
                 "TransformMatrix = 1 0 0 0 1 0 0 0 1\n"
                 "AnatomicalOrientation = LPS\n"),
        {"AnatomicalOrientation 'LPS' disagrees with TransformMatrix 1 0 0 0 1 0 0 0 1"});
    expectRejected(writeMha(file, ramp, "AnatomicalOrientation = RAX\n"),
                   {"AnatomicalOrientation 'RAX' has the letter 'X'"});
    expectRejected(writeMha(file, ramp, "AnatomicalOrientation = RA\n"),
                   {"AnatomicalOrientation 'RA' must be three letters"});
    expectRejected(writeMha(file, ramp, "AnatomicalOrientation = RLI\n"),
                   {"AnatomicalOrientation 'RLI' names one patient axis twice"});
    expectRejected(writeMha(file, ramp, "TransformMatrix = 2 0 0 0 1 0 0 0 1\n"),
                   {"TransformMatrix 2 0 0 0 1 0 0 0 1: the direction of index axis i has length "
                    "2, not 1"});
}

// ---- Round trips -----------------------------------------------------------------------------

// The direction a volume gets from `d`: Volume re-orthonormalises every direction it is given
// (checkedRotation), which is not exact to the bit even for a direction it made itself, so the
// file is exact when the loaded volume's direction is what `d` itself becomes.
glm::dmat3 directionFrom(const glm::dmat3& d) {
    return Volume(VoxelType::U8, {1, 1, 1}, glm::dvec3(1.0), glm::dvec3(0.0), d).direction();
}

TEST(DatasetsFormatsRoundTrip, RotatedVolumesRoundTripExactlyThroughEveryLayout) {
    test::Rng rng(31);
    for (const char* ext : {".nrrd", ".nhdr", ".mha", ".mhd"}) {
        for (bool compress : {false, true}) {
            for (VoxelType type : {VoxelType::I16, VoxelType::F32}) {
                SCOPED_TRACE(std::string(ext) + (compress ? " compressed " : " raw ") +
                             voxelTypeName(type));
                const glm::dvec3 spacing(rng.uniform(0.3, 3), rng.uniform(0.3, 3),
                                         rng.uniform(0.3, 3));
                const glm::dvec3 origin(rng.uniform(-300, 300), rng.uniform(-300, 300),
                                        rng.uniform(-300, 300));
                Volume original(type, {5, 4, 3}, spacing, origin, randomRotation(rng));
                for (int64_t i = 0; i < original.voxelCount(); ++i) {
                    original.setValue(i % 5, (i / 5) % 4, i / 20, rng.uniform(-1000, 1000));
                }
                VolumeSaveOptions options;
                options.compress = compress;
                const fs::path file = testDir() / (std::string("v") + ext);
                saveVolume(original, file, options);
                const LoadedVolume loaded = readVolume(file);
                EXPECT_TRUE(loaded.notes.empty()) << notesOf(loaded);
                EXPECT_EQ(loaded.volume.spacing(), original.spacing());
                EXPECT_EQ(loaded.volume.origin(), original.origin());
                EXPECT_EQ(loaded.volume.direction(), directionFrom(original.direction()));
                EXPECT_EQ(bytesOf(loaded.volume), bytesOf(original));
                for (const glm::dvec3 corner : {glm::dvec3(0), glm::dvec3(4, 3, 2)}) {
                    EXPECT_LT(glm::length(loaded.volume.placement().indexToWorld(corner) -
                                          original.placement().indexToWorld(corner)),
                              1e-12);
                }
            }
        }
    }
}

TEST(DatasetsFormatsRoundTrip, SpaceDirectionsOverruleExactPairsThatDisagree) {
    test::Rng rng(32);
    const fs::path dir = testDir();
    const Volume original(VoxelType::U8, {2, 2, 2}, {0.3, 0.7, 2.9}, glm::dvec3(0.0),
                          randomRotation(rng));
    saveVolume(original, dir / "v.nhdr");
    std::string header = test::readFile(dir / "v.nhdr");
    const size_t at = header.find("leapscope_spacing:=");
    ASSERT_NE(at, std::string::npos) << header;
    header.replace(at, header.find('\n', at) - at, "leapscope_spacing:=1 1 1");
    writeFile(dir / "v.nhdr", header);
    const Volume loaded = loadVolume(dir / "v.nhdr");
    for (int a = 0; a < 3; ++a) {
        EXPECT_NEAR(loaded.spacing()[a], original.spacing()[a], 1e-12);
        EXPECT_LT(glm::length(loaded.direction()[a] - original.direction()[a]), 1e-12);
    }
}

TEST(DatasetsFormatsRoundTrip, AxisAlignedHeadersNameLpsAndTheIdentity) {
    const fs::path dir = testDir();
    const Volume v(VoxelType::I16, {5, 4, 3}, {0.5, 0.75, 1.1}, {-10.3, 3.25, 100.125});
    saveVolume(v, dir / "v.nhdr");
    EXPECT_EQ(test::readFile(dir / "v.nhdr"),
              "NRRD0004\n# Written by leapscope\ntype: int16\ndimension: 3\n"
              "space: left-posterior-superior\nsizes: 5 4 3\n"
              "space directions: (0.5,0,0) (0,0.75,0) (0,0,1.1)\nkinds: domain domain domain\n"
              "endian: little\nencoding: raw\nspace origin: (-10.3,3.25,100.125)\n"
              "data file: v.raw\n");
    saveVolume(v, dir / "w.mhd");
    EXPECT_EQ(test::readFile(dir / "w.mhd"),
              "ObjectType = Image\nNDims = 3\nBinaryData = True\nBinaryDataByteOrderMSB = False\n"
              "CompressedData = False\nTransformMatrix = 1 0 0 0 1 0 0 0 1\n"
              "Offset = -10.3 3.25 100.125\nCenterOfRotation = 0 0 0\n"
              "AnatomicalOrientation = RAI\nElementSpacing = 0.5 0.75 1.1\nDimSize = 5 4 3\n"
              "ElementType = MET_SHORT\nElementDataFile = w.raw\n");
}

// ---- NRRD data in several files --------------------------------------------------------------

const std::string kNrrdRamp = "NRRD0004\ntype: int16\ndimension: 3\nsizes: 4 3 5\nendian: little\n";

TEST(DatasetsDataFiles, NrrdReadsOneFilePerSliceFromAPattern) {
    const fs::path dir = testDir();
    const Volume ramp = rampVolume(kDims);
    fs::create_directory(dir / "s");
    // Numbered backwards, 10 down to 2: slice k is file 10 - 2k.
    for (int64_t k = 0; k < 5; ++k) {
        char name[32];
        std::snprintf(name, sizeof name, "s/slice%03d.raw", int(10 - 2 * k));
        writeFile(dir / name, slicesOf(ramp, k));
    }
    writeFile(dir / "p.nhdr", kNrrdRamp + "encoding: raw\ndata file: s/slice%03d.raw 10 2 -2\n");
    EXPECT_EQ(bytesOf(loadVolume(dir / "p.nhdr")), bytesOf(ramp));
    // The same with the piece dimension said, and "%%" for a literal '%'.
    for (int64_t k = 0; k < 5; ++k) {
        writeFile(dir / ("100%_" + std::to_string(k) + ".raw"), slicesOf(ramp, k));
    }
    writeFile(dir / "q.nhdr", kNrrdRamp + "encoding: raw\ndata file: 100%%_%d.raw 0 4 1 2\n");
    EXPECT_EQ(bytesOf(loadVolume(dir / "q.nhdr")), bytesOf(ramp));
}

TEST(DatasetsDataFiles, NrrdReadsRowsAndSlabsCompressedWithSkipsInEachFile) {
    const fs::path dir = testDir();
    const Volume ramp = rampVolume(kDims);
    // One gzip file per row, each with two junk lines before the stream and 3 inflated bytes of
    // junk before the row: line skip and byte skip apply to every file.
    for (int64_t row = 0; row < 15; ++row) {
        writeFile(dir / ("row" + std::to_string(row) + ".gz"),
                  "junk\nmore junk\n" + test::compress("XYZ" + rowOf(ramp, row), true));
    }
    writeFile(dir / "rows.nhdr", kNrrdRamp +
                                     "encoding: gzip\nline skip: 2\nbyte skip: 3\n"
                                     "data file: row%d.gz 0 14 1 1\n");
    EXPECT_EQ(bytesOf(loadVolume(dir / "rows.nhdr")), bytesOf(ramp));
    // Pieces of the volume's own dimension: slabs of whole slices, here one slice each, raw with
    // the data at the end of each file (byte skip -1).
    for (int64_t k = 0; k < 5; ++k) {
        writeFile(dir / ("slab" + std::to_string(k) + ".raw"), "header?" + slicesOf(ramp, k));
    }
    writeFile(dir / "slabs.nhdr",
              kNrrdRamp + "encoding: raw\nbyte skip: -1\ndata file: slab%d.raw 0 4 1 3\n");
    EXPECT_EQ(bytesOf(loadVolume(dir / "slabs.nhdr")), bytesOf(ramp));
}

TEST(DatasetsDataFiles, NrrdReadsAListOfFiles) {
    const fs::path dir = testDir();
    const Volume ramp = rampVolume(kDims);
    fs::create_directory(dir / "d");
    std::string names;
    for (int64_t k = 0; k < 5; ++k) {
        const std::string name = "d/part " + std::to_string(k) + ".raw";  // names may hold spaces
        writeFile(dir / name, "line\n" + slicesOf(ramp, k));
        names += name + "\n";
    }
    writeFile(dir / "l.nhdr", kNrrdRamp + "encoding: raw\nline skip: 1\ndata file: LIST\n" + names);
    EXPECT_EQ(bytesOf(loadVolume(dir / "l.nhdr")), bytesOf(ramp));
    // LIST 3: slabs of whole slices, here one file with all of them; what follows the blank
    // line that ends the list is not a name.
    writeFile(dir / "all.gz", test::compress(bytesOf(ramp), true));
    writeFile(dir / "one.nhdr",
              kNrrdRamp + "encoding: gzip\ndata file: LIST 3\nall.gz\n\nignored after the list\n");
    EXPECT_EQ(bytesOf(loadVolume(dir / "one.nhdr")), bytesOf(ramp));
}

TEST(DatasetsDataFiles, NrrdByteSkipMinusOneAndLineSkipInAnAttachedHeader) {
    const fs::path dir = testDir();
    const Volume ramp = rampVolume({2, 2, 1});
    writeFile(dir / "a.nrrd",
              "NRRD0004\ntype: int16\ndimension: 3\nsizes: 2 2 1\nendian: little\n"
              "encoding: raw\nbyte skip: -1\n\nwhatever precedes the data" +
                  bytesOf(ramp));
    EXPECT_EQ(bytesOf(loadVolume(dir / "a.nrrd")), bytesOf(ramp));
    writeFile(dir / "b.nrrd",
              "NRRD0004\ntype: int16\ndimension: 3\nsizes: 2 2 1\nendian: little\n"
              "encoding: raw\nline skip: 2\n\none\ntwo\n" +
                  bytesOf(ramp));
    EXPECT_EQ(bytesOf(loadVolume(dir / "b.nrrd")), bytesOf(ramp));
}

TEST(DatasetsDataFiles, NrrdRejectsBrokenPiecesNamingTheFile) {
    const fs::path dir = testDir();
    const Volume ramp = rampVolume(kDims);
    fs::create_directory(dir / "h");
    for (int64_t k = 0; k < 5; ++k) {
        writeFile(dir / "h" / ("s" + std::to_string(k) + ".raw"), slicesOf(ramp, k));
        writeFile(dir / "h" / ("g" + std::to_string(k) + ".gz"),
                  test::compress(slicesOf(ramp, k), true));
    }
    const fs::path file = dir / "h" / "v.nhdr";
    const auto header = [&](const std::string& fields) {
        writeFile(file, kNrrdRamp + fields);
        return file;
    };
    fs::remove(dir / "h" / "s3.raw");
    expectRejected(header("encoding: raw\ndata file: s%d.raw 0 4 1\n"),
                   {"data file 's3.raw' does not exist"});
    writeFile(dir / "h" / "s3.raw", "short");
    expectRejected(header("encoding: raw\ndata file: s%d.raw 0 4 1\n"),
                   {"data needs 24 bytes but data file '" +
                    fs::weakly_canonical(dir / "h" / "s3.raw").string() + "' has 5"});
    writeFile(dir / "x.raw", slicesOf(ramp, 0));
    expectRejected(header("encoding: raw\ndata file: LIST\ns0.raw\ns1.raw\n../x.raw\ns3.raw\n"
                          "s4.raw\n"),
                   {"data file '../x.raw' is outside the header's folder"});
    const std::string g2 = test::compress(slicesOf(ramp, 2), true);
    writeFile(dir / "h" / "g2.gz", g2.substr(0, g2.size() - 6));
    expectRejected(header("encoding: gzip\ndata file: g%d.gz 0 4 1\n"),
                   {"compressed data are truncated after",
                    "in data file '" + fs::weakly_canonical(dir / "h" / "g2.gz").string() + "'"});
}

TEST(DatasetsDataFiles, NrrdRejectsBadPatternsAndLists) {
    const fs::path file = testDir() / "v.nhdr";
    const auto header = [&](const std::string& dataFile) {
        writeFile(file, kNrrdRamp + "encoding: raw\ndata file: " + dataFile + "\n");
        return file;
    };
    expectRejected(header("slice%s.raw 1 5 1"),
                   {"data file 'slice%s.raw' is not a file name pattern: its one conversion must "
                    "be %d"});
    expectRejected(header("s%d_%d.raw 1 5 1"), {"has more than one %d"});
    expectRejected(header("s%d.raw 1 5"), {"needs MIN MAX STEP [SUBDIM] after the pattern"});
    expectRejected(header("s%d.raw 1 5 0"),
                   {"data file numbers 1 to 5 by 0: the step must not be 0"});
    expectRejected(header("s%d.raw 1 5 -1"), {"the step goes away from the last number"});
    expectRejected(header("s%d.raw 1 2 1"),
                   {"data file pattern names 2 files but the sizes 4 3 5 need 5 (one per slice)"});
    expectRejected(header("s%d.raw 1 3 1 3"), {"need a number of files that divides the 5 slices"});
    expectRejected(header("s%d.raw 1 5 1 4"), {"pieces of 4 dimensions do not fit a 3-D volume"});
    expectRejected(header("LIST"), {"data file LIST is not followed by file names"});
    writeFile(file, kNrrdRamp + "encoding: raw\ndata file: LIST\na.raw\nb.raw\n");
    expectRejected(file, {"data file LIST names 2 files but the sizes 4 3 5 need 5"});
}

// ---- MetaImage data in several files ---------------------------------------------------------

const std::string kMetaRamp =
    "ObjectType = Image\nNDims = 3\nDimSize = 4 3 5\nElementType = MET_SHORT\n";

TEST(DatasetsDataFiles, MetaImageReadsListsOfSlicesAndVolumes) {
    const fs::path dir = testDir();
    const Volume ramp = rampVolume(kDims);
    std::string names;
    for (int64_t k = 0; k < 5; ++k) {
        const std::string name = "slice " + std::to_string(k) + ".raw";
        writeFile(dir / name, "HDR" + slicesOf(ramp, k));
        names += name + "\n";
    }
    // HeaderSize applies to each file, as MetaIO reads them.
    writeFile(dir / "l.mhd", kMetaRamp + "HeaderSize = 3\nElementDataFile = LIST\n" + names);
    EXPECT_EQ(bytesOf(loadVolume(dir / "l.mhd")), bytesOf(ramp));
    writeFile(dir / "l2.mhd", kMetaRamp + "HeaderSize = 3\nElementDataFile = LIST 2D\n" + names);
    EXPECT_EQ(bytesOf(loadVolume(dir / "l2.mhd")), bytesOf(ramp));
    writeFile(dir / "all.zraw", test::compress(bytesOf(ramp), false));
    writeFile(dir / "l3.mhd",
              kMetaRamp + "CompressedData = True\nElementDataFile = LIST 3D\nall.zraw\n");
    EXPECT_EQ(bytesOf(loadVolume(dir / "l3.mhd")), bytesOf(ramp));
}

TEST(DatasetsDataFiles, MetaImageReadsNumberedFiles) {
    const fs::path dir = testDir();
    const Volume ramp = rampVolume(kDims);
    for (int64_t k = 0; k < 5; ++k) {
        char name[32];
        std::snprintf(name, sizeof name, "im%03d.raw", int(1 + k));
        writeFile(dir / name, slicesOf(ramp, k));
        std::snprintf(name, sizeof name, "z %d.zraw", int(20 - 5 * k));
        writeFile(dir / name, test::compress(slicesOf(ramp, k), false));
    }
    // MetaIO's defaults: numbered from 1 by 1.
    writeFile(dir / "a.mhd", kMetaRamp + "ElementDataFile = im%03d.raw\n");
    EXPECT_EQ(bytesOf(loadVolume(dir / "a.mhd")), bytesOf(ramp));
    writeFile(dir / "b.mhd", kMetaRamp + "ElementDataFile = im%03d.raw 1 5 1\n");
    EXPECT_EQ(bytesOf(loadVolume(dir / "b.mhd")), bytesOf(ramp));
    // A name with a space, numbered downwards, compressed.
    writeFile(dir / "c.mhd",
              kMetaRamp + "CompressedData = True\nElementDataFile = z %d.zraw 20 0 -5\n");
    EXPECT_EQ(bytesOf(loadVolume(dir / "c.mhd")), bytesOf(ramp));
}

TEST(DatasetsDataFiles, MetaImageRejectsBadListsPatternsAndPieces) {
    const fs::path dir = testDir();
    const fs::path file = dir / "v.mhd";
    const auto header = [&](const std::string& rest) {
        writeFile(file, kMetaRamp + rest);
        return file;
    };
    expectRejected(header("ElementDataFile = LIST\n"),
                   {"ElementDataFile = LIST is not followed by file names"});
    expectRejected(header("ElementDataFile = LIST 4D\na.raw\n"),
                   {"must be LIST, LIST 2D or LIST 3D"});
    expectRejected(header("ElementDataFile = LIST\na.raw\nb.raw\n"),
                   {"ElementDataFile LIST names 2 files but the sizes 4 3 5 need 5 (one per "
                    "slice)"});
    expectRejected(header("ElementDataFile = im%s.raw 1 5 1\n"), {"is not a file name pattern"});
    expectRejected(header("ElementDataFile = im%03d.raw 1 9 1\n"),
                   {"ElementDataFile pattern names 9 files but the sizes 4 3 5 need 5"});
    expectRejected(header("ElementDataFile = im%03d.raw\n"),
                   {"data file 'im001.raw' does not exist"});
    const Volume ramp = rampVolume(kDims);
    for (int64_t k = 0; k < 5; ++k) {
        std::string name = "p";
        name += std::to_string(k) + ".raw";
        writeFile(dir / name, slicesOf(ramp, k).substr(k == 4 ? 1 : 0));  // the last one short
    }
    expectRejected(header("ElementDataFile = p%d.raw 0\n"),
                   {"data needs 24 bytes but data file '" +
                    fs::weakly_canonical(dir / "p4.raw").string() + "' has 23"});
}

// ---- MetaImage compressed sizes --------------------------------------------------------------

TEST(DatasetsDataFiles, MetaImageTakesTheStreamOverAShortCompressedDataSize) {
    const fs::path dir = testDir();
    const Volume ramp = rampVolume(kDims);
    const std::string z = test::compress(bytesOf(ramp), false);
    const auto write = [&](const std::string& name, uint64_t statedSize, const std::string& data) {
        writeFile(dir / name, kMetaRamp + "CompressedData = True\nCompressedDataSize = " +
                                  std::to_string(statedSize) + "\nElementDataFile = LOCAL\n" +
                                  data);
        return dir / name;
    };
    // As ITK and VTK read it: the zlib stream says where it ends.
    const LoadedVolume loaded = readVolume(write("short.mha", z.size() - 20, z));
    EXPECT_EQ(bytesOf(loaded.volume), bytesOf(ramp));
    EXPECT_TRUE(hasNote(loaded, "compressed data size, " + std::to_string(z.size() - 20) +
                                    " bytes, disagrees with the " + std::to_string(z.size()) +
                                    "-byte compressed stream"))
        << notesOf(loaded);
    const LoadedVolume exact = readVolume(write("exact.mha", z.size(), z));
    EXPECT_TRUE(exact.notes.empty()) << notesOf(exact);
    // A stream that really ends early is still refused, and so is a size beyond the file.
    expectRejected(write("cut.mha", 10, z.substr(0, z.size() - 8)),
                   {"compressed data are truncated after"});
    expectRejected(write("big.mha", z.size() + 1, z),
                   {"compressed data size " + std::to_string(z.size() + 1) + " exceeds the " +
                    std::to_string(z.size()) + " bytes after the header"});
}

}  // namespace
}  // namespace leapscope
