// Each command is a struct: its options as members, add() registering them on its subcommand
// (help texts, defaults and validators as `leapscope COMMAND --help` shows them), and run().
#include "app/commands.h"

#include "app/bench.h"
#include "app/command_options.h"
#include "app/coverage_command.h"
#include "app/findings_command.h"
#include "app/movie_command.h"
#include "app/scene.h"
#include "app/slice_command.h"
#include "app/soak.h"
#include "app/tradeoff.h"
#include "app/volume_info.h"
#include "datasets/colon_cache.h"
#include "datasets/volume_io.h"
#include "navigation/centerline.h"
#include "navigation/default_path.h"
#include "navigation/recorded_path.h"
#include "renderer/image.h"
#include "renderer/truth.h"
#include "renderer/util/atomic_file.h"
#include "renderer/verify.h"

#include <nlohmann/json.hpp>

#include <algorithm>
#include <cctype>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <ostream>
#include <sstream>
#include <stdexcept>

namespace leapscope {

namespace {

namespace fs = std::filesystem;
using nlohmann::json;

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
    j["shaded_samples"] = s.shadedSamples;
    j["empty_cell_tests"] = s.emptyCellTests;
    j["samples_leaped"] = s.samplesLeaped;
    j["samples_skipped_by_detectors"] = s.samplesSkippedByDetectors;
    j["rays_limited"] = s.raysLimited;
    j["time_ms"] = {{"detect", s.detectMs},
                    {"fill", s.fillMs},
                    {"cast", s.castMs},
                    {"total", s.totalMs},
                    {"oracle_prepass_untimed", s.oraclePrepassMs}};
    if (std::isfinite(s.leapDepthLimitMm)) j["leap_depth_limit_mm"] = s.leapDepthLimitMm;
    if (s.leap == LeapMode::Buffer) j["leap_bytes"] = s.leapBytes;
    j["leap_note"] = s.leapNote;
    return j;
}

void printStats(std::ostream& out, const RenderStats& s) {
    char line[256];
    std::snprintf(
        line, sizeof line, "%-7s %8.1f ms (detect %.1f, fill %.1f, cast %.1f)  %.1f samples/ray",
        leapModeName(s.leap), s.totalMs, s.detectMs, s.fillMs, s.castMs, s.samplesPerRay());
    out << line << "\n";
    if (!s.leapNote.empty()) out << "        note: " << s.leapNote << "\n";
}

void printDepth(std::ostream& out, const DepthImage& depth, const std::string& path) {
    const auto hit =
        std::count_if(depth.t.begin(), depth.t.end(), [](float t) { return std::isfinite(t); });
    out << "first-hit depth of " << hit << " of " << depth.t.size() << " pixels to " << path
        << "\n";
}

// The views of bench and tradeoff when no path is given: with no scene, the built-in colon's
// shipped path; else spread along the scene's centreline, or the scene's camera.
std::vector<Camera> defaultViews(const SceneOptions& options, const Scene& s, int frames) {
    return options.scene.empty() ? benchCameras(shippedColonPath(s.truthCenterline()), frames)
                                 : benchCameras(s, frames);
}

// The truth renderer's default step: a thirty-second of the finest voxel.
double truthStepMm(const Volume& v) {
    const glm::dvec3 sp = v.spacing();
    return std::min({sp.x, sp.y, sp.z}) / 32.0;
}

struct RenderCommand : Command {
    SceneOptions scene;
    std::string leap, outPath, statsPath, depthPath;

    CLI::App* add(CLI::App& root) override {
        CLI::App* app = root.add_subcommand("render", "Render one image of a scene (headless)");
        scene.add(app);
        addLeapOption(app, leap, "Leap mode, overriding the scene: none, buffer or oracle");
        app->add_option("--out", outPath, "Image to write (.png, .jpg, .tif, .exr, ...)")
            ->required();
        app->add_option("--stats", statsPath, "Write the render statistics as JSON here");
        app->add_option("--depth", depthPath,
                        "Write each pixel's first-hit depth (mm along its ray, inf where nothing "
                        "was hit) as a float image (.exr, .tif)");
        app->add_flag("--truth", truth,
                      "Render the continuous field the generated volume samples instead of its "
                      "voxels (the truth renderer; --step defaults to 1/32 voxel)")
            ->excludes("--stats");
        return app;
    }
    int threads() const override { return scene.threads; }

