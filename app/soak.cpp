#include "app/soak.h"

#include "app/bench.h"
#include "app/command_options.h"
#include "app/plot.h"
#include "app/statistics.h"
#include "navigation/coverage.h"
#include "navigation/lumen.h"
#include "renderer/verify.h"

#include <nlohmann/json.hpp>

#include <sys/resource.h>
#include <unistd.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <fstream>
#include <limits>
#include <memory>
#include <ostream>

namespace leapscope {

namespace {

constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();

// The timed frames among frames [begin, end).
std::vector<double> timed(const std::vector<double>& ms, size_t begin, size_t end) {
    std::vector<double> v;
    for (size_t i = begin; i < std::min(end, ms.size()); ++i) {
        if (std::isfinite(ms[i])) v.push_back(ms[i]);
    }
    return v;
}

}  // namespace

int soakWindow(int frames) { return std::max(1, std::min(1000, frames / 10)); }

double residentMb() {
    std::ifstream statm("/proc/self/statm");
    long sizePages = 0, residentPages = 0;
    if (!(statm >> sizePages >> residentPages)) return kNaN;
    return double(residentPages) * double(sysconf(_SC_PAGESIZE)) / (1024.0 * 1024.0);
}

double peakResidentMb() {
    rusage u{};
    if (getrusage(RUSAGE_SELF, &u) != 0) return kNaN;
    return double(u.ru_maxrss) / 1024.0;  // kilobytes on Linux
}

double SoakReport::firstMs(double q) const { return percentile(timed(frameMs, 0, window), q); }

double SoakReport::secondMs(double q) const {
    return percentile(timed(frameMs, window, 2 * size_t(window)), q);
}

double SoakReport::lastMs(double q) const {
    const size_t n = frameMs.size();
    return percentile(timed(frameMs, n - std::min(n, size_t(window)), n), q);
}

double SoakReport::warmMb() const {
    for (const SoakSample& s : memory) {
        if (s.frame >= window) return s.residentMb;
    }
    return memory.empty() ? kNaN : memory.back().residentMb;
}

double SoakReport::endMb() const { return memory.empty() ? kNaN : memory.back().residentMb; }

double SoakReport::peakMb() const {
    double peak = kNaN;
    for (const SoakSample& s : memory) {
        peak = std::isnan(peak) ? s.residentMb : std::max(peak, s.residentMb);
    }
    return peak;
}

bool SoakReport::timeSteady() const {
    auto within = [](double last, double first) { return std::abs(last / first - 1.0) <= 0.10; };
    return within(lastMs(0.5), firstMs(0.5)) && within(lastMs(0.99), firstMs(0.99));
}

SoakMeter::SoakMeter(int frames, int sampleEvery) : sampleEvery_(std::max(1, sampleEvery)) {
    report_.frames = frames;
    report_.window = soakWindow(frames);
    report_.frameMs.reserve(size_t(std::max(0, frames)));
    report_.memory.push_back({0, residentMb()});
}

void SoakMeter::frame(double ms, bool timedFrame) {
    report_.frameMs.push_back(timedFrame ? ms : kNaN);
    const int done = framesDone();
    if (done % sampleEvery_ == 0 || done == report_.frames) {
        report_.memory.push_back({done, residentMb()});
    }
}

void SoakMeter::showProgress(std::ostream& progress) const {
    const int done = framesDone();
    if (done % 100 != 0 && done != report_.frames) return;
    const double s =
        std::chrono::duration<double>(std::chrono::steady_clock::now() - start_).count();
    char line[160];
    std::snprintf(line, sizeof line,
                  "\rsoak: frame %d of %d, %.0f MB resident, %lld pixels differ, %.0f s left   ",
                  done, report_.frames, report_.memory.back().residentMb,
                  static_cast<long long>(report_.differingPixels),
                  s / std::max(done, 1) * (report_.frames - done));
    progress << line << (done == report_.frames ? "\n" : "") << std::flush;
}

void SoakMeter::verified(int64_t differingPixels) {
    ++report_.verifiedFrames;
    report_.differingPixels += differingPixels;
}

SoakReport runBenchSoak(const Scene& scene, const std::vector<Camera>& views,
                        const SoakOptions& options, std::ostream& progress) {
    if (views.empty()) throw std::invalid_argument("soak: no views");
    std::unique_ptr<CoverageMap> coverage;
    if (options.coverage) {
        progress << "soak: segmenting the lumen for coverage..." << std::flush;
        const Lumen lumen = segmentLumen(scene.volume);
        coverage =
            std::make_unique<CoverageMap>(std::make_shared<const WallSurface>(lumen.distance));
        progress << " " << coverage->surface().size() << " wall elements\n";
    }
    SoakMeter meter(options.frames);
    SoakReport& r = meter.report();
    r.what = "bench";
    r.machine = machineDescription();
    r.threads = threadsInUse();
    r.width = scene.width;
    r.height = scene.height;
    r.verifyEvery = options.verifyEvery;
    Image img, plain;
    DepthImage depth;
    RenderSettings plainSettings = scene.settings;
    plainSettings.leap = LeapMode::None;
    for (int f = 0; f < options.frames; ++f) {
        const Camera& camera = views[size_t(f) % views.size()];
        const auto t0 = std::chrono::steady_clock::now();
        render(scene.volume, scene.tf, camera, scene.width, scene.height, scene.settings, img,
               coverage ? &depth : nullptr);
        if (coverage) coverage->markFrame(camera, depth, 0);
        const double ms =
            std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t0)
                .count();
        const bool verify = options.verifyEvery > 0 && (f + 1) % options.verifyEvery == 0;
        if (verify) {
            render(scene.volume, scene.tf, camera, scene.width, scene.height, plainSettings, plain);
            meter.verified(compareImages(img, plain).differingPixels);
        }
        meter.frame(ms, !verify);
        meter.showProgress(progress);
    }
    if (coverage) r.coverageShare = coverage->coverage();
    return r;
}

