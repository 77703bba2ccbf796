// The truth renderer: ray casting through a continuous field (field.h) instead of the voxels,
// the reference that reconstruction error is measured against (`leapscope tradeoff --truth`).
//
//   renderTruth(field, volume, tf, camera, width, height, settings, image, &depth)
//
// The rays, the sample lattice t_j = j * dt, the classification (the same tabulated transfer
// function, step-corrected), the front-to-back compositing, early termination and the
// headlight's shading are the renderer's (raycaster.h); only the samples differ: each is the
// field's value at the sample's world position, in double precision, and the shading normal is
// the field's own gradient. `volume` gives the geometry only (its box bounds the rays, as in
// render()). With the fine step of a reference (a thirty-second of a voxel), what remains
// between render() and this is the reconstruction and the sampling along the ray.
//
// Samples that cannot be visible are skipped exactly: where the field's value lies in a range
// the transfer function maps to opacity 0, no sample closer than (distance to the nearest
// visible value) / field.lipschitz() can be visible either.
#pragma once

#include "renderer/camera.h"
#include "renderer/field.h"
#include "renderer/image.h"
#include "renderer/raycaster.h"
#include "renderer/transfer_function.h"
#include "renderer/volume.h"

#include <cstdint>

namespace leapscope {

struct TruthStats {
    int64_t samples = 0;  // field values taken along the rays (skipped ones not counted)
    int64_t shaded = 0;   // field gradients taken for shading
    int64_t skipped = 0;  // lattice samples skipped by the Lipschitz bound
    double totalMs = 0.0;
};

// Renders `field` as render() renders `volume` with these settings (their leap mode and
// gradient filter do not apply). `depth`, when not null, receives each pixel's first visible
// point: the ray parameter t (mm) where the classified opacity first rises above 0, found by
// bisection between the lattice samples around it to a millionth of the step, or +infinity.
// Throws std::invalid_argument as render() does.
TruthStats renderTruth(const ScalarField& field, const Volume& volume, const TransferFunction& tf,
                       const Camera& camera, int width, int height, const RenderSettings& settings,
                       Image& image, DepthImage* depth = nullptr);

}  // namespace leapscope