    int run(std::ostream& out, std::ostream& err) override {
        checkOutput(outPath, true);
        checkOutput(statsPath, false);
        checkOutput(depthPath, true);
        Scene s = scene.load(err);
        if (!leap.empty()) s.settings.leap = parseLeapMode(leap);
        if (truth) return renderTruthImage(s, out, err);
        Image img;
        DepthImage depth;
        const RenderStats st = render(s.volume, s.tf, s.camera, s.width, s.height, s.settings, img,
                                      depthPath.empty() ? nullptr : &depth);
        OutputSet outputs;
        writeImage(img, stageImage(outputs, outPath));
        if (!depthPath.empty()) {
            writeFloatImage(depth.t, depth.width, depth.height, stageImage(outputs, depthPath));
        }
        if (!statsPath.empty()) outputs.stage(statsPath).write(statsJson(st, s).dump(2) + "\n");
        outputs.publish();
        out << "rendered " << s.volumeDescription << " at " << s.width << "x" << s.height << " to "
            << outPath << "\n";
        if (!depthPath.empty()) printDepth(out, depth, depthPath);
        printStats(out, st);
        return kExitOk;
    }

  private:
    bool truth = false;

    int renderTruthImage(Scene& s, std::ostream& out, std::ostream& err) const {
        if (!s.makeField) {
            throw CLI::ValidationError("--truth", s.volumeDescription +
                                                      " is read from a file: only generated "
                                                      "volumes have a continuous field to render");
        }
        if (scene.step <= 0.0) s.settings.stepMm = truthStepMm(s.volume);
        err << "rendering the truth of " << s.volumeDescription << " at step " << s.settings.stepMm
            << " mm..." << std::flush;
        const std::unique_ptr<ScalarField> field = s.makeField();
        Image img;
        DepthImage depth;
        const TruthStats st = renderTruth(*field, s.volume, s.tf, s.camera, s.width, s.height,
                                          s.settings, img, depthPath.empty() ? nullptr : &depth);
        err << "\n";
        OutputSet outputs;
        writeImage(img, stageImage(outputs, outPath));
        if (!depthPath.empty()) {
            writeFloatImage(depth.t, depth.width, depth.height, stageImage(outputs, depthPath));
        }
        outputs.publish();
        out << "rendered the truth of " << s.volumeDescription << " at " << s.width << "x"
            << s.height << " to " << outPath << "\n";
        if (!depthPath.empty()) printDepth(out, depth, depthPath);
        char line[160];
        std::snprintf(line, sizeof line,
                      "truth      %.1f ms  %.1f field values/ray (%.1f skipped by the bound)\n",
                      st.totalMs, double(st.samples) / double(img.pixels.size()),
                      double(st.skipped) / double(img.pixels.size()));
        out << line;
        return kExitOk;
    }
};

struct VerifyCommand : Command {
    SceneOptions scene;
    std::string mode = "buffer", diffPath;

    CLI::App* add(CLI::App& root) override {
        CLI::App* app = root.add_subcommand(
            "verify",
            "Render plain and leaped, compare pixel by pixel; exit 1 if any pixel differs");
        scene.add(app);
        app->add_option("--mode", mode, "Leap mode to check against none: buffer or oracle")
            ->check(CLI::IsMember({"buffer", "oracle"}));
        app->add_option("--diff", diffPath, "Write the difference image (x16) here");
        return app;
    }
    int threads() const override { return scene.threads; }

    int run(std::ostream& out, std::ostream& err) override {
        checkOutput(diffPath, true);
        Scene s = scene.load(err);
        Image plain, leaped;
        RenderSettings set = s.settings;
        set.leap = LeapMode::None;
        const RenderStats a = render(s.volume, s.tf, s.camera, s.width, s.height, set, plain);
        set.leap = parseLeapMode(mode);
        const RenderStats b = render(s.volume, s.tf, s.camera, s.width, s.height, set, leaped);
        Image diff;
        const VerifyResult v =
            compareImages(leaped, plain, diffPath.empty() ? nullptr : &diff, 16.0f);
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
};

struct MakeColonCommand : Command {
    std::string outPath;
    int64_t seed = 1;
    std::vector<int64_t> dims;
    std::vector<double> spacing;
    bool gzip = true;