void printSoak(const SoakReport& r, std::ostream& out) {
    char line[256];
    std::snprintf(line, sizeof line, "soak (%s): %d frames of %d x %d, %d threads, %s\n",
                  r.what.c_str(), r.frames, r.width, r.height, r.threads, r.machine.c_str());
    out << line;
    std::snprintf(line, sizeof line,
                  "  frame time, first %d frames: p50 %.1f ms, p99 %.1f ms; last %d: p50 %.1f "
                  "ms (%+.1f%%), p99 %.1f ms (%+.1f%%)  [bound 10%%: %s]\n",
                  r.window, r.firstMs(0.5), r.firstMs(0.99), r.window, r.lastMs(0.5),
                  100.0 * (r.lastMs(0.5) / r.firstMs(0.5) - 1.0), r.lastMs(0.99),
                  100.0 * (r.lastMs(0.99) / r.firstMs(0.99) - 1.0),
                  r.timeSteady() ? "within" : "OUTSIDE");
    out << line;
    if (r.frames >= 3 * r.window) {  // what the first window's warm-up leaves out
        std::snprintf(line, sizeof line,
                      "  after warm-up, frames %d to %d: p50 %.1f ms, p99 %.1f ms; the last "
                      "against them: p50 %+.1f%%, p99 %+.1f%%\n",
                      r.window + 1, 2 * r.window, r.secondMs(0.5), r.secondMs(0.99),
                      100.0 * (r.lastMs(0.5) / r.secondMs(0.5) - 1.0),
                      100.0 * (r.lastMs(0.99) / r.secondMs(0.99) - 1.0));
        out << line;
    }
    std::snprintf(line, sizeof line,
                  "  resident memory: %.1f MB after the first %d frames, %.1f MB at the end "
                  "(%+.2f%%), peak %.1f MB  [bound 1%%: %s]\n",
                  r.warmMb(), r.window, r.endMb(), 100.0 * r.memoryGrowth(), r.peakMb(),
                  r.memoryFlat() ? "within" : "OUTSIDE");
    out << line;
    std::snprintf(line, sizeof line,
                  "  verification: %lld frames (every %d), %lld pixels differ from plain ray "
                  "casting\n",
                  static_cast<long long>(r.verifiedFrames), r.verifyEvery,
                  static_cast<long long>(r.differingPixels));
    out << line;
    if (r.coverageShare >= 0.0) {
        std::snprintf(line, sizeof line, "  coverage: %.1f%% of the wall seen\n",
                      100.0 * r.coverageShare);
        out << line;
    }
}

