#include "renderer/truth.h"

#include "renderer/detail/classified_table.h"
#include "renderer/detail/ray_setup.h"

#include <glm/geometric.hpp>
#include <tbb/blocked_range2d.h>
#include <tbb/combinable.h>
#include <tbb/parallel_for.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <limits>
#include <stdexcept>

namespace leapscope {

namespace {

using detail::ClassifiedTable;

// One ray through the field: the renderer's ray and lattice (ray_setup.h) in double precision.
class TruthRay {
  public:
    TruthRay(const ScalarField& field, const detail::Frame& f, const GridPlacement& grid, int x,
             int y)
        : field_(field) {
        glm::dvec3 o, d;  // grid axes, mm
        f.cam.rayThrough(x + 0.5, y + 0.5, o, d);
        // World position origin + direction * (q - origin) for the grid-axes point q.
        origin_ = grid.origin + grid.toWorldAxes(o - grid.origin);
        dir_ = grid.toWorldAxes(d);
        const glm::dvec3 ov = (o - f.origin) * f.invSpacing, dv = d * f.invSpacing;
        double t0, t1;
        const bool hit = detail::clipToBox(ov, 1.0 / dv, f.boxLo, f.boxHi, t0, t1);
        detail::latticeRange(hit, t0, t1, f.dtD, jBegin, jEnd);
    }
    glm::dvec3 at(double t) const { return origin_ + t * dir_; }
    double value(double t) const { return field_.value(at(t)); }
    const glm::dvec3& direction() const { return dir_; }

    int32_t jBegin = 0, jEnd = 0;

  private:
    const ScalarField& field_;
    glm::dvec3 origin_, dir_;
};

// The renderer's headlight (compositing.cpp) in double, with the field's gradient as normal.
glm::dvec3 shade(const Shading& s, const glm::dvec3& gradient, const glm::dvec3& dir,
                 const glm::dvec3& colour) {
    const double len = glm::length(gradient);
    const double ndotl = len > 0.0 && std::isfinite(len)
                             ? std::min(1.0, std::abs(glm::dot(gradient, dir)) / len)
                             : 1.0;
    const double lit = s.ambient + s.diffuse * ndotl;
    return colour * lit + glm::dvec3(s.specular * std::pow(ndotl, s.shininess));
}

// How far (in value) from v every value is still classified as opacity 0: nearly the largest r
// with the whole of [v - r, v + r] empty (0 when v itself is visible). `span` is the transfer
// function's value range, where the search starts; halving, then bisection to 1/64 of r.
double emptyRadius(const ClassifiedTable& table, double v, double span) {
    auto empty = [&](double r) { return table.rangeIsEmpty(float(v - r), float(v + r)); };
    double r = span;
    while (!empty(r)) {
        r *= 0.5;
        if (r < span * 0x1p-20) return 0.0;
    }
    if (r == span) return r;
    double hi = 2.0 * r;  // not empty
    for (int i = 0; i < 6; ++i) (empty(0.5 * (r + hi)) ? r : hi) = 0.5 * (r + hi);
    return r;
}

// How many of the `left` lattice samples after an empty sample of value v are empty too:
// |field(t') - v| <= lipschitz * |t' - t|, so those within emptyRadius / lipschitz are. A field
// that is constant (lipschitz 0) stays at v to the ray's end.
int32_t emptySamples(const ClassifiedTable& table, double v, double span, double lipschitz,
                     double dt, int32_t left) {
    const double r = emptyRadius(table, v, span);
    if (!(r > 0.0) || !(lipschitz >= 0.0)) return 0;
    const double samples = lipschitz > 0.0 ? std::floor(r / lipschitz / dt) : double(left);
    return samples < double(left) ? int32_t(samples) : left;
}

struct Counts {
    int64_t samples = 0, shaded = 0, skipped = 0;
};

}  // namespace

TruthStats renderTruth(const ScalarField& field, const Volume& volume, const TransferFunction& tf,
                       const Camera& camera, int width, int height, const RenderSettings& settings,
                       Image& image, DepthImage* depth) {
    detail::checkRenderSettings(settings, width, height);
    if (volume.voxelCount() <= 0) throw std::invalid_argument("volume is empty");
    const auto start = std::chrono::steady_clock::now();
    const detail::Frame f(camera, width, height, volume, settings);
    const ClassifiedTable table(tf, settings.stepMm / settings.referenceStepMm);
    const double span = tf.points().back().value - tf.points().front().value + 1.0;
    const double lipschitz = field.lipschitz();
    const double dt = f.dtD;
    image.resize(width, height);
    if (depth) depth->resize(width, height);

    tbb::combinable<Counts> counts;
    tbb::parallel_for(tbb::blocked_range2d<int>(0, height, 8, 0, width, 8), [&](const auto& b) {
        Counts& k = counts.local();
        for (int y = b.rows().begin(); y < b.rows().end(); ++y) {
            for (int x = b.cols().begin(); x < b.cols().end(); ++x) {
                const TruthRay ray(field, f, volume.placement(), x, y);
                glm::dvec3 c(0.0);
                double a = 0.0;
                float hit = std::numeric_limits<float>::infinity();
                for (int32_t j = ray.jBegin; j < ray.jEnd && a < f.ert;) {
                    const double t = j * dt;
                    const double v = ray.value(t);
                    ++k.samples;
                    const glm::vec4 rgba = table.lookup(float(v));
                    if (rgba.a <= 0.0f) {
                        const int32_t skip = emptySamples(table, v, span, lipschitz, dt,
                                                          ray.jEnd - j - 1);
                        k.skipped += skip;
                        j += skip + 1;
                        continue;
                    }
                    if (std::isinf(hit)) {
                        // The crossing lies between the previous sample (empty) and this one.
                        double lo = std::max(t - dt, ray.jBegin * dt), hi = t;
                        if (j > ray.jBegin) {
                            for (int i = 0; i < 20; ++i) {
                                const double mid = 0.5 * (lo + hi);
                                (table.lookup(float(ray.value(mid))).a > 0.0f ? hi : lo) = mid;
                            }
                        }
                        hit = float(hi);
                    }
                    glm::dvec3 colour(rgba.r, rgba.g, rgba.b);
                    if (settings.shading) {
                        colour = shade(settings.shade, field.gradient(ray.at(t)), ray.direction(),
                                       colour);
                        ++k.shaded;
                    }
                    const double w = (1.0 - a) * rgba.a;
                    c += w * colour;
                    a += w;
                    ++j;
                }
                image.at(x, y) = glm::vec4(glm::dvec4(c, a));
                if (depth) depth->t[size_t(y) * width + x] = hit;
            }
        }
    });
    TruthStats st;
    counts.combine_each([&](const Counts& k) {
        st.samples += k.samples;
        st.shaded += k.shaded;
        st.skipped += k.skipped;
    });
    st.totalMs =
        std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - start).count();
    return st;
}

}  // namespace leapscope
