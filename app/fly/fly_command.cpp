#include "app/fly/fly_command.h"

#include "app/command_options.h"
#include "app/findings.h"
#include "app/fly/keys.h"
#include "app/movie_writer.h"
#include "app/volume_info.h"

#include <algorithm>
#include <ostream>

namespace leapscope {

namespace fs = std::filesystem;

namespace {

// A bare volume: the colon preset, a camera at its centre (the flight then starts on the
// extracted centreline), a step of half the finest spacing.
Scene bareVolumeScene(const std::string& file, const std::string& series, std::ostream& err) {
    Scene s;
    {
        Progress progress(err, "loading " + file);
        setSceneVolume(s, readVolumeInput(file, VolumeLoadOptions{series, progress.callback()}),
                       file);
    }
    printLoadingNotes(s, err);
    s.tf = transferFunctionPreset("colon");
    const glm::dvec3 c = 0.5 * (s.volume.boundsMinMm() + s.volume.boundsMaxMm());
    s.camera.eye = c;
    s.camera.lookAt = c + glm::dvec3(0.0, 0.0, 10.0);
    s.camera.fovYDeg = 70.0;
    const glm::dvec3 sp = s.volume.spacing();
    s.settings.stepMm = 0.5 * std::min({sp.x, sp.y, sp.z});
    s.settings.shading = true;
    return s;
}

}  // namespace

CLI::App* FlyCommand::add(CLI::App& root) {
    CLI::App* app = root.add_subcommand(
        "fly",
        "Fly through the colon in a window (the default): autopilot along the centreline, "
        "live statistics, side-by-side verification");
    CLI::Option* sceneOption =
        app->add_option("--scene", scene, "Scene file (JSON); default: the built-in colon")
            ->check(CLI::ExistingFile);
    app->add_option("--volume", volume,
                    "A CT volume to fly through, with the colon preset: a file (.nrrd, .nhdr, "
                    ".mhd, .mha, .nii, .nii.gz) or DICOM input (a folder, DICOMDIR or file)")
        ->check(CLI::ExistingPath)
        ->excludes(sceneOption);
    app->add_option("--series", series,
                    "DICOM: the series of --volume (or of the scene's volume) to read, a Series "
                    "Instance UID (see 'leapscope series')");
    app->add_option("--path", path, "Recorded path (JSON) for F6 to play")
        ->check(CLI::ExistingFile);
    app->add_option("--size", size, "Window size WxH (default 1024x768)");
    app->add_option("--threads", threadCount, "Render threads (default: all hardware threads)")
        ->check(CLI::Range(1, 1024));
    app->add_option("--step", step, "Sample step in mm, overriding the scene")
        ->check(numberIn(1e-4, 1e4));
    app->add_option("--shading", shading, "Gradient shading on or off, overriding the scene")
        ->check(CLI::IsMember({"on", "off"}));
    app->add_option("--gradient", gradient,
                    "Shading's gradient filter, overriding the scene: bspline, central or "
                    "precomputed (the fastest of the smooth ones: built at start, 12 bytes per "
                    "voxel)")
        ->check(CLI::IsMember({"central", "bspline", "precomputed"}));
    app->add_option("--sampling", sampling,
                    "Sample reconstruction, overriding the scene: trilinear or bspline (the cubic "
                    "B-spline: smoother, about twice the time per frame)")
        ->check(CLI::IsMember({"trilinear", "bspline"}));
    addLeapOption(app, leap, "Leap mode to start with: none, buffer or oracle");
    app->add_flag("--verify", verify, "Start in verification mode (leap buffer | plain)");
    app->add_flag("--no-adaptive", noAdaptive, "Always render at full resolution");
    app->add_flag("--no-slices", noSlices,
                  "Start without the slice views beside the 3-D view (Tab shows them)");
    app->add_option("--frames", frames,
                    "Batch mode: fly the autopilot for N frames, then exit (exit 1 if "
                    "verification found a difference)")
        ->check(CLI::Range(1, 1000000));
    app->add_option("--screenshot", screenshot,
                    "Batch mode: write the window (with the overlay) to this PNG after the last "
                    "frame");
    app->add_option("--click", click,
                    "Batch mode: click the window at X,Y (pixels) halfway through, as the mouse "
                    "would: in the 3-D view the slices go to the surface point under it, in a "
                    "slice the camera moves there")
        ->delimiter(',')
        ->expected(2);
    app->add_option("--findings", findings,
                    "The findings file (JSON), read at the start and saved on every change, key "
                    "images beside it; default: beside the volume or scene file "
                    "(NAME.findings.json), for the built-in colon leapscope-colon.findings.json "
                    "in the current folder");
    app->add_option("--mark", mark,
                    "Batch mode: press F halfway through, then click at X,Y (the finding) and at "
                    "X2,Y2 and X3,Y3 (its diameter's ends) on the frames after it")
        ->delimiter(',')
        ->expected(2, 6);
    app->add_flag("--movie", movie,
                  "Batch mode: record every frame of the 3-D view to an H.264 MP4 at 30 fps, "
                  "leapscope-movie-NNN.mp4 in the current folder (as F7 does)");
    app->add_option("--movie-out", movieOut,
                    "Batch mode: the movie's file instead (implies --movie; an .mp4 or a frame "
                    "pattern such as frames/%04d.png)");
    app->add_flag("--soak", soak,
                  "Batch mode: a soak. The autopilot flies the colon there and back every 1,000 "
                  "frames, coverage is marked on every frame and every 100th is verified; at "
                  "the end, the frame times and resident memory of the first and last 1,000 "
                  "frames, or of a tenth of a shorter soak (see --soak-json, --soak-plot)");
    app->add_option("--soak-json", soakJson,
                    "Batch mode: write the soak's report as JSON here (implies --soak)");
    app->add_option("--soak-plot", soakPlot,
                    "Batch mode: write a chart of the soak's frame times and memory here (.png, "
                    "...; implies --soak)");
    app->footer(flyKeysFooter());
    return app;
}

int FlyCommand::run(std::ostream& out, std::ostream& err) {
    if (!runner) {
        err << "leapscope fly: this leapscope was built without the window (GLFW, Dear ImGui "
               "and OpenGL were not found; scripts/install-deps.sh installs them). The headless "
               "commands render, verify and bench work.\n";
        return kExitBadInput;
    }
    FlyOptions f;
    if (!size.empty()) parseSize(size, "--size", f.width, f.height);
    if (!frames && !screenshot.empty()) {
        throw CLI::ValidationError("--screenshot", "needs --frames N (batch mode)");
    }
    if (!series.empty() && scene.empty() && volume.empty()) {
        throw CLI::ValidationError("--series",
                                   "needs --volume or --scene: the built-in colon is "
                                   "generated and has no DICOM series");
    }
    if (!frames && !click.empty()) {
        throw CLI::ValidationError("--click", "needs --frames N (batch mode)");
    }
    if (!frames && (movie || !movieOut.empty())) {
        throw CLI::ValidationError(movie ? "--movie" : "--movie-out",
                                   "needs --frames N (batch mode); in the window F7 records");
    }
    const bool soaking = soak || !soakJson.empty() || !soakPlot.empty();
    if (!frames && soaking) {
        throw CLI::ValidationError(soak                ? "--soak"
                                   : !soakJson.empty() ? "--soak-json"
                                                       : "--soak-plot",
                                   "needs --frames N (batch mode)");
    }
    checkOutput(soakJson, false);
    checkOutput(soakPlot, true);
    if (!movieOut.empty()) checkMovieOutput(movieOut, 2, 2);  // the view's size comes later
    if (!mark.empty() && (!frames || mark.size() % 2 != 0)) {
        throw CLI::ValidationError("--mark", "needs --frames N and X,Y pairs (1 to 3)");
    }
    checkOutput(screenshot, true);
    f.findingsFile = findingsFile().string();
    if (fs::exists(f.findingsFile)) {
        readFindings(f.findingsFile);  // a bad file stops here, before the window (exit 2)
    } else if (!findings.empty()) {
        checkOutput(f.findingsFile, false);  // the default's folder is checked when saving
    }
    for (size_t i = 0; i + 1 < mark.size(); i += 2) f.mark.emplace_back(mark[i], mark[i + 1]);
    f.builtInColon = scene.empty() && volume.empty();
    f.pathFile = path;
    f.frames = frames;
    f.screenshot = screenshot;
    f.verify = verify;
    f.adaptive = !noAdaptive;
    f.slices = !noSlices;
    f.movie = movie || !movieOut.empty();
    f.movieOut = movieOut;
    f.soak = soaking;
    f.soakJson = soakJson;
    f.soakPlot = soakPlot;
    if (!click.empty()) {
        f.click = true;
        f.clickX = click[0];
        f.clickY = click[1];
    }
    // The scene's choices by value: the window may load the scene whenever it is ready.
    f.loadScene = [scene = scene, volume = volume, series = series, step = step, shading = shading,
                   gradient = gradient, sampling = sampling, leap = leap](std::ostream& e) {
        return loadFlyScene(scene, volume, series, step, shading, gradient, sampling, leap, e);
    };
    return runner(f, out, err);
}

std::filesystem::path FlyCommand::findingsFile() const {
    if (!findings.empty()) return findings;
    return defaultFindingsFile(!volume.empty() ? volume : scene);
}

Scene loadFlyScene(const std::string& scene, const std::string& volume, const std::string& series,
                   double step, const std::string& shading, const std::string& gradient,
                   const std::string& sampling, const std::string& leap, std::ostream& err) {
    Scene s = volume.empty() ? loadSceneOrColon(scene, series, err)
                             : bareVolumeScene(volume, series, err);
    if (step > 0.0) s.settings.stepMm = step;
    if (!shading.empty()) s.settings.shading = shading == "on";
    if (!leap.empty()) s.settings.leap = parseLeapMode(leap);
    if (!gradient.empty()) s.settings.gradient = parseGradientFilter(gradient);
    if (!sampling.empty()) s.settings.sampling = parseSampleFilter(sampling);
    prepareGradients(s, err);  // after the overrides
    return s;
}

std::string flyKeysFooter() {
    std::string text = "Keys in the window:\n";
    for (const KeyHelp& k : keyHelp()) {
        std::string keys = k.keys;
        keys.resize(std::max<size_t>(keys.size() + 1, 22), ' ');
        text += "  " + keys + k.what + "\n";
    }
    text +=
        "Without a display the window cannot open (exit 2): use render, verify or bench, or\n"
        "xvfb-run -a leapscope fly --frames 10 --screenshot shot.png for a headless check.";
    return text;
}

}  // namespace leapscope
