#include "app/slice_command.h"

#include "app/command_options.h"
#include "app/scene.h"
#include "app/volume_info.h"
#include "renderer/image.h"
#include "renderer/reslice.h"
#include "renderer/util/atomic_file.h"

#include <glm/geometric.hpp>

#include <algorithm>
#include <chrono>
#include <sstream>
#include <stdexcept>
#include <vector>

namespace leapscope {

namespace {

constexpr const char* kSliceFooter =
    R"(Axial, coronal and sagittal follow the radiological convention: the patient's right on the
image's left (axial, coronal), anterior on the left (sagittal), anterior and the head at the
top. Oblique is perpendicular to --normal (default: the scene camera's view direction), with
the camera's up at the top. The centre pixel lies at --at (default: the scene camera's eye, or
the volume's centre with --volume); through a voxel centre with --spacing equal to the voxel
spacing, the pixels are the voxels themselves, elsewhere trilinear. Outside the volume the
grey image is black and --raw holds NaN.
--window takes W,L in HU or a preset: lung (1500,-200), soft-tissue (400,40), bone (2000,500).
Examples:
  leapscope slice --plane axial --out axial.png
  leapscope slice --volume scans/ct --plane coronal --at 0,-20,-150 --window lung --out c.png
  leapscope slice --scene s.json --plane oblique --raw oblique.exr --out oblique.png
)";

// "X,Y,Z" as three finite numbers; `option` names it in the message.
glm::dvec3 parseVector(const std::string& text, const std::string& option) {
    std::istringstream in(text);
    glm::dvec3 v;
    char c1 = 0, c2 = 0;
    if (!(in >> v.x >> c1 >> v.y >> c2 >> v.z) || c1 != ',' || c2 != ',' || !in.eof() ||
        !std::isfinite(v.x + v.y + v.z)) {
        throw std::invalid_argument(option + " needs X,Y,Z (three numbers), got '" + text + "'");
    }
    return v;
}

WindowLevel parseWindow(const std::string& text) {
    if (text.find(',') == std::string::npos) return windowPreset(text);
    std::istringstream in(text);
    WindowLevel w;
    char comma = 0;
    if (!(in >> w.width >> comma >> w.level) || comma != ',' || !in.eof() || !(w.width > 0.0) ||
        !std::isfinite(w.level)) {
        throw std::invalid_argument(
            "--window needs W,L (a positive width and a level, HU) or "
            "lung, soft-tissue or bone; got '" +
            text + "'");
    }
    return w;
}

struct SliceCommand : Command {
    std::string scene, volume, series, plane = "axial", at, normal, window = "soft-tissue";
    std::string size = "512x512", outPath, rawPath;
    double spacing = 0.0;
    int threadCount = 0;

    CLI::App* add(CLI::App& root) override {
        CLI::App* app = root.add_subcommand(
            "slice", "Write one 2-D slice of a volume in patient orientation (headless)");
        CLI::Option* s = app->add_option("--scene", scene, "Scene file (default: built-in colon)");
        app->add_option("--volume", volume, "A volume file or DICOM input instead of a scene")
            ->excludes(s);
        app->add_option("--series", series, "DICOM: the series to read (see 'leapscope series')");
        app->add_option("--plane", plane, "axial, coronal, sagittal or oblique")
            ->check(CLI::IsMember({"axial", "coronal", "sagittal", "oblique"}));
        app->add_option("--at", at, "Centre of the slice, X,Y,Z in mm (patient LPS)");
        app->add_option("--normal", normal, "Oblique: the direction the slice faces, X,Y,Z");
        app->add_option("--window", window, "W,L in HU, or lung, soft-tissue, bone");
        app->add_option("--size", size, "Image size WxH (default 512x512)");
        app->add_option("--spacing", spacing,
                        "Pixel size in mm (default: the finest voxel spacing)")
            ->check(numberIn(1e-6, 1e6));
        app->add_option("--out", outPath, "Grey image to write (.png, .tif, ...)")->required();
        app->add_option("--raw", rawPath, "Also write the values as a float image (.exr, .tif)");
        app->add_option("--threads", threadCount, "Worker threads (0: all)")
            ->check(numberIn(0, 1024));
        app->footer(kSliceFooter);
        return app;
    }
    int threads() const override { return threadCount; }

    int run(std::ostream& out, std::ostream& err) override;
};

int SliceCommand::run(std::ostream& out, std::ostream& err) {
    int w = 0, h = 0;
    parseSize(size, "--size", w, h);
    const WindowLevel win = parseWindow(window);
    checkOutput(outPath, true);
    checkOutput(rawPath, true);
    Scene s;
    if (!volume.empty()) {
        Progress progress(err, "loading " + volume);
        LoadedVolume loaded =
            readVolumeInput(volume, VolumeLoadOptions{series, progress.callback()});
        s.volume = std::move(loaded.volume);
        s.volumeDescription = volume;
        s.seriesUid = loaded.seriesUid;
        for (const std::string& n : loaded.notes) s.notes.push_back(volume + ": " + n);
        const glm::dvec3 c = 0.5 * (s.volume.boundsMinMm() + s.volume.boundsMaxMm());
        s.camera.eye = c;
        s.camera.lookAt = c + glm::dvec3(0.0, 0.0, 1.0);
        s.camera.up = glm::dvec3(0.0, -1.0, 0.0);
    } else {
        s = loadSceneOrColon(scene, series, err);
    }
    if (!volume.empty()) printLoadingNotes(s, err);
    const glm::dvec3 sp = s.volume.spacing();
    const double pixel = spacing > 0.0 ? spacing : std::min({sp.x, sp.y, sp.z});
    const glm::dvec3 centre = at.empty() ? s.camera.eye : parseVector(at, "--at");
    const glm::dvec3 view =
        normal.empty() ? s.camera.lookAt - s.camera.eye : parseVector(normal, "--normal");
    const SlicePlane p =
        standardPlane(parseSliceOrientation(plane), centre, pixel, view, s.camera.up);
    const auto t0 = std::chrono::steady_clock::now();
    const std::vector<float> values = reslice(s.volume, p, w, h);
    const double ms =
        std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t0).count();
    OutputSet outputs;
    writeImage(windowed(values, w, h, win), stageImage(outputs, outPath));
    if (!rawPath.empty()) writeFloatImage(values, w, h, stageImage(outputs, rawPath));
    outputs.publish();
    out << "wrote " << outPath << (rawPath.empty() ? "" : " and " + rawPath) << ": " << plane
        << " slice of " << s.volumeDescription << ", " << w << "x" << h << " pixels of " << pixel
        << " mm, resliced in " << ms << " ms\n";
    return kExitOk;
}

}  // namespace

std::unique_ptr<Command> makeSliceCommand() { return std::make_unique<SliceCommand>(); }

}  // namespace leapscope
