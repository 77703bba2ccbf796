#include "app/commands.h"

#include "app/bench.h"
#include "app/fly/fly_options.h"
#include "app/fly/keys.h"
#include "app/scene.h"
#include "app/tradeoff.h"
#include "datasets/volume_io.h"
#include "navigation/centerline.h"
#include "navigation/default_path.h"
#include "navigation/recorded_path.h"
#include "renderer/image.h"
#include "renderer/util/atomic_file.h"
#include "renderer/verify.h"

#include <CLI/CLI.hpp>
#include <nlohmann/json.hpp>
#include <tbb/global_control.h>
#include <tbb/info.h>
#include <fcntl.h>
#include <unistd.h>

#include <algorithm>
#include <cctype>
#include <cerrno>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <iostream>
#include <memory>
#include <mutex>
#include <sstream>
#include <thread>

namespace leapscope {

namespace fs = std::filesystem;
using nlohmann::json;

namespace {

// Fails before long work when an output could not be written at its end: its folder is
// missing or not writable, a folder is in its place, its name is too long for the file system,
// or (images) no writer handles its extension. An empty path is an output not asked for.
// Commands with two outputs check both first, so the second cannot fail after the first
// replaced an existing file.
void checkOutput(const std::string& path, bool image) {
    if (path.empty()) return;
    checkWritable(path);
    if (image) checkImageWriter(path);
}

void sayNotes(const Scene& s, std::ostream& err) {
    for (const std::string& n : s.notes) err << "leapscope: note: " << n << "\n";
}

// A number in [lo, hi]. CLI11's Range and PositiveNumber let NaN through (every comparison
// with it is false), and a step of 1e-7 mm would take a render days.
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

}  // namespace

std::string machineDescription() {
    std::string model = "unknown CPU";
    std::ifstream cpu("/proc/cpuinfo");
    for (std::string line; std::getline(cpu, line);) {
        if (line.rfind("model name", 0) == 0) {
            const size_t c = line.find(':');
            if (c != std::string::npos) model = line.substr(c + 2);
            break;
        }
    }
    std::ostringstream m;
    m << model << ", " << std::thread::hardware_concurrency() << " hardware threads";
    return m.str();
}

namespace {

// Progress of long work on stderr, one line rewritten in place, at most every whole percent.
class Progress {
public:
    Progress(std::ostream& err, std::string what) : err_(err), what_(std::move(what)) {}
    ~Progress() {
        if (shown_) err_ << "\r" << what_ << ": done        \n" << std::flush;
    }
    ProgressCallback callback() {
        return [this](double f) {
            std::lock_guard<std::mutex> lock(m_);
            const int pct = static_cast<int>(std::floor(std::clamp(f, 0.0, 1.0) * 100.0));
            if (pct == last_) return;
            last_ = pct;
            shown_ = true;
            err_ << "\r" << what_ << ": " << pct << "%" << std::flush;
        };
    }

private:
    std::ostream& err_;
    std::string what_;
    std::mutex m_;
    int last_ = -1;
    bool shown_ = false;
};

json statsJson(const RenderStats& s, const Scene& scene) {
    json j;
    j["leap"] = leapModeName(s.leap);
    j["width"] = scene.width;
    j["height"] = scene.height;
    j["rays"] = s.rays;
    j["detector_rays"] = s.detectorRays;
    j["leap_rays"] = s.leapRays;
    j["block_rays"] = s.blockRays;
    j["rays_in_volume"] = s.raysInVolume;
    j["samples_interpolated"] = s.samplesInterpolated;
    j["samples_per_ray"] = s.samplesPerRay();
    j["gradient_samples"] = s.gradientSamples;
    j["empty_cell_tests"] = s.emptyCellTests;
    j["samples_leaped"] = s.samplesLeaped;
    j["samples_skipped_by_detectors"] = s.samplesSkippedByDetectors;
    j["rays_limited"] = s.raysLimited;
    j["backtrack_steps"] = s.backtrackSteps;
    j["time_ms"] = {{"detect", s.detectMs}, {"fill", s.fillMs}, {"cast", s.castMs},
                    {"total", s.totalMs}, {"oracle_prepass_untimed", s.oraclePrepassMs}};
    if (std::isfinite(s.leapDepthLimitMm)) j["leap_depth_limit_mm"] = s.leapDepthLimitMm;
    j["leap_note"] = s.leapNote;
    return j;
}

void printStats(std::ostream& out, const RenderStats& s) {
    char line[256];
    std::snprintf(line, sizeof line, "%-7s %8.1f ms (detect %.1f, fill %.1f, cast %.1f)  %.1f samples/ray",
                  leapModeName(s.leap), s.totalMs, s.detectMs, s.fillMs, s.castMs, s.samplesPerRay());
    out << line << "\n";
    if (!s.leapNote.empty()) out << "        note: " << s.leapNote << "\n";
}

// Options every rendering command shares.
struct SceneOptions {
    std::string scene;
    int threads = 0;
    std::string size;  // "WxH" override
    double step = 0.0;
    std::string shading;  // "", "on", "off"