    CLI::App* add(CLI::App& root) override {
        CLI::App* app =
            root.add_subcommand("make-colon", "Write the synthetic colon and its ground truth");
        app->add_option("--out", outPath,
                        "Volume file (.nrrd, .nhdr, .mhd or .mha); NAME.truth.json beside it")
            ->required();
        app->add_option("--seed", seed, "Random seed (default 1)")
            ->check(CLI::Range(int64_t(0), int64_t(1) << 62));  // as a scene's "seed"
        app->add_option("--dims", dims, "Voxels X Y Z (default 512 512 361)")
            ->expected(3)
            ->check(CLI::Range(int64_t(4), int64_t(4096)));
        app->add_option("--spacing", spacing, "Voxel spacing X Y Z in mm (default 0.7 0.7 0.7)")
            ->expected(3)
            ->check(numberIn(0.01, 100.0));
        app->add_flag("!--raw", gzip, "Write uncompressed data (default: gzip)");
        return app;
    }

    int run(std::ostream& out, std::ostream& err) override {
        ColonParams p;
        p.seed = seed;
        if (!dims.empty()) p.dims = {dims[0], dims[1], dims[2]};
        if (!spacing.empty()) p.spacing = {spacing[0], spacing[1], spacing[2]};
        const fs::path file(outPath);
        std::string ext = file.extension().string();
        // Case-insensitive, as the loaders.
        for (char& c : ext) c = char(std::tolower(static_cast<unsigned char>(c)));
        if (ext != ".nrrd" && ext != ".nhdr" && ext != ".mhd" && ext != ".mha") {
            throw CLI::ValidationError("--out",
                                       "'" + outPath + "' must end in .nrrd, .nhdr, .mhd or .mha");
        }
        VolumeSaveOptions opt;
        opt.compress = gzip;
        const fs::path truth = colonTruthPath(file);
        checkOutput(outPath, false);
        checkOutput(truth.string(), false);
        checkVolumeSave(file, opt);
        const SyntheticColon colon = generate(p, err);
        OutputSet outputs;  // the volume (and its data file) and the truth, all or nothing
        saveVolume(colon.volume, file, opt, outputs);
        writeColonTruthJson(colon.truth, outputs.stage(truth));
        outputs.publish();
        out << "wrote " << outPath << " (" << p.dims.x << "x" << p.dims.y << "x" << p.dims.z
            << " i16, " << p.spacing.x << " x " << p.spacing.y << " x " << p.spacing.z
            << " mm) and " << truth.string() << " (" << colon.truth.centerlineMm.size()
            << " centreline points, " << colon.truth.polyps.size() << " polyps)\n";
        return kExitOk;
    }

    static SyntheticColon generate(const ColonParams& p, std::ostream& err) {
        Progress progress(err, "generating the synthetic colon");
        try {
            return generateColon(p, progress.callback());
        } catch (const std::invalid_argument& e) {  // the extent: (dims - 1) x spacing
            throw CLI::ValidationError("--dims, --spacing", e.what());
        }
    }
};

struct BenchCommand : Command {
    SceneOptions scene;
    int frames = 24, repeat = 3, soak = 0, versusThreads = 0;
    bool coverage = false;
    std::string modes = "none,buffer,oracle", jsonPath, plotPath, pathFile, versusGradient,
                versusSampling;

