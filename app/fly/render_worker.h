// The render worker: one thread that renders the newest request and hands finished frames to
// the GUI, so the window never waits for a render.
//
// Hand-over. submit() replaces the pending request (older ones are dropped: only the newest
// camera matters); the worker renders into its own back frame and swaps it with the ready slot
// under a mutex held only for the swap. takeFrame() swaps the ready frame out if there is a new
// one. Neither side ever holds the lock while rendering or uploading.
//
// Adaptive resolution. While the camera moves (request.moving) and request.adaptive is set, the
// worker renders at 1/2 or 1/4 of the size when its estimate of the full-size frame time (from
// the last frame's time per pixel) exceeds request.targetMs; the GUI upscales. A request with
// moving == false, and every verification frame, is rendered at full size.
//
// Verification. Left half: the request's leap mode (Buffer when it is None); right half: plain
// ray casting (LeapMode::None) from the same camera, or with showDiff the difference image
// (x16, black when identical); verification frames have no depth. differingPixels counts the pixels
// that differ; the worker also keeps the total over every verification frame it rendered, even
// those the GUI never showed.
#pragma once

#include "renderer/camera.h"
#include "renderer/raycaster.h"
#include "renderer/transfer_function.h"
#include "renderer/volume.h"

#include <chrono>
#include <condition_variable>
#include <cstdint>
#include <mutex>
#include <optional>
#include <string>
#include <thread>
#include <vector>

namespace leapscope {

struct FrameRequest {
    Camera camera;
    TransferFunction tf;
    RenderSettings settings;
    int width = 0, height = 0;  // full-size image in pixels
    bool verify = false;
    bool showDiff = false;
    bool moving = false;
    bool adaptive = true;
    double targetMs = 50.0;  // adaptive resolution aims at this time per frame
    int baseScale = 1;       // 1, 2 or 4: the user's resolution, at rest too (not in verification)
    bool depth = false;      // also the first-hit depth (not in verification)
};

struct FrameResult {
    uint64_t requestId = 0;
    int width = 0, height = 0;  // of rgba
    std::vector<uint8_t> rgba;  // 8-bit RGBA over black, row-major, y down
    Camera camera;              // the request's
    TransferFunction tf;        // the request's
    RenderSettings settings;    // the request's
    DepthImage depth;           // of the image (width x height) when asked for, else empty
    int scale = 1;              // the image is the full size divided by this (1, 2 or 4)
    RenderStats stats;          // the leaped image (or the only one)
    bool verified = false;
    RenderStats plainStats;            // verification: the plain image
    int64_t differingPixels = 0;       // this frame
    int64_t totalDifferingPixels = 0;  // every verification frame so far
    int64_t verifiedFrames = 0;
    double frameMs = 0.0;  // wall time of the whole frame in the worker
    std::string error;     // the renderer threw (bad settings); no image then
};

// 1, 2 or 4: the smallest downscale whose estimated time (a quarter per halving) meets the target.
int chooseScale(double fullSizeMsEstimate, double targetMs);

class RenderWorker {
  public:
    // `volume` must outlive the worker.
    explicit RenderWorker(const Volume& volume);
    ~RenderWorker();  // stops the thread after the frame in progress
    RenderWorker(const RenderWorker&) = delete;
    RenderWorker& operator=(const RenderWorker&) = delete;

    // Queues the request in place of any pending one; returns its id (increasing from 1).
    uint64_t submit(FrameRequest request);
    // Moves the newest finished frame into `out` if there is one the GUI has not taken.
    bool takeFrame(FrameResult& out);
    // Batch mode only: waits until the frame for request `id` (or a newer one) is finished.
    bool waitForFrame(uint64_t id, FrameResult& out, std::chrono::milliseconds timeout);

  private:
    void run();
    void renderOne(const FrameRequest& request, FrameResult& frame);

    const Volume& volume_;
    std::mutex mutex_;
    std::condition_variable wake_, done_;
    std::optional<FrameRequest> pending_;
    uint64_t nextId_ = 1, pendingId_ = 0;
    FrameResult ready_;
    bool readyIsNew_ = false;
    bool stop_ = false;
    // Worker-thread state: the time-per-pixel estimate and verification totals.
    double msPerPixel_ = 0.0;
    int64_t totalDiff_ = 0, verifiedFrames_ = 0;
    Image leaped_, plain_, diff_;
    std::vector<uint8_t> half_;
    std::thread thread_;  // last: starts after everything above is constructed
};

}  // namespace leapscope
