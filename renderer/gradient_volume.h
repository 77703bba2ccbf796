// The gradient volume of GradientFilter::Precomputed (raycaster.h): the cubic B-spline gradient
// of GradientFilter::BSpline evaluated once at every voxel, which shading then interpolates
// trilinearly, 8 voxels of 3 floats per shaded sample instead of the B-spline's 4 x 4 x 4
// voxels. It depends on the voxels alone, not on the transfer function, so one build serves
// every frame of a volume: build it when the volume is loaded (with progress), pass it in
// RenderSettings::gradientVolume.
//
// Memory: 12 bytes per voxel (three floats), beside the volume's own: a 512 x 512 x 700 series
// of 16-bit voxels (0.37 GB) needs 2.2 GB more.
#pragma once

#include "renderer/util/progress.h"
#include "renderer/volume.h"

#include <glm/glm.hpp>

#include <cstdint>
#include <memory>

namespace leapscope {

class GradientVolume {
  public:
    // The B-spline gradient (index units: value per voxel step) at every voxel of `volume`, in
    // parallel; the same values for any thread count. Progress per slice; throws
    // std::bad_alloc when the 12 bytes per voxel cannot be had.
    static std::shared_ptr<const GradientVolume> build(const Volume& volume,
                                                       const ProgressCallback& progress = {});

    glm::i64vec3 dims() const { return dims_; }
    // x, y, z of voxel i at 3 i .. 3 i + 2 (Volume::index order).
    const float* data() const { return g_.get(); }
    size_t byteCount() const { return bytes_; }
    // Whether it was built from a volume of this grid (the check render() makes; it cannot
    // tell a volume whose voxels changed since).
    bool fits(const Volume& volume) const { return dims_ == volume.dims(); }

    // The bytes a build for `dims` needs, for messages before building.
    static uint64_t bytesFor(glm::i64vec3 dims) {
        return uint64_t(dims.x) * uint64_t(dims.y) * uint64_t(dims.z) * 3 * sizeof(float);
    }

  private:
    GradientVolume() = default;
    glm::i64vec3 dims_{0, 0, 0};
    // Huge pages, as the voxels (volume.h), and not zeroed first: the build writes every float,
    // in parallel, so the pages are first touched by the threads that fill them.
    struct Free {
        size_t bytes;
        void operator()(float* p) const { VoxelAllocator<float>::freeVoxels(p, bytes); }
    };
    size_t bytes_ = 0;
    std::unique_ptr<float[], Free> g_{nullptr, Free{0}};
};

}  // namespace leapscope
