// What the commands (app/commands.cpp, app/fly/fly_command.cpp) share: option validators, the
// scene options of every rendering command, progress on stderr, the up-front output checks.
#pragma once

#include "app/scene.h"
#include "navigation/recorded_path.h"
#include "renderer/util/progress.h"

#include <CLI/CLI.hpp>

#include <chrono>
#include <iosfwd>
#include <memory>
#include <mutex>
#include <string>

namespace leapscope {

// A number in [lo, hi]. CLI11's Range and PositiveNumber let NaN through (every comparison
// with it is false), and a step of 1e-7 mm would take a render days.
CLI::Validator numberIn(double lo, double hi);

// "WxH" with 1..16384 into w and h, else CLI::ValidationError naming the option.
void parseSize(const std::string& text, const std::string& option, int& w, int& h);

// Fails before long work when an output could not be written at its end: its folder is
// missing or not writable, a folder is in its place, its name is too long for the file system,
// or (images) no writer handles its extension. An empty path is an output not asked for.
// Commands check every output first, so none fails for a reason known before the work.
void checkOutput(const std::string& path, bool image);

// "about 1 min 05 s left" for work `fraction` done in `elapsedSeconds`, assuming the rest goes
// at the same pace; empty before any progress.
std::string timeLeftText(double elapsedSeconds, double fraction);

// Progress of long work on stderr, one line rewritten in place, at most every whole percent;
// with `timeLeft`, followed by an estimate of the time left (timeLeftText).
class Progress {
  public:
    Progress(std::ostream& err, std::string what, bool timeLeft = false)
        : err_(err), what_(std::move(what)), timeLeft_(timeLeft) {}
    ~Progress();
    Progress(const Progress&) = delete;
    Progress& operator=(const Progress&) = delete;
    ProgressCallback callback();

  private:
    std::ostream& err_;
    std::string what_;
    bool timeLeft_;
    std::chrono::steady_clock::time_point start_ = std::chrono::steady_clock::now();
    std::mutex m_;
    int last_ = -1;
    bool shown_ = false;
};

// The scene file, or the built-in colon when `file` is empty, with progress and the loading's
// notes on `err`. `series`: the DICOM series of the scene's volume (--series), overriding the
// scene's; empty for the scene's own choice.
Scene loadSceneOrColon(const std::string& file, const std::string& series, std::ostream& err);

// What the loading of a scene said, on `err`: the DICOM series read, then every note, one line
// each ("leapscope: note: <input>: <note>").
void printLoadingNotes(const Scene& scene, std::ostream& err);

// The gradient volume the Precomputed filter interpolates (renderer/gradient_volume.h): the
// scene's own when it has one, else built now from its volume with progress on `err` when
// `needed`; null when not needed. Its memory is said on `err` as it is built.
std::shared_ptr<const GradientVolume> gradientVolumeFor(const Scene& scene, bool needed,
                                                        std::ostream& err);
// Gives the scene its gradient volume when its settings shade with the Precomputed filter. The
// commands that render call it once their overrides are applied (SceneOptions::load, fly);
// loadSceneOrColon does not, so commands that only read the volume or its truth build none.
void prepareGradients(Scene& scene, std::ostream& err);

// The worker threads rendering uses: the task arena's size, cut to --threads (a
// tbb::global_control limit the arena does not show).
int threadsInUse();

// --leap on `app`: none, buffer or oracle, into `leap` (empty when not given).
CLI::Option* addLeapOption(CLI::App* app, std::string& leap, const std::string& help);

// Options every headless rendering command shares.
struct SceneOptions {
    std::string scene;
    std::string series;  // DICOM: the series of the scene's volume
    int threads = 0;
    std::string size;  // "WxH" override
    double step = 0.0;
    std::string shading;   // "", "on", "off"
    std::string gradient;  // "", "central", "bspline", "precomputed"
    std::string sampling;  // "", "trilinear", "bspline"

    void add(CLI::App* app);
    // The scene with the overrides applied.
    Scene load(std::ostream& err) const;
};

// The flight of commands given no --path: the built-in colon's shipped path (no --scene); a
// generated colon's default flight; else a flight along the centreline extracted from the
// volume (progress on `err`).
RecordedPath defaultScenePath(const SceneOptions& options, const Scene& scene, std::ostream& err);

}  // namespace leapscope
