// The soak: thousands of frames in a row, to show that a long reading session stays flat in
// memory and in time. A SoakMeter takes every frame's time and, every `sampleEvery` frames, the
// process's resident memory; its report compares the first and the last window of frames.
//
// Comparing like with like. The flight of a soak repeats itself (the bench plays the same
// window of views again and again; the window's autopilot flies the colon there and back every
// 1,000 frames), so in a soak of 10,000 frames the first and the last thousand show the same
// views and differ only by what the long run did to the process: a leak, a cache that grows, a
// fragmented heap, a slower allocator. (In the window's shorter soaks the windows are shorter
// than the flight's period: their times compare different views.) Verification frames (the leaped
// image against plain ray casting, every `verifyEvery` frames) render twice and are left out of the
// times.
//
// Warm-up. The first window fills the caches and pools of the process (the renderer's buffers,
// OpenGL's, the coverage map's regions); memory is compared from its end to the end of the run.
#pragma once

#include "app/scene.h"
#include "renderer/camera.h"

#include <chrono>
#include <cstdint>
#include <iosfwd>
#include <string>
#include <vector>

namespace leapscope {

class StagedFile;

// The frames a soak compares at its start and its end: 1,000, or a tenth of a shorter run.
int soakWindow(int frames);

// This process's resident memory in MB (/proc/self/statm); NaN where it cannot be read.
double residentMb();
// The most this process has been resident so far, in MB (getrusage); NaN where it cannot be read.
double peakResidentMb();

struct SoakSample {
    int frame = 0;  // frames done when it was taken
    double residentMb = 0.0;
};

struct SoakReport {
    std::string what;  // "bench" or "window", and the scene
    std::string machine;
    int threads = 0, width = 0, height = 0;
    int frames = 0, window = 0, verifyEvery = 0;
    std::vector<double> frameMs;  // every frame; NaN for verification frames (not timed)
    std::vector<SoakSample> memory;
    int64_t verifiedFrames = 0, differingPixels = 0;
    // Every verified frame equal to plain ray casting: a soak with any differing pixel fails
    // (exit 1 of bench --soak and fly --soak).
    bool exact() const { return differingPixels == 0; }
    double coverageShare = -1.0;  // share of the wall seen at the end; < 0 without coverage

    // Percentile q of the timed frames among the first, the second or the last `window` frames.
    double firstMs(double q) const;
    double secondMs(double q) const;
    double lastMs(double q) const;
    // Resident memory at the end of the first window (after warm-up) and at the end; the largest.
    double warmMb() const;
    double endMb() const;
    double peakMb() const;
    double memoryGrowth() const { return endMb() / warmMb() - 1.0; }  // 0.01 is 1%
    // The bounds of a soak: memory grows at most 1% after warm-up; the median and the 99th
    // percentile of the last window are within 10% of the first's.
    bool memoryFlat() const { return memoryGrowth() <= 0.01; }
    bool timeSteady() const;
};

class SoakMeter {
  public:
    SoakMeter(int frames, int sampleEvery = 100);
    // One frame done, `ms` long; verification frames pass timed = false.
    void frame(double ms, bool timed);
    void verified(int64_t differingPixels);
    // Every 100 frames and at the end: "soak: frame N of M, ... s left" on one line.
    void showProgress(std::ostream& progress) const;
    int framesDone() const { return int(report_.frameMs.size()); }
    const SoakReport& report() const { return report_; }
    SoakReport& report() { return report_; }

  private:
    int sampleEvery_;
    SoakReport report_;
    std::chrono::steady_clock::time_point start_ = std::chrono::steady_clock::now();
};

struct SoakOptions {
    int frames = 10000;
    int verifyEvery = 100;  // every this many frames, the frame is checked against plain
    bool coverage = true;   // mark every frame's first hits on the wall (navigation/coverage.h)
};

// The bench's soak: `options.frames` frames in the scene's leap mode, frame i showing
// views[i % views.size()] (views.size() should be soakWindow(frames)), every verifyEvery-th one
// also rendered plain and compared, coverage marked on every frame when asked (the lumen and its
// wall are set up first, untimed). Progress on `progress`.
SoakReport runBenchSoak(const Scene& scene, const std::vector<Camera>& views,
                        const SoakOptions& options, std::ostream& progress);

void printSoak(const SoakReport& r, std::ostream& out);
std::string soakJson(const SoakReport& r);
// The median and the 99th percentile of every 100 frames and the resident memory, each relative
// to its value in the first window, against the frame; the bounds drawn dashed. Staged with the
// image's extension (app/plot.h); throws FileError naming the target.
void writeSoakPlot(const SoakReport& r, StagedFile& out);

}  // namespace leapscope
