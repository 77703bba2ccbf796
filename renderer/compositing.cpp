#include "renderer/detail/compositing.h"

#include <limits>

namespace leapscope::detail {

namespace {

// Headlight shading of kLanes samples with colours `col` at p (two-sided Blinn-Phong; with the
// light at the eye the half vector is the view vector). Each lane's arithmetic is scalar float
// arithmetic in a fixed order (simd.h), so a sample's colour is a function of its position,
// direction and classified colour alone.
template <typename T, ShadeKernel S>
simd::V3 shadePacket(const VolumeView<T>& vol, const Frame& f, const simd::V3& p,
                     const simd::V3& dir, const simd::V3& col) {
    using namespace simd;
    // The gradient in index units, scaled per axis to world units (up to a common factor,
    // which the normalisation removes).
    V3 cd;
    if constexpr (S == ShadeKernel::BSpline) {
        cd = vol.bsplineGradientPacket(p);
    } else if constexpr (S == ShadeKernel::Precomputed) {
        cd = vol.precomputedGradientPacket(p);
    } else {
        cd = vol.centralDifferencePacket(p);
    }
    const V3 g{cd.x * f.gradScale.x, cd.y * f.gradScale.y, cd.z * f.gradScale.z};
    const Vf len2 = (g.x * g.x + g.y * g.y) + g.z * g.z;  // glm::dot's order
    const Vi ok = (len2 > 0.0f) & (len2 <= std::numeric_limits<float>::max());
    const Vf root = simd::sqrt(len2);
    const Vf gd = (g.x * dir.x + g.y * dir.y) + g.z * dir.z;
    const Vf q =
        reinterpret_cast<Vf>(reinterpret_cast<Vi>(gd) & splat(0x7fffffff)) / root;  // |gd| / root
    const Vf ndotl = select(ok, select(q < 1.0f, q, splat(1.0f)), splat(1.0f));  // std::min(1, q)
    Vf spec = splat(1.0f), base = ndotl;  // ndotl^shininess by squaring, cheaper than pow
    for (int e = f.shade.shininess; e > 0; e >>= 1) {
        if (e & 1) spec *= base;
        base *= base;
    }
    const Vf lit = f.shade.ambient + f.shade.diffuse * ndotl;
    const Vf highlight = f.shade.specular * spec;
    return {col.x * lit + highlight, col.y * lit + highlight, col.z * lit + highlight};
}

// p in the lanes of `keep` (not empty), the first of them's position in the others: so that
// every lane reads voxels where a real sample does (lanes are independent, so the borrowed
// positions change no kept lane).
simd::V3 keepLanes(simd::Vi keep, const simd::V3& p) {
    using namespace simd;
    const int lead = __builtin_ctz(bits(keep));
    return {select(keep, p.x, splat(p.x[lead])), select(keep, p.y, splat(p.y[lead])),
            select(keep, p.z, splat(p.z[lead]))};
}

}  // namespace

template <typename T, SampleFilter R, ShadeKernel S, bool Depth>
void march(const VolumeView<T>& vol, const ClassifiedTable& tf, const Frame& f,
           const Ray rays[simd::kLanes], const int32_t start[simd::kLanes], int lanes,
           glm::vec4 out[simd::kLanes], float depth[simd::kLanes], Counters& k) {
    using namespace simd;
    constexpr bool Shade = S != ShadeKernel::Off;
    V3 o, d, dir;
    Vi j, jEnd;
    for (int l = 0; l < kLanes; ++l) {
        const Ray& r = rays[l < lanes ? l : 0];
        o.x[l] = r.o.x, o.y[l] = r.o.y, o.z[l] = r.o.z;
        d.x[l] = r.d.x, d.y[l] = r.d.y, d.z[l] = r.d.z;
        dir.x[l] = r.dirWorld.x, dir.y[l] = r.dirWorld.y, dir.z[l] = r.dirWorld.z;
        jEnd[l] = r.jEnd;
        j[l] = l < lanes ? start[l] : r.jEnd;
    }
    Vi active = j < jEnd;
    V3 C{splat(0.0f), splat(0.0f), splat(0.0f)};
    Vf A = splat(0.0f);
    Vi first = splat(-1);  // Depth: each lane's first visible sample, -1 until it has one
    int64_t n = 0, shaded = 0;
    // With shading, a lane whose sample is visible waits (pend) with that sample's position,
    // opacity and colour while other lanes walk on through transparent samples, until every
    // active lane has one waiting or kShadeWait steps have passed; then one shadePacket() serves
    // them all. Leap rays start at different depths, so visible samples rarely line up on
    // their own (docs/performance.md: shaded lane steps per shaded sample fall by a fifth).
    constexpr int kShadeWait = 2;
    Vi pend = splat(0);
    V3 pp{splat(0.0f), splat(0.0f), splat(0.0f)}, pcol = pp;
    Vf pa = splat(0.0f);
    int waited = 0;
    auto composite = [&](Vi m, Vf a, const V3& col) {
        const Vf w = (1.0f - A) * a;
        C.x = select(m, C.x + w * col.x, C.x);
        C.y = select(m, C.y + w * col.y, C.y);
        C.z = select(m, C.z + w * col.z, C.z);
        A = select(m, A + w, A);
        active &= ~(m & (A >= f.ert));
    };
    while (any(active)) {
        const Vi go = active & ~pend;  // lanes that take a sample this step
        if (any(go)) {
            const Vf t = toFloat(j) * f.dt;  // Ray::position()
            const V3 p{o.x + t * d.x, o.y + t * d.y, o.z + t * d.z};
            Vf v;
            if constexpr (R == SampleFilter::BSpline) {
                // Lanes that take no sample (finished rays step on past the volume, idle lanes
                // sit on its border) borrow the first sampling lane's position, so that they do
                // not send the packet to the lane-by-lane path for samples near the border.
                v = vol.bsplineSamplePacket(keepLanes(go, p));
            } else {
                v = vol.samplePacket(p);
            }
            n += count(go);
            const ClassifiedTable::PlacePacket q = tf.placePacket(v);
            const Vf a = tf.alphaPacket(q);
            const Vi vis = go & (a > 0.0f);  // transparent samples change nothing
            if (any(vis)) {
                // Taken when found: a shaded sample is composited steps later.
                if constexpr (Depth) first = select(vis & (first < 0), j, first);
                const V3 col = tf.rgbPacket(q);  // used in the visible lanes only
                if constexpr (Shade) {
                    pend |= vis;
                    pp = {select(vis, p.x, pp.x), select(vis, p.y, pp.y), select(vis, p.z, pp.z)};
                    pcol = {select(vis, col.x, pcol.x), select(vis, col.y, pcol.y),
                            select(vis, col.z, pcol.z)};
                    pa = select(vis, a, pa);
                } else {
                    composite(vis, a, col);
                }
            }
            // Every lane but the pending ones steps, finished lanes too (their samples are
            // never used): so the next sample's position depends on no loaded value, only on
            // the branches above, and the processor can start its loads early.
            j -= ~pend;  // masks are -1
            active &= j < jEnd;
        }
        if constexpr (Shade) {
            if (any(pend) && (bits(pend) == bits(active) || waited++ >= kShadeWait)) {
                // Lanes without a waiting sample borrow the first waiting lane's position.
                composite(pend, pa, shadePacket<T, S>(vol, f, keepLanes(pend, pp), dir, pcol));
                shaded += count(pend);
                j -= pend;
                active &= j < jEnd;
                pend = splat(0);
                waited = 0;
            }
        }
    }
    for (int l = 0; l < lanes; ++l) out[l] = glm::vec4(C.x[l], C.y[l], C.z[l], A[l]);
    if constexpr (Depth) {
        for (int l = 0; l < lanes; ++l) {
            depth[l] = first[l] < 0 ? std::numeric_limits<float>::infinity()
                                    : static_cast<float>(first[l]) * f.dt;  // Ray::position()
        }
    }
    k.samples += n;
    k.shaded += shaded;
}

// march() for every voxel type, sample filter, shade kernel and with and without depth
// (raycaster.cpp dispatches to them).
#define LEAPSCOPE_MARCH(T, R, SHADE, DEPTH)                                                       \
    template void march<T, SampleFilter::R, ShadeKernel::SHADE, DEPTH>(                           \
        const VolumeView<T>&, const ClassifiedTable&, const Frame&, const Ray[], const int32_t[], \
        int, glm::vec4[], float[], Counters&);
#define LEAPSCOPE_MARCH_SHADES(T, R)          \
    LEAPSCOPE_MARCH(T, R, Off, false)         \
    LEAPSCOPE_MARCH(T, R, Off, true)          \
    LEAPSCOPE_MARCH(T, R, Central, false)     \
    LEAPSCOPE_MARCH(T, R, Central, true)      \
    LEAPSCOPE_MARCH(T, R, BSpline, false)     \
    LEAPSCOPE_MARCH(T, R, BSpline, true)      \
    LEAPSCOPE_MARCH(T, R, Precomputed, false) \
    LEAPSCOPE_MARCH(T, R, Precomputed, true)
#define LEAPSCOPE_MARCH_ALL(T)           \
    LEAPSCOPE_MARCH_SHADES(T, Trilinear) \
    LEAPSCOPE_MARCH_SHADES(T, BSpline)
LEAPSCOPE_MARCH_ALL(uint8_t)
LEAPSCOPE_MARCH_ALL(uint16_t)
LEAPSCOPE_MARCH_ALL(int16_t)
LEAPSCOPE_MARCH_ALL(float)
#undef LEAPSCOPE_MARCH_ALL
#undef LEAPSCOPE_MARCH_SHADES
#undef LEAPSCOPE_MARCH

}  // namespace leapscope::detail