std::string soakJson(const SoakReport& r) {
    nlohmann::json j;
    auto number = [](double v) { return std::isfinite(v) ? nlohmann::json(v) : nlohmann::json(); };
    j["what"] = r.what;
    j["machine"] = r.machine;
    j["threads"] = r.threads;
    j["width"] = r.width;
    j["height"] = r.height;
    j["frames"] = r.frames;
    j["window"] = r.window;
    j["first"] = {{"p50_ms", number(r.firstMs(0.5))}, {"p99_ms", number(r.firstMs(0.99))}};
    j["second"] = {{"p50_ms", number(r.secondMs(0.5))}, {"p99_ms", number(r.secondMs(0.99))}};
    j["last"] = {{"p50_ms", number(r.lastMs(0.5))}, {"p99_ms", number(r.lastMs(0.99))}};
    j["time_steady"] = r.timeSteady();
    j["resident_mb"] = {{"warm", number(r.warmMb())},
                        {"end", number(r.endMb())},
                        {"peak", number(r.peakMb())},
                        {"growth", number(r.memoryGrowth())}};
    j["memory_flat"] = r.memoryFlat();
    nlohmann::json samples = nlohmann::json::array();
    for (const SoakSample& s : r.memory) samples.push_back({s.frame, number(s.residentMb)});
    j["resident_samples"] = samples;  // [frames done, MB]
    nlohmann::json ms = nlohmann::json::array();
    for (double v : r.frameMs) ms.push_back(number(v));  // null: a verification frame
    j["frame_ms"] = ms;
    j["verification"] = {{"every", r.verifyEvery},
                         {"frames", r.verifiedFrames},
                         {"differing_pixels", r.differingPixels}};
    if (r.coverageShare >= 0.0) j["coverage_share"] = r.coverageShare;
    return j.dump(1) + "\n";
}

void writeSoakPlot(const SoakReport& r, StagedFile& out) {
    const double p50 = r.firstMs(0.5), p99 = r.firstMs(0.99), warm = r.warmMb();
    PlotSeries median{"p50 of 100 frames", {0.15f, 0.40f, 0.80f}, false, {}};
    PlotSeries tail{"p99 of 100 frames", {0.80f, 0.25f, 0.15f}, false, {}};
    PlotSeries memory{"resident memory", {0.20f, 0.60f, 0.25f}, false, {}};
    for (size_t b = 0; b < r.frameMs.size(); b += 100) {
        const std::vector<double> v = timed(r.frameMs, b, b + 100);
        const double x = double(std::min(b + 100, r.frameMs.size()));
        median.points.push_back({x, percentile(v, 0.5) / p50});
        tail.points.push_back({x, percentile(v, 0.99) / p99});
    }
    for (const SoakSample& s : r.memory) {  // from the end of the warm-up on
        if (s.frame >= r.window) memory.points.push_back({double(s.frame), s.residentMb / warm});
    }
    auto bound = [&](const char* label, double y, glm::vec3 colour) {
        PlotSeries s{label, colour, true, {{0.0, y}, {double(r.frames), y}}};
        return s;
    };
    const std::vector<PlotSeries> series{median, tail, memory,
                                         bound("time bound +10%", 1.10, {0.5f, 0.5f, 0.5f}),
                                         bound("memory bound +1%", 1.01, {0.20f, 0.60f, 0.25f})};
    PlotAxes axes;
    axes.xLog = axes.yLog = false;
    const std::string title = "leapscope soak (" + r.what + "): " + std::to_string(r.frames) +
                              " frames, " + std::to_string(r.width) + " x " +
                              std::to_string(r.height) + ", " + std::to_string(r.threads) +
                              " threads";
    writePlot(
        out,
        {title, "frame",
         "relative to the first " + std::to_string(r.window) + " frames (memory: to their end)"},
        series, axes);
}

}  // namespace leapscope
