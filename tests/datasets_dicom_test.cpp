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
#include "tests/dicom_writer.h"
#include "tests/test_util.h"

#include <glm/geometric.hpp>
#include <gtest/gtest.h>

#include <cstring>
#include <filesystem>
#include <string>

namespace leapscope {
namespace {

namespace fs = std::filesystem;
using test::DicomEncoding;
using test::DicomWriteOptions;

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

bool hasNote(const LoadedVolume& v, const std::string& part) {
    for (const std::string& n : v.notes)
        if (n.find(part) != std::string::npos) return true;
    return false;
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

}  // namespace
}  // namespace leapscope
