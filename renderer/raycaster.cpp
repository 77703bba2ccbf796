// render(): one frame in the leap mode asked for (Lakare & Kaufman 2004, sections 3 and 4). The
// kernels live beside it: ray set-up (ray_setup.cpp), compositing (compositing.cpp), the leap
// buffer (leap_buffer.cpp) and its empty-space search (leap_search.cpp). This file holds why the
// leap modes change no pixel, and the order in which a frame runs them.
//
// Why leaping is exact
// --------------------
// A plain ray composites samples j = jBegin .. jEnd-1 and skips, exactly, every sample whose
// classified opacity is 0 (compositing it would change nothing). A leaped ray composites the
// same samples from some s onwards with the same code, so its pixel is bit-identical to the
// plain one iff every sample it starts past has opacity 0. Each start must be proved so. Its
// first-hit depth (the first sample of opacity above 0) is then the plain ray's too, index and
// all.
//
// (1) Empty-cell test (detail/classified_table.h). A cell is empty when every corner-value range
//     it can interpolate maps to table entries of opacity 0, widened by the rounding error of
//     trilinear interpolation. A sample inside an empty cell has opacity exactly 0. This is the
//     post-classification test; the paper's OR of corner opacities is only right when opacity
//     is interpolated. With the B-spline sample filter a sample in cell c reads the voxels
//     c-1 .. c+2 with weights that are not negative and sum to 1, so it lies in their range
//     (up to the filter's rounding bound, ClassifiedTable::kBSplineRelError): every box of cells a
//     test covers is grown by one cell each side (VolumeView::cubicSupport), and a test of the
//     grown box is a test of every sample in the box. Everything below then holds as written.
//
// (2) Same-index distance. All rays sample t_j = j*dt along unit directions from a common
//     origin (perspective) or from origins a pixel pitch apart (orthographic). For 4-adjacent
//     pixels r and d, |p_r(t_j) - p_d(t_j)| <= delta(t_j) with delta(t) = t / f (perspective,
//     f = focal length in pixels: the angle between adjacent rays is at most 1/f, and a chord
//     is shorter than its arc) or delta = pixel pitch (orthographic).
//
// (3) Dilated detectors. A detector ray tests, at each of its samples, not the one cell of the
//     sample but every cell that any point within delta(t_j) of it (per axis, in voxels, plus a
//     float-rounding margin) falls in. cellOf() is monotonic, so this is a box of cells. The
//     detector's count c_d is its first index whose box is not empty: for every j < c_d, the
//     samples p_r(t_j) of each 4-neighbour r lie in empty cells.
//
// (4) Leap rays start at the maximum count of their adjacent detectors. The paper takes the
//     minimum and starts one sample before it; by (3) each adjacent detector's count alone
//     proves every earlier sample of the pixel empty, so the largest does, and the sample at
//     the count itself needs no proof: it is composited. By (3) every skipped sample is in an
//     empty cell. No assumption about cell-group sizes, grazing rays or where samples fall
//     inside a cell is needed; those are the gaps in the paper's argument (its section 4.1 needs
//     each crossed cell group to be sampled, which a grazing ray does not do). The paper's
//     backtracking (section 4.4) tests whether a leap ray's first sample is in an empty cell and
//     backs up while it is not. Started at the count, that sample is the first one (3) leaves
//     unproved, so a non-empty cell there is normal, and backing up would only add the proved
//     sample before it: leapscope does not backtrack. Exactness rests on (1) to (7); it is
//     checked by the exactness tests over random and adversarial scenes and, at run time, by
//     `verify`, the window's verification and the soak's checked frames (the plain image
//     against the leaped one, pixel by pixel).
//
// (5) The perspective accuracy bound. delta(t) grows with depth, and so does the box a detector
//     tests. The paper limits leaping to the depth where adjacent rays are p_max apart: from its
//     equation 7, t_max = ex_1 + x_1x_n = ex_1 * p_max / p (its equation 8 as printed drops the
//     division by p). Here p_max is the largest dilation we allow (maxDilationVoxels, in voxels
//     of the finest axis), so t_max = maxDilation * mu_min * f. Detectors stop proving emptiness
//     there; leap rays that would have gone further are counted as limited. The orthographic
//     analogue is the paper's equation 4: when the pixel pitch exceeds the allowed dilation,
//     leaping is dropped for the frame and the note says so.
//
// (6) Image border (section 4.3): every border pixel is a detector, and in the zig-zag lattice
//     every other pixel has an adjacent detector (leap_buffer.h), so (4) applies everywhere.
//
// (7) Block rays, an extension of the paper's detectors. Near the eye, rays are far denser than
//     voxels and neighbouring detectors test nearly the same cells. So one coarse detector per
//     8 x 8 pixels, through the block's centre, first proves emptiness for all of them: its box
//     at sample j is dilated to contain every detector's box at j (the same-index argument of
//     (2) with the pixel distance to the block centre), so a detector starts its own tests
//     where the block ray stopped. The same holds one level up: a ray per 16 x 16 pixels whose
//     box contains every box of their detectors proves emptiness for them too, so its four
//     8 x 8 block rays start where it stopped, and likewise 32 x 32 above 16 x 16 (a level's
//     proof is about the detectors, so it needs no containment of the finer levels' boxes).
//     Block rays stop where their dilation reaches four times the detectors' limit; beyond
//     that the finer levels and then the detectors continue alone.
//
// The counts are 16-bit and saturate; a saturated count only shortens a leap.

