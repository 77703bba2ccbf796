// Scene files: a JSON file that says exactly what one rendering needs, and nothing more.
//
//   {
//     "volume": {"file": "colon.nrrd"},                    (or {"generator": "colon", ...})
//                                   (DICOM input: {"file": "scans/ct", "series": "1.2.840..."})
//     "transfer_function": {"points": [[v, r, g, b, a], ...]},   (or {"preset": "colon"})
//     "camera": {"projection": "perspective", "eye": [x, y, z], "look_at": [x, y, z],
//                "up": [x, y, z], "fov_deg": 70},           (orthographic: "height_mm")
//     "image": {"width": 512, "height": 512},
//     "render": {"step_mm": 0.35, "shading": true, "leap": "buffer"}
//   }
//
// What a scene leaves out costs nothing: shading is off unless asked for (no gradient work), an
// orthographic camera takes the orthographic kernels. Unknown keys, wrong types and values out
// of range are errors that name the file and the key path (FileError, from the one strict JSON
// reader, renderer/util/json_reader.h). A relative volume path is relative to the scene file's
// folder. README.md lists every key.
#pragma once

#include "datasets/synthetic.h"
#include "datasets/volume_io.h"
#include "renderer/camera.h"
#include "renderer/field.h"
#include "renderer/raycaster.h"
#include "renderer/transfer_function.h"
#include "renderer/volume.h"

#include <filesystem>
#include <functional>
#include <memory>
#include <optional>
#include <string>
#include <vector>

namespace leapscope {

struct Scene {
    Volume volume;
    std::string volumeDescription;    // file name or generator, for reports
    std::string seriesUid;            // the DICOM series read; empty for other volumes
    std::optional<ColonTruth> truth;  // the synthetic colon's ground truth, when that is the volume
    // The continuous field a generated volume samples (datasets/fields.h), made on demand (the
    // colon's rebuilds its course, a second or so); empty for volumes read from files.
    std::function<std::unique_ptr<ScalarField>()> makeField;
    TransferFunction tf;
    Camera camera;
    int width = 512, height = 512;
    RenderSettings settings;
    // What the user should hear about the loading, e.g. that the colon cache could not be
    // written (so the next run generates the colon again).
    std::vector<std::string> notes;

    // The generator's centreline, for the built-in colon's shipped path. Throws
    // std::invalid_argument when the volume has no ground truth (it is not a generated colon).
    const std::vector<glm::dvec3>& truthCenterline() const;
};

// Reads and validates a scene file; generators run (and the colon is cached) as needed. Throws
// FileError naming the scene file and the key. volume.seriesUid, when set, is the DICOM series
// to read, overriding the scene's volume.series (a command's --series); volume.progress reports
// the volume's loading or generation.
Scene loadScene(const std::filesystem::path& file, const VolumeLoadOptions& volume = {});

// Makes `loaded`, read from `input`, the scene's volume: the description names the input, the
// series is kept, and the loader's notes become the scene's, as "<input>: <note>".
void setSceneVolume(Scene& scene, LoadedVolume loaded, const std::string& input);

// The built-in scene: the synthetic colon at its default size, the colon preset, and a camera
// inside the lumen looking along the centreline.
Scene defaultColonScene(const ProgressCallback& progress = {});

// A camera at `fraction` (0..1) of the way along a centreline, looking `aheadMm` further on.
Camera cameraOnCenterline(const std::vector<glm::dvec3>& centerlineMm, double fraction,
                          double aheadMm, double fovDeg);

}  // namespace leapscope
