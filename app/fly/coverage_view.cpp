#include "app/fly/coverage_view.h"

#include <tbb/blocked_range.h>
#include <tbb/parallel_for.h>
#include <tbb/task_arena.h>

#include <algorithm>
#include <cmath>

namespace leapscope {

int coveragePass(const PilotState& pilot, bool reviewing) {
    if (reviewing) return kReviewPass;
    return pilot.autopilot && pilot.reverse ? kBackwardPass : kForwardPass;
}

CoverageFigures coverageFigures(const CoverageMap& map) {
    const WallSurface& s = map.surface();
    double any = 0.0, forward = 0.0, backward = 0.0, review = 0.0;
    for (size_t e = 0; e < s.size(); ++e) {
        if (!map.seen(e)) continue;
        const double a = s.areaMm2(e);
        any += a;
        if (map.seen(e, uint8_t(1u << kForwardPass))) forward += a;
        if (map.seen(e, uint8_t(1u << kBackwardPass))) backward += a;
        if (map.seen(e, uint8_t(1u << kReviewPass))) review += a;
    }
    const double total = s.totalAreaMm2();
    if (!(total > 0.0)) return {};
    return {any / total, forward / total, backward / total, review / total};
}

TintImage unseenTint(const Camera& camera, const DepthImage& depth, const CoverageMap& map,
                     const std::array<uint8_t, 4>& rgba, int step) {
    TintImage out;
    if (depth.width <= 0 || depth.height <= 0 || step < 1) return out;
    out.width = (depth.width + step - 1) / step;
    out.height = (depth.height + step - 1) / step;
    out.rgba.assign(size_t(out.width) * size_t(out.height) * 4, 0);
    const CameraFrame frame(camera, depth.width, depth.height);
    const WallSurface& s = map.surface();
    tbb::parallel_for(
        tbb::blocked_range<int>(0, out.height), [&](const tbb::blocked_range<int>& r) {
            for (int j = r.begin(); j != r.end(); ++j) {
                const int y = std::min(j * step + step / 2, depth.height - 1);
                for (int i = 0; i < out.width; ++i) {
                    const int x = std::min(i * step + step / 2, depth.width - 1);
                    const float t = depth.at(x, y);
                    if (!std::isfinite(t)) continue;
                    const int64_t e = s.nearestElement(frame.pointOnRay(x, y, t));
                    if (e < 0 || map.seen(size_t(e))) continue;
                    std::copy(rgba.begin(), rgba.end(),
                              &out.rgba[(size_t(j) * size_t(out.width) + size_t(i)) * 4]);
                }
            }
        });
    return out;
}

void RegionTour::setRegions(std::vector<MissedRegion> regions) {
    regions_ = std::move(regions);
    visited_.assign(regions_.size(), false);
    for (size_t i = 0; i < regions_.size(); ++i) {
        const std::vector<uint32_t>& el = regions_[i].elements;
        visited_[i] = std::any_of(el.begin(), el.end(), [&](uint32_t e) {
            return e < visitedElement_.size() && visitedElement_[e];
        });
    }
}

std::optional<size_t> RegionTour::next() {
    const auto it = std::find(visited_.begin(), visited_.end(), false);
    if (it == visited_.end()) return std::nullopt;
    const size_t i = size_t(it - visited_.begin());
    visited_[i] = true;
    for (uint32_t e : regions_[i].elements) {
        if (e < visitedElement_.size()) visitedElement_[e] = true;
    }
    return i;
}

RegionStop nextRegionStop(RegionTour& tour, const std::vector<glm::dvec3>& centerline,
                          const DistanceField& lumen, double viewDistanceMm, double fovDeg) {
    RegionStop stop;
    while (const std::optional<size_t> i = tour.next()) {
        const std::optional<Camera> c =
            viewpointFor(tour.regions()[*i], centerline, lumen, viewDistanceMm, fovDeg);
        if (c) {
            stop.index = i;
            stop.camera = *c;
            return stop;
        }
        ++stop.skipped;
    }
    return stop;
}

FlyCoverage::FlyCoverage(std::shared_ptr<const WallSurface> wall, const CoverageSettings& settings)
    : map_(wall, settings), tour_(wall->size()) {}

void FlyCoverage::mark(const Camera& camera, const DepthImage& depth, int pass) {
    using Clock = std::chrono::steady_clock;
    const Clock::time_point t0 = Clock::now();
    // Isolated: the window's thread must not pick up the render worker's tasks meanwhile.
    int64_t fresh = 0;
    tbb::this_task_arena::isolate([&] { fresh = map_.markFrame(camera, depth, pass); });
    if (fresh > 0) {
        ++generation_;
        figures_ = coverageFigures(map_);
    }
    markMs_ = std::chrono::duration<double, std::milli>(Clock::now() - t0).count();
}

void FlyCoverage::computeRegions(double minAreaMm2) {
    if (computing()) return;
    pendingGeneration_ = generation_;
    pendingMinArea_ = minAreaMm2;
    // The copy is the map as it is now; the window goes on marking its own.
    pending_ = std::async(std::launch::async, [map = map_, minAreaMm2] {
        const auto t0 = std::chrono::steady_clock::now();
        Found f;
        f.regions = map.missedRegions(minAreaMm2);
        f.ms = std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t0)
                   .count();
        return f;
    });
}

bool FlyCoverage::takeRegions(std::chrono::milliseconds wait) {
    if (!computing() || pending_.wait_for(wait) != std::future_status::ready) return false;
    Found f = pending_.get();
    tour_.setRegions(std::move(f.regions));
    regionsMs_ = f.ms;
    regionsGeneration_ = pendingGeneration_;
    regionsMinArea_ = pendingMinArea_;
    haveRegions_ = true;
    return true;
}

bool FlyCoverage::regionsSince(uint64_t generation, double minAreaMm2) const {
    return haveRegions_ && regionsGeneration_ >= generation && regionsMinArea_ == minAreaMm2;
}

}  // namespace leapscope
