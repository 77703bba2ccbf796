#include "app/tradeoff.h"

#include "app/plot.h"
#include "renderer/verify.h"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <limits>
#include <ostream>
#include <sstream>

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

}  // namespace leapscope
