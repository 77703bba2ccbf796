#include "app/fly/render_worker.h"

#include "renderer/verify.h"

#include <algorithm>
#include <cmath>
#include <exception>

namespace leapscope {

int chooseScale(double fullSizeMsEstimate, double targetMs) {
    if (!(fullSizeMsEstimate > targetMs)) return 1;  // also for NaN and no estimate yet
    if (fullSizeMsEstimate / 4.0 <= targetMs) return 2;
    return 4;
}

RenderWorker::RenderWorker(const Volume& volume) : volume_(volume), thread_([this] { run(); }) {}

RenderWorker::~RenderWorker() {
    {
        std::lock_guard<std::mutex> lock(mutex_);
        stop_ = true;
    }
    wake_.notify_all();
    thread_.join();
}

uint64_t RenderWorker::submit(FrameRequest request) {
    uint64_t id;
    {
        std::lock_guard<std::mutex> lock(mutex_);
        id = nextId_++;
        pending_ = std::move(request);
        pendingId_ = id;
    }
    wake_.notify_one();
    return id;
}

bool RenderWorker::takeFrame(FrameResult& out) {
    std::lock_guard<std::mutex> lock(mutex_);
    if (!readyIsNew_) return false;
    std::swap(out, ready_);
    readyIsNew_ = false;
    return true;
}

bool RenderWorker::waitForFrame(uint64_t id, FrameResult& out, std::chrono::milliseconds timeout) {
    std::unique_lock<std::mutex> lock(mutex_);
    const bool ok =
        done_.wait_for(lock, timeout, [&] { return readyIsNew_ && ready_.requestId >= id; });
    if (!ok) return false;
    std::swap(out, ready_);
    readyIsNew_ = false;
    return true;
}

void RenderWorker::run() {
    FrameResult back;
    for (;;) {
        FrameRequest request;
        {
            std::unique_lock<std::mutex> lock(mutex_);
            wake_.wait(lock, [&] { return stop_ || pending_.has_value(); });
            if (stop_) return;
            request = std::move(*pending_);
            pending_.reset();
            back.requestId = pendingId_;
        }
        renderOne(request, back);
        {
            std::lock_guard<std::mutex> lock(mutex_);
            std::swap(back, ready_);
            readyIsNew_ = true;
        }
        done_.notify_all();
    }
}

void RenderWorker::renderOne(const FrameRequest& r, FrameResult& f) {
    const auto start = std::chrono::steady_clock::now();
    f.error.clear();
    f.verified = r.verify;
    f.differingPixels = 0;
    f.camera = r.camera;
    f.tf = r.tf;
    f.settings = r.settings;
    f.depth = DepthImage{};
    try {
        if (!r.verify) {
            const double estimate = msPerPixel_ * r.width * r.height;
            const int base = std::clamp(r.baseScale, 1, 4);
            f.scale =
                r.moving && r.adaptive ? std::max(base, chooseScale(estimate, r.targetMs)) : base;
            const int w = std::max(1, r.width / f.scale), h = std::max(1, r.height / f.scale);
            f.stats = render(volume_, r.tf, r.camera, w, h, r.settings, leaped_,
                             r.depth ? &f.depth : nullptr);
            msPerPixel_ = f.stats.totalMs / (double(w) * h);
            toRgba8(leaped_, f.rgba);
            f.width = w;
            f.height = h;
        } else {
            // Two halves of the full size, same camera; full resolution always, since a
            // verification at lower resolution would check other rays than the user sees.
            f.scale = 1;
            const int w = std::max(1, r.width / 2), h = std::max(1, r.height);
            RenderSettings s = r.settings;
            if (s.leap == LeapMode::None) s.leap = LeapMode::Buffer;
            f.stats = render(volume_, r.tf, r.camera, w, h, s, leaped_);
            s.leap = LeapMode::None;
            f.plainStats = render(volume_, r.tf, r.camera, w, h, s, plain_);
            const VerifyResult v =
                compareImages(leaped_, plain_, r.showDiff ? &diff_ : nullptr, 16.0f);
            f.differingPixels = v.differingPixels;
            totalDiff_ += v.differingPixels;
            ++verifiedFrames_;
            msPerPixel_ = f.stats.totalMs / (double(w) * h);
            // Side by side in one image: leaped | plain (or the difference).
            f.width = 2 * w;
            f.height = h;
            f.rgba.resize(size_t(f.width) * h * 4);
            toRgba8(leaped_, half_);
            for (int y = 0; y < h; ++y) {
                std::copy_n(&half_[size_t(y) * w * 4], size_t(w) * 4,
                            &f.rgba[size_t(y) * f.width * 4]);
            }
            toRgba8(r.showDiff ? diff_ : plain_, half_);
            for (int y = 0; y < h; ++y) {
                std::copy_n(&half_[size_t(y) * w * 4], size_t(w) * 4,
                            &f.rgba[(size_t(y) * f.width + w) * 4]);
            }
        }
    } catch (const std::exception& e) {
        f.error = e.what();
        f.width = f.height = 0;
        f.rgba.clear();
    }
    f.totalDifferingPixels = totalDiff_;
    f.verifiedFrames = verifiedFrames_;
    f.frameMs =
        std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - start).count();
}

}  // namespace leapscope