#include "renderer/raycaster.h"

#include "renderer/detail/classified_table.h"
#include "renderer/detail/compositing.h"
#include "renderer/detail/counters.h"
#include "renderer/detail/leap_search.h"
#include "renderer/detail/ray_setup.h"
#include "renderer/detail/sampler.h"
#include "renderer/detail/simd.h"
#include "renderer/gradient_volume.h"
#include "renderer/leap_buffer.h"
#ifdef LEAPSCOPE_TEST_SEAMS
#include "renderer/detail/testing.h"
#endif

#include <tbb/blocked_range.h>
#include <tbb/blocked_range2d.h>
#include <tbb/parallel_for.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <limits>
#include <sstream>
#include <stdexcept>
#include <type_traits>

namespace leapscope {

#ifndef LEAPSCOPE_TEST_SEAMS
const char* leapModeName(LeapMode mode) {
    switch (mode) {
        case LeapMode::None:
            return "none";
        case LeapMode::Buffer:
            return "buffer";
        case LeapMode::Oracle:
            return "oracle";
    }
    return "?";
}

LeapMode parseLeapMode(const std::string& name) {
    if (name == "none") return LeapMode::None;
    if (name == "buffer") return LeapMode::Buffer;
    if (name == "oracle") return LeapMode::Oracle;
    throw std::invalid_argument("unknown leap mode '" + name + "' (choose none, buffer or oracle)");
}
#endif

namespace {

using namespace detail;

using Clock = std::chrono::steady_clock;
double msSince(Clock::time_point t0) {
    return std::chrono::duration<double, std::milli>(Clock::now() - t0).count();
}

// Cast packets: kLanes neighbouring pixels, as square as the width allows (2 x 2 or 4 x 2):
// close rays agree most on depth and voxels (2 x 2 measured faster than 1 x 4; see
// docs/performance.md).
constexpr int kPacketW = simd::kLanes >= 8 ? 4 : 2;
constexpr int kPacketH = simd::kLanes / kPacketW;
static_assert(kPacketW * kPacketH == simd::kLanes && simd::kLanes % kRayW == 0);  // makeRays()

template <typename F>
void forEachTile(int width, int height, int tile, F&& f) {
    tbb::parallel_for(tbb::blocked_range2d<int>(0, height, tile, 0, width, tile),
                      [&](const tbb::blocked_range2d<int>& b) {
                          for (int y = b.rows().begin(); y < b.rows().end(); ++y) {
                              for (int x = b.cols().begin(); x < b.cols().end(); ++x) f(x, y);
                          }
                      });
}

// What render() does to the leap buffer between the fill and the cast: nothing.
struct KeepLeapBuffer {
    void operator()(LeapBuffer&) const {}
};

// One frame, specialised once per frame on the voxel type, the projection, the sample filter,
// the shade kernel and whether the first-hit depth is asked for (into `depth`, sized as the
// image, when Depth).
template <typename T, Projection P, SampleFilter R, ShadeKernel S, bool Depth>
class FrameRenderer {
  public:
    FrameRenderer(const Volume& v, const ClassifiedTable& tf, const Frame& f,
                  const RenderSettings& s, Image& img, DepthImage* depth)
        : vol_(v), tf_(tf), f_(f), s_(s), img_(img), depth_(depth) {
        if constexpr (S == ShadeKernel::Precomputed) vol_.useGradients(s.gradientVolume->data());
    }