    void add(CLI::App* app) {
        app->add_option("--scene", scene, "Scene file (JSON); default: the built-in synthetic colon")
            ->check(CLI::ExistingFile);
        app->add_option("--threads", threads, "Worker threads (default: all hardware threads)")
            ->check(CLI::Range(1, 1024));
        app->add_option("--size", size, "Image size WxH, overriding the scene (e.g. 512x512)");
        app->add_option("--step", step, "Sample step in mm, overriding the scene")
            ->check(numberIn(1e-4, 1e4));  // the scene file's bounds
        app->add_option("--shading", shading, "Gradient shading on or off, overriding the scene")
            ->check(CLI::IsMember({"on", "off"}));
    }

    Scene load(std::ostream& err) const {
        Scene s = [&] {
            Progress progress(err, "preparing the synthetic colon");
            return scene.empty() ? defaultColonScene(progress.callback())
                                 : loadScene(scene, progress.callback());
        }();
        sayNotes(s, err);
        if (!size.empty()) {
            int w = 0, h = 0;
            char x = 0;
            std::istringstream in(size);
            if (!(in >> w >> x >> h) || x != 'x' || w < 1 || h < 1 || w > 16384 || h > 16384 ||
                !in.eof()) {
                throw CLI::ValidationError("--size", "expected WxH with 1..16384, got '" + size + "'");
            }
            s.width = w;
            s.height = h;
        }
        if (step > 0.0) s.settings.stepMm = step;
        if (!shading.empty()) s.settings.shading = shading == "on";
        return s;
    }
};

int cmdRender(const SceneOptions& so, const std::string& leap, const std::string& outPath,
              const std::string& statsPath, std::ostream& out, std::ostream& err) {
    checkOutput(outPath, true);
    checkOutput(statsPath, false);
    Scene s = so.load(err);
    if (!leap.empty()) s.settings.leap = parseLeapMode(leap);
    Image img;
    const RenderStats st = render(s.volume, s.tf, s.camera, s.width, s.height, s.settings, img);
    writeImage(img, outPath);
    if (!statsPath.empty()) writeFileAtomic(statsPath, statsJson(st, s).dump(2) + "\n");
    out << "rendered " << s.volumeDescription << " at " << s.width << "x" << s.height << " to "
        << outPath << "\n";
    printStats(out, st);
    return kExitOk;
}

int cmdVerify(const SceneOptions& so, const std::string& mode, const std::string& diffPath,
              std::ostream& out, std::ostream& err) {
    checkOutput(diffPath, true);
    Scene s = so.load(err);
    Image plain, leaped;
    RenderSettings set = s.settings;
    set.leap = LeapMode::None;
    const RenderStats a = render(s.volume, s.tf, s.camera, s.width, s.height, set, plain);
    set.leap = parseLeapMode(mode);
    const RenderStats b = render(s.volume, s.tf, s.camera, s.width, s.height, set, leaped);
    Image diff;
    const VerifyResult v = compareImages(leaped, plain, diffPath.empty() ? nullptr : &diff, 16.0f);
    if (!diffPath.empty()) writeImage(diff, diffPath);
    printStats(out, a);
    printStats(out, b);
    out << "verify " << mode << " against none: " << v.differingPixels << " of " << v.pixels
        << " pixels differ";
    if (!v.pass()) {
        out << ", largest difference " << v.maxDifference << ", first at (" << v.firstX << ", "
            << v.firstY << "), PSNR " << v.psnr << " dB";
    }
    out << "\n" << (v.pass() ? "PASS: bit-identical\n" : "FAIL: images differ\n");
    return v.pass() ? kExitOk : kExitVerifyFailed;
}

int cmdMakeColon(const std::string& outPath, int64_t seed, const std::vector<int64_t>& dims,
                 const std::vector<double>& spacing, bool gzip, std::ostream& out, std::ostream& err) {
    ColonParams p;
    p.seed = seed;
    if (!dims.empty()) p.dims = {dims[0], dims[1], dims[2]};
    if (!spacing.empty()) p.spacing = {spacing[0], spacing[1], spacing[2]};
    const fs::path file(outPath);
    std::string ext = file.extension().string();
    for (char& c : ext) c = char(std::tolower(static_cast<unsigned char>(c)));  // as the loaders
    if (ext != ".nrrd" && ext != ".nhdr" && ext != ".mhd" && ext != ".mha") {
        throw CLI::ValidationError("--out",
                                   "'" + outPath + "' must end in .nrrd, .nhdr, .mhd or .mha");
    }
    VolumeSaveOptions opt;
    opt.compress = gzip;
    fs::path truth = file;
    truth.replace_extension(".truth.json");
    checkOutput(outPath, false);
    checkOutput(truth.string(), false);
    checkVolumeSave(file, opt);
    SyntheticColon colon = [&] {
        Progress progress(err, "generating the synthetic colon");
        try {
            return generateColon(p, progress.callback());
        } catch (const std::invalid_argument& e) {  // the extent: (dims - 1) x spacing
            throw CLI::ValidationError("--dims, --spacing", e.what());
        }
    }();
    saveVolume(colon.volume, file, opt);
    writeColonTruthJson(colon.truth, truth);
    out << "wrote " << outPath << " (" << p.dims.x << "x" << p.dims.y << "x" << p.dims.z << " i16, "
        << p.spacing.x << " x " << p.spacing.y << " x " << p.spacing.z << " mm) and " << truth.string()
        << " (" << colon.truth.centerlineMm.size() << " centreline points, "
        << colon.truth.polyps.size() << " polyps)\n";
    return kExitOk;
}

int cmdBench(const SceneOptions& so, const std::string& pathFile, int frames, int repeat,
             const std::string& modes, const std::string& jsonPath, const std::string& plotPath,
             std::ostream& out, std::ostream& err) {
    checkOutput(jsonPath, false);
    checkOutput(plotPath, true);
    Scene s = so.load(err);
    // Views: the given path; with no scene, the built-in colon's shipped path; else the scene.
    std::vector<Camera> cameras;
    std::string views;
    if (!pathFile.empty()) {
        cameras = benchCameras(readRecordedPath(pathFile), frames);
        views = "recorded path " + pathFile;
    } else if (so.scene.empty()) {
        cameras = benchCameras(shippedColonPath(s.truth->centerlineMm), frames);
        views = "the built-in colon's default path (datasets/paths/colon-default.path.json)";
    } else {
        cameras = benchCameras(s, frames);
    }
    BenchOptions opt;
    opt.frames = frames;
    opt.repeat = repeat;
    opt.modes.clear();
    std::istringstream list(modes);
    for (std::string m; std::getline(list, m, ',');) opt.modes.push_back(parseLeapMode(m));
    BenchResult r = runBench(s, cameras, opt, err);
    if (!views.empty()) r.path = views;
    printBench(r, out);
    if (!jsonPath.empty()) writeFileAtomic(jsonPath, benchJson(r));
    if (!plotPath.empty()) {
        writeBenchPlot(r, plotPath);
        out << "wrote " << plotPath << "\n";
    }
    int64_t diff = 0;
    for (const BenchModeResult& m : r.modes) diff += m.diffPixelsTotal;
    return diff == 0 ? kExitOk : kExitVerifyFailed;
}

template <typename T>
std::vector<T> parseList(const std::string& text, const std::string& option) {
    std::vector<T> out;
    std::istringstream list(text);
    for (std::string item; std::getline(list, item, ',');) {
        std::istringstream one(item);
        T v{};
        if (!(one >> v) || !one.eof() || !(v > T(0))) {
            throw CLI::ValidationError(option, "expected positive numbers separated by commas, got '" + text + "'");
        }
        out.push_back(v);
    }
    if (out.empty()) throw CLI::ValidationError(option, "needs at least one value");
    return out;
}

int cmdTradeoff(const SceneOptions& so, int frames, const std::string& steps, const std::string& sizes,
                const std::string& csvPath, const std::string& plotPath, std::ostream& out,
                std::ostream& err) {
    checkOutput(csvPath, false);
    checkOutput(plotPath, true);
    TradeoffOptions opt;
    opt.frames = frames;
    opt.stepsVoxels = parseList<double>(steps, "--steps");
    for (double v : opt.stepsVoxels) {
        // Its reference step is a quarter of the finest: below 0.01 voxels it would take hours.
        if (!(v >= 0.01 && v <= 100.0)) {
            throw CLI::ValidationError("--steps",
                                       "steps go from 0.01 to 100 voxels, got '" + steps + "'");
        }
    }
    opt.sizes = parseList<int>(sizes, "--sizes");
    for (int s : opt.sizes) {
        if (s > 4096) throw CLI::ValidationError("--sizes", "sizes go up to 4096");
    }
    opt.referenceStepVoxels = *std::min_element(opt.stepsVoxels.begin(), opt.stepsVoxels.end()) / 4.0;
    Scene s = so.load(err);
    const std::vector<Camera> cameras = so.scene.empty() ? benchCameras(shippedColonPath(s.truth->centerlineMm), frames)
                                                         : benchCameras(s, frames);
    const std::vector<TradeoffRow> rows = runTradeoff(s, cameras, opt, err);
    printTradeoff(rows, out);
    writeFileAtomic(csvPath, tradeoffCsv(rows));
    writeTradeoffPlot(rows, plotPath, "leapscope: image error against time per frame, " +
                                          std::to_string(frames) + " views along the colon");
    out << "wrote " << csvPath << " and " << plotPath << "\n";
    int64_t diff = 0;
    for (const TradeoffRow& r : rows) diff += r.diffPixelsVsNone;
    return diff == 0 ? kExitOk : kExitVerifyFailed;
}

int cmdCenterline(const SceneOptions& so, const std::string& outPath, std::ostream& out, std::ostream& err) {
    checkOutput(outPath, false);
    Scene s = so.load(err);
    std::vector<glm::dvec3> line;
    {
        Progress progress(err, "extracting the centreline");
        line = extractCenterline(s.volume, CenterlineSettings{}, progress.callback());
    }
    // The library returns a one-voxel lumen's centreline of 0 mm; as a file it is of no use.
    const glm::dvec3 sp = s.volume.spacing();
    if (polylineLengthMm(line) < std::min({sp.x, sp.y, sp.z})) {
        throw std::runtime_error(s.volumeDescription + ": the largest enclosed air region is "
                                 "shorter than a voxel, so there is no centreline to follow (is "
                                 "it a CT volume in Hounsfield units, with air inside?)");
    }
    writeCenterlineJson(line, outPath);
    out << "wrote " << outPath << ": " << line.size() << " points, " << polylineLengthMm(line)
        << " mm\n";
    if (s.truth) {
        const PolylineDeviation d = deviationFromPolyline(line, s.truth->centerlineMm);
        out << "deviation from the generator's centreline: mean " << d.meanMm << " mm, max "
            << d.maxMm << " mm\n";
    }
    return kExitOk;
}

int cmdMakePath(const std::string& outPath, std::ostream& out, std::ostream& err) {
    checkOutput(outPath, false);
    const Scene s = SceneOptions{}.load(err);
    const RecordedPath path = defaultColonFlightPath(s.truth->centerlineMm);
    writeRecordedPath(path, outPath);
    out << "wrote " << outPath << ": " << path.poses.size() << " poses, " << path.durationSeconds()
        << " s through the built-in colon\n";
    return kExitOk;
}

// Options of `leapscope fly` (and of `leapscope` with no arguments).
struct FlyCommandOptions {
    std::string scene, volume, path, size, shading, leap, screenshot;
    int threads = 0, frames = 0;
    double step = 0.0;
    bool verify = false, noAdaptive = false;
};

// "WxH" with 1..16384, else CLI::ValidationError naming the option.
void parseSize(const std::string& text, const std::string& option, int& w, int& h) {
    char x = 0;
    std::istringstream in(text);
    if (!(in >> w >> x >> h) || x != 'x' || w < 1 || h < 1 || w > 16384 || h > 16384 || !in.eof()) {
        throw CLI::ValidationError(option, "expected WxH with 1..16384, got '" + text + "'");
    }
}

int cmdFly(const FlyCommandOptions& o, std::ostream& out, std::ostream& err) {
    if (!flyRunner) {
        err << "leapscope fly: this leapscope was built without the window (GLFW, Dear ImGui "
               "and OpenGL were not found; scripts/install-deps.sh installs them). The headless "
               "commands render, verify and bench work.\n";
        return kExitBadInput;
    }
    FlyOptions f;
    if (!o.size.empty()) parseSize(o.size, "--size", f.width, f.height);
    if (!o.frames && !o.screenshot.empty()) {
        throw CLI::ValidationError("--screenshot", "needs --frames N (batch mode)");
    }
    checkOutput(o.screenshot, true);
    f.builtInColon = o.scene.empty() && o.volume.empty();
    f.pathFile = o.path;
    f.frames = o.frames;
    f.screenshot = o.screenshot;
    f.verify = o.verify;
    f.adaptive = !o.noAdaptive;
    f.loadScene = [o](std::ostream& e) {
        Scene s;
        if (!o.volume.empty()) {
            // A bare volume: the colon preset, a camera at its centre (the flight then starts
            // on the extracted centreline), a step of half the finest spacing.
            s.volume = loadVolume(o.volume);
            s.volumeDescription = o.volume;
            s.tf = transferFunctionPreset("colon");
            const glm::dvec3 c = 0.5 * (s.volume.boundsMinMm() + s.volume.boundsMaxMm());
            s.camera.eye = c;
            s.camera.lookAt = c + glm::dvec3(0.0, 0.0, 10.0);
            s.camera.fovYDeg = 70.0;
            const glm::dvec3 sp = s.volume.spacing();
            s.settings.stepMm = 0.5 * std::min({sp.x, sp.y, sp.z});
            s.settings.shading = true;
        } else {
            {
                Progress progress(e, "preparing the synthetic colon");
                s = o.scene.empty() ? defaultColonScene(progress.callback())
                                    : loadScene(o.scene, progress.callback());
            }
            sayNotes(s, e);
        }
        if (o.step > 0.0) s.settings.stepMm = o.step;
        if (!o.shading.empty()) s.settings.shading = o.shading == "on";
        if (!o.leap.empty()) s.settings.leap = parseLeapMode(o.leap);
        return s;
    };
    return flyRunner(f, out, err);
}

std::string flyKeysFooter() {
    std::string text = "Keys in the window:\n";
    for (const KeyHelp& k : keyHelp()) {
        std::string keys = k.keys;
        keys.resize(std::max<size_t>(keys.size() + 1, 22), ' ');
        text += "  " + keys + k.what + "\n";
    }
    text += "Without a display the window cannot open (exit 2): use render, verify or bench, or\n"
            "xvfb-run -a leapscope fly --frames 10 --screenshot shot.png for a headless check.";
    return text;
}

}  // namespace

int runCommandLine(const std::vector<std::string>& args, std::ostream& out, std::ostream& err) {
    CLI::App app{"leapscope: virtual endoscopy by CPU ray casting with exact light-weight space "
                 "leaping (Lakare & Kaufman 2004).\nExit codes: 0 success, 1 verification "
                 "failed, 2 bad usage or bad input.\nWith no command, 'leapscope' opens the "
                 "fly-through window on the built-in synthetic colon (leapscope fly).",
                 "leapscope"};
    app.require_subcommand(1);
    app.set_help_all_flag("--help-all", "Print this help and every command's options, then exit");
    app.footer("Run 'leapscope COMMAND --help' for a command's options.\n");

    FlyCommandOptions fo;
    auto* fly = app.add_subcommand(
        "fly", "Fly through the colon in a window (the default): autopilot along the centreline, "
               "live statistics, side-by-side verification");
    auto* flyScene = fly->add_option("--scene", fo.scene, "Scene file (JSON); default: the built-in colon")
                         ->check(CLI::ExistingFile);
    fly->add_option("--volume", fo.volume, "A CT volume (.nrrd, .nhdr, .mhd, .mha) to fly through, "
                                           "with the colon preset")
        ->check(CLI::ExistingFile)
        ->excludes(flyScene);
    fly->add_option("--path", fo.path, "Recorded path (JSON) for F6 to play")->check(CLI::ExistingFile);
    fly->add_option("--size", fo.size, "Window size WxH (default 1024x768)");
    fly->add_option("--threads", fo.threads, "Render threads (default: all hardware threads)")
        ->check(CLI::Range(1, 1024));
    fly->add_option("--step", fo.step, "Sample step in mm, overriding the scene")
        ->check(numberIn(1e-4, 1e4));
    fly->add_option("--shading", fo.shading, "Gradient shading on or off, overriding the scene")
        ->check(CLI::IsMember({"on", "off"}));
    fly->add_option("--leap", fo.leap, "Leap mode to start with: none, buffer or oracle")
        ->check(CLI::IsMember({"none", "buffer", "oracle"}));
    fly->add_flag("--verify", fo.verify, "Start in verification mode (leap buffer | plain)");
    fly->add_flag("--no-adaptive", fo.noAdaptive, "Always render at full resolution");
    fly->add_option("--frames", fo.frames, "Batch mode: fly the autopilot for N frames, then exit "
                                           "(exit 1 if verification found a difference)")
        ->check(CLI::Range(1, 1000000));
    fly->add_option("--screenshot", fo.screenshot, "Batch mode: write the window (with the "
                                                   "overlay) to this PNG after the last frame");
    fly->footer(flyKeysFooter());

    SceneOptions so;
    std::string leap, outPath, statsPath, diffPath, mode = "buffer";
    auto* render = app.add_subcommand("render", "Render one image of a scene (headless)");
    so.add(render);
    render->add_option("--leap", leap, "Leap mode, overriding the scene: none, buffer or oracle")
        ->check(CLI::IsMember({"none", "buffer", "oracle"}));
    render->add_option("--out", outPath, "Image to write (.png, .jpg, .tif, .exr, ...)")->required();
    render->add_option("--stats", statsPath, "Write the render statistics as JSON here");

    SceneOptions vo;
    auto* verify = app.add_subcommand(
        "verify", "Render plain and leaped, compare pixel by pixel; exit 1 if any pixel differs");
    vo.add(verify);
    verify->add_option("--mode", mode, "Leap mode to check against none: buffer or oracle")
        ->check(CLI::IsMember({"buffer", "oracle"}));
    verify->add_option("--diff", diffPath, "Write the difference image (x16) here");

    std::string colonOut;
    int64_t seed = 1;
    std::vector<int64_t> dims;
    std::vector<double> spacing;
    bool gzip = true;
    auto* mk = app.add_subcommand("make-colon", "Write the synthetic colon and its ground truth");
    mk->add_option("--out", colonOut,
                   "Volume file (.nrrd, .nhdr, .mhd or .mha); NAME.truth.json beside it")
        ->required();
    mk->add_option("--seed", seed, "Random seed (default 1)")
        ->check(CLI::Range(int64_t(0), int64_t(1) << 62));  // as a scene's "seed"
    mk->add_option("--dims", dims, "Voxels X Y Z (default 512 512 361)")
        ->expected(3)
        ->check(CLI::Range(int64_t(4), int64_t(4096)));
    mk->add_option("--spacing", spacing, "Voxel spacing X Y Z in mm (default 0.7 0.7 0.7)")
        ->expected(3)
        ->check(numberIn(0.01, 100.0));
    mk->add_flag("!--raw", gzip, "Write uncompressed data (default: gzip)");

    SceneOptions bo;
    int frames = 24;
    std::string benchModes = "none,buffer,oracle", benchJsonPath;
    auto* bench = app.add_subcommand(
        "bench", "Time every leap mode over views along the colon (interleaved), check exactness");
    bo.add(bench);
    bench->add_option("--frames", frames, "Number of views (default 24)")->check(CLI::Range(1, 100000));
    int benchRepeat = 3;
    bench->add_option("--repeat", benchRepeat,
                      "Renders of each view per mode; the median time is kept (default 3)")
        ->check(CLI::Range(1, 100));
    bench->add_option("--modes", benchModes, "Comma-separated leap modes (default none,buffer,oracle)")
        ->check([](const std::string& v) {
            std::istringstream list(v);
            for (std::string m; std::getline(list, m, ',');) {
                if (m != "none" && m != "buffer" && m != "oracle") {
                    return "unknown leap mode '" + m + "' (choose none, buffer or oracle)";
                }
            }
            return std::string();
        });
    bench->add_option("--json", benchJsonPath, "Write the results as JSON here");
    std::string benchPlotPath;
    bench->add_option("--plot", benchPlotPath,
                      "Write a chart of every view's time per mode here (.png, .jpg, ...)");
    std::string benchPath;
    bench->add_option("--path", benchPath, "Recorded path to play (default: the built-in colon's)")
        ->check(CLI::ExistingFile);

    SceneOptions co;
    std::string centerlineOut;
    auto* cl = app.add_subcommand("centerline", "Extract the lumen's centreline from the volume");
    co.add(cl);
    cl->add_option("--out", centerlineOut, "JSON to write: {\"points_mm\": [[x, y, z], ...]}")->required();

    SceneOptions to;
    int tradeFrames = 4;
    std::string tradeSteps = "0.125,0.25,0.5,1,2", tradeSizes = "256,512";
    std::string csvPath = "tradeoff.csv", plotPath = "tradeoff.png";
    auto* trade = app.add_subcommand(
        "tradeoff", "Image error against time per frame, over step sizes, image sizes and leap modes");
    to.add(trade);
    trade->add_option("--frames", tradeFrames, "Views along the colon (default 4)")->check(CLI::Range(1, 1000));
    trade->add_option("--steps", tradeSteps, "Steps in voxels, comma-separated (default 0.125,0.25,0.5,1,2)");
    trade->add_option("--sizes", tradeSizes, "Square image sizes, comma-separated (default 256,512)");
    trade->add_option("--csv", csvPath, "CSV to write (default tradeoff.csv)");
    trade->add_option("--plot", plotPath, "Plot to write (default tradeoff.png)");

    std::string pathOut;
    auto* mp = app.add_subcommand("make-path",
                                  "Write the default autopilot path through the built-in colon");
    mp->add_option("--out", pathOut, "Recorded path (JSON) to write")->required();

    // No command means the window: `leapscope` and `leapscope --size 800x600` both fly.
    std::vector<const char*> argv{"leapscope"};
    const bool optionFirst = !args.empty() && args[0].size() > 1 && args[0][0] == '-' &&
                             args[0] != "-h" && args[0] != "--help" && args[0] != "--help-all";
    if (args.empty() || optionFirst) argv.push_back("fly");
    if (!args.empty() && !optionFirst && args[0][0] != '-') {
        // CLI11 would only say "A subcommand is required": name the word and the commands.
        std::string names;
        bool known = false;
        for (const CLI::App* c : app.get_subcommands([](const CLI::App*) { return true; })) {
            known = known || c->get_name() == args[0];
            names += (names.empty() ? "" : ", ") + c->get_name();
        }
        if (!known) {
            err << "leapscope: unknown command '" << args[0] << "' (the commands: " << names
                << ")\nRun 'leapscope --help' for what they do.\n";
            return kExitBadInput;
        }
    }
    for (const std::string& a : args) argv.push_back(a.c_str());
    try {
        app.parse(static_cast<int>(argv.size()), argv.data());
    } catch (const CLI::CallForHelp&) {
        out << app.help();
        return kExitOk;
    } catch (const CLI::CallForAllHelp&) {
        out << app.help("", CLI::AppFormatMode::All);
        return kExitOk;
    } catch (const CLI::ParseError& e) {
        err << "leapscope: " << e.what() << "\n";
        if (app.get_subcommands().empty()) err << "Run 'leapscope --help' for the commands.\n";
        return kExitBadInput;
    }

    std::unique_ptr<tbb::global_control> threads;
    const int nThreads = fly->parsed()      ? fo.threads
                         : render->parsed() ? so.threads
                         : verify->parsed() ? vo.threads
                         : bench->parsed()  ? bo.threads
                         : trade->parsed()  ? to.threads
                         : cl->parsed()     ? co.threads
                                            : 0;
    if (nThreads > 0) {
        threads = std::make_unique<tbb::global_control>(tbb::global_control::max_allowed_parallelism, nThreads);
    }
    try {
        if (fly->parsed()) return cmdFly(fo, out, err);
        if (render->parsed()) return cmdRender(so, leap, outPath, statsPath, out, err);
        if (verify->parsed()) return cmdVerify(vo, mode, diffPath, out, err);
        if (bench->parsed()) {
            return cmdBench(bo, benchPath, frames, benchRepeat, benchModes, benchJsonPath,
                            benchPlotPath, out, err);
        }
        if (cl->parsed()) return cmdCenterline(co, centerlineOut, out, err);
        if (trade->parsed()) {
            return cmdTradeoff(to, tradeFrames, tradeSteps, tradeSizes, csvPath, plotPath, out, err);
        }
        if (mp->parsed()) return cmdMakePath(pathOut, out, err);
        if (mk->parsed()) return cmdMakeColon(colonOut, seed, dims, spacing, gzip, out, err);
    } catch (const CLI::Error& e) {
        err << "leapscope: " << e.what() << "\n";
        return kExitBadInput;
    } catch (const std::bad_alloc&) {
        err << "leapscope: out of memory: the volume or image asked for does not fit in this "
               "machine's memory\n";
        return kExitBadInput;
    } catch (const std::exception& e) {
        // SceneError, VolumeFileError, image-writing errors: they name the file and the problem.
        err << "leapscope: " << e.what() << "\n";
        return kExitBadInput;
    }
    return kExitBadInput;
}

}  // namespace leapscope
