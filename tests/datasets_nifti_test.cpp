// NIfTI reading and writing (datasets/nifti.h): round trips through saveVolume() and loadVolume(),
// and foreign files built byte by byte from the format's own header structs (nifti1.h, nifti2.h),
// independent of the writer under test: qform only, sform over qform, left-handed grids, scaling,
// units, NIfTI-2, converted datatypes, and the files that must be refused.
#include "datasets/nifti.h"
#include "datasets/volume_io.h"
#include "tests/datasets_test_util.h"
#include "tests/test_util.h"
#include "tests/test_zlib.h"

#include <glm/geometric.hpp>
#include <glm/mat3x3.hpp>
#include <gtest/gtest.h>

#include <cmath>
#include <cstring>
#include <nifti/nifti1.h>
#include <nifti/nifti2.h>
#include <string>
#include <vector>

namespace leapscope {
namespace {

namespace fs = std::filesystem;
using test::expectRejected;
using test::hasNote;

using test::testDir;
using test::writeFile;

static_assert(sizeof(nifti_1_header) == 348 && sizeof(nifti_2_header) == 540);

// ---- Fixtures -----------------------------------------------------------------------------------

// A rotation by `angle` radians about `axis` (Rodrigues).
glm::dmat3 rotation(glm::dvec3 axis, double angle) {
    axis = glm::normalize(axis);
    const double c = std::cos(angle), s = std::sin(angle);
    const glm::dmat3 k(glm::dvec3(0, axis.z, -axis.y), glm::dvec3(-axis.z, 0, axis.x),
                       glm::dvec3(axis.y, -axis.x, 0));
    return glm::dmat3(1.0) + s * k + (1.0 - c) * k * k;
}

// A volume of random values of its type, rotated and moved.
Volume randomVolume(VoxelType type, uint64_t seed, glm::i64vec3 dims = {5, 4, 3}) {
    Volume v(type, dims, {0.7, 0.8, 1.25}, {-12.5, 30.25, 100.0}, rotation({1.0, 2.0, 3.0}, 0.7));
    test::Rng rng(seed);
    for (int64_t k = 0; k < dims.z; ++k) {
        for (int64_t j = 0; j < dims.y; ++j) {
            for (int64_t i = 0; i < dims.x; ++i) {
                double x = 0.0;
                switch (type) {
                    case VoxelType::U8:
                        x = rng.integer(0, 255);
                        break;
                    case VoxelType::U16:
                        x = rng.integer(0, 65535);
                        break;
                    case VoxelType::I16:
                        x = rng.integer(-32768, 32767);
                        break;
                    case VoxelType::F32:
                        x = float(rng.uniform(-1000.0, 1000.0));
                        break;
                }
                v.setValue(i, j, k, x);
            }
        }
    }
    return v;
}

template <typename T>
std::string pack(const std::vector<T>& values) {
    return std::string(reinterpret_cast<const char*>(values.data()), values.size() * sizeof(T));
}

// A NIfTI-1 single-file header: dims, datatype, 1 mm voxels, mm units, no qform or sform.
nifti_1_header header1(glm::i64vec3 dims, short datatype, short bitpix) {
    nifti_1_header h{};
    h.sizeof_hdr = 348;
    h.dim[0] = 3;
    for (int a = 0; a < 3; ++a) h.dim[a + 1] = short(dims[a]);
    for (int a = 4; a < 8; ++a) h.dim[a] = 1;
    h.datatype = datatype;
    h.bitpix = bitpix;
    for (int a = 0; a < 8; ++a) h.pixdim[a] = 1.0f;
    h.vox_offset = 352.0f;
    h.xyzt_units = NIFTI_UNITS_MM;
    std::memcpy(h.magic, "n+1", 4);
    return h;
}

std::string fileBytes(const nifti_1_header& h, const std::string& data) {
    return std::string(reinterpret_cast<const char*>(&h), sizeof h) + std::string(4, '\0') + data;
}

nifti_2_header header2(glm::i64vec3 dims, short datatype, short bitpix) {
    nifti_2_header h{};
    h.sizeof_hdr = 540;
    std::memcpy(h.magic, "n+2\0\r\n\032\n", 8);
    h.dim[0] = 3;
    for (int a = 0; a < 3; ++a) h.dim[a + 1] = dims[a];
    for (int a = 4; a < 8; ++a) h.dim[a] = 1;
    h.datatype = datatype;
    h.bitpix = bitpix;
    for (int a = 0; a < 8; ++a) h.pixdim[a] = 1.0;
    h.vox_offset = 544;
    h.xyzt_units = NIFTI_UNITS_MM;
    return h;
}

std::string fileBytes(const nifti_2_header& h, const std::string& data) {
    return std::string(reinterpret_cast<const char*>(&h), sizeof h) + std::string(4, '\0') + data;
}

// Sets the sform (code 1) to rows of a voxel-to-RAS affine.
void setSform(nifti_1_header& h, const double rows[3][4]) {
    h.sform_code = NIFTI_XFORM_SCANNER_ANAT;
    for (int c = 0; c < 4; ++c) {
        h.srow_x[c] = float(rows[0][c]);
        h.srow_y[c] = float(rows[1][c]);
        h.srow_z[c] = float(rows[2][c]);
    }
}

// Where voxel ijk of a RAS affine (rows, in file units) is in leapscope's world (LPS, mm).
glm::dvec3 lpsOf(const double rows[3][4], glm::dvec3 ijk, double mmPerUnit = 1.0) {
    glm::dvec3 ras;
    for (int r = 0; r < 3; ++r) {
        ras[r] = float(rows[r][0]) * ijk.x + float(rows[r][1]) * ijk.y + float(rows[r][2]) * ijk.z +
                 float(rows[r][3]);
    }
    return glm::dvec3(-ras.x, -ras.y, ras.z) * mmPerUnit;
}

void expectNear(const glm::dvec3& a, const glm::dvec3& b, double tolerance,
                const std::string& what) {
    EXPECT_LE(glm::length(a - b), tolerance)
        << what << ": (" << a.x << ", " << a.y << ", " << a.z << ") vs (" << b.x << ", " << b.y
        << ", " << b.z << ")";
}

std::string allNotes(const LoadedVolume& v) {
    std::string s;
    for (const std::string& n : v.notes) s += "\n  " + n;
    return s;
}

// 4 x 3 x 2 int16 voxels 0, 1, 2, ... (their linear index).
std::string rampI16() {
    std::vector<int16_t> v(24);
    for (int i = 0; i < 24; ++i) v[i] = int16_t(i);
    return pack(v);
}

// ---- Round trips --------------------------------------------------------------------------------

void expectSamePlacedVoxels(const Volume& a, const Volume& b) {
    ASSERT_EQ(a.dims(), b.dims());
    ASSERT_EQ(a.type(), b.type());
    const glm::i64vec3 n = a.dims();
    for (int64_t k = 0; k < n.z; ++k) {
        for (int64_t j = 0; j < n.y; ++j) {
            for (int64_t i = 0; i < n.x; ++i) {
                ASSERT_EQ(a.value(i, j, k), b.value(i, j, k)) << i << " " << j << " " << k;
                const glm::dvec3 ijk(i, j, k);
                expectNear(a.placement().indexToWorld(ijk), b.placement().indexToWorld(ijk), 1e-4,
                           "voxel world position");
            }
        }
    }
}

TEST(DatasetsNifti, RoundTripsEveryTypeRotatedRawAndCompressed) {
    const fs::path dir = testDir();
    uint64_t seed = 11;
    for (VoxelType type : {VoxelType::U8, VoxelType::U16, VoxelType::I16, VoxelType::F32}) {
        for (const char* name : {"v.nii", "v.nii.gz"}) {
            SCOPED_TRACE(std::string(voxelTypeName(type)) + " " + name);
            const Volume v = randomVolume(type, seed++);
            saveVolume(v, dir / name);
            const LoadedVolume back = readVolume(dir / name);
            EXPECT_EQ(back.format, "NIfTI-1");
            EXPECT_TRUE(back.notes.empty()) << allNotes(back);
            expectSamePlacedVoxels(v, back.volume);
            for (int a = 0; a < 3; ++a) {
                EXPECT_NEAR(back.volume.spacing()[a], v.spacing()[a], 1e-6);
                expectNear(back.volume.direction()[a], v.direction()[a], 1e-6, "direction");
            }
        }
    }
    // One gzip stream: the whole file inflates to header, extender and data.
    const std::string gz = test::readFile(dir / "v.nii.gz");
    ASSERT_GE(gz.size(), 2u);
    EXPECT_EQ(uint8_t(gz[0]), 0x1f);
    EXPECT_EQ(uint8_t(gz[1]), 0x8b);
    EXPECT_EQ(test::readFile(dir / "v.nii").size(), 352u + 5 * 4 * 3 * 4);
}

TEST(DatasetsNifti, AnAxisAlignedVolumeReadsBackExactlyAxisAligned) {
    const fs::path dir = testDir();
    Volume v(VoxelType::I16, {3, 4, 5}, {0.5, 0.75, 2.0}, {-1.5, 2.25, 8.0});
    v.setValue(1, 2, 3, -1000);
    saveVolume(v, dir / "a.nii.gz");
    const Volume back = loadVolume(dir / "a.nii.gz");
    EXPECT_TRUE(back.placement().axisAligned());
    EXPECT_EQ(back.spacing(), v.spacing());
    EXPECT_EQ(back.origin(), v.origin());
    EXPECT_EQ(back.value(1, 2, 3), -1000);
}

TEST(DatasetsNifti, RoundTripsBigEndianAndUpperCaseNames) {
    const fs::path dir = testDir();
    const Volume v = randomVolume(VoxelType::I16, 21);
    VolumeSaveOptions big;
    big.byteOrder = ByteOrder::Big;
    for (const char* name : {"BIG.NII", "BIG.NII.GZ"}) {
        SCOPED_TRACE(name);
        saveVolume(v, dir / name, big);
        expectSamePlacedVoxels(v, loadVolume(dir / name));
    }
    const std::string bytes = test::readFile(dir / "BIG.NII");
    ASSERT_GE(bytes.size(), 4u);
    EXPECT_EQ(bytes.substr(0, 4), std::string("\0\0\x01\x5c", 4));  // sizeof_hdr 348, big-endian
}

TEST(DatasetsNifti, WritesNifti2WhenAnAxisExceedsNifti1) {
    const fs::path dir = testDir();
    Volume v(VoxelType::U8, {40000, 1, 2}, {0.5, 1.0, 1.0});
    v.setValue(39999, 0, 1, 7);
    saveVolume(v, dir / "long.nii.gz");
    const LoadedVolume back = readVolume(dir / "long.nii.gz");
    EXPECT_EQ(back.format, "NIfTI-2");
    EXPECT_EQ(back.volume.dims(), v.dims());
    EXPECT_EQ(back.volume.value(39999, 0, 1), 7);
}

TEST(DatasetsNifti, AFailedSaveLeavesNothingBehind) {
    const fs::path dir = testDir();
    const Volume v(VoxelType::F32, {64, 64, 64});
    {
        test::FileSizeLimit limit(100000);
        EXPECT_THROW(saveVolume(v, dir / "full.nii"), FileError);
    }
    EXPECT_TRUE(test::listing(dir).empty());
}

// ---- Geometry of foreign files ------------------------------------------------------------------

TEST(DatasetsNifti, ReadsAQformOnlyFile) {
    const fs::path file = testDir() / "q.nii";
    nifti_1_header h = header1({4, 3, 2}, DT_INT16, 16);
    h.qform_code = NIFTI_XFORM_SCANNER_ANAT;
    h.quatern_d = float(std::sqrt(0.5));  // 90 degrees about z: i to +y, j to -x (RAS)
    h.qoffset_x = 10.0f, h.qoffset_y = 20.0f, h.qoffset_z = 30.0f;
    h.pixdim[0] = 1.0f;
    h.pixdim[1] = 2.0f, h.pixdim[2] = 3.0f, h.pixdim[3] = 4.0f;
    writeFile(file, fileBytes(h, rampI16()));
    const LoadedVolume v = readVolume(file);
    EXPECT_TRUE(v.notes.empty()) << allNotes(v);
    EXPECT_NEAR(v.volume.spacing().x, 2.0, 1e-6);
    EXPECT_NEAR(v.volume.spacing().y, 3.0, 1e-6);
    EXPECT_NEAR(v.volume.spacing().z, 4.0, 1e-6);
    for (int64_t i : {0, 3}) {
        for (int64_t j : {0, 2}) {
            for (int64_t k : {0, 1}) {
                // RAS (10 - 3j, 20 + 2i, 30 + 4k), in LPS:
                const glm::dvec3 expected(-10.0 + 3.0 * j, -20.0 - 2.0 * i, 30.0 + 4.0 * k);
                expectNear(v.volume.placement().indexToWorld(glm::dvec3(i, j, k)), expected, 1e-5,
                           "qform voxel");
                EXPECT_EQ(v.volume.value(i, j, k), double(i + 4 * (j + 3 * k)));
            }
        }
    }
}

TEST(DatasetsNifti, PrefersTheSformOverADifferentQform) {
    const fs::path file = testDir() / "s.nii";
    nifti_1_header h = header1({4, 3, 2}, DT_INT16, 16);
    h.qform_code = NIFTI_XFORM_SCANNER_ANAT;  // identity rotation at (100, 100, 100)
    h.qoffset_x = h.qoffset_y = h.qoffset_z = 100.0f;
    const glm::dmat3 r = rotation({0.3, -1.0, 0.5}, 1.1);
    double rows[3][4];
    const glm::dvec3 s(0.9, 1.1, 2.5), t(-20.0, 35.5, -60.25);
    for (int row = 0; row < 3; ++row) {
        for (int c = 0; c < 3; ++c) rows[row][c] = r[c][row] * s[c];
        rows[row][3] = t[row];
    }
    setSform(h, rows);
    writeFile(file, fileBytes(h, rampI16()));
    const Volume v = loadVolume(file);
    for (int64_t i : {0, 3}) {
        for (int64_t k : {0, 1}) {
            const glm::dvec3 ijk(i, 2, k);
            expectNear(v.placement().indexToWorld(ijk), lpsOf(rows, ijk), 1e-4, "sform voxel");
        }
    }
    EXPECT_NEAR(v.spacing().z, 2.5, 1e-6);
}

// Every voxel of a left-handed file keeps its value and its world position; the grid is
// reversed along i.
void expectReversedAlongI(const fs::path& file, const double rows[3][4]) {
    const LoadedVolume v = readVolume(file);
    EXPECT_TRUE(hasNote(v, "reversed along i")) << allNotes(v);
    EXPECT_NEAR(glm::determinant(v.volume.direction()), 1.0, 1e-9);
    for (int64_t i = 0; i < 4; ++i) {
        for (int64_t j : {0, 2}) {
            for (int64_t k : {0, 1}) {
                SCOPED_TRACE(std::to_string(i) + " " + std::to_string(j) + " " + std::to_string(k));
                const glm::dvec3 loaded(3 - i, j, k);
                EXPECT_EQ(v.volume.value(3 - i, j, k), double(i + 4 * (j + 3 * k)));
                expectNear(v.volume.placement().indexToWorld(loaded),
                           lpsOf(rows, glm::dvec3(i, j, k)), 1e-4, "reversed voxel");
            }
        }
    }
}

TEST(DatasetsNifti, ReversesALeftHandedSformAlongIKeepingWorldPositions) {
    const fs::path dir = testDir();
    // Radiological storage: i runs towards the left, x of RAS decreasing.
    const double radiological[3][4] = {{-0.8, 0, 0, 40.0}, {0, 0.9, 0, -30.0}, {0, 0, 1.5, 20.0}};
    nifti_1_header h = header1({4, 3, 2}, DT_INT16, 16);
    setSform(h, radiological);
    writeFile(dir / "radiological.nii", fileBytes(h, rampI16()));
    expectReversedAlongI(dir / "radiological.nii", radiological);

    // A rotated one with k reversed.
    const glm::dmat3 r = rotation({2.0, -1.0, 0.5}, 0.9);
    const glm::dvec3 s(0.6, 0.7, -1.8), t(5.0, -6.0, 7.0);
    double rows[3][4];
    for (int row = 0; row < 3; ++row) {
        for (int c = 0; c < 3; ++c) rows[row][c] = r[c][row] * s[c];
        rows[row][3] = t[row];
    }
    setSform(h, rows);
    writeFile(dir / "rotated.nii.gz", test::compress(fileBytes(h, rampI16()), true));
    expectReversedAlongI(dir / "rotated.nii.gz", rows);
}

TEST(DatasetsNifti, ReversesALeftHandedQformToo) {
    const fs::path file = testDir() / "qfac.nii";
    nifti_1_header h = header1({4, 3, 2}, DT_INT16, 16);
    h.qform_code = NIFTI_XFORM_SCANNER_ANAT;
    h.pixdim[0] = -1.0f;  // qfac: k reversed
    h.qoffset_x = 1.0f;
    writeFile(file, fileBytes(h, rampI16()));
    const double rows[3][4] = {{1, 0, 0, 1.0}, {0, 1, 0, 0}, {0, 0, -1, 0}};
    expectReversedAlongI(file, rows);
}

TEST(DatasetsNifti, PlacesAFileWithoutTransformsByPixdimWithANote) {
    const fs::path file = testDir() / "plain.nii";
    nifti_1_header h = header1({4, 3, 2}, DT_INT16, 16);
    h.pixdim[1] = 0.5f, h.pixdim[2] = 0.25f, h.pixdim[3] = 3.0f;
    writeFile(file, fileBytes(h, rampI16()));
    const LoadedVolume v = readVolume(file);
    EXPECT_TRUE(hasNote(v, "neither sform nor qform")) << allNotes(v);
    EXPECT_EQ(v.volume.spacing(), glm::dvec3(0.5, 0.25, 3.0));
    EXPECT_EQ(v.volume.origin(), glm::dvec3(0.0));
    EXPECT_EQ(v.volume.direction(),
              glm::dmat3(glm::dvec3(-1, 0, 0), glm::dvec3(0, -1, 0), glm::dvec3(0, 0, 1)));
}

TEST(DatasetsNifti, ScalesMetresAndMicrometresToMillimetres) {
    const fs::path dir = testDir();
    const double metres[3][4] = {{0.001, 0, 0, 0.1}, {0, 0.002, 0, 0.2}, {0, 0, 0.003, 0.3}};
    nifti_1_header h = header1({4, 3, 2}, DT_INT16, 16);
    setSform(h, metres);
    h.xyzt_units = NIFTI_UNITS_METER | NIFTI_UNITS_SEC;
    writeFile(dir / "m.nii", fileBytes(h, rampI16()));
    const LoadedVolume m = readVolume(dir / "m.nii");
    EXPECT_TRUE(hasNote(m, "metres")) << allNotes(m);
    expectNear(m.volume.spacing(), {1.0, 2.0, 3.0}, 1e-4, "spacing from metres");
    expectNear(m.volume.origin(), {-100.0, -200.0, 300.0}, 1e-3, "origin from metres");

    const double microns[3][4] = {{500, 0, 0, 0}, {0, 500, 0, 0}, {0, 0, 2000, 1000}};
    setSform(h, microns);
    h.xyzt_units = NIFTI_UNITS_MICRON;
    writeFile(dir / "um.nii", fileBytes(h, rampI16()));
    const LoadedVolume um = readVolume(dir / "um.nii");
    expectNear(um.volume.spacing(), {0.5, 0.5, 2.0}, 1e-9, "spacing from micrometres");
    expectNear(um.volume.origin(), {0.0, 0.0, 1.0}, 1e-9, "origin from micrometres");

    h.xyzt_units = 0;
    writeFile(dir / "unknown.nii", fileBytes(h, rampI16()));
    const LoadedVolume unknown = readVolume(dir / "unknown.nii");
    EXPECT_TRUE(hasNote(unknown, "millimetres assumed")) << allNotes(unknown);
    expectNear(unknown.volume.spacing(), {500.0, 500.0, 2000.0}, 1e-9, "spacing as mm");
}

TEST(DatasetsNifti, ReorthonormalisesAxesOffByRoundingWithANote) {
    const fs::path file = testDir() / "almost.nii";
    const double rows[3][4] = {{1, 2e-5, 0, 0}, {0, 1, 0, 0}, {0, 0, 1, 0}};
    nifti_1_header h = header1({4, 3, 2}, DT_INT16, 16);
    setSform(h, rows);
    writeFile(file, fileBytes(h, rampI16()));
    const LoadedVolume v = readVolume(file);
    EXPECT_TRUE(hasNote(v, "not quite orthogonal")) << allNotes(v);
    expectNear(v.volume.placement().indexToWorld({3, 2, 1}), lpsOf(rows, {3, 2, 1}), 1e-3,
               "nearly orthogonal voxel");
}

TEST(DatasetsNifti, ReadsAFileWithAHeaderExtension) {
    const fs::path file = testDir() / "ext.nii";
    nifti_1_header h = header1({4, 3, 2}, DT_INT16, 16);
    h.vox_offset = 368.0f;  // extender, then one 16-byte comment extension
    std::string bytes(reinterpret_cast<const char*>(&h), sizeof h);
    bytes += std::string("\x01\0\0\0", 4);
    const int32_t ext[2] = {16, 6};  // esize, ecode 6: a comment
    bytes += std::string(reinterpret_cast<const char*>(ext), 8) + std::string("comment\0", 8);
    writeFile(file, bytes + rampI16());
    const Volume v = loadVolume(file);
    EXPECT_EQ(v.value(3, 2, 1), 23.0);
}

// ---- Values -------------------------------------------------------------------------------------

TEST(DatasetsNifti, AppliesSlopeAndInterceptKeepingIntegersWhereTheyFit) {
    const fs::path dir = testDir();
    nifti_1_header h = header1({4, 3, 2}, DT_INT16, 16);
    h.scl_slope = 2.0f;
    h.scl_inter = -1024.0f;
    writeFile(dir / "i16.nii", fileBytes(h, rampI16()));
    const LoadedVolume kept = readVolume(dir / "i16.nii");
    EXPECT_EQ(kept.volume.type(), VoxelType::I16);
    EXPECT_EQ(kept.volume.value(3, 2, 1), 2.0 * 23 - 1024);
    EXPECT_TRUE(hasNote(kept, "scl_slope 2 and scl_inter -1024")) << allNotes(kept);

    h.scl_slope = 0.5f;  // halves: not integers
    writeFile(dir / "half.nii", fileBytes(h, rampI16()));
    const Volume half = loadVolume(dir / "half.nii");
    EXPECT_EQ(half.type(), VoxelType::F32);
    EXPECT_EQ(half.value(1, 0, 0), 0.5 - 1024);

    // uint16 CT with an intercept: negative values, but int16 holds them.
    nifti_1_header u = header1({4, 3, 2}, DT_UINT16, 16);
    u.scl_slope = 1.0f;
    u.scl_inter = -1024.0f;
    std::vector<uint16_t> raw(24, 0);
    raw[23] = 4095;
    writeFile(dir / "u16.nii", fileBytes(u, pack(raw)));
    const Volume ct = loadVolume(dir / "u16.nii");
    EXPECT_EQ(ct.type(), VoxelType::I16);
    EXPECT_EQ(ct.value(0, 0, 0), -1024.0);
    EXPECT_EQ(ct.value(3, 2, 1), 3071.0);

    h.scl_slope = 1.0f;  // (1, 0): no scaling, no note
    h.scl_inter = 0.0f;
    writeFile(dir / "unit.nii", fileBytes(h, rampI16()));
    const LoadedVolume unit = readVolume(dir / "unit.nii");
    EXPECT_FALSE(hasNote(unit, "scl_slope")) << allNotes(unit);
    EXPECT_EQ(unit.volume.value(3, 2, 1), 23.0);

    h.scl_slope = NAN;
    writeFile(dir / "nan.nii", fileBytes(h, rampI16()));
    const LoadedVolume nan = readVolume(dir / "nan.nii");
    EXPECT_TRUE(hasNote(nan, "scl_slope nan is not finite: ignored")) << allNotes(nan);
    EXPECT_EQ(nan.volume.value(3, 2, 1), 23.0);
}

TEST(DatasetsNifti, ConvertsOtherDatatypes) {
    const fs::path dir = testDir();
    std::vector<int8_t> s8(24);
    for (int i = 0; i < 24; ++i) s8[i] = int8_t(-100 + 8 * i);
    writeFile(dir / "i8.nii", fileBytes(header1({4, 3, 2}, DT_INT8, 8), pack(s8)));
    const LoadedVolume i8 = readVolume(dir / "i8.nii");
    EXPECT_EQ(i8.volume.type(), VoxelType::I16);
    EXPECT_EQ(i8.volume.value(0, 0, 0), -100.0);
    EXPECT_TRUE(hasNote(i8, "int8 voxels stored as i16")) << allNotes(i8);

    std::vector<int32_t> s32(24, -2000);
    writeFile(dir / "small.nii", fileBytes(header1({4, 3, 2}, DT_INT32, 32), pack(s32)));
    EXPECT_EQ(loadVolume(dir / "small.nii").type(), VoxelType::I16);
    s32[5] = 16777217;  // 2^24 + 1: float rounds it
    writeFile(dir / "big.nii", fileBytes(header1({4, 3, 2}, DT_INT32, 32), pack(s32)));
    const LoadedVolume big = readVolume(dir / "big.nii");
    EXPECT_EQ(big.volume.type(), VoxelType::F32);
    EXPECT_EQ(big.volume.value(1, 1, 0), 16777216.0);
    EXPECT_TRUE(hasNote(big, "int32 voxels stored as f32 (1 values were rounded)"))
        << allNotes(big);

    std::vector<double> f64(24, 0.25);
    f64[0] = 1e300;  // beyond float: clamped as Volume's f32 policy says
    f64[1] = 0.1;    // rounded
    writeFile(dir / "f64.nii", fileBytes(header1({4, 3, 2}, DT_FLOAT64, 64), pack(f64)));
    const LoadedVolume d = readVolume(dir / "f64.nii");
    EXPECT_EQ(d.volume.type(), VoxelType::F32);
    EXPECT_EQ(d.volume.value(0, 0, 0), double(kMaxVoxelMagnitude));
    EXPECT_EQ(d.volume.value(1, 0, 0), double(0.1f));
    EXPECT_EQ(d.volume.value(2, 0, 0), 0.25);
    EXPECT_TRUE(hasNote(d, "float64 voxels stored as f32 (1 values were rounded)")) << allNotes(d);
    EXPECT_TRUE(hasNote(d, "1 f32 voxels were not finite or beyond")) << allNotes(d);
}

TEST(DatasetsNifti, KeepsNonFiniteFloatsForTheSanitizePolicy) {
    const fs::path file = testDir() / "nan.nii";
    std::vector<float> f(24, 1.0f);
    f[0] = NAN;
    f[1] = INFINITY;
    writeFile(file, fileBytes(header1({4, 3, 2}, DT_FLOAT32, 32), pack(f)));
    const LoadedVolume v = readVolume(file);
    EXPECT_EQ(v.volume.value(0, 0, 0), -double(kMaxVoxelMagnitude));  // not libnifti's 0
    EXPECT_EQ(v.volume.value(1, 0, 0), double(kMaxVoxelMagnitude));
    EXPECT_EQ(v.volume.sanitizedVoxels(), 2);
}

TEST(DatasetsNifti, ReadsNifti2) {
    const fs::path dir = testDir();
    nifti_2_header h = header2({4, 3, 2}, DT_FLOAT64, 64);
    h.sform_code = NIFTI_XFORM_SCANNER_ANAT;
    const double rows[3][4] = {{0, 0, 1.5, 10}, {0.5, 0, 0, -20}, {0, 0.75, 0, 30}};
    for (int c = 0; c < 4; ++c) {
        h.srow_x[c] = rows[0][c];
        h.srow_y[c] = rows[1][c];
        h.srow_z[c] = rows[2][c];
    }
    std::vector<double> values(24);
    for (int i = 0; i < 24; ++i) values[i] = 0.5 * i;
    writeFile(dir / "two.nii", fileBytes(h, pack(values)));
    writeFile(dir / "two.nii.gz", test::compress(fileBytes(h, pack(values)), true));
    for (const char* name : {"two.nii", "two.nii.gz"}) {
        SCOPED_TRACE(name);
        const LoadedVolume v = readVolume(dir / name);
        EXPECT_EQ(v.format, "NIfTI-2");
        EXPECT_EQ(v.volume.type(), VoxelType::F32);
        EXPECT_EQ(v.volume.value(3, 2, 1), 11.5);
        expectNear(v.volume.placement().indexToWorld({3, 2, 1}), lpsOf(rows, {3, 2, 1}), 1e-9,
                   "NIfTI-2 voxel");
    }
}

// ---- Rejects ------------------------------------------------------------------------------------

TEST(DatasetsNifti, RejectsTruncatedAndOverlongData) {
    const fs::path dir = testDir();
    const nifti_1_header h = header1({4, 3, 2}, DT_INT16, 16);  // 48 bytes
    writeFile(dir / "short.nii", fileBytes(h, rampI16().substr(0, 40)));
    expectRejected(dir / "short.nii",
                   "data needs 48 bytes but the file has 40 after vox_offset 352");
    writeFile(dir / "long.nii", fileBytes(h, rampI16() + "xx"));
    expectRejected(dir / "long.nii", "data needs 48 bytes but the file has 50");
    writeFile(dir / "cut.nii", fileBytes(h, "").substr(0, 350));
    expectRejected(dir / "cut.nii",
                   "data start at byte 352 (vox_offset) but the file has only 350");
}

TEST(DatasetsNifti, RejectsTruncatedOverlongAndCorruptGzip) {
    const fs::path dir = testDir();
    const nifti_1_header h = header1({64, 64, 16}, DT_INT16, 16);
    std::vector<int16_t> data(64 * 64 * 16);
    test::Rng rng(5);
    for (int16_t& v : data) v = int16_t(rng.integer(-1000, 1000));
    const std::string whole = test::compress(fileBytes(h, pack(data)), true);
    writeFile(dir / "half.nii.gz", whole.substr(0, whole.size() / 2));
    expectRejected(dir / "half.nii.gz", "compressed data end after");
    writeFile(dir / "notrailer.nii.gz", whole.substr(0, whole.size() - 4));
    expectRejected(dir / "notrailer.nii.gz",
                   "compressed data are corrupt or truncated at their end");
    writeFile(dir / "long.nii.gz", test::compress(fileBytes(h, pack(data) + "extra"), true));
    expectRejected(dir / "long.nii.gz", "compressed data hold more than the 131424 bytes");
    std::string corrupt = whole;
    for (size_t i = whole.size() / 2; i < whole.size() / 2 + 60; ++i) {
        corrupt[i] = char(corrupt[i] ^ 0x5a);
    }
    writeFile(dir / "corrupt.nii.gz", corrupt);
    expectRejected(dir / "corrupt.nii.gz", "compressed data are corrupt");
}

TEST(DatasetsNifti, RejectsFilesThatAreNotNifti) {
    const fs::path dir = testDir();
    writeFile(dir / "text.nii", "hello, this is not a volume\n");
    expectRejected(dir / "text.nii",
                   "not a NIfTI file: it does not start with a NIfTI-1 or NIfTI-2 header (the file "
                   "has only 28 bytes)");
    writeFile(dir / "zipped.nii",
              test::compress(fileBytes(header1({4, 3, 2}, DT_INT16, 16), rampI16()), true));
    expectRejected(dir / "zipped.nii", "its content is gzip-compressed: name it .nii.gz");
    nifti_1_header pair = header1({4, 3, 2}, DT_INT16, 16);
    std::memcpy(pair.magic, "ni1", 4);
    writeFile(dir / "pair.nii", fileBytes(pair, rampI16()));
    expectRejected(dir / "pair.nii", "the first half of a .hdr/.img pair");
    std::memset(pair.magic, 0, 4);
    writeFile(dir / "analyze.nii", fileBytes(pair, rampI16()));
    expectRejected(dir / "analyze.nii", "no NIfTI magic");
    writeFile(dir / "v.hdr", fileBytes(header1({4, 3, 2}, DT_INT16, 16), ""));
    expectRejected(dir / "v.hdr", ".hdr/.img pairs are not supported");
    expectRejected(dir / "absent.nii.gz", "file does not exist");
}

TEST(DatasetsNifti, RejectsOtherDimensionCounts) {
    const fs::path dir = testDir();
    nifti_1_header h = header1({4, 3, 1}, DT_INT16, 16);
    h.dim[0] = 2;
    writeFile(dir / "flat.nii", fileBytes(h, rampI16().substr(0, 24)));
    expectRejected(dir / "flat.nii", "a 2-D image (dim[0] = 2): leapscope reads 3-D volumes");
    h = header1({4, 3, 2}, DT_INT16, 16);
    h.dim[0] = 4;
    h.dim[4] = 5;
    writeFile(dir / "time.nii", fileBytes(h, rampI16()));
    expectRejected(dir / "time.nii", "dimension 4 has 5 entries (a time series");
    h.dim[4] = 1;  // 4-D and 5-D with extra dimensions of 1 are volumes
    h.dim[0] = 5;
    writeFile(dir / "five.nii", fileBytes(h, rampI16()));
    EXPECT_EQ(loadVolume(dir / "five.nii").dims(), glm::i64vec3(4, 3, 2));
    h.dim[2] = 0;
    writeFile(dir / "zero.nii", fileBytes(h, rampI16()));
    expectRejected(dir / "zero.nii", "dimensions 4 0 2 must all be positive");
}

TEST(DatasetsNifti, RejectsUnsupportedDatatypes) {
    const fs::path dir = testDir();
    writeFile(dir / "rgb.nii", fileBytes(header1({4, 3, 2}, DT_RGB24, 24), std::string(72, 'x')));
    expectRejected(dir / "rgb.nii", "datatype RGB24 (128) is not supported (leapscope reads");
    writeFile(dir / "cx.nii",
              fileBytes(header1({4, 3, 2}, DT_COMPLEX64, 64), std::string(192, '\0')));
    expectRejected(dir / "cx.nii", "datatype COMPLEX64 (32) is not supported");
    writeFile(dir / "odd.nii", fileBytes(header1({4, 3, 2}, 3, 16), rampI16()));
    expectRejected(dir / "odd.nii", "datatype 3 is not a NIfTI datatype");
}

TEST(DatasetsNifti, RejectsHugeDimensionsWithoutAllocating) {
    const fs::path dir = testDir();
    // 32767^3 floats are 140 TB; the file has no data at all.
    writeFile(dir / "huge.nii", fileBytes(header1({32767, 32767, 32767}, DT_FLOAT32, 32), ""));
    expectRejected(dir / "huge.nii",
                   "data needs 140724603846652 bytes but the file has 0 after vox_offset 352");
    writeFile(dir / "huge.nii.gz",
              test::compress(fileBytes(header1({2048, 2048, 2048}, DT_FLOAT32, 32), ""), true));
    expectRejected(dir / "huge.nii.gz",
                   "bytes of compressed data cannot inflate to the 34359738720 bytes the header "
                   "describes");
    writeFile(dir / "overflow.nii",
              fileBytes(header2({4000000000, 4000000000, 4000000000}, DT_FLOAT32, 32), ""));
    expectRejected(dir / "overflow.nii",
                   "dimensions 4000000000 4000000000 4000000000 of 4-byte voxels overflow a "
                   "64-bit byte count");
}

TEST(DatasetsNifti, RejectsNonFiniteTransformsAndBadPixdim) {
    const fs::path dir = testDir();
    double rows[3][4] = {{1, 0, 0, 0}, {0, 1, 0, 0}, {0, 0, 1, 0}};
    rows[1][3] = NAN;
    nifti_1_header h = header1({4, 3, 2}, DT_INT16, 16);
    setSform(h, rows);
    h.qform_code = NIFTI_XFORM_SCANNER_ANAT;  // a valid qform does not excuse the sform
    writeFile(dir / "nan.nii", fileBytes(h, rampI16()));
    expectRejected(dir / "nan.nii", "the sform has a non-finite entry (NaN or Inf)");

    h = header1({4, 3, 2}, DT_INT16, 16);
    h.qform_code = NIFTI_XFORM_SCANNER_ANAT;
    h.quatern_c = NAN;
    writeFile(dir / "q.nii", fileBytes(h, rampI16()));
    expectRejected(dir / "q.nii", "the qform has a non-finite entry");
    h.quatern_c = 0.0f;
    h.pixdim[2] = -1.0f;
    writeFile(dir / "pix.nii", fileBytes(h, rampI16()));
    expectRejected(dir / "pix.nii", "pixdim 1 -1 1 must be positive (the qform's voxel size)");

    const double zero[3][4] = {{1, 0, 0, 0}, {0, 0, 0, 0}, {0, 0, 1, 0}};
    setSform(h, zero);
    writeFile(dir / "flat.nii", fileBytes(h, rampI16()));
    expectRejected(dir / "flat.nii", "sform voxel spacing 1 0 1 must be between");

    h = header1({4, 3, 2}, DT_INT16, 16);
    h.vox_offset = 100.0f;
    writeFile(dir / "offset.nii", fileBytes(h, rampI16()));
    expectRejected(dir / "offset.nii",
                   "vox_offset 100 must be a whole number of bytes, at least 348");
}

TEST(DatasetsNifti, ResamplesATiltedSformAndRejectsOtherShears) {
    const fs::path dir = testDir();
    // Orthogonal rows and columns, slices stepping sideways: a tilted gantry's stack, resampled
    // onto a regular grid 1 mm between slices, with columns reaching the far edge of the slices'
    // union (3.3 mm: 5 columns, the last one fill).
    const double tilted[3][4] = {{1, 0, 0.3, 0}, {0, 1, 0, 0}, {0, 0, 1, 0}};
    nifti_1_header h = header1({4, 3, 2}, DT_INT16, 16);
    setSform(h, tilted);
    writeFile(dir / "tilted.nii", fileBytes(h, rampI16()));
    const LoadedVolume got = readVolume(dir / "tilted.nii");
    EXPECT_EQ(got.volume.dims(), glm::i64vec3(5, 3, 2));
    EXPECT_DOUBLE_EQ(got.volume.spacing().z, 1.0);
    bool resampled = false;
    for (const std::string& n : got.notes) resampled |= n.find("gantry tilt or shear") != n.npos;
    EXPECT_TRUE(resampled);

    const double skewed[3][4] = {{1, 0.2, 0, 0}, {0, 1, 0, 0}, {0, 0, 1, 0}};
    setSform(h, skewed);
    writeFile(dir / "skewed.nii", fileBytes(h, rampI16()));
    expectRejected(dir / "skewed.nii", "the sform's i and j axes are not orthogonal");

    const double flat[3][4] = {{1, 0, 1, 0}, {0, 1, 0, 0}, {0, 0, 0, 0}};  // k along i
    setSform(h, flat);
    writeFile(dir / "flat.nii", fileBytes(h, rampI16()));
    expectRejected(dir / "flat.nii", "the sform's k axis lies in the plane of its i and j axes");
}

TEST(DatasetsNifti, DispatchNamesTheNiftiExtensions) {
    const fs::path dir = testDir();
    writeFile(dir / "v.vti", "<VTKFile/>");
    expectRejected(dir / "v.vti",
                   "unknown volume file extension '.vti' (leapscope reads .nrrd, .nhdr, .mhd, "
                   ".mha, .nii and .nii.gz files, and DICOM files and folders)");
    writeFile(dir / "v.img", "");
    expectRejected(dir / "v.img", ".hdr/.img pairs are not supported");
    EXPECT_THROW(saveVolume(Volume(VoxelType::U8, {1, 1, 1}), dir / "v.hdr"), VolumeFileError);
    EXPECT_EQ(test::listing(dir), (std::set<std::string>{"v.img", "v.vti"}));
}

}  // namespace
}  // namespace leapscope
