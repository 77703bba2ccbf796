// Error against run time: sweeps the sample step, the image size and the leap mode over the
// benchmark views and measures, for each, the time per frame and the image error against a
// fine-step reference (RMS, largest difference, PSNR). Because leaping is exact, leaped and
// plain images are identical at every step: leaping moves the curve left, never up.
#pragma once

#include "app/scene.h"

#include <iosfwd>
#include <string>
#include <vector>

namespace leapscope {

class StagedFile;

struct TradeoffOptions {
    int frames = 4;
    std::vector<double> stepsVoxels{0.125, 0.25, 0.5, 1.0, 2.0};  // in voxels of the finest axis
    std::vector<int> sizes{256, 512};                             // square images
    std::vector<LeapMode> modes{LeapMode::None, LeapMode::Buffer};
    double referenceStepVoxels = 1.0 / 32.0;
};

struct TradeoffRow {
    int size = 0;
    double stepVoxels = 0.0, stepMm = 0.0;
    LeapMode mode = LeapMode::None;
    double meanMs = 0.0;           // mean timed frame
    double rms = 0.0;              // RGB over black, against the reference, mean over frames
    double maxError = 0.0;         // largest channel difference over all frames
    double psnrDb = 0.0;           // from the mean squared error
    int64_t diffPixelsVsNone = 0;  // leaped modes: pixels differing from plain at this step
};

std::vector<TradeoffRow> runTradeoff(const Scene& scene, const std::vector<Camera>& cameras,
                                     const TradeoffOptions& options, std::ostream& progress);

std::string tradeoffCsv(const std::vector<TradeoffRow>& rows);
void printTradeoff(const std::vector<TradeoffRow>& rows, std::ostream& out);
// RMS error against time per frame, log-log, one line per size and mode, into an output staged
// with the image's extension (app/plot.h). Throws FileError naming the target.
void writeTradeoffPlot(const std::vector<TradeoffRow>& rows, StagedFile& out,
                       const std::string& title);

}  // namespace leapscope