    CLI::App* add(CLI::App& root) override {
        CLI::App* app = root.add_subcommand(
            "bench",
            "Time every leap mode over views along the colon (interleaved), check exactness");
        scene.add(app);
        CLI::Option* framesOption =
            app->add_option("--frames", frames, "Number of views (default 24)")
                ->check(CLI::Range(1, 100000));
        CLI::Option* repeatOption =
            app->add_option("--repeat", repeat,
                            "Renders of each view per mode; the median time is kept (default 3)")
                ->check(CLI::Range(1, 100));
        CLI::Option* modesOption =
            app->add_option("--modes", modes,
                            "Comma-separated leap modes (default none,buffer,oracle)")
                ->check(checkModes);
        app->add_option("--json", jsonPath, "Write the results as JSON here");
        app->add_option("--plot", plotPath,
                        "Write a chart of every view's time per mode here (.png, .jpg, ...)");
        app->add_option("--path", pathFile, "Recorded path to play (default: the built-in colon's)")
            ->check(CLI::ExistingFile);
        app->add_flag("--coverage", coverage,
                      "Also time the coverage accounting of each view (marking what it shows of "
                      "the wall)");
        CLI::Option* versusOption =
            app->add_option("--versus-gradient", versusGradient,
                            "Also time every mode with this gradient filter (central, bspline or "
                            "precomputed), interleaved, and print the time ratio to the scene's")
                ->check(CLI::IsMember({"central", "bspline", "precomputed"}));
        CLI::Option* versusSamplingOption =
            app->add_option("--versus-sampling", versusSampling,
                            "Also time every mode with this sample filter (trilinear or "
                            "bspline), interleaved, and print the time ratio to the scene's")
                ->check(CLI::IsMember({"trilinear", "bspline"}));
        CLI::Option* threadsOption =
            app->add_option("--versus-threads", versusThreads,
                            "Also time every mode with N worker threads (fewer than the run's, "
                            "e.g. 1), interleaved: the ratio, the serial share of a frame "
                            "(Karp-Flatt) and what it projects for 16 threads")
                ->check(CLI::Range(1, 1024));
        app->add_option("--soak", soak,
                        "Instead: a soak of N frames in the scene's leap mode (1,000 views "
                        "along the path, or N/10 for a shorter soak, over and over), every 100th "
                        "checked against plain ray casting: frame times and resident memory of "
                        "the first and last 1,000 (or N/10) frames (--coverage marks the wall "
                        "too; --json, --plot)")
            ->check(CLI::Range(10, 10000000))
            ->excludes(framesOption)
            ->excludes(repeatOption)
            ->excludes(modesOption)
            ->excludes(versusOption)
            ->excludes(versusSamplingOption)
            ->excludes(threadsOption);
        return app;
    }
    int threads() const override { return scene.threads; }

    // bench --soak: the views repeat every window (1,000 frames, or a tenth of a shorter
    // soak), so the first and the last window compare (app/soak.h).
    int runSoak(std::ostream& out, std::ostream& err) {
        const Scene s = scene.load(err);
        const int period = soakWindow(soak);  // the window's views, every window
        const std::vector<Camera> views = pathFile.empty()
                                              ? defaultViews(scene, s, period)
                                              : benchCameras(readRecordedPath(pathFile), period);
        SoakOptions opt;
        opt.frames = soak;
        opt.coverage = coverage;
        SoakReport r = runBenchSoak(s, views, opt, err);
        r.what =
            "bench, " + (scene.scene.empty() ? std::string("the built-in colon") : scene.scene);
        printSoak(r, out);
        OutputSet outputs;
        if (!jsonPath.empty()) outputs.stage(jsonPath).write(soakJson(r));
        if (!plotPath.empty()) writeSoakPlot(r, stageImage(outputs, plotPath));
        outputs.publish();
        if (!plotPath.empty()) out << "wrote " << plotPath << "\n";
        return r.exact() ? kExitOk : kExitVerifyFailed;
    }

