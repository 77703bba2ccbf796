// Coverage in the fly-through window, as plain data and functions without a window, so that it
// is unit-tested: which pass a frame counts for, the figures the overlay shows, the tint of the
// unseen wall over the 3-D view, and the tour of the missed regions that N flies through.
// coverage_panel.cpp draws it with Dear ImGui.
//
// What counts as seen is navigation/coverage.h's: an element inside the field of view of a
// frame, facing it, within the viewing distance and not occluded in its first-hit depth.
#pragma once

#include "app/fly/keys.h"
#include "navigation/coverage.h"
#include "navigation/wall_surface.h"
#include "renderer/camera.h"
#include "renderer/raycaster.h"

#include <glm/vec3.hpp>

#include <array>
#include <chrono>
#include <cstdint>
#include <future>
#include <memory>
#include <optional>
#include <vector>

namespace leapscope {

constexpr int kForwardPass = 0, kBackwardPass = 1;  // and kReviewPass (navigation/coverage.h)

// The pass a frame counts for: review from a jump to a missed region until the autopilot is
// switched on again, backward while the autopilot flies in reverse, else forward (manual
// flight too).
int coveragePass(const PilotState& pilot, bool reviewing);

// Shares of the wall's area seen, 0 to 1: in any pass and in each.
struct CoverageFigures {
    double total = 0.0, forward = 0.0, backward = 0.0, review = 0.0;
};
CoverageFigures coverageFigures(const CoverageMap& map);

// The tint of the unseen wall over a frame: an RGBA image of the depth image's size divided by
// `step` (rounded up; pixel (i, j) stands for the depth pixels of block (i, j) and is decided by
// the block's middle one), transparent except where the first-hit point lies on an element (its
// nearest, as WallSurface::nearestElement finds it) not seen in any pass, which gets `rgba`.
// Pixels that hit nothing, or nothing near the wall, stay transparent. `camera` and the depth
// must be the frame's own.
struct TintImage {
    int width = 0, height = 0;
    std::vector<uint8_t> rgba;
};
TintImage unseenTint(const Camera& camera, const DepthImage& depth, const CoverageMap& map,
                     const std::array<uint8_t, 4>& rgba, int step = 1);

// The missed regions N visits: largest first, each once. A recomputed list keeps what was
// visited: its regions that share an element with one visited before count as visited, so what
// is left unseen of a visited region is not visited again.
class RegionTour {
  public:
    explicit RegionTour(size_t wallElements = 0) : visitedElement_(wallElements, false) {}

    void setRegions(std::vector<MissedRegion> regions);
    const std::vector<MissedRegion>& regions() const { return regions_; }
    bool visited(size_t region) const { return visited_[region]; }
    // The next region not visited yet, now visited: its index in regions(); none when all are.
    std::optional<size_t> next();

  private:
    std::vector<MissedRegion> regions_;
    std::vector<bool> visited_;         // per region
    std::vector<bool> visitedElement_;  // per wall element: in a region visited
};

// Where N goes: the next region of the tour with a viewpoint on the centreline (viewpointFor),
// the regions before it that have none passed over (and so visited). No index when no region
// is left.
struct RegionStop {
    std::optional<size_t> index;
    int skipped = 0;
    Camera camera;
};
RegionStop nextRegionStop(RegionTour& tour, const std::vector<glm::dvec3>& centerlineMm,
                          const DistanceField& lumen, double viewDistanceMm, double fovDeg);

// The window's coverage: the map each frame is marked in, the figures, and the missed regions,
// found on a copy of the map on another thread (a union-find over every unseen element takes
// 100 to 200 ms on the colon, too long for the window to wait).
class FlyCoverage {
  public:
    explicit FlyCoverage(std::shared_ptr<const WallSurface> wall,
                         const CoverageSettings& settings = {});

    // Marks one frame (its camera and first-hit depth) for `pass`; the figures follow.
    void mark(const Camera& camera, const DepthImage& depth, int pass);
    const CoverageMap& map() const { return map_; }
    const CoverageFigures& figures() const { return figures_; }
    double markMs() const { return markMs_; }
    // Goes up whenever a frame sees an element for the first time in its pass.
    uint64_t generation() const { return generation_; }

    // Starts finding the missed regions of at least minAreaMm2 unless that is under way.
    void computeRegions(double minAreaMm2);
    bool computing() const { return pending_.valid(); }
    // Moves finished regions into the tour (waiting up to `wait`); true when they arrived.
    bool takeRegions(std::chrono::milliseconds wait = std::chrono::milliseconds(0));
    // Whether the tour's regions were found at `generation` or later with this threshold.
    bool regionsSince(uint64_t generation, double minAreaMm2) const;
    bool haveRegions() const { return haveRegions_; }
    double regionsMs() const { return regionsMs_; }
    RegionTour& tour() { return tour_; }
    const RegionTour& tour() const { return tour_; }

  private:
    struct Found {
        std::vector<MissedRegion> regions;
        double ms = 0.0;
    };
    CoverageMap map_;
    CoverageFigures figures_;
    double markMs_ = 0.0;
    uint64_t generation_ = 0;
    std::future<Found> pending_;
    uint64_t pendingGeneration_ = 0, regionsGeneration_ = 0;
    double pendingMinArea_ = 0.0, regionsMinArea_ = 0.0;
    bool haveRegions_ = false;
    double regionsMs_ = 0.0;
    RegionTour tour_;
};

}  // namespace leapscope
