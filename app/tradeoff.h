// Error against run time: sweeps the sample step, the image size and the leap mode over the
// benchmark views and measures, for each, the time per frame and the image error against a
// fine-step reference (RMS, largest difference, PSNR). Because leaping is exact, leaped and
// plain images are identical at every step: leaping moves the curve left, never up.
//
// The fine-step reference shares the renderer's reconstruction, so it sees only the sampling
// along the ray. The truth report (runTruthTradeoff) measures against the truth renderer
// (renderer/truth.h) casting through the scene's continuous field instead: the image, the first
// hit and the shading normal, for every gradient filter and sample filter as well.
#pragma once

#include "app/scene.h"
#include "renderer/field.h"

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

struct TruthTradeoffOptions {
    std::vector<double> stepsVoxels{0.25, 0.5, 1.0};  // in voxels of the finest axis
    std::vector<int> sizes{256, 512};
    std::vector<LeapMode> modes{LeapMode::None, LeapMode::Buffer};  // none always runs, first
    std::vector<GradientFilter> gradients{GradientFilter::Central, GradientFilter::BSpline};
    std::vector<SampleFilter> samplings{SampleFilter::Trilinear};
    double truthStepVoxels = 1.0 / 32.0;
};

struct TruthRow {
    int size = 0;
    double stepVoxels = 0.0, stepMm = 0.0;
    LeapMode mode = LeapMode::None;
    GradientFilter gradient = GradientFilter::Central;
    SampleFilter sampling = SampleFilter::Trilinear;
    double meanMs = 0.0;               // mean timed frame
    double rms = 0.0, maxError = 0.0;  // RGB over black against the truth image
    // First-hit depth error over the pixels both hit: the median (the wall), the RMS and 99th
    // percentile (silhouettes, where one image sees a fold's edge and the other what lies
    // behind, dominate those).
    double hitMedianMm = 0.0, hitRmsMm = 0.0, hitP99Mm = 0.0;
    double hitMismatch = 0.0;  // share of pixels hit in one of the two images only
    // The same error once the image's depths are refined between lattice samples
    // (refineFirstHits): what is left is the reconstruction's.
    double refinedMedianMm = 0.0, refinedRmsMm = 0.0, refinedP99Mm = 0.0;
    double refineMs = 0.0;  // mean time of the refinement per frame
    // The angle between the shading gradient at the image's first hit and the field's gradient
    // there, as lines (the headlight is two-sided), over the pixels both hit.
    double normalMedianDeg = 0.0, normalRmsDeg = 0.0, normalP99Deg = 0.0;
    int64_t diffPixelsVsNone = 0;  // leaped modes: pixels differing from plain
};

// Every option x step x size x mode over the views, against truth images of `field` rendered
// once per view and size at the truth step. Progress (with the time left) on `progress`.
std::vector<TruthRow> runTruthTradeoff(const Scene& scene, const ScalarField& field,
                                       const std::vector<Camera>& cameras,
                                       const TruthTradeoffOptions& options, std::ostream& progress);
std::string truthCsv(const std::vector<TruthRow>& rows);
void printTruthTradeoff(const std::vector<TruthRow>& rows, std::ostream& out);
// The median normal error (the error the voxel-grid ripple shows in; the image RMS is set by
// the geometry the voxels cannot hold, and barely moves) against time per frame, log-log, one
// line per sample filter, gradient filter, size and mode.
void writeTruthPlot(const std::vector<TruthRow>& rows, StagedFile& out, const std::string& title);

std::string tradeoffCsv(const std::vector<TradeoffRow>& rows);
void printTradeoff(const std::vector<TradeoffRow>& rows, std::ostream& out);
// RMS error against time per frame, log-log, one line per size and mode, into an output staged
// with the image's extension (app/plot.h). Throws FileError naming the target.
void writeTradeoffPlot(const std::vector<TradeoffRow>& rows, StagedFile& out,
                       const std::string& title);

}  // namespace leapscope