    int run(std::ostream& out, std::ostream& err) override {
        checkOutput(jsonPath, false);
        checkOutput(plotPath, true);
        if (versusThreads > 0 && versusThreads >= threadsInUse()) {
            throw CLI::ValidationError("--versus-threads",
                                       "must be fewer than the " + std::to_string(threadsInUse()) +
                                           " worker threads the run uses (--threads, or all "
                                           "hardware threads)");
        }
        if (soak) return runSoak(out, err);
        const Scene s = scene.load(err);
        std::vector<Camera> cameras;
        std::string views;
        if (!pathFile.empty()) {
            cameras = benchCameras(readRecordedPath(pathFile), frames);
            views = "recorded path " + pathFile;
        } else {
            cameras = defaultViews(scene, s, frames);
            if (scene.scene.empty()) {
                views =
                    "the built-in colon's default path (datasets/paths/colon-default.path.json)";
            }
        }
        BenchOptions opt;
        opt.frames = frames;
        opt.repeat = repeat;
        opt.coverage = coverage;
        if (!versusGradient.empty()) opt.versusGradient = parseGradientFilter(versusGradient);
        if (!versusSampling.empty()) opt.versusSampling = parseSampleFilter(versusSampling);
        opt.versusThreads = versusThreads;
        opt.modes.clear();
        std::istringstream list(modes);
        for (std::string m; std::getline(list, m, ',');) opt.modes.push_back(parseLeapMode(m));
        BenchResult r = runBench(s, cameras, opt, err);
        if (!views.empty()) r.path = views;
        printBench(r, out);
        OutputSet outputs;  // the JSON and the chart, all or nothing
        if (!jsonPath.empty()) outputs.stage(jsonPath).write(benchJson(r));
        if (!plotPath.empty()) writeBenchPlot(r, stageImage(outputs, plotPath));
        outputs.publish();
        if (!plotPath.empty()) out << "wrote " << plotPath << "\n";
        int64_t diff = 0;
        for (const BenchModeResult& m : r.modes) diff += m.diffPixelsTotal;
        return diff == 0 ? kExitOk : kExitVerifyFailed;
    }

    static std::string checkModes(const std::string& v) {
        std::istringstream list(v);
        for (std::string m; std::getline(list, m, ',');) {
            if (m != "none" && m != "buffer" && m != "oracle") {
                return "unknown leap mode '" + m + "' (choose none, buffer or oracle)";
            }
        }
        return std::string();
    }
};

struct CenterlineCommand : Command {
    SceneOptions scene;
    std::string outPath;

    CLI::App* add(CLI::App& root) override {
        CLI::App* app =
            root.add_subcommand("centerline", "Extract the lumen's centreline from the volume");
        scene.add(app);
        app->add_option("--out", outPath, "JSON to write: {\"points_mm\": [[x, y, z], ...]}")
            ->required();
        return app;
    }
    int threads() const override { return scene.threads; }

