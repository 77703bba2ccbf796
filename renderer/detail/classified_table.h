// The per-frame tabulation of a transfer function, which is the definition the renderer uses:
// sampling looks it up with linear interpolation between entries, and the empty-range test of
// the leap machinery reads the same entries, so both agree exactly. Internal to the renderer.
#pragma once

#include "renderer/detail/simd.h"
#include "renderer/transfer_function.h"

#include <glm/vec4.hpp>

#include <cstdint>
#include <vector>

namespace leapscope::detail {

// Entry e holds the step-corrected RGBA at value lo + e / scale.
class ClassifiedTable {
  public:
    // dtOverRef = step / reference step (opacity correction exponent), > 0. relError: the
    // rounding bound of the sample filter, relative to the largest voxel magnitude (the
    // trilinear one, or kBSplineRelError), by which the empty tests widen ranges.
    ClassifiedTable(const TransferFunction& tf, double dtOverRef,
                    float relError = kTrilinearRelError);

    int size() const { return static_cast<int>(rgba_.size()); }

    // Continuous table position of a value, clamped to [0, size-1]. A single function used by
    // both the sampler and the empty-range test: it is monotonic in v (correctly rounded
    // subtraction and multiplication by a positive constant are), which the exactness argument
    // needs.
    float position(float v) const {
        float x = (v - lo_) * scale_;
        x = x > 0.0f ? x : 0.0f;  // also maps NaN to 0 (NaN voxels are sanitized anyway)
        return x < maxPos_ ? x : maxPos_;
    }
    // Index of the table segment [e, e+1] a position falls in.
    int segment(float x) const {
        const int e = static_cast<int>(x);
        return e < lastSegment_ ? e : lastSegment_;
    }

    // Where a value falls in the table: segment [e, e+1] and the fraction f along it.
    struct Place {
        int e;
        float f;
    };
    Place place(float v) const {
        const float x = position(v);
        const int e = segment(x);
        return {e, x - static_cast<float>(e)};
    }
    // Classified, step-corrected sample: linear interpolation of the two table entries. The
    // ray caster asks alpha() first and rgba() only for visible samples, from one place().
    float alpha(Place q) const {
        const float a = rgba_[q.e].a, b = rgba_[q.e + 1].a;
        return a + q.f * (b - a);
    }
    glm::vec4 rgba(Place q) const {
        const glm::vec4 a = rgba_[q.e], b = rgba_[q.e + 1];
        return a + q.f * (b - a);
    }
    float alpha(float v) const { return alpha(place(v)); }

    // kLanes-wide position(), segment(), place() and alpha() (simd.h): lane l equals the
    // scalar result bit for bit.
    struct PlacePacket {
        simd::Vi e;
        simd::Vf f;
    };
    simd::Vf positionPacket(simd::Vf v) const {
        using namespace simd;
        Vf x = (v - lo_) * scale_;
        x = select(x > 0.0f, x, splat(0.0f));
        return select(x < maxPos_, x, splat(maxPos_));
    }
    simd::Vi segmentPacket(simd::Vf x) const {
        using namespace simd;
        const Vi e = truncToInt(x);
        return select(e < lastSegment_, e, splat(lastSegment_));
    }
    PlacePacket placePacket(simd::Vf v) const {
        const simd::Vf x = positionPacket(v);
        const simd::Vi e = segmentPacket(x);
        return {e, x - simd::toFloat(e)};
    }
    simd::Vf alphaPacket(const PlacePacket& q) const {
        static_assert(sizeof(glm::vec4) == 4 * sizeof(float), "table entries are 4 floats apart");
        const simd::Vf a = simd::gather(&rgba_[0].a, q.e, 4), b = simd::gather(&rgba_[1].a, q.e, 4);
        return a + q.f * (b - a);
    }
    // The colours of rgba() for kLanes places at once: lane l equals rgba(place) of its value.
    simd::V3 rgbPacket(const PlacePacket& q) const {
        using simd::gather;
        const simd::Vf r0 = gather(&rgba_[0].r, q.e, 4), r1 = gather(&rgba_[1].r, q.e, 4);
        const simd::Vf g0 = gather(&rgba_[0].g, q.e, 4), g1 = gather(&rgba_[1].g, q.e, 4);
        const simd::Vf b0 = gather(&rgba_[0].b, q.e, 4), b1 = gather(&rgba_[1].b, q.e, 4);
        return {r0 + q.f * (r1 - r0), g0 + q.f * (g1 - g0), b0 + q.f * (b1 - b0)};
    }
    glm::vec4 lookup(float v) const { return rgba(place(v)); }

