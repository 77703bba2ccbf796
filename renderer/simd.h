// Four-lane float and int vectors for the ray-packet kernels (GCC/Clang vector extensions).
//
// The packet kernels (sampler.h sample4 / centralDifference4, raycaster.cpp march4) run four
// rays side by side, one per lane. Every lane computes exactly the operations, in exactly the
// order, of the scalar code it mirrors: the vector operators below are IEEE per lane, the
// project builds with -ffp-contract=off (no fused multiply-add), and there is no reduction
// across lanes. So a lane's result is bit-identical to the scalar result and does not depend on
// which rays share its packet; tests/renderer_sampler_test.cpp checks it.
//
// The extensions compile to SSE2 on x86-64 (its baseline, no run-time dispatch needed) and to
// NEON on ARM.
#pragma once

#include <cstdint>

#if defined(__SSE2__)
#include <emmintrin.h>
#endif

namespace leapscope::simd {

constexpr int kLanes = 4;
typedef float Vf __attribute__((vector_size(16)));
typedef int32_t Vi __attribute__((vector_size(16)));   // also the lane masks: -1 true, 0 false
typedef uint32_t Vu __attribute__((vector_size(16)));

inline Vf splat(float x) { return Vf{x, x, x, x}; }
inline Vi splat(int32_t x) { return Vi{x, x, x, x}; }
inline Vf toFloat(Vi v) { return __builtin_convertvector(v, Vf); }
inline Vi truncToInt(Vf v) { return __builtin_convertvector(v, Vi); }  // as static_cast<int>

// Lane masks.
inline bool any(Vi m) {
#if defined(__SSE2__)
    return _mm_movemask_ps(reinterpret_cast<__m128>(m)) != 0;
#else
    return (m[0] | m[1] | m[2] | m[3]) != 0;
#endif
}
inline int count(Vi m) {
#if defined(__SSE2__)
    // A table, since __builtin_popcount is a library call without -mpopcnt.
    static constexpr int8_t kBits[16] = {0, 1, 1, 2, 1, 2, 2, 3, 1, 2, 2, 3, 2, 3, 3, 4};
    return kBits[_mm_movemask_ps(reinterpret_cast<__m128>(m))];
#else
    return -(m[0] + m[1] + m[2] + m[3]);
#endif
}
// m ? a : b per lane (bitwise, so it never touches the float values it does not pick).
inline Vf select(Vi m, Vf a, Vf b) {
    const Vi r = (m & reinterpret_cast<Vi>(a)) | (~m & reinterpret_cast<Vi>(b));
    return reinterpret_cast<Vf>(r);
}
inline Vi select(Vi m, Vi a, Vi b) { return (m & a) | (~m & b); }

// Four-lane vector of three components (structure of arrays).
struct V3 {
    Vf x, y, z;
};

}  // namespace leapscope::simd