    int run(std::ostream& out, std::ostream& err) override {
        checkOutput(outPath, false);
        const Scene s = scene.load(err);
        std::vector<glm::dvec3> line;
        {
            Progress progress(err, "extracting the centreline");
            line = extractCenterline(s.volume, CenterlineSettings{}, progress.callback());
        }
        // The library returns a one-voxel lumen's centreline of 0 mm; as a file it is of no use.
        const glm::dvec3 sp = s.volume.spacing();
        if (polylineLengthMm(line) < std::min({sp.x, sp.y, sp.z})) {
            throw std::runtime_error(s.volumeDescription +
                                     ": the largest enclosed air region is "
                                     "shorter than a voxel, so there is no centreline to follow "
                                     "(is it a CT volume in Hounsfield units, with air inside?)");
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
};

// "0.5,1,2": positive numbers, else CLI::ValidationError naming the option.
template <typename T>
std::vector<T> parseList(const std::string& text, const std::string& option) {
    std::vector<T> out;
    std::istringstream list(text);
    for (std::string item; std::getline(list, item, ',');) {
        std::istringstream one(item);
        T v{};
        if (!(one >> v) || !one.eof() || !(v > T(0))) {
            throw CLI::ValidationError(
                option, "expected positive numbers separated by commas, got '" + text + "'");
        }
        out.push_back(v);
    }
    if (out.empty()) throw CLI::ValidationError(option, "needs at least one value");
    return out;
}

struct TradeoffCommand : Command {
    SceneOptions scene;
    int frames = 4;
    std::string steps, sizes = "256,512", gradients = "central,bspline", samplings = "trilinear";
    std::string csvPath, plotPath;
    bool truth = false;
    double truthStep = 1.0 / 32.0;

    CLI::App* add(CLI::App& root) override {
        CLI::App* app = root.add_subcommand(
            "tradeoff",
            "Image error against time per frame, over step sizes, image sizes and leap modes "
            "(and gradient and sample filters, against the truth)");
        scene.add(app);
        app->add_option("--frames", frames, "Views along the colon (default 4)")
            ->check(CLI::Range(1, 1000));
        app->add_option("--steps", steps,
                        "Steps in voxels, comma-separated (default 0.125,0.25,0.5,1,2; with "
                        "--truth 0.25,0.5,1)");
        app->add_option("--sizes", sizes, "Square image sizes, comma-separated (default 256,512)");
        app->add_flag("--truth", truth,
                      "Measure against the truth (the generated volume's continuous field, "
                      "rendered at --truth-step) instead of a fine step of the same "
                      "reconstruction: image, first-hit and shading-normal errors");
        app->add_option("--truth-step", truthStep,
                        "With --truth: the truth's step in voxels (default 1/32)")
            ->check(CLI::Range(1e-3, 1.0))
            ->needs("--truth");
        app->add_option("--gradients", gradients,
                        "With --truth: gradient filters to compare, of central, bspline and "
                        "precomputed (default central,bspline)")
            ->needs("--truth");
        app->add_option("--samplings", samplings,
                        "With --truth: sample filters to compare, of trilinear and bspline "
                        "(default trilinear)")
            ->needs("--truth");
        app->add_option("--csv", csvPath,
                        "CSV to write (default tradeoff.csv; with --truth tradeoff-truth.csv)");
        app->add_option("--plot", plotPath,
                        "Plot to write (default tradeoff.png; with --truth tradeoff-truth.png)");
        return app;
    }
    int threads() const override { return scene.threads; }

    int run(std::ostream& out, std::ostream& err) override {
        if (csvPath.empty()) csvPath = truth ? "tradeoff-truth.csv" : "tradeoff.csv";
        if (plotPath.empty()) plotPath = truth ? "tradeoff-truth.png" : "tradeoff.png";
        checkOutput(csvPath, false);
        checkOutput(plotPath, true);
        if (truth) return runAgainstTruth(out, err);
        const TradeoffOptions opt = options();
        const Scene s = scene.load(err);
        const std::vector<TradeoffRow> rows =
            runTradeoff(s, defaultViews(scene, s, frames), opt, err);
        printTradeoff(rows, out);
        OutputSet outputs;  // the CSV and the chart, all or nothing
        outputs.stage(csvPath).write(tradeoffCsv(rows));
        writeTradeoffPlot(rows, stageImage(outputs, plotPath),
                          "leapscope: image error against time per frame, " +
                              std::to_string(frames) + " views along the colon");
        outputs.publish();
        out << "wrote " << csvPath << " and " << plotPath << "\n";
        int64_t diff = 0;
        for (const TradeoffRow& r : rows) diff += r.diffPixelsVsNone;
        return diff == 0 ? kExitOk : kExitVerifyFailed;
    }

    int runAgainstTruth(std::ostream& out, std::ostream& err) const {
        TruthTradeoffOptions opt;
        if (!steps.empty()) opt.stepsVoxels = checkedSteps();
        opt.sizes = checkedSizes();
        opt.truthStepVoxels = truthStep;
        opt.gradients = filterList(gradients, "--gradients", parseGradientFilter);
        opt.samplings = filterList(samplings, "--samplings", parseSampleFilter);
        const Scene s = scene.load(err);
        if (!s.makeField) {
            throw CLI::ValidationError("--truth", s.volumeDescription +
                                                      " is read from a file: only generated "
                                                      "volumes have a truth to measure against");
        }
        const std::unique_ptr<ScalarField> field = s.makeField();
        const std::vector<TruthRow> rows =
            runTruthTradeoff(s, *field, defaultViews(scene, s, frames), opt, err);
        printTruthTradeoff(rows, out);
        OutputSet outputs;  // the CSV and the chart, all or nothing
        outputs.stage(csvPath).write(truthCsv(rows));
        writeTruthPlot(rows, stageImage(outputs, plotPath),
                       "leapscope: error against the truth and time per frame, " +
                           std::to_string(frames) + " views");
        outputs.publish();
        out << "wrote " << csvPath << " and " << plotPath << "\n";
        int64_t diff = 0;
        for (const TruthRow& r : rows) diff += r.diffPixelsVsNone;
        return diff == 0 ? kExitOk : kExitVerifyFailed;
    }

    // A comma-separated list of filters, each parsed by `parse`; at least one.
    template <typename F>
    static std::vector<F> filterList(const std::string& text, const std::string& option,
                                     F (*parse)(const std::string&)) {
        std::vector<F> v;
        std::istringstream list(text);
        for (std::string name; std::getline(list, name, ',');) {
            try {
                v.push_back(parse(name));
            } catch (const std::invalid_argument& e) {
                throw CLI::ValidationError(option, e.what());
            }
        }
        if (v.empty()) throw CLI::ValidationError(option, "needs at least one filter");
        return v;
    }

    std::vector<double> checkedSteps() const {
        std::vector<double> v = parseList<double>(steps, "--steps");
        for (double x : v) {
            // Its reference step is a quarter of the finest: below 0.01 voxels it would take hours.
            if (!(x >= 0.01 && x <= 100.0)) {
                throw CLI::ValidationError("--steps",
                                           "steps go from 0.01 to 100 voxels, got '" + steps + "'");
            }
        }
        return v;
    }
    std::vector<int> checkedSizes() const {
        std::vector<int> v = parseList<int>(sizes, "--sizes");
        for (int n : v) {
            if (n > 4096) throw CLI::ValidationError("--sizes", "sizes go up to 4096");
        }
        return v;
    }

    TradeoffOptions options() const {
        TradeoffOptions opt;
        opt.frames = frames;
        if (!steps.empty()) opt.stepsVoxels = checkedSteps();
        opt.sizes = checkedSizes();
        opt.referenceStepVoxels =
            *std::min_element(opt.stepsVoxels.begin(), opt.stepsVoxels.end()) / 4.0;
        return opt;
    }
};

struct MakePathCommand : Command {
    std::string outPath;
    bool reverse = false;

    CLI::App* add(CLI::App& root) override {
        CLI::App* app = root.add_subcommand(
            "make-path", "Write the default autopilot path through the built-in colon");
        app->add_option("--out", outPath, "Recorded path (JSON) to write")->required();
        app->add_flag("--reverse", reverse,
                      "The retrograde flight instead: the same path flown back, looking ahead");
        return app;
    }

    int run(std::ostream& out, std::ostream& err) override {
        checkOutput(outPath, false);
        const Scene s = SceneOptions{}.load(err);
        const RecordedPath forward = defaultColonFlightPath(s.truthCenterline());
        const RecordedPath path = reverse ? reversedPath(forward) : forward;
        writeRecordedPath(path, outPath);
        out << "wrote " << outPath << ": " << path.poses.size() << " poses, "
            << path.durationSeconds() << " s through the built-in colon\n";
        return kExitOk;
    }
};

// A report to stdout, or with --out to a file, atomically (then stdout says so).
void writeReport(const std::string& report, const std::string& outPath, std::ostream& out) {
    if (outPath.empty()) {
        out << report;
        return;
    }
    writeFileAtomic(outPath, report);
    out << "wrote " << outPath << "\n";
}

constexpr const char* kInfoFooter =
    R"(Prints the format, the DICOM series read, dims, voxel type, spacing (mm), origin
(mm: the world position of voxel (0, 0, 0), patient LPS), direction (3x3; column c is
the world direction of index axis c), the value range and the percentiles 1, 5, 50,
95 and 99 (exact, over every voxel: the smallest value with at least p% of the voxels
at or below it), the voxels' memory, and every note the loader made.
--json prints {"format", "series_uid" (null unless DICOM), "dims": [x, y, z], "type",
"spacing", "origin", "direction" (9 numbers, row-major), "range": {"min", "max"},
"percentiles": {"p1", "p5", "p50", "p95", "p99"}, "bytes", "notes": [...]}.
Examples:
  leapscope info colon.nrrd
  leapscope info scans/ct --series 1.2.840.113619.2.55.3.604688 --json --out ct.json
)";

struct InfoCommand : Command {
    std::string input, series, outPath;
    bool json = false;