    // True when lookup(v) has opacity exactly 0 for every float v that the sample filter can
    // produce from voxel values in [lo, hi]. Widens [lo, hi] by the filter's bound on its
    // rounding error, then asks whether every table entry the widened range can touch is 0.
    // One subtraction, two positions and one table read.
    bool rangeIsEmpty(float lo, float hi) const {
        const float mag = -lo > hi ? -lo : hi;  // max(|lo|, |hi|) since lo <= hi
        const float margin = relError_ * mag + kTrilinearAbsError;
        // Infinite corners (an unsanitized f32 volume) make the margin infinite or NaN;
        // position() sends -inf and NaN to 0 and +inf to the last entry, so the test then
        // covers the whole table.
        const int e0 = segment(position(lo - margin));
        const int e1 = segment(position(hi + margin)) + 1;
        return nextOpaque_[e0] > e1;
    }

    // rangeIsEmpty() for kLanes ranges at once: lane l is true (-1) iff rangeIsEmpty(lo[l], hi[l]).
    simd::Vi rangeIsEmptyPacket(simd::Vf lo, simd::Vf hi) const {
        using namespace simd;
        const Vf mag = select(-lo > hi, -lo, hi);
        const Vf margin = relError_ * mag + kTrilinearAbsError;
        const Vi e0 = segmentPacket(positionPacket(lo - margin));
        const Vi e1 = segmentPacket(positionPacket(hi + margin)) + 1;
        return gather(nextOpaque_.data(), e0) > e1;
    }

    // Bound on |fl(trilinear) - trilinear| relative to the largest corner magnitude: three
    // nested lerps a + t(b - a), each with three roundings of at most 2^-24 relative to
    // 2 * max|corner|, and input errors that a convex combination does not grow: under
    // 18 * 2^-24 = 1.1e-6. We use 4e-6 for headroom; it widens the range by a few millionths
    // of the value, far below a table entry for any sensible table.
    static constexpr float kTrilinearRelError = 4e-6f;
    static constexpr float kTrilinearAbsError = 1e-30f;

    // Bound on |fl(VolumeView::bsplineSample) - exact B-spline| relative to the largest voxel
    // magnitude of its support (u = 2^-24). Each weight is a cubic in a fraction x in [0, 1] with
    // at most 6 roundings; w[0] and w[3] are products (under 6 u relative), w[1] and w[2] sums
    // whose terms reach 4 where the result falls to 1 (under 25 u relative near x = 1, as 3x^3 -
    // 6x^2 + 4 cancels), so an axis's four weights, which sum to 1, carry under 2 * 6 u + 2 * 25 u
    // = 62 u absolute error together; each 4-term sum adds at most 4 u of the weighted magnitude.
    // Three axes: under 3 * (62 + 4) u = 198 u = 1.2e-5 of the largest voxel. We use 2e-5; it
    // widens an empty test's range by 0.06 at a voxel of 3000 HU, far below a table entry. (The
    // test Sampler.BSplineSampleStaysWithinItsSupportsRange measures the real error: 3.6e-7.)
    static constexpr float kBSplineRelError = 2e-5f;

  private:
    std::vector<glm::vec4> rgba_;
    std::vector<int32_t> nextOpaque_;  // smallest entry index >= e with alpha > 0, or size()
    float lo_ = 0.0f, scale_ = 1.0f, maxPos_ = 0.0f, relError_ = kTrilinearRelError;
    int lastSegment_ = 0;
};

}  // namespace leapscope::detail
