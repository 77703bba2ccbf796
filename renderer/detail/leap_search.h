// The leap buffer's empty-space search (Lakare & Kaufman, section 3.1, made exact): block rays
// and detector rays find, for every detector pixel, the first sample its dilated test cannot
// prove empty, and store it in the leap buffer. The points cited, (3), (5) and (7), are those of
// the proof in raycaster.cpp, "Why leaping is exact".
//
//   LeapSetup setup;
//   if (setUpLeaping(frame, volume, settings, setup, note))      per frame
//       searchEmptySpace<T, P, R>(vol, table, frame, setup, scratch, stats);
//   then LeapBuffer::fillRows() spreads the counts, and the cast starts the rays there.
#pragma once

#include "renderer/camera.h"
#include "renderer/detail/classified_table.h"
#include "renderer/detail/ray_setup.h"
#include "renderer/detail/sampler.h"
#include "renderer/leap_buffer.h"
#include "renderer/raycaster.h"
#include "renderer/volume.h"

#include <glm/vec3.hpp>

#include <cstdint>
#include <memory>
#include <string>
#include <vector>

namespace leapscope::detail {

// Block rays, point (7): level n has one ray per (kBlock << n)^2 pixels, and its 2 x 2 children
// at level n - 1 start where it stopped. The search runs tile by tile, a tile being one cell of
// the coarsest level (kSearchTile pixels square): its block rays, coarsest first, then its
// detectors, which then read voxels the block rays have just brought into cache.
constexpr int kBlock = 8;
constexpr int kBlockLevels = 3;
constexpr int kSearchTile = kBlock << (kBlockLevels - 1);

// The dilation of one level of block rays.
struct BlockLevel {
    bool on = false;                      // a level is on only if the finer ones are
    glm::vec3 slope{0.0f}, bias{0.0f};    // as LeapSetup's, for the level's boxes
    glm::dvec3 growLo{0.0}, growHi{0.0};  // the box its rays test in
    int32_t jCap = 0;                     // last index it may prove empty
};

// How far the detectors' tests are dilated, point (3), and how deep they may go, point (5).
struct LeapSetup {
    glm::vec3 dilationSlope{0.0f};  // voxels of dilation per mm of depth (perspective)
    glm::vec3 dilationBias{0.0f};   // constant dilation in voxels (orthographic pitch, rounding)
    glm::dvec3 growLo{0.0}, growHi{0.0};  // the box detectors test in (the volume, grown)
    int32_t jCap = kMaxSampleIndex;       // last index a detector may prove empty
    BlockLevel blockLevel[kBlockLevels];
};

// Sets up the dilations, grown boxes and depth caps of points (3), (5) and (7). Returns false,
// with the reason in `note`, when a condition of the guarantee fails for the whole frame (then
// leaping is dropped for it).
bool setUpLeaping(const Frame& f, const Volume& volume, const RenderSettings& s, LeapSetup& setup,
                  std::string& note);

// The leap buffer's per-frame arrays, kept per thread from frame to frame: a fresh megabyte per
// frame costs page faults (docs/performance.md). Every element a frame reads it first writes.
struct LeapScratch {
    LeapBuffer lb;
    std::vector<int32_t> blockStart, blockCount;  // per finest block: its ray's proved range
    std::vector<int32_t> detectorCount;           // per pixel, written and read for detectors only

    size_t bytes() const {  // what one frame uses (RenderStats::leapBytes)
        return lb.bytes() +
               (blockStart.size() + blockCount.size() + detectorCount.size()) * sizeof(int32_t);
    }
};

// The calling thread's scratch for one frame; a fresh one if that thread is already inside a
// frame (a render() called from a task of another render()'s parallel loop).
class ScratchLease {
  public:
    ScratchLease();
    ~ScratchLease();
    ScratchLease(const ScratchLease&) = delete;
    ScratchLease& operator=(const ScratchLease&) = delete;
    LeapScratch& get();

  private:
    std::unique_ptr<LeapScratch> own_;
};

// Phase 1 of a leap-buffer frame: every detector pixel's count, in scratch.lb (where the fill
// spreads it) and scratch.detectorCount (where its own ray starts), both sized to the image
// by the caller. Adds the block rays, detector rays and their tests to `st`. With the B-spline
// sample filter R every box tested is grown to its cubic support (VolumeView::cubicSupport).
// Instantiated for every voxel type, both projections and both filters (leap_search.cpp).
template <typename T, Projection P, SampleFilter R>
void searchEmptySpace(const VolumeView<T>& vol, const ClassifiedTable& tf, const Frame& f,
                      const LeapSetup& setup, LeapScratch& scratch, RenderStats& st);

}  // namespace leapscope::detail