    CLI::App* add(CLI::App& root) override {
        CLI::App* app = root.add_subcommand(
            "info",
            "Print what a volume file or DICOM input holds: geometry, voxel type, value "
            "range and percentiles, the loader's notes");
        app->add_option("input", input,
                        "Volume file (.nrrd, .nhdr, .mhd, .mha, .nii, .nii.gz) or DICOM input "
                        "(a folder, DICOMDIR or file)")
            ->required();
        app->add_option("--series", series,
                        "DICOM: the series to read (a Series Instance UID, see 'leapscope "
                        "series'); default: the CT (else MR) series with the most images");
        app->add_flag("--json", json, "Print JSON instead of text");
        app->add_option("--out", outPath, "Write the report to this file instead of stdout");
        app->footer(kInfoFooter);
        return app;
    }

    // The notes are part of the report, so unlike the other commands info does not repeat them
    // on stderr.
    int run(std::ostream& out, std::ostream& err) override {
        checkOutput(outPath, false);
        LoadedVolume loaded;
        {
            Progress progress(err, "loading " + input);
            loaded = readVolumeInput(input, VolumeLoadOptions{series, progress.callback()});
        }
        const VoxelStatistics stats = voxelStatistics(loaded.volume);
        writeReport(json ? infoJson(loaded, stats) : infoText(input, loaded, stats), outPath, out);
        return kExitOk;
    }
};

constexpr const char* kSeriesFooter =
    R"(Lists every DICOM series under a folder (nested folders too; other files are
ignored), a DICOMDIR or a file: its Series Instance UID, modality, description, number
of images, dims (columns x rows x slices), spacing (mm), orientation (3x3; columns: the
row direction, the column direction and the slice normal, patient LPS) and, when the
series does not form a volume, why not; then how many files were ignored. Pass a UID to
--series of info, render, fly, ... to read that series.
--json prints [{"series_uid", "modality", "description", "images", "dims": [x, y, z],
"spacing": [x, y, z], "orientation" (9 numbers, row-major), "problem" (only when the
series does not form a volume)}, ...]; the ignored files are then a note on stderr.
Examples:
  leapscope series scans/ct
  leapscope series /media/cdrom/DICOMDIR --json
)";

struct SeriesCommand : Command {
    std::string input, outPath;
    bool json = false;