    // None: every ray from where it enters the volume.
    void plain(RenderStats& st) {
        const auto t0 = Clock::now();
        runPackets(st, [&](int, int, const Ray& r, Counters& k) {
            if (r.jBegin < r.jEnd) ++k.raysInVolume;
            return r.jBegin;
        });
        st.castMs = st.totalMs = msSince(t0);
    }

    // Oracle: every ray from its first sample whose cell is not empty, found by brute force
    // before the timed part.
    void oracle(RenderStats& st) {
        const int w = img_.width, h = img_.height;
        const auto t0 = Clock::now();
        std::vector<int32_t> first(static_cast<size_t>(w) * h);
        forEachTile(w, h, s_.tileSize, [&](int x, int y) {
            const Ray r = f_.makeRay(x, y);
            int32_t j = r.jBegin;
            while (j < r.jEnd && cellIsEmpty<T, R>(vol_, tf_, r.position(j, f_.dt))) ++j;
            first[static_cast<size_t>(y) * w + x] = j;
        });
        st.oraclePrepassMs = msSince(t0);
        const auto t1 = Clock::now();
        runPackets(st, [&](int x, int y, const Ray& r, Counters& k) {
            if (r.jBegin < r.jEnd) ++k.raysInVolume;
            const int32_t j = first[static_cast<size_t>(y) * w + x];
            k.leaped += j - r.jBegin;
            return j;
        });
        st.castMs = st.totalMs = msSince(t1);
    }

    // Buffer, the paper's algorithm: the empty-space search (detector rays, section 3.1, and
    // block rays, point (7)), the fill of the leap buffer (section 3.2), then the cast of every
    // ray (section 3.3; detector rays composite their own pixel here too, so that the search's
    // time is exactly what leaping adds). `edit` sees the filled leap buffer before the cast.
    template <typename Edit>
    void buffer(const LeapSetup& setup, RenderStats& st, Edit&& edit) {
        ScratchLease lease;
        LeapScratch& scratch = lease.get();
        scratch.lb.resize(img_.width, img_.height);
        scratch.detectorCount.resize(size_t(img_.width) * img_.height);
        const auto t0 = Clock::now();
        searchEmptySpace<T, P, R>(vol_, tf_, f_, setup, scratch, st);
        st.detectMs = msSince(t0);
        st.leapBytes = static_cast<int64_t>(scratch.bytes());

        const auto t1 = Clock::now();
        fill(scratch.lb);
        st.fillMs = msSince(t1);
        edit(scratch.lb);

        const auto t2 = Clock::now();
        castFromLeapBuffer(setup, scratch, st);
        st.castMs = msSince(t2);
        st.totalMs = msSince(t0);
        st.leapRays = int64_t(img_.width) * img_.height - st.detectorRays;
    }

  private:
    // Section 3.2, with the maximum: every leap pixel takes the largest of its adjacent detectors'
    // counts (point (4) above).
    void fill(LeapBuffer& lb) {
        const int rowsPerTask = std::max(1, s_.tileSize);
        tbb::parallel_for(
            tbb::blocked_range<int>(0, img_.height, rowsPerTask),
            [&](const tbb::blocked_range<int>& b) { lb.fillRows(b.begin(), b.end()); });
    }

