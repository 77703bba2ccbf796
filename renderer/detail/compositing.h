// Front-to-back compositing: the kernel every leap mode renders with, kLanes rays at a time,
// with headlight shading.
#pragma once

#include "renderer/detail/classified_table.h"
#include "renderer/detail/counters.h"
#include "renderer/detail/ray_setup.h"
#include "renderer/detail/sampler.h"
#include "renderer/detail/simd.h"

#include <glm/vec3.hpp>
#include <glm/vec4.hpp>

#include <cstdint>

namespace leapscope::detail {

// Whether every sample the filter R takes in the cell of index-space position p has opacity 0
// under the table (point (1)): the cell's 8 corners, or with the B-spline its 4 x 4 x 4 support.
template <typename T, SampleFilter R>
bool cellIsEmpty(const VolumeView<T>& vol, const ClassifiedTable& tf, const glm::vec3& p) {
    float lo, hi;
    const glm::ivec3 c = vol.cellAt(p);
    if constexpr (R == SampleFilter::BSpline) {
        vol.boxRange(vol.cubicSupport(CellBox{c, c}), lo, hi);
    } else {
        vol.cellRange(c, lo, hi);
    }
    return tf.rangeIsEmpty(lo, hi);
}

// What march() does at a visible sample: composite its classified colour (Off) or shade it
// first with the gradient filter named (RenderSettings::gradient).
enum class ShadeKernel { Off, Central, BSpline, Precomputed };

// The packet kernel: kLanes rays side by side (simd.h), sampling with filter R. Lane l
// composites samples [start[l],
// rays[l].jEnd) of its ray; lanes from `lanes` on idle. Transparent samples (opacity 0) are
// skipped, so starting past them changes nothing; a ray stops once its opacity reaches the
// early-termination threshold. Each lane computes what a scalar loop over its own ray would, in the
// same order, so a pixel depends only on its ray and its first sample, never on the rays sharing
// its packet or on when its samples are taken. The packet steps while any lane is active.
//
// Depth: depth[l] receives the t of lane l's first visible sample (Ray::position()'s, so the
// same float in every leap mode), +infinity when it has none; without Depth, depth is not
// touched and the kernel does nothing but composite. Instantiated for every voxel type, sample
// filter, shade kernel and with and without depth (compositing.cpp).
template <typename T, SampleFilter R, ShadeKernel S, bool Depth>
void march(const VolumeView<T>& vol, const ClassifiedTable& tf, const Frame& f,
           const Ray rays[simd::kLanes], const int32_t start[simd::kLanes], int lanes,
           glm::vec4 out[simd::kLanes], float depth[simd::kLanes], Counters& k);

}  // namespace leapscope::detail