    CLI::App* add(CLI::App& root) override {
        CLI::App* app =
            root.add_subcommand("series", "List the DICOM series of a folder, DICOMDIR or file");
        app->add_option("input", input, "DICOM folder, DICOMDIR or file")->required();
        app->add_flag("--json", json, "Print JSON instead of text");
        app->add_option("--out", outPath, "Write the list to this file instead of stdout");
        app->footer(kSeriesFooter);
        return app;
    }

    int run(std::ostream& out, std::ostream& err) override {
        checkOutput(outPath, false);
        checkInputExists(input);
        DicomScan scan;
        {
            Progress progress(err, "scanning " + input);
            scan = scanDicom(input, progress.callback());
        }
        if (json && scan.ignoredFiles > 0) {
            err << "leapscope: note: " << input << ": " << scan.ignoredFiles << " of " << scan.files
                << " files ignored (not DICOM, or DICOM without an image)\n";
        }
        writeReport(json ? seriesJson(scan) : seriesText(input, scan), outPath, out);
        return kExitOk;
    }
};

}  // namespace

void addHeadlessCommands(CommandLine& commandLine) {
    commandLine.add(std::make_unique<RenderCommand>());
    commandLine.add(std::make_unique<VerifyCommand>());
    commandLine.add(std::make_unique<MakeColonCommand>());
    commandLine.add(std::make_unique<BenchCommand>());
    commandLine.add(std::make_unique<CenterlineCommand>());
    commandLine.add(std::make_unique<TradeoffCommand>());
    commandLine.add(std::make_unique<MakePathCommand>());
    commandLine.add(std::make_unique<InfoCommand>());
    commandLine.add(std::make_unique<SeriesCommand>());
    commandLine.add(makeSliceCommand());
    commandLine.add(makeCoverageCommand());
    commandLine.add(makeFindingsCommand());
    commandLine.add(makeMovieCommand());
}

}  // namespace leapscope