    // Detector rays start at their own count (every sample before it is in an empty cell), leap
    // rays at their leap-buffer count, limited by the depth bound (section 4.1; points (4) and
    // (5)).
    void castFromLeapBuffer(const LeapSetup& setup, const LeapScratch& scratch, RenderStats& st) {
        const int w = img_.width, h = img_.height;
        const LeapBuffer& lb = scratch.lb;
        const std::vector<int32_t>& detectorCount = scratch.detectorCount;
        const int32_t limitCount =
            std::min<int32_t>(setup.jCap >= kMaxSampleIndex ? kMaxSampleIndex : setup.jCap + 1,
                              LeapBuffer::kSaturated);
        runPackets(st, [&](int x, int y, const Ray& r, Counters& k) {
            if (r.jBegin < r.jEnd) ++k.raysInVolume;
            if (LeapBuffer::isDetector(x, y, w, h)) {
                const int32_t start =
                    std::max(r.jBegin, std::min(detectorCount[size_t(y) * w + x], r.jEnd));
                k.skipped += start - r.jBegin;
                return start;
            }
            const int32_t count = lb.at(x, y);
            if (count >= limitCount && count < r.jEnd) ++k.limited;
            const int32_t s = std::min(std::max(count, r.jBegin), r.jEnd);
            k.leaped += s - r.jBegin;
            return s;
        });
    }

    // The cast: rays in packets of kPacketW x kPacketH pixels over tiles of the image.
    // start(x, y, ray, counters) takes pixel (x, y)'s ray and returns its first sample; march()
    // composites the packet.
    template <typename F>
    void runPackets(RenderStats& st, F&& start) {
        ThreadCounters local;
        const int tile = s_.tileSize;
        tbb::parallel_for(tbb::blocked_range2d<int>(0, img_.height, tile, 0, img_.width, tile),
                          [&](const tbb::blocked_range2d<int>& b) {
                              Counters& k = local.local();
                              for (int y = b.rows().begin(); y < b.rows().end(); y += kPacketH) {
                                  for (int x = b.cols().begin(); x < b.cols().end();
                                       x += kPacketW) {
                                      castPacket(x, y, b, start, k);
                                  }
                              }
                          });
        addCounters(st, local);
    }

    // The packet whose top-left pixel is (x, y), clipped to the tile b.
    template <typename F>
    void castPacket(int x, int y, const tbb::blocked_range2d<int>& b, F& start, Counters& k) {
        Ray rays[simd::kLanes];
        int32_t j0[simd::kLanes];
        glm::vec4 out[simd::kLanes];
        float t[simd::kLanes];
        int px[simd::kLanes], py[simd::kLanes];
        int n = 0;  // the pixels of this packet that lie in the tile
        for (int dy = 0; dy < kPacketH; ++dy) {
            for (int dx = 0; dx < kPacketW; ++dx) {
                if (x + dx >= b.cols().end() || y + dy >= b.rows().end()) continue;
                px[n] = x + dx;
                py[n] = y + dy;
                ++n;
            }
        }
        for (int l = n; l < simd::kLanes; ++l) px[l] = px[0], py[l] = py[0];  // unused lanes
        for (int l = 0; l < simd::kLanes; l += kRayW) f_.makeRays(px + l, py + l, rays + l);
        for (int l = 0; l < n; ++l) j0[l] = start(px[l], py[l], rays[l], k);
        march<T, R, S, Depth>(vol_, tf_, f_, rays, j0, n, out, t, k);
        for (int l = 0; l < n; ++l) img_.at(px[l], py[l]) = out[l];
        if constexpr (Depth) {
            for (int l = 0; l < n; ++l) depth_->t[size_t(py[l]) * img_.width + px[l]] = t[l];
        }
    }

