// Writes the seed inputs of the fuzz targets (tests/fuzz/corpus/TARGET/seed-*), each in the
// target's input layout (a variant byte first for the volume and DICOM targets), from files that
// leapscope's own writers and the tests' DICOM writer make, plus hand-written headers for what
// the writers never produce (lists, patterns, byte skips). The seeds are kept in the repository;
// run this (`leapscope_fuzz_make_corpus tests/fuzz/corpus`) only to remake them. Inputs that
// once found a bug sit beside the seeds as crash-*, and are never remade.
#include "app/findings.h"
#include "datasets/nifti.h"
#include "datasets/synthetic.h"
#include "datasets/volume_io.h"
#include "navigation/centerline.h"
#include "navigation/recorded_path.h"
#include "tests/dicom_writer.h"

#include <glm/gtc/quaternion.hpp>

#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <iterator>
#include <string>
#include <vector>

namespace fs = std::filesystem;
using namespace leapscope;

namespace {

fs::path gOut, gTmp;

std::string readAll(const fs::path& p) {
    std::ifstream in(p, std::ios::binary);
    return std::string((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
}

void seed(const std::string& target, const std::string& name, const std::string& bytes) {
    fs::create_directories(gOut / target);
    std::ofstream(gOut / target / ("seed-" + name), std::ios::binary) << bytes;
}

// A variant byte, then the content.
std::string variant(int v, const std::string& content) { return std::string(1, char(v)) + content; }

// Detached: the header, a blank line, the data file.
std::string detached(const fs::path& header, const fs::path& data) {
    std::string h = readAll(header);
    if (h.empty() || h.back() != '\n') h += '\n';
    return variant(1, h + "\n" + readAll(data));
}

// Small volumes of every voxel type, with values that vary.
Volume smallVolume(VoxelType type, glm::i64vec3 dims, bool rotated) {
    glm::dmat3 dir(1.0);
    if (rotated) {
        const double c = std::cos(0.3), s = std::sin(0.3);
        dir = glm::dmat3(c, s, 0, -s, c, 0, 0, 0, 1);
    }
    Volume v(type, dims, {0.7, 0.8, 1.25}, {-10.0, 5.0, 2.5}, dir);
    for (int64_t k = 0; k < dims.z; ++k)
        for (int64_t j = 0; j < dims.y; ++j)
            for (int64_t i = 0; i < dims.x; ++i)
                v.setValue(i, j, k, double(i * 7 + j * 3 + k * 11));
    return v;
}

void volumeSeeds() {
    const Volume u8 = smallVolume(VoxelType::U8, {3, 2, 2}, false);
    const Volume i16 = smallVolume(VoxelType::I16, {4, 3, 2}, true);
    const Volume f32 = smallVolume(VoxelType::F32, {2, 2, 3}, false);
    const Volume u16 = smallVolume(VoxelType::U16, {2, 3, 2}, false);
    VolumeSaveOptions gz;
    gz.compress = true;
    VolumeSaveOptions big;
    big.byteOrder = ByteOrder::Big;

    // NRRD: attached raw and gzip, big-endian, rotated; detached raw and gzip.
    saveNrrd(u8, gTmp / "a.nrrd");
    seed("nrrd", "u8-raw", variant(0, readAll(gTmp / "a.nrrd")));
    saveNrrd(i16, gTmp / "b.nrrd", gz);
    seed("nrrd", "i16-gzip-rotated", variant(0, readAll(gTmp / "b.nrrd")));
    saveNrrd(f32, gTmp / "c.nrrd", big);
    seed("nrrd", "f32-big-endian", variant(0, readAll(gTmp / "c.nrrd")));
    saveNrrd(u16, gTmp / "data.nhdr");
    seed("nrrd", "u16-detached", detached(gTmp / "data.nhdr", gTmp / "data.raw"));
    fs::remove(gTmp / "data.nhdr");
    fs::remove(gTmp / "data.raw");
    saveNrrd(i16, gTmp / "data.nhdr", gz);
    seed("nrrd", "i16-detached-gzip", detached(gTmp / "data.nhdr", gTmp / "data.raw.gz"));
    // What the writer never writes: a slice pattern, a list, skips, axis mins and spacings.
    const std::string slice(6, '\x05');
    seed("nrrd", "pattern",
         variant(1,
                 "NRRD0004\ntype: uint8\ndimension: 3\nsizes: 3 2 3\nspacings: 1 1 2\n"
                 "encoding: raw\ndata file: s%d.raw 0 2 1 2\n\n" +
                     slice));
    seed("nrrd", "list",
         variant(1,
                 "NRRD0005\ntype: uint8\ndimension: 3\nsizes: 3 2 3\n"
                 "space: right-anterior-superior\nspace directions: (1,0,0) (0,1,0) (0,0,1)\n"
                 "space origin: (1,2,3)\nencoding: raw\ndata file: LIST 2\ns0.raw\ns1.raw\n"
                 "s2.raw\n\n" +
                     slice));
    seed("nrrd", "skips",
         variant(0,
                 "NRRD0004\ntype: short\ndimension: 3\nsizes: 2 1 1\nendian: big\n"
                 "axis mins: 0 0 0\nspacings: 0.5 0.5 0.5\nencoding: raw\nline skip: 1\n"
                 "byte skip: -1\n\nskipped line\n\x01\x02\x03\x04"));

    // MetaImage: attached raw and compressed, detached raw and compressed, a slice list.
    saveMetaImage(u8, gTmp / "a.mha");
    seed("metaimage", "u8-raw", variant(0, readAll(gTmp / "a.mha")));
    saveMetaImage(i16, gTmp / "b.mha", gz);
    seed("metaimage", "i16-compressed-rotated", variant(0, readAll(gTmp / "b.mha")));
    saveMetaImage(f32, gTmp / "c.mha", big);
    seed("metaimage", "f32-msb", variant(0, readAll(gTmp / "c.mha")));
    for (const char* f : {"data.nhdr", "data.raw", "data.raw.gz"}) fs::remove(gTmp / f);
    saveMetaImage(u16, gTmp / "data.mhd");
    seed("metaimage", "u16-detached", detached(gTmp / "data.mhd", gTmp / "data.raw"));
    fs::remove(gTmp / "data.mhd");
    fs::remove(gTmp / "data.raw");
    saveMetaImage(i16, gTmp / "data.mhd", gz);
    seed("metaimage", "i16-detached-compressed", detached(gTmp / "data.mhd", gTmp / "data.zraw"));
    seed("metaimage", "list",
         variant(1,
                 "ObjectType = Image\nNDims = 3\nDimSize = 3 2 3\nElementType = MET_UCHAR\n"
                 "ElementSpacing = 1 1 2\nOffset = 0 0 0\nTransformMatrix = 1 0 0 0 1 0 0 0 1\n"
                 "AnatomicalOrientation = RAI\nHeaderSize = 0\nElementDataFile = LIST 2D\n"
                 "s0.raw\ns1.raw\ns2.raw\n\n" +
                     slice));

    // NIfTI: raw, the content the target compresses, a real .nii.gz; NIfTI-1 and NIfTI-2.
    saveNifti(i16, gTmp / "a.nii");
    seed("nifti", "i16-nifti1", variant(0, readAll(gTmp / "a.nii")));
    seed("nifti", "i16-nifti1-gzipped-by-target", variant(1, readAll(gTmp / "a.nii")));
    saveNifti(f32, gTmp / "b.nii.gz");
    seed("nifti", "f32-gz", variant(2, readAll(gTmp / "b.nii.gz")));
    const Volume tall = smallVolume(VoxelType::U8, {1, 1, 40000}, false);
    saveNifti(tall, gTmp / "c.nii.gz");  // an axis beyond 32767: NIfTI-2 (compressed: 40 KB raw)
    seed("nifti", "u8-nifti2-gz", variant(2, readAll(gTmp / "c.nii.gz")));
}

void dicomSeeds() {
    const Volume ct = smallVolume(VoxelType::I16, {4, 3, 2}, false);
    test::DicomWriteOptions o;
    o.shuffleNames = false;
    const fs::path dir = gTmp / "dicom";
    const std::vector<fs::path> files = test::writeDicomSeries(ct, dir, o);
    const std::string a = readAll(dir / files.at(0)), b = readAll(dir / files.at(1));
    seed("dicom", "slice", variant(0, a));
    std::string two = std::string(1, char(a.size() & 0xff)) + char(a.size() >> 8 & 0xff);
    if (a.size() > 0xffff) throw std::runtime_error("a DICOM seed slice over 64 KB");
    seed("dicom", "series-of-two", variant(1, two + a + b));
    test::writeDicomMultiFrame(ct, gTmp / "multi.dcm");
    seed("dicom", "multi-frame", variant(0, readAll(gTmp / "multi.dcm")));
    o.encoding = test::DicomEncoding::Rle;
    o.seriesUid = "1.2.826.0.1.3680043.9.7623.1.2";
    const fs::path rle = gTmp / "rle";
    const std::vector<fs::path> rleFiles = test::writeDicomSeries(ct, rle, o);
    seed("dicom", "slice-rle", variant(0, readAll(rle / rleFiles.at(0))));
}

void jsonSeeds() {
    RecordedPath path;
    for (int i = 0; i < 3; ++i) {
        PathPose p;
        p.t = 0.5 * i;
        p.position = {10.0 + i, 20.0, 30.0 - i};
        p.orientation = glm::angleAxis(0.1 * i, glm::dvec3(0, 0, 1));
        appendPose(path, p);
    }
    writeRecordedPath(path, gTmp / "p.json");
    seed("recorded_path", "three-poses", readAll(gTmp / "p.json"));

    writeCenterlineJson({{0, 0, 0}, {1, 2, 3}, {4, 5, 6.5}}, gTmp / "c.json");
    seed("centerline", "three-points", readAll(gTmp / "c.json"));

    ColonTruth truth;
    truth.centerlineMm = {{10, 10, 10}, {11, 10, 10}, {12, 10.5, 10}};
    truth.polyps = {{{20, 30, 40}, 4.5}, {{25, 35, 45}, 8.0}};
    writeColonTruthJson(truth, gTmp / "t.json");
    seed("colon_truth", "two-polyps", readAll(gTmp / "t.json"));
    truth.cacheCheck = ColonTruth::CacheCheck{{64, 64, 56}, {2.0, 2.0, 2.0}, 0x12345678u, 42u};
    writeColonTruthJson(truth, gTmp / "t.json");
    seed("colon_truth", "cache-check", readAll(gTmp / "t.json"));

    Findings f;
    f.volume = "colon.nrrd";
    Finding a;
    a.number = 1;
    a.positionMm = {10, 20, 30};
    a.measureMm = {{{9, 20, 30}, {11.5, 20, 30}}};
    a.centerlineMm = 123.4;
    a.note = "sessile, \"near\" a fold";
    PathPose view;
    view.position = {5, 20, 30};
    a.view = view;
    a.keyImage = "findings-001.png";
    Finding b;
    b.number = 7;
    b.positionMm = {1, 2, 3};
    f.findings = {a, b};
    writeFindings(f, gTmp / "f.json");
    seed("findings", "two", readAll(gTmp / "f.json"));

    for (const char* s : {"neghip.json", "hydrogen.json", "marschner_lobb.json"}) {
        seed("scene", s, readAll(fs::path(LEAPSCOPE_SOURCE_DIR) / "datasets/scenes" / s));
    }
    seed("scene", "sphere-ortho",
         R"({"volume": {"generator": "sphere", "dims": [16, 16, 16], "radius": 5},
 "transfer_function": {"points": [[0, 0, 0, 0, 0], [1, 1, 0.5, 0.2, 0.8]]},
 "camera": {"projection": "orthographic", "eye": [8, 8, -20], "look_at": [8, 8, 8],
            "up": [0, 1, 0], "height_mm": 20},
 "image": {"width": 64, "height": 48},
 "render": {"step_mm": 0.5, "shading": true, "gradient": "bspline", "leap": "oracle",
            "early_termination": 0.95, "max_dilation_voxels": 2}}
)");
    seed("scene", "volume-file",
         R"({"volume": {"file": "v.nrrd"}, "transfer_function": {"preset": "colon"},
 "camera": {"eye": [0, 0, 0], "look_at": [1, 0, 0], "fov_deg": 70}})");

    seed("imgui_ini", "layout",
         "[Window][leapscope]\nPos=10,10\nSize=300,200\nCollapsed=0\n\n"
         "[Window][slices]\nPos=900,10\nSize=360,760\n\n[Window][Debug##Default]\nPos=60,60\n"
         "Size=400,400\nCollapsed=1\n\n[Docking][Data]\n");
}

}  // namespace

int main(int argc, char** argv) {
    if (argc != 2) {
        std::fprintf(stderr, "usage: %s CORPUS_FOLDER (tests/fuzz/corpus)\n", argv[0]);
        return 2;
    }
    gOut = argv[1];
    gTmp = fs::temp_directory_path() / "leapscope-make-corpus";
    fs::remove_all(gTmp);
    fs::create_directories(gTmp);
    volumeSeeds();
    dicomSeeds();
    jsonSeeds();
    fs::remove_all(gTmp);
    std::printf("seeds written under %s\n", gOut.c_str());
    return 0;
}
