// The playback benchmark: renders a sequence of views in every leap mode, interleaved frame by
// frame so machine noise hits the modes alike, each view `repeat` times per mode with the median
// time kept (on a shared virtual machine single frames swing widely: docs/performance.md), and
// reports times, speedups, samples per ray, the share of the oracle's saving the leap buffer
// achieves, and the pixels that differ from plain ray casting in every frame (which must be 0).
#pragma once

#include "app/scene.h"
#include "navigation/recorded_path.h"

#include <iosfwd>
#include <limits>
#include <optional>
#include <string>
#include <vector>

namespace leapscope {

class StagedFile;

struct BenchOptions {
    int frames = 24;
    int repeat = 3;  // renders of each view per mode; the median time is kept
    std::vector<LeapMode> modes{LeapMode::None, LeapMode::Buffer, LeapMode::Oracle};
    // Also time the coverage accounting of each view (navigation/coverage.h): the lumen and its
    // wall are set up once, untimed; each view is rendered once more with its first-hit depth,
    // and marking it is the timed phase.
    bool coverage = false;
    // Also time every mode with this gradient filter (when it differs from the scene's),
    // interleaved with the others and checked against plain ray casting with the same filter:
    // what a reconstruction option costs, as a ratio in one run.
    std::optional<GradientFilter> versusGradient;
    // Likewise with this sample filter (with the scene's gradient filter).
    std::optional<SampleFilter> versusSampling;
    // Also time every mode with this many worker threads (fewer than the run's; 0: not at all),
    // in a task arena of that size, interleaved with the others: how a frame scales with
    // threads, as a ratio in one run, and the share of it that does not (BenchResult).
    int versusThreads = 0;
};

struct BenchModeResult {
    LeapMode mode = LeapMode::None;
    GradientFilter gradient = GradientFilter::Central;
    SampleFilter sampling = SampleFilter::Trilinear;
    int threads = 0;              // worker threads it rendered with
    std::vector<double> frameMs;  // timed part of each frame (median over the repeats)
    std::vector<double> leapMs;   // Buffer: block + detector rays and filling, per frame (median)
    // The rest of each render() call (median): classifying the transfer function, setting up
    // the frame and its leaping, the oracle's untimed search excluded. Serial code, run per frame.
    std::vector<double> setUpMs;
    double samplesPerRay = 0.0;   // mean over frames
    int64_t diffPixelsTotal = 0;  // against none, over all frames and repeats
    int64_t raysLimited = 0;
    double mean() const;
    double median() const;
    double p95() const;
};

struct BenchResult {
    std::string machine;
    int threads = 0;
    int frames = 0, width = 0, height = 0, repeat = 1;
    std::string path;  // what the frames follow
    std::vector<BenchModeResult> modes;
    std::vector<double> coverageMs;  // BenchOptions::coverage: marking each view
    size_t wallElements = 0;
    GradientFilter gradient = GradientFilter::Central;  // the scene's
    SampleFilter sampling = SampleFilter::Trilinear;    // the scene's
    bool versus = false;                                // BenchOptions::versusGradient ran
    bool versusSampling = false;                        // BenchOptions::versusSampling ran
    int versusThreads = 0;                              // BenchOptions::versusThreads, if it ran
    int64_t leapBytes = 0;  // the leap buffer's per-frame memory (RenderStats::leapBytes)
    double peakResidentMb = std::numeric_limits<double>::quiet_NaN();  // the process's, at the end
    // The mode with the scene's filters and the run's threads, or with `g`, `s` and `threads`;
    // null if it did not run.
    const BenchModeResult* find(LeapMode m) const { return find(m, gradient, sampling, threads); }
    const BenchModeResult* find(LeapMode m, GradientFilter g, SampleFilter s, int threads) const;
    // Whether m rendered with the scene's gradient and sample filters.
    bool scenesFilters(const BenchModeResult& m) const {
        return m.gradient == gradient && m.sampling == sampling;
    }
    // (t_none - t_buffer) / (t_none - t_oracle) from the mean frame times; NaN if unavailable.
    double oracleSavingShare() const;
    // The serial share of mode m's frame (scene's filter) from its mean times with
    // versusThreads and with the run's threads: e in t(n) = t(1) (e + (1 - e) / n), the
    // experimentally determined serial fraction of Karp and Flatt (1990). It holds whatever does
    // not scale: serial code, load imbalance, and on a machine whose threads share a core, the
    // sharing. NaN if versusThreads did not run.
    double serialShare(LeapMode m) const;
    // Mode m's mean frame time on n threads by t(n) = t(1) (e + (1 - e) / n), e = serialShare().
    double projectedMs(LeapMode m, int n) const;
};

// The views: `frames` poses spread evenly in time over a recorded path when one is given; else,
// for a scene with a centreline (the synthetic colon), cameras spread along it looking ahead;
// otherwise the scene's camera for every frame.
std::vector<Camera> benchCameras(const Scene& scene, int frames);
std::vector<Camera> benchCameras(const RecordedPath& path, int frames);

BenchResult runBench(const Scene& scene, const std::vector<Camera>& cameras,
                     const BenchOptions& options, std::ostream& progress);

void printBench(const BenchResult& r, std::ostream& out);
std::string benchJson(const BenchResult& r);
// The time of every view, one line per mode, and the leap buffer's search (block and detector
// rays plus the fill), as a chart with linear axes from 0 ms, into an output staged with the
// image's extension (app/plot.h). Throws FileError naming the target.
void writeBenchPlot(const BenchResult& r, StagedFile& out);

// "<cpu model>, N hardware threads" for benchmark reports.
std::string machineDescription();

}  // namespace leapscope
