// Float and int vectors for the ray-packet kernels (GCC/Clang vector extensions).
//
// The packet kernels (sampler.h samplePacket / centralDifferencePacket / smallBoxRangePacket,
// classified_table.h placePacket / rangeIsEmptyPacket, compositing.cpp march, leap_search.cpp
// detectLanes) run kLanes rays side by side, one per lane. Every lane computes exactly the
// operations, in exactly the order, of the scalar code it mirrors: the vector operators below are
// IEEE per lane, the project builds with -ffp-contract=off (no fused multiply-add), and there is no
// reduction across lanes. So a lane's result is bit-identical to the scalar result and does not
// depend on which rays share its packet; the sampler and transfer-function tests check it.
//
// The extensions compile to AVX2 or SSE2 on x86-64 (elsewhere to what the target offers, with
// plain loops for the mask helpers; only x86-64 is built and tested here). The width is fixed at
// build time (no run-time dispatch): a build for the host (-march=native, the default) is
// meant to run on the machine that built it.
#pragma once

#include <cstddef>
#include <cstdint>
#include <type_traits>

#if defined(__SSE2__)
#include <immintrin.h>
#endif

namespace leapscope::simd {

// The lane count follows the instruction set the build targets (CMake option LEAPSCOPE_NATIVE):
// 8 lanes with AVX2, else 4 (SSE2, x86-64's baseline). A lane's result does not
// depend on the width, so images are the same on every machine. (16 lanes of AVX-512 measured
// slower than 8, presumably because larger packets idle more lanes at the walls.)
#if defined(__AVX2__)
constexpr int kLanes = 8;
#else
constexpr int kLanes = 4;
#endif
typedef float Vf __attribute__((vector_size(4 * kLanes)));
typedef int32_t Vi
    __attribute__((vector_size(4 * kLanes)));  // also the lane masks: -1 true, 0 false
typedef uint32_t Vu __attribute__((vector_size(4 * kLanes)));

inline Vf splat(float x) {
    Vf v;
    for (int l = 0; l < kLanes; ++l) v[l] = x;
    return v;
}
inline Vi splat(int32_t x) {
    Vi v;
    for (int l = 0; l < kLanes; ++l) v[l] = x;
    return v;
}
inline Vf toFloat(Vi v) { return __builtin_convertvector(v, Vf); }
inline Vi truncToInt(Vf v) { return __builtin_convertvector(v, Vi); }  // as static_cast<int>

// Lane masks: one bit per lane.
inline unsigned bits(Vi m) {
#if defined(__AVX2__)
    return _mm256_movemask_ps(reinterpret_cast<__m256>(m));
#elif defined(__SSE2__)
    return _mm_movemask_ps(reinterpret_cast<__m128>(m));
#else
    unsigned b = 0;
    for (int l = 0; l < kLanes; ++l) b |= (m[l] != 0 ? 1u : 0u) << l;
    return b;
#endif
}
inline bool any(Vi m) { return bits(m) != 0; }
// The mask whose lane l is true iff bit l of b is set (bits() inverted).
inline Vi fromBits(unsigned b) {
    Vi bit;
    for (int l = 0; l < kLanes; ++l) bit[l] = int32_t(1) << l;
    return (splat(int32_t(b)) & bit) != 0;
}
inline int count(Vi m) {
#if defined(__POPCNT__)
    return __builtin_popcount(bits(m));
#else
    // A table, since __builtin_popcount is a library call without -mpopcnt.
    static constexpr int8_t kBits[16] = {0, 1, 1, 2, 1, 2, 2, 3, 1, 2, 2, 3, 2, 3, 3, 4};
    int n = 0;
    for (unsigned b = bits(m); b != 0; b >>= 4) n += kBits[b & 15];
    return n;
#endif
}
// m ? a : b per lane, m a mask (-1 or 0 per lane). A vector conditional, so the compiler sees
// what it is: a blend, or a single min / max where m compares a with b.
inline Vf select(Vi m, Vf a, Vf b) { return m ? a : b; }
inline Vi select(Vi m, Vi a, Vi b) { return m ? a : b; }
// Per-lane minimum and maximum of integers (one instruction each: pminsd / pmaxsd).
inline Vi min(Vi a, Vi b) { return a < b ? a : b; }
inline Vi max(Vi a, Vi b) { return a > b ? a : b; }

// Correctly rounded square root per lane (IEEE, as std::sqrt).
inline Vf sqrt(Vf x) {
#if defined(__AVX2__)
    return reinterpret_cast<Vf>(_mm256_sqrt_ps(reinterpret_cast<__m256>(x)));
#elif defined(__SSE2__)
    return reinterpret_cast<Vf>(_mm_sqrt_ps(reinterpret_cast<__m128>(x)));
#else
    for (int l = 0; l < kLanes; ++l) x[l] = __builtin_sqrtf(x[l]);
    return x;
#endif
}

// base[index[l]] per lane: a table lookup (one gather with AVX2). `stride` is in elements, so
// gather(&table[0].a, e, 4) reads the .a of 16-byte entries.
template <typename E>
inline auto gather(const E* base, Vi index, int stride = 1) {
    static_assert(sizeof(E) == 4, "32-bit elements");
    using R = std::conditional_t<std::is_floating_point_v<E>, Vf, Vi>;
#if defined(__AVX2__)
    const __m256i i = reinterpret_cast<__m256i>(index * stride);
    if constexpr (std::is_floating_point_v<E>) {
        return reinterpret_cast<R>(_mm256_i32gather_ps(base, i, 4));
    } else {
        return reinterpret_cast<R>(
            _mm256_i32gather_epi32(reinterpret_cast<const int*>(base), i, 4));
    }
#else
    R r;
    for (int l = 0; l < kLanes; ++l) r[l] = base[static_cast<ptrdiff_t>(index[l]) * stride];
    return r;
#endif
}

// Vector of three components (structure of arrays).
struct V3 {
    Vf x, y, z;
};

}  // namespace leapscope::simd
