#include "app/tradeoff.h"

#include "app/command_options.h"
#include "app/plot.h"
#include "app/statistics.h"
#include "renderer/gradient_volume.h"
#include "renderer/truth.h"
#include "renderer/verify.h"

#include <glm/geometric.hpp>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <limits>
#include <ostream>
#include <sstream>
#include <tuple>

namespace leapscope {

namespace {

// Squared error and largest difference of the RGB images as written (over black).
void rgbError(const Image& a, const Image& ref, double& sumSq, double& maxErr) {
    for (size_t i = 0; i < a.pixels.size(); ++i) {
        for (int c = 0; c < 3; ++c) {
            const double d = double(a.pixels[i][c]) - double(ref.pixels[i][c]);
            sumSq += d * d;
            maxErr = std::max(maxErr, std::abs(d));
        }
    }
}

}  // namespace

std::vector<TradeoffRow> runTradeoff(const Scene& scene, const std::vector<Camera>& cameras,
                                     const TradeoffOptions& o, std::ostream& progress) {
    const glm::dvec3 sp = scene.volume.spacing();
    const double voxel = std::min({sp.x, sp.y, sp.z});
    std::vector<TradeoffRow> rows;
    const size_t total =
        o.sizes.size() * cameras.size() * (1 + o.stepsVoxels.size() * o.modes.size());
    size_t done = 0;
    for (int size : o.sizes) {
        std::vector<TradeoffRow> block;
        for (double st : o.stepsVoxels) {
            for (LeapMode m : o.modes) {
                TradeoffRow r;
                r.size = size;
                r.stepVoxels = st;
                r.stepMm = st * voxel;
                r.mode = m;
                block.push_back(r);
            }
        }
        std::vector<double> sumSq(block.size(), 0.0);
        for (const Camera& cam : cameras) {
            // The reference: a fine step. Rendered with the leap buffer, which is exact, so it
            // is the plain image at a fraction of the cost.
            RenderSettings s = scene.settings;
            s.stepMm = o.referenceStepVoxels * voxel;
            s.leap = LeapMode::Buffer;
            Image ref, img, plain;
            render(scene.volume, scene.tf, cam, size, size, s, ref);
            progress << "\rtradeoff: " << ++done << " of " << total << " renders" << std::flush;
            for (size_t i = 0; i < block.size(); ++i) {
                TradeoffRow& r = block[i];
                s.stepMm = r.stepMm;
                s.leap = r.mode;
                const RenderStats stats = render(scene.volume, scene.tf, cam, size, size, s, img);
                r.meanMs += stats.totalMs / cameras.size();
                rgbError(img, ref, sumSq[i], r.maxError);
                if (r.mode == LeapMode::None)
                    plain = img;
                else if (!plain.pixels.empty())
                    r.diffPixelsVsNone += compareImages(img, plain).differingPixels;
                progress << "\rtradeoff: " << ++done << " of " << total << " renders" << std::flush;
            }
        }
        const double n = 3.0 * size * size * cameras.size();
        for (size_t i = 0; i < block.size(); ++i) {
            block[i].rms = std::sqrt(sumSq[i] / n);
            block[i].psnrDb = block[i].rms > 0.0 ? 20.0 * std::log10(1.0 / block[i].rms)
                                                 : std::numeric_limits<double>::infinity();
            rows.push_back(block[i]);
        }
    }
    progress << "\n";
    return rows;
}

std::string tradeoffCsv(const std::vector<TradeoffRow>& rows) {
    std::ostringstream o;
    o << "width,height,step_voxels,step_mm,mode,mean_ms,rms,max_error,psnr_db,diff_pixels_vs_"
         "none\n";
    char line[256];
    for (const TradeoffRow& r : rows) {
        std::snprintf(line, sizeof line, "%d,%d,%.6g,%.6g,%s,%.3f,%.6g,%.6g,%.3f,%lld\n", r.size,
                      r.size, r.stepVoxels, r.stepMm, leapModeName(r.mode), r.meanMs, r.rms,
                      r.maxError, r.psnrDb, (long long)r.diffPixelsVsNone);
        o << line;
    }
    return o.str();
}

void printTradeoff(const std::vector<TradeoffRow>& rows, std::ostream& out) {
    char line[256];
    std::snprintf(line, sizeof line, "%6s %8s %8s %-7s %9s %10s %9s %8s %8s\n", "size", "step vx",
                  "step mm", "mode", "ms/frame", "RMS", "max", "PSNR dB", "diff px");
    out << line;
    for (const TradeoffRow& r : rows) {
        std::snprintf(line, sizeof line, "%6d %8.3f %8.3f %-7s %9.1f %10.5f %9.4f %8.2f %8lld\n",
                      r.size, r.stepVoxels, r.stepMm, leapModeName(r.mode), r.meanMs, r.rms,
                      r.maxError, r.psnrDb, (long long)r.diffPixelsVsNone);
        out << line;
    }
}

void writeTradeoffPlot(const std::vector<TradeoffRow>& rows, StagedFile& file,
                       const std::string& title) {
    std::vector<PlotSeries> series;
    const glm::vec3 colours[] = {
        {0.80f, 0.25f, 0.15f}, {0.15f, 0.40f, 0.80f}, {0.20f, 0.60f, 0.25f}};
    std::vector<int> sizes;
    for (const TradeoffRow& r : rows) {
        if (std::find(sizes.begin(), sizes.end(), r.size) == sizes.end()) sizes.push_back(r.size);
    }
    for (size_t si = 0; si < sizes.size(); ++si) {
        for (LeapMode m : {LeapMode::None, LeapMode::Buffer, LeapMode::Oracle}) {
            PlotSeries s;
            s.label = std::string(leapModeName(m)) + " " + std::to_string(sizes[si]) + "^2";
            s.colour = colours[si % 3] * (m == LeapMode::None ? 1.0f : 0.6f);
            s.dashed = m == LeapMode::None;
            for (const TradeoffRow& r : rows) {
                if (r.size == sizes[si] && r.mode == m) s.points.push_back({r.meanMs, r.rms});
            }
            if (!s.points.empty()) series.push_back(s);
        }
    }
    writePlot(file, {title, "time per frame (ms)", "RMS error against the fine-step reference"},
              series, PlotAxes{});  // log-log
}

// ---- Against the truth ----------------------------------------------------------------------

namespace {

double rmsOf(const std::vector<double>& v) {
    double s = 0.0;
    for (double x : v) s += x * x;
    return v.empty() ? std::numeric_limits<double>::quiet_NaN() : std::sqrt(s / double(v.size()));
}

// The first-hit and normal errors of one image against the truth's depth, added to the lists.
struct HitErrors {
    std::vector<double> depthMm, refinedMm, angleDeg;
    int64_t mismatched = 0, pixels = 0;
};

void addHitErrors(const Scene& scene, const ScalarField& field, const Camera& camera,
                  GradientFilter gradient, const GradientVolume* gradients, const DepthImage& depth,
                  const DepthImage& truth, HitErrors& e) {
    const CameraFrame frame(camera, depth.width, depth.height);
    const GridPlacement& grid = scene.volume.placement();
    for (int y = 0; y < depth.height; ++y) {
        for (int x = 0; x < depth.width; ++x) {
            const float t = depth.at(x, y), tt = truth.at(x, y);
            ++e.pixels;
            if (std::isfinite(t) != std::isfinite(tt)) ++e.mismatched;
            if (!std::isfinite(t) || !std::isfinite(tt)) continue;
            e.depthMm.push_back(std::abs(double(t) - double(tt)));
            const glm::dvec3 p = frame.pointOnRay(x, y, t);
            const glm::dvec3 g = grid.toWorldAxes(
                shadingGradient(scene.volume, gradient, grid.worldToIndex(p), gradients));
            const glm::dvec3 gt = field.gradient(p);
            const double lg = glm::length(g), lt = glm::length(gt);
            if (!(lg > 0.0 && lt > 0.0)) continue;  // no direction to compare
            const double c = std::min(1.0, std::abs(glm::dot(g, gt)) / (lg * lt));
            e.angleDeg.push_back(std::acos(c) * 180.0 / 3.14159265358979323846);
        }
    }
}

}  // namespace

std::vector<TruthRow> runTruthTradeoff(const Scene& scene, const ScalarField& field,
                                       const std::vector<Camera>& cameras,
                                       const TruthTradeoffOptions& o, std::ostream& progress) {
    const glm::dvec3 sp = scene.volume.spacing();
    const double voxel = std::min({sp.x, sp.y, sp.z});
    std::vector<TruthRow> rows;
    // Plain casting first for each filter and step: the leaped rows are checked against it and
    // share its hits.
    std::vector<LeapMode> modes{LeapMode::None};
    for (LeapMode m : o.modes) {
        if (m != LeapMode::None) modes.push_back(m);
    }
    const size_t perView =
        o.samplings.size() * o.gradients.size() * o.stepsVoxels.size() * modes.size();
    const size_t total = o.sizes.size() * cameras.size() * (1 + perView);
    size_t done = 0;
    const auto start = std::chrono::steady_clock::now();
    auto step = [&] {
        ++done;
        const double s =
            std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
        progress << "\rtradeoff against the truth: " << done << " of " << total << " renders, "
                 << int(std::lround(s / double(done) * double(total - done))) << " s left   "
                 << std::flush;
    };
    // Built before any frame is timed, when a filter compared needs it.
    const std::shared_ptr<const GradientVolume> gradientVolume = gradientVolumeFor(
        scene, std::count(o.gradients.begin(), o.gradients.end(), GradientFilter::Precomputed) > 0,
        progress);
    for (int size : o.sizes) {
        std::vector<TruthRow> block;
        for (SampleFilter sf : o.samplings) {
            for (GradientFilter g : o.gradients) {
                for (double st : o.stepsVoxels) {
                    for (LeapMode m : modes) {
                        TruthRow r;
                        r.size = size;
                        r.stepVoxels = st;
                        r.stepMm = st * voxel;
                        r.mode = m;
                        r.gradient = g;
                        r.sampling = sf;
                        block.push_back(r);
                    }
                }
            }
        }
        std::vector<double> sumSq(block.size(), 0.0);
        std::vector<HitErrors> hits(block.size());
        for (const Camera& cam : cameras) {
            RenderSettings s = scene.settings;
            s.gradientVolume = gradientVolume;
            s.stepMm = o.truthStepVoxels * voxel;
            Image truth, img, plain;
            DepthImage truthDepth, depth;
            renderTruth(field, scene.volume, scene.tf, cam, size, size, s, truth, &truthDepth);
            step();
            for (size_t i = 0; i < block.size(); ++i) {
                TruthRow& r = block[i];
                s.stepMm = r.stepMm;
                s.leap = r.mode;
                s.gradient = r.gradient;
                s.sampling = r.sampling;
                const RenderStats stats = render(scene.volume, scene.tf, cam, size, size, s, img);
                r.meanMs += stats.totalMs / double(cameras.size());
                rgbError(img, truth, sumSq[i], r.maxError);
                if (r.mode == LeapMode::None) {
                    plain = img;
                    // Depth and normals are the same in every leap mode (raycaster.h).
                    render(scene.volume, scene.tf, cam, size, size, s, img, &depth);
                    addHitErrors(scene, field, cam, r.gradient, s.gradientVolume.get(), depth,
                                 truthDepth, hits[i]);
                    const auto t0 = std::chrono::steady_clock::now();
                    refineFirstHits(scene.volume, scene.tf, cam, size, size, s, depth);
                    r.refineMs += std::chrono::duration<double, std::milli>(
                                      std::chrono::steady_clock::now() - t0)
                                      .count() /
                                  double(cameras.size());
                    for (size_t p = 0; p < depth.t.size(); ++p) {
                        if (std::isfinite(depth.t[p]) && std::isfinite(truthDepth.t[p])) {
                            hits[i].refinedMm.push_back(
                                std::abs(double(depth.t[p]) - double(truthDepth.t[p])));
                        }
                    }
                } else if (!plain.pixels.empty()) {
                    r.diffPixelsVsNone += compareImages(img, plain).differingPixels;
                }
                step();
            }
        }
        const double n = 3.0 * size * size * double(cameras.size());
        for (size_t i = 0; i < block.size(); ++i) {
            TruthRow& r = block[i];
            r.rms = std::sqrt(sumSq[i] / n);
            // Leaped rows share the hits of their plain row, the last plain row before them.
            size_t k = i;
            while (block[k].mode != LeapMode::None) --k;
            const HitErrors* h = &hits[k];
            r.refineMs = block[k].refineMs;
            r.hitMedianMm = percentile(h->depthMm, 0.5);
            r.hitRmsMm = rmsOf(h->depthMm);
            r.hitP99Mm = percentile(h->depthMm, 0.99);
            r.hitMismatch = h->pixels ? double(h->mismatched) / double(h->pixels) : 0.0;
            r.refinedMedianMm = percentile(h->refinedMm, 0.5);
            r.refinedRmsMm = rmsOf(h->refinedMm);
            r.refinedP99Mm = percentile(h->refinedMm, 0.99);
            r.normalMedianDeg = percentile(h->angleDeg, 0.5);
            r.normalRmsDeg = rmsOf(h->angleDeg);
            r.normalP99Deg = percentile(h->angleDeg, 0.99);
            rows.push_back(r);
        }
    }
    progress << "\n";
    return rows;
}

std::string truthCsv(const std::vector<TruthRow>& rows) {
    std::ostringstream o;
    o << "width,height,gradient,sampling,step_voxels,step_mm,mode,mean_ms,rms,max_error,hit_"
         "median_mm,hit_rms_mm,hit_p99_mm,hit_mismatch,normal_median_deg,normal_rms_deg,normal_"
         "p99_deg,refined_hit_median_mm,refined_hit_rms_mm,refined_hit_p99_mm,refine_ms,diff_"
         "pixels_vs_none\n";
    char line[320];
    for (const TruthRow& r : rows) {
        std::snprintf(
            line, sizeof line,
            "%d,%d,%s,%s,%.6g,%.6g,%s,%.3f,%.6g,%.6g,%.6g,%.6g,%.6g,%.6g,%.6g,%.6g,%.6g,%.6g,%.6g,"
            "%.6g,%.3f,%lld\n",
            r.size, r.size, gradientFilterName(r.gradient), sampleFilterName(r.sampling),
            r.stepVoxels, r.stepMm, leapModeName(r.mode), r.meanMs, r.rms, r.maxError,
            r.hitMedianMm, r.hitRmsMm, r.hitP99Mm, r.hitMismatch, r.normalMedianDeg, r.normalRmsDeg,
            r.normalP99Deg, r.refinedMedianMm, r.refinedRmsMm, r.refinedP99Mm, r.refineMs,
            (long long)r.diffPixelsVsNone);
        o << line;
    }
    return o.str();
}

void printTruthTradeoff(const std::vector<TruthRow>& rows, std::ostream& out) {
    char line[320];
    std::snprintf(line, sizeof line,
                  "%6s %-8s %-9s %7s %-7s %9s %8s %7s %8s %8s %8s %8s %8s %8s %8s %8s %8s\n",
                  "size", "gradient", "sampling", "step vx", "mode", "ms/frame", "RMS", "max",
                  "hit med", "hit RMS", "hit p99", "nrm med", "nrm RMS", "nrm p99", "ref med",
                  "ref p99", "diff px");
    out << line;
    for (const TruthRow& r : rows) {
        std::snprintf(line, sizeof line,
                      "%6d %-8s %-9s %7.3f %-7s %9.1f %8.5f %7.4f %8.4f %8.4f %8.4f %8.2f %8.2f "
                      "%8.2f %8.4f %8.4f %8lld\n",
                      r.size, gradientFilterName(r.gradient), sampleFilterName(r.sampling),
                      r.stepVoxels, leapModeName(r.mode), r.meanMs, r.rms, r.maxError,
                      r.hitMedianMm, r.hitRmsMm, r.hitP99Mm, r.normalMedianDeg, r.normalRmsDeg,
                      r.normalP99Deg, r.refinedMedianMm, r.refinedP99Mm,
                      (long long)r.diffPixelsVsNone);
        out << line;
    }
}

void writeTruthPlot(const std::vector<TruthRow>& rows, StagedFile& file, const std::string& title) {
    std::vector<PlotSeries> series;
    const glm::vec3 colours[] = {
        {0.80f, 0.25f, 0.15f}, {0.15f, 0.40f, 0.80f}, {0.20f, 0.60f, 0.25f}, {0.55f, 0.30f, 0.65f},
        {0.85f, 0.55f, 0.10f}, {0.10f, 0.65f, 0.70f}, {0.55f, 0.55f, 0.15f}, {0.85f, 0.35f, 0.60f}};
    // (sample filter, gradient filter, size), in row order
    std::vector<std::tuple<SampleFilter, GradientFilter, int>> curves;
    for (const TruthRow& r : rows) {
        const auto c = std::make_tuple(r.sampling, r.gradient, r.size);
        if (std::find(curves.begin(), curves.end(), c) == curves.end()) curves.push_back(c);
    }
    for (size_t ci = 0; ci < curves.size(); ++ci) {
        const auto [sampling, gradient, size] = curves[ci];
        for (LeapMode m : {LeapMode::None, LeapMode::Buffer, LeapMode::Oracle}) {
            PlotSeries s;
            // "bspline buffer 512", "bspline cubic buffer 512" with B-spline sampling.
            s.label = std::string(gradientFilterName(gradient)) +
                      (sampling == SampleFilter::Trilinear ? "" : " cubic") + " " +
                      leapModeName(m) + " " + std::to_string(size);
            s.colour = colours[ci % 8] * (m == LeapMode::None ? 1.0f : 0.6f);
            s.dashed = m == LeapMode::None;
            for (const TruthRow& r : rows) {
                if (r.sampling == sampling && r.gradient == gradient && r.size == size &&
                    r.mode == m)
                    s.points.push_back({r.meanMs, r.normalMedianDeg});
            }
            if (!s.points.empty()) series.push_back(s);
        }
    }
    writePlot(file,
              {title, "time per frame (ms)",
               "shading normal's angle to the truth's, median over the wall (degrees)"},
              series, PlotAxes{});
}

}  // namespace leapscope