    VolumeView<T> vol_;
    const ClassifiedTable& tf_;
    const Frame& f_;
    const RenderSettings& s_;
    Image& img_;
    DepthImage* depth_;
};

// Calls f with `b` as a type (std::true_type or std::false_type), for a template argument.
template <typename F>
void withConstant(bool b, F&& f) {
    if (b) {
        f(std::true_type{});
    } else {
        f(std::false_type{});
    }
}

// Calls f with the shade kernel the settings ask for, as a std::integral_constant.
template <typename F>
void withShadeKernel(const RenderSettings& s, F&& f) {
    using K = ShadeKernel;
    if (!s.shading) {
        f(std::integral_constant<K, K::Off>{});
    } else if (s.gradient == GradientFilter::BSpline) {
        f(std::integral_constant<K, K::BSpline>{});
    } else if (s.gradient == GradientFilter::Precomputed) {
        f(std::integral_constant<K, K::Precomputed>{});
    } else {
        f(std::integral_constant<K, K::Central>{});
    }
}

// render(), with `edit` applied to the leap buffer between the fill and the cast.
template <typename Edit>
RenderStats renderFrame(const Volume& volume, const TransferFunction& tf, const Camera& camera,
                        int width, int height, const RenderSettings& settings, Image& image,
                        DepthImage* depth, Edit&& edit) {
    checkRenderSettings(settings, width, height);
    if (volume.voxelCount() <= 0) throw std::invalid_argument("volume is empty");
    if (settings.shading && settings.gradient == GradientFilter::Precomputed &&
        !(settings.gradientVolume && settings.gradientVolume->fits(volume))) {
        throw std::invalid_argument(
            "the precomputed gradient filter needs a gradient volume built from this volume "
            "(RenderSettings::gradientVolume, GradientVolume::build)");
    }
    const Frame f(camera, width, height, volume, settings);
    const ClassifiedTable table(tf, settings.stepMm / settings.referenceStepMm,
                                settings.sampling == SampleFilter::BSpline
                                    ? ClassifiedTable::kBSplineRelError
                                    : ClassifiedTable::kTrilinearRelError);
    image.resize(width, height);
    if (depth) depth->resize(width, height);

    RenderStats st;
    st.rays = int64_t(width) * height;
    st.leap = settings.leap;
    st.leapDepthLimitMm = std::numeric_limits<double>::infinity();
    LeapSetup setup;
    if (settings.leap == LeapMode::Buffer) {
        if (!setUpLeaping(f, volume, settings, setup, st.leapNote)) {
            st.leap = LeapMode::None;
        } else if (setup.jCap < kMaxSampleIndex - 1) {
            st.leapDepthLimitMm = (setup.jCap + 1) * f.dtD;
        }
    }

    dispatchVoxelType(volume.type(), [&](auto* tag) {
        using T = std::remove_pointer_t<decltype(tag)>;
        auto go = [&](auto renderer) {
            switch (st.leap) {
                case LeapMode::None:
                    renderer.plain(st);
                    break;
                case LeapMode::Oracle:
                    renderer.oracle(st);
                    break;
                case LeapMode::Buffer:
                    renderer.buffer(setup, st, edit);
                    break;
            }
        };
        // Specialise the kernels once per frame on projection, sample filter, shade kernel and
        // depth.
        const bool persp = f.cam.projection() == Projection::Perspective;
        withConstant(persp, [&](auto perspective) {
            withConstant(settings.sampling == SampleFilter::BSpline, [&](auto bspline) {
                withShadeKernel(settings, [&](auto shade) {
                    withConstant(depth != nullptr, [&](auto wantDepth) {
                        constexpr Projection P = decltype(perspective)::value
                                                     ? Projection::Perspective
                                                     : Projection::Orthographic;
                        constexpr SampleFilter R = decltype(bspline)::value
                                                       ? SampleFilter::BSpline
                                                       : SampleFilter::Trilinear;
                        go(FrameRenderer<T, P, R, decltype(shade)::value,
                                         decltype(wantDepth)::value>(volume, table, f, settings,
                                                                     image, depth));
                    });
                });
            });
        });
    });
    if (st.leap == LeapMode::Buffer && st.raysLimited > 0) {
        std::ostringstream m;
        m << "leaping limited: " << st.raysLimited << " leap rays stopped at the depth bound of "
          << st.leapDepthLimitMm << " mm or the 65535-sample buffer limit";
        st.leapNote = m.str();
    }
    return st;
}

}  // namespace

#ifndef LEAPSCOPE_TEST_SEAMS
RenderStats render(const Volume& volume, const TransferFunction& tf, const Camera& camera,
                   int width, int height, const RenderSettings& settings, Image& image,
                   DepthImage* depth) {
    return renderFrame(volume, tf, camera, width, height, settings, image, depth, KeepLeapBuffer{});
}
#else
RenderStats testing::renderWithEditedLeapBuffer(const Volume& volume, const TransferFunction& tf,
                                                const Camera& camera, int width, int height,
                                                const RenderSettings& settings, Image& image,
                                                const std::function<void(LeapBuffer&)>& edit) {
    return renderFrame(volume, tf, camera, width, height, settings, image, nullptr, edit);
}
#endif

}  // namespace leapscope
