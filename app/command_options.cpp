#include "app/command_options.h"

#include "navigation/centerline.h"
#include "navigation/default_path.h"
#include "renderer/gradient_volume.h"
#include "renderer/image.h"
#include "renderer/util/atomic_file.h"

#include <tbb/global_control.h>
#include <tbb/task_arena.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <iomanip>
#include <ostream>
#include <sstream>

namespace leapscope {

CLI::Validator numberIn(double lo, double hi) {
    std::ostringstream range;
    range << "[" << lo << ", " << hi << "]";
    return CLI::Validator(
        [lo, hi, r = range.str()](std::string& text) -> std::string {
            std::istringstream in(text);
            double v = 0.0;
            if (!(in >> v) || !in.eof() || !(v >= lo && v <= hi)) {
                return "expected a number in " + r + ", got '" + text + "'";
            }
            return "";
        },
        "FLOAT in " + range.str());
}

void parseSize(const std::string& text, const std::string& option, int& w, int& h) {
    char x = 0;
    std::istringstream in(text);
    if (!(in >> w >> x >> h) || x != 'x' || w < 1 || h < 1 || w > 16384 || h > 16384 || !in.eof()) {
        throw CLI::ValidationError(option, "expected WxH with 1..16384, got '" + text + "'");
    }
}

void checkOutput(const std::string& path, bool image) {
    if (path.empty()) return;
    checkWritable(path);
    if (image) checkImageWriter(path);
}

Progress::~Progress() {
    if (shown_) {
        err_ << "\r" << what_ << ": done" << std::string(timeLeft_ ? 32 : 8, ' ') << "\n"
             << std::flush;
    }
}

std::string timeLeftText(double elapsedSeconds, double fraction) {
    if (!(fraction > 0.0) || !(elapsedSeconds >= 0.0)) return "";
    const long s = std::lround(elapsedSeconds * (1.0 - std::min(fraction, 1.0)) / fraction);
    char text[64];
    if (s < 60) {
        std::snprintf(text, sizeof text, "about %ld s left", s);
    } else {
        std::snprintf(text, sizeof text, "about %ld min %02ld s left", s / 60, s % 60);
    }
    return text;
}

ProgressCallback Progress::callback() {
    return [this](double f) {
        std::lock_guard<std::mutex> lock(m_);
        const int pct = static_cast<int>(std::floor(std::clamp(f, 0.0, 1.0) * 100.0));
        if (pct == last_) return;
        last_ = pct;
        shown_ = true;
        err_ << "\r" << what_ << ": " << pct << "%";
        if (timeLeft_ && pct < 100) {
            const double elapsed =
                std::chrono::duration<double>(std::chrono::steady_clock::now() - start_).count();
            // Spaces: the line is rewritten in place and the estimate may get shorter.
            err_ << ", " << timeLeftText(elapsed, f) << "    ";
        }
        err_ << std::flush;
    };
}

Scene loadSceneOrColon(const std::string& file, const std::string& series, std::ostream& err) {
    Scene s = [&] {
        if (file.empty()) {
            Progress progress(err, "preparing the synthetic colon");
            return defaultColonScene(progress.callback());
        }
        Progress progress(err, "loading " + file);
        return loadScene(file, VolumeLoadOptions{series, progress.callback()});
    }();
    printLoadingNotes(s, err);
    return s;
}

std::shared_ptr<const GradientVolume> gradientVolumeFor(const Scene& scene, bool needed,
                                                        std::ostream& err) {
    if (!needed) return nullptr;
    const std::shared_ptr<const GradientVolume>& own = scene.settings.gradientVolume;
    if (own && own->fits(scene.volume)) return own;
    const double mb = double(GradientVolume::bytesFor(scene.volume.dims())) / (1024.0 * 1024.0);
    std::ostringstream what;
    what << "computing the gradient volume (" << std::fixed << std::setprecision(0) << mb << " MB)";
    Progress progress(err, what.str());
    return GradientVolume::build(scene.volume, progress.callback());
}

void prepareGradients(Scene& scene, std::ostream& err) {
    RenderSettings& s = scene.settings;
    s.gradientVolume =
        gradientVolumeFor(scene, s.shading && s.gradient == GradientFilter::Precomputed, err);
}

void printLoadingNotes(const Scene& scene, std::ostream& err) {
    // The DICOM reader's own notes say what the series is (modality, description, images).
    if (!scene.seriesUid.empty()) {
        err << "leapscope: reading series " << scene.seriesUid << " from "
            << scene.volumeDescription << "\n";
    }
    for (const std::string& n : scene.notes) err << "leapscope: note: " << n << "\n";
}

void SceneOptions::add(CLI::App* app) {
    CLI::Option* sceneOption =
        app->add_option("--scene", scene,
                        "Scene file (JSON); default: the built-in synthetic colon")
            ->check(CLI::ExistingFile);
    app->add_option("--series", series,
                    "DICOM: the series of the scene's volume to read (a Series Instance UID, see "
                    "'leapscope series'), overriding the scene's volume.series")
        ->needs(sceneOption);
    app->add_option("--threads", threads, "Worker threads (default: all hardware threads)")
        ->check(CLI::Range(1, 1024));
    app->add_option("--size", size, "Image size WxH, overriding the scene (e.g. 512x512)");
    app->add_option("--step", step, "Sample step in mm, overriding the scene")
        ->check(numberIn(1e-4, 1e4));  // the scene file's bounds
    app->add_option("--shading", shading, "Gradient shading on or off, overriding the scene")
        ->check(CLI::IsMember({"on", "off"}));
    app->add_option("--gradient", gradient,
                    "Shading's gradient filter, overriding the scene: central (central "
                    "differences), bspline (cubic B-spline, smooth walls) or precomputed (the "
                    "B-spline's gradient at every voxel, built once at 12 bytes per voxel, "
                    "interpolated trilinearly)")
        ->check(CLI::IsMember({"central", "bspline", "precomputed"}));
    app->add_option("--sampling", sampling,
                    "How samples are reconstructed from the voxels, overriding the scene: "
                    "trilinear (8 voxels) or bspline (the cubic B-spline through 64 voxels: "
                    "smoother, about twice the time of a leaped frame)")
        ->check(CLI::IsMember({"trilinear", "bspline"}));
}

int threadsInUse() {
    return int(std::min<size_t>(
        size_t(tbb::this_task_arena::max_concurrency()),
        tbb::global_control::active_value(tbb::global_control::max_allowed_parallelism)));
}

CLI::Option* addLeapOption(CLI::App* app, std::string& leap, const std::string& help) {
    return app->add_option("--leap", leap, help)
        ->check(CLI::IsMember({"none", "buffer", "oracle"}));
}

Scene SceneOptions::load(std::ostream& err) const {
    Scene s = loadSceneOrColon(scene, series, err);
    if (!size.empty()) parseSize(size, "--size", s.width, s.height);
    if (step > 0.0) s.settings.stepMm = step;
    if (!shading.empty()) s.settings.shading = shading == "on";
    if (!gradient.empty()) s.settings.gradient = parseGradientFilter(gradient);
    if (!sampling.empty()) s.settings.sampling = parseSampleFilter(sampling);
    prepareGradients(s, err);  // after the overrides: --gradient precomputed, --shading on
    return s;
}

RecordedPath defaultScenePath(const SceneOptions& options, const Scene& s, std::ostream& err) {
    if (options.scene.empty()) return shippedColonPath(s.truthCenterline());
    if (s.truth) return defaultColonFlightPath(s.truth->centerlineMm);
    err << "extracting the centreline..." << std::flush;
    const std::vector<glm::dvec3> line = extractCenterline(s.volume);
    err << " " << line.size() << " points\n";
    DefaultPathSettings d;
    d.fovDeg = s.camera.fovYDeg;
    return defaultFlightPath(line, d);
}

}  // namespace leapscope
