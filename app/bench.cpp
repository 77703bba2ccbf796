#include "app/bench.h"

#include "app/command_options.h"
#include "app/plot.h"
#include "app/soak.h"
#include "app/statistics.h"
#include "navigation/coverage.h"
#include "navigation/default_path.h"
#include "navigation/lumen.h"
#include "renderer/gradient_volume.h"
#include "renderer/verify.h"

#include <nlohmann/json.hpp>
#include <tbb/task_arena.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <fstream>
#include <limits>
#include <memory>
#include <ostream>
#include <sstream>
#include <thread>

namespace leapscope {

double BenchModeResult::mean() const { return leapscope::mean(frameMs); }
double BenchModeResult::median() const { return percentile(frameMs, 0.5); }
double BenchModeResult::p95() const { return percentile(frameMs, 0.95); }

const BenchModeResult* BenchResult::find(LeapMode m, GradientFilter g, SampleFilter s,
                                         int n) const {
    for (const BenchModeResult& r : modes) {
        if (r.mode == m && r.gradient == g && r.sampling == s && r.threads == n) return &r;
    }
    return nullptr;
}

double BenchResult::serialShare(LeapMode m) const {
    const BenchModeResult *few = find(m, gradient, sampling, versusThreads), *all = find(m);
    if (!versusThreads || !few || !all) return std::numeric_limits<double>::quiet_NaN();
    // t(a) / t(b) = (e + (1 - e) / a) / (e + (1 - e) / b), solved for e.
    const double a = versusThreads, b = threads, ratio = few->mean() / all->mean();
    const double e = (ratio / b - 1.0 / a) / (1.0 - 1.0 / a - ratio + ratio / b);
    // Outside 0..1 the times scaled better than linearly or not at all: noise, not a share.
    return e >= 0.0 && e <= 1.0 ? e : std::numeric_limits<double>::quiet_NaN();
}

double BenchResult::projectedMs(LeapMode m, int n) const {
    const double e = serialShare(m);
    const BenchModeResult* all = find(m);
    if (!std::isfinite(e) || !all) return std::numeric_limits<double>::quiet_NaN();
    return all->mean() * (e + (1.0 - e) / n) / (e + (1.0 - e) / threads);
}

double BenchResult::oracleSavingShare() const {
    const BenchModeResult *n = find(LeapMode::None), *b = find(LeapMode::Buffer),
                          *o = find(LeapMode::Oracle);
    if (!n || !b || !o) return std::numeric_limits<double>::quiet_NaN();
    return (n->mean() - b->mean()) / (n->mean() - o->mean());
}

std::vector<Camera> benchCameras(const Scene& scene, int frames) {
    std::vector<Camera> cams;
    for (int i = 0; i < frames; ++i) {
        if (scene.truth && scene.truth->centerlineMm.size() >= 2) {
            // Spread over the colon, away from its closed ends.
            const double f = 0.05 + 0.9 * (i + 0.5) / frames;
            cams.push_back(
                cameraOnCenterline(scene.truth->centerlineMm, f, 20.0, scene.camera.fovYDeg));
        } else {
            cams.push_back(scene.camera);
        }
    }
    return cams;
}

std::vector<Camera> benchCameras(const RecordedPath& path, int frames) {
    if (path.poses.empty()) throw std::invalid_argument("the path has no poses");
    std::vector<Camera> cams;
    const double t0 = path.poses.front().t, d = path.durationSeconds();
    for (int i = 0; i < frames; ++i) {
        cams.push_back(cameraFromPose(samplePath(path, t0 + d * (i + 0.5) / frames)));
    }
    return cams;
}

namespace {

void benchCoverage(const Scene& scene, const std::vector<Camera>& cameras, BenchResult& r,
                   std::ostream& progress) {
    progress << "bench: segmenting the lumen for coverage..." << std::flush;
    const Lumen lumen = segmentLumen(scene.volume);
    CoverageMap map(std::make_shared<const WallSurface>(lumen.distance));
    r.wallElements = map.surface().size();
    progress << " " << r.wallElements << " wall elements\n";
    Image img;
    DepthImage depth;
    for (const Camera& c : cameras) {
        render(scene.volume, scene.tf, c, scene.width, scene.height, scene.settings, img, &depth);
        const auto t0 = std::chrono::steady_clock::now();
        map.markFrame(c, depth, 0);
        r.coverageMs.push_back(
            std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t0)
                .count());
    }
}

}  // namespace

BenchResult runBench(const Scene& scene, const std::vector<Camera>& cameras,
                     const BenchOptions& options, std::ostream& progress) {
    BenchResult r;
    r.machine = machineDescription();
    r.threads = threadsInUse();
    r.frames = static_cast<int>(cameras.size());
    r.width = scene.width;
    r.height = scene.height;
    r.path = scene.truth
                 ? "cameras spread along the synthetic colon's centreline, looking 20 mm ahead"
                 : "the scene's camera, repeated";
    // Plain ray casting always runs, with every pair of filters timed: every other mode is
    // checked against it, frame by frame.
    r.gradient = scene.settings.gradient;
    r.sampling = scene.settings.sampling;
    std::vector<std::pair<GradientFilter, SampleFilter>> filters{{r.gradient, r.sampling}};
    if (options.versusGradient && *options.versusGradient != r.gradient) {
        filters.emplace_back(*options.versusGradient, r.sampling);
        r.versus = true;
    }
    if (options.versusSampling && *options.versusSampling != r.sampling) {
        filters.emplace_back(r.gradient, *options.versusSampling);
        r.versusSampling = true;
    }
    std::vector<int> threadCounts{r.threads};
    if (options.versusThreads > 0 && options.versusThreads < r.threads) {
        threadCounts.push_back(options.versusThreads);
        r.versusThreads = options.versusThreads;
    }
    for (const auto& [g, sf] : filters) {
        for (int n : threadCounts) {
            // Threads: the scene's filters only.
            if (n != r.threads && (g != r.gradient || sf != r.sampling)) continue;
            BenchModeResult none;
            none.gradient = g;
            none.sampling = sf;
            none.threads = n;
            r.modes.push_back(none);
            for (LeapMode m : options.modes) {
                if (m == LeapMode::None) continue;
                BenchModeResult mode = none;
                mode.mode = m;
                r.modes.push_back(mode);
            }
        }
    }
    // The frames with fewer threads run in an arena of that many slots (the calling thread's
    // included), so TBB's parallel loops inside render() use no more.
    std::optional<tbb::task_arena> fewer;
    if (r.versusThreads) {
        fewer.emplace(r.versusThreads);
        fewer->initialize();  // its set-up is not a frame's
    }
    // Built before the timed frames when a filter timed needs it (and the scene has none).
    const std::shared_ptr<const GradientVolume> gradientVolume = gradientVolumeFor(
        scene,
        scene.settings.shading &&
            std::any_of(filters.begin(), filters.end(),
                        [](const auto& f) { return f.first == GradientFilter::Precomputed; }),
        progress);
    Image plain, img;
    const int repeat = std::max(1, options.repeat);
    r.repeat = repeat;
    const size_t n = r.modes.size();
    for (size_t f = 0; f < cameras.size(); ++f) {
        std::vector<std::vector<double>> total(n), leap(n), setUp(n);
        for (int rep = 0; rep < repeat; ++rep) {
            for (size_t m = 0; m < n; ++m) {  // each plain frame comes before the leaped ones
                BenchModeResult& out = r.modes[m];
                RenderSettings s = scene.settings;
                s.leap = out.mode;
                s.gradient = out.gradient;
                s.sampling = out.sampling;
                s.gradientVolume = gradientVolume;
                Image& target = out.mode == LeapMode::None ? plain : img;
                RenderStats st;
                const auto t0 = std::chrono::steady_clock::now();
                auto frame = [&] {
                    st = render(scene.volume, scene.tf, cameras[f], scene.width, scene.height, s,
                                target);
                };
                if (out.threads == r.threads) {
                    frame();
                } else {
                    fewer->execute(frame);
                }
                const double callMs =
                    std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t0)
                        .count();
                total[m].push_back(st.totalMs);
                leap[m].push_back(st.detectMs + st.fillMs);
                setUp[m].push_back(std::max(0.0, callMs - st.totalMs - st.oraclePrepassMs));
                if (rep == 0) {  // the counts are the same in every repeat
                    out.samplesPerRay += st.samplesPerRay() / cameras.size();
                    out.raysLimited += st.raysLimited;
                    r.leapBytes = std::max(r.leapBytes, st.leapBytes);
                }
                if (out.mode != LeapMode::None)
                    out.diffPixelsTotal += compareImages(img, plain).differingPixels;
            }
        }
        for (size_t m = 0; m < n; ++m) {
            r.modes[m].frameMs.push_back(percentile(total[m], 0.5));
            r.modes[m].leapMs.push_back(percentile(leap[m], 0.5));
            r.modes[m].setUpMs.push_back(percentile(setUp[m], 0.5));
        }
        progress << "\rbench: frame " << (f + 1) << " of " << cameras.size() << std::flush;
    }
    progress << "\n";
    if (options.coverage) benchCoverage(scene, cameras, r, progress);
    r.peakResidentMb = peakResidentMb();
    return r;
}

namespace {
// "buffer", "buffer/bspline" when the run compares gradient filters, "buffer/bspline sampling"
// when it compares sample filters, "buffer/1 thread" for the frames of
// BenchOptions::versusThreads.
std::string modeLabel(const BenchResult& r, const BenchModeResult& m) {
    std::string label = leapModeName(m.mode);
    if (r.versus) label += std::string("/") + gradientFilterName(m.gradient);
    if (r.versusSampling) label += std::string("/") + sampleFilterName(m.sampling) + " sampling";
    if (m.threads != r.threads) {
        label += "/" + std::to_string(m.threads) + (m.threads == 1 ? " thread" : " threads");
    }
    return label;
}

const BenchModeResult& noneOf(const BenchResult& r, const BenchModeResult& m) {
    return *r.find(LeapMode::None, m.gradient, m.sampling, m.threads);
}
}  // namespace

void printBench(const BenchResult& r, std::ostream& out) {
    out << r.frames << " frames at " << r.width << "x" << r.height << ", " << r.threads
        << " threads, " << r.machine << "\n"
        << "views: " << r.path << "\n";
    if (r.repeat > 1) {
        out << "each view rendered " << r.repeat
            << " times per mode, interleaved; median time kept\n";
    }
    out << "\n";
    char line[256];
    int labelWidth = 7;
    for (const BenchModeResult& m : r.modes) {
        labelWidth = std::max(labelWidth, static_cast<int>(modeLabel(r, m).size()));
    }
    std::snprintf(line, sizeof line, "%-*s %9s %9s %9s %7s %8s %12s %10s\n", labelWidth, "mode",
                  "mean ms", "median", "p95", "fps", "speedup", "samples/ray", "diff px");
    out << line;
    for (const BenchModeResult& m : r.modes) {
        std::snprintf(line, sizeof line, "%-*s %9.1f %9.1f %9.1f %7.2f %7.2fx %12.1f %10lld\n",
                      labelWidth, modeLabel(r, m).c_str(), m.mean(), m.median(), m.p95(),
                      1000.0 / m.mean(), noneOf(r, m).mean() / m.mean(), m.samplesPerRay,
                      (long long)m.diffPixelsTotal);
        out << line;
    }
    if (r.versus || r.versusSampling) {
        out << "\n";
        for (const BenchModeResult& m : r.modes) {
            if (r.scenesFilters(m) || m.threads != r.threads) continue;
            std::snprintf(line, sizeof line, "%s: %.2fx the time of %s\n", modeLabel(r, m).c_str(),
                          m.mean() / r.find(m.mode)->mean(), modeLabel(r, *r.find(m.mode)).c_str());
            out << line;
        }
    }
    if (r.versusThreads) {
        out << "\nthreads (Karp-Flatt: the serial share e in t(n) = t(1) (e + (1 - e) / n)):\n";
        for (const BenchModeResult& m : r.modes) {
            if (!r.scenesFilters(m) || m.threads != r.threads) continue;
            const BenchModeResult* few = r.find(m.mode, m.gradient, m.sampling, r.versusThreads);
            auto threads = [](int n) {
                return std::to_string(n) + (n == 1 ? " thread" : " threads");
            };
            std::snprintf(line, sizeof line, "%-7s %.1f ms on %s, %.1f ms on %s: %.2fx; ",
                          leapModeName(m.mode), few->mean(), threads(r.versusThreads).c_str(),
                          m.mean(), threads(r.threads).c_str(), few->mean() / m.mean());
            out << line;
            const double e = r.serialShare(m.mode), t16 = r.projectedMs(m.mode, 16);
            if (std::isfinite(e)) {
                std::snprintf(line, sizeof line,
                              "serial share %.1f%%; projected on 16 threads %.1f ms (%.0f fps)\n",
                              100.0 * e, t16, 1000.0 / t16);
            } else {
                std::snprintf(line, sizeof line, "serial share not measurable (noise)\n");
            }
            out << line;
        }
    }
    if (const BenchModeResult* b = r.find(LeapMode::Buffer)) {
        const double leap = leapscope::mean(b->leapMs);
        out << "\nleap buffer: ";
        if (std::isfinite(r.oracleSavingShare())) {
            std::snprintf(line, sizeof line, "%.0f%% of the oracle's saving; ",
                          100.0 * r.oracleSavingShare());
            out << line;
        }
        std::snprintf(line, sizeof line,
                      "block and detector rays plus filling take %.0f%% of its frame; %lld leap "
                      "rays depth-limited\n",
                      100.0 * leap / b->mean(), (long long)b->raysLimited);
        out << line;
        std::snprintf(line, sizeof line,
                      "set-up outside the timed frame (checks, transfer-function table, frame and "
                      "leaping set-up, clearing the image; serial): %.2f ms per frame\n",
                      leapscope::mean(b->setUpMs));
        out << line;
        if (r.leapBytes > 0) {
            std::snprintf(line, sizeof line,
                          "leaping memory: %.2f bytes per pixel, %.2f MB a frame, kept from frame "
                          "to frame\n",
                          double(r.leapBytes) / (double(r.width) * r.height),
                          double(r.leapBytes) / (1024.0 * 1024.0));
            out << line;
        }
    }
    if (std::isfinite(r.peakResidentMb)) {
        std::snprintf(line, sizeof line, "peak resident memory of the process: %.0f MB\n",
                      r.peakResidentMb);
        out << line;
    }
    if (!r.coverageMs.empty()) {
        std::vector<double> ms = r.coverageMs;
        std::snprintf(line, sizeof line,
                      "coverage: marking what each view shows of the %zu wall elements takes %.2f "
                      "ms (median; max "
                      "%.2f ms)\n",
                      r.wallElements, percentile(ms, 0.5), *std::max_element(ms.begin(), ms.end()));
        out << line;
    }
    bool exact = true;
    for (const BenchModeResult& m : r.modes) exact = exact && m.diffPixelsTotal == 0;
    out << (exact ? "every frame of every mode is bit-identical to plain ray casting\n"
                  : "FAIL: some frames differ from plain ray casting\n");
}

std::string benchJson(const BenchResult& r) {
    nlohmann::json j;
    j["machine"] = r.machine;
    j["threads"] = r.threads;
    j["frames"] = r.frames;
    j["repeat"] = r.repeat;
    j["width"] = r.width;
    j["height"] = r.height;
    j["path"] = r.path;
    j["gradient"] = gradientFilterName(r.gradient);
    j["sampling"] = sampleFilterName(r.sampling);
    if (r.leapBytes > 0) j["leap_bytes"] = r.leapBytes;
    if (std::isfinite(r.peakResidentMb)) j["peak_resident_mb"] = r.peakResidentMb;
    for (const BenchModeResult& m : r.modes) {
        const BenchModeResult* none = &noneOf(r, m);
        nlohmann::json e;
        e["mean_ms"] = m.mean();
        e["median_ms"] = m.median();
        e["p95_ms"] = m.p95();
        e["fps"] = 1000.0 / m.mean();
        e["speedup_vs_none"] = none->mean() / m.mean();
        e["samples_per_ray"] = m.samplesPerRay;
        e["diff_pixels_total"] = m.diffPixelsTotal;
        e["frame_ms"] = m.frameMs;  // per view, in path order (median over the repeats)
        e["set_up_ms"] = m.setUpMs;
        if (m.threads != r.threads) {
            e["time_vs_all_threads"] = m.mean() / r.find(m.mode)->mean();
            const double serial = r.serialShare(m.mode);
            if (std::isfinite(serial)) {
                e["serial_share"] = serial;
                e["projected_ms_16_threads"] = r.projectedMs(m.mode, 16);
            }
            j["versus_threads"][std::to_string(m.threads)][leapModeName(m.mode)] = e;
            continue;
        }
        if (m.mode == LeapMode::Buffer && r.scenesFilters(m)) {
            const double share = r.oracleSavingShare();
            if (std::isfinite(share)) e["oracle_saving_share"] = share;
            e["leap_overhead_share"] = leapscope::mean(m.leapMs) / m.mean();
            e["leap_ms"] = m.leapMs;
        }
        if (r.scenesFilters(m)) {
            j["modes"][leapModeName(m.mode)] = e;
        } else if (m.gradient != r.gradient) {
            e["time_vs_scene_gradient"] = m.mean() / r.find(m.mode)->mean();
            j["versus_gradient"][gradientFilterName(m.gradient)][leapModeName(m.mode)] = e;
        } else {
            e["time_vs_scene_sampling"] = m.mean() / r.find(m.mode)->mean();
            j["versus_sampling"][sampleFilterName(m.sampling)][leapModeName(m.mode)] = e;
        }
    }
    if (!r.coverageMs.empty()) {
        j["coverage"] = {{"wall_elements", r.wallElements}, {"marking_ms", r.coverageMs}};
    }
    return j.dump(2) + "\n";
}

void writeBenchPlot(const BenchResult& r, StagedFile& file) {
    std::vector<PlotSeries> series;
    auto colour = [](LeapMode m) {
        return m == LeapMode::None     ? glm::vec3(0.80f, 0.25f, 0.15f)
               : m == LeapMode::Buffer ? glm::vec3(0.15f, 0.40f, 0.80f)
                                       : glm::vec3(0.20f, 0.60f, 0.25f);
    };
    char label[96];
    for (const BenchModeResult& m : r.modes) {
        PlotSeries s;
        std::snprintf(label, sizeof label, "%s (mean %.1f)", modeLabel(r, m).c_str(), m.mean());
        s.label = label;
        s.colour =
            colour(m.mode) * (m.gradient == r.gradient && m.threads == r.threads ? 1.0f : 0.55f);
        for (size_t f = 0; f < m.frameMs.size(); ++f) {
            s.points.push_back({double(f + 1), m.frameMs[f]});
        }
        series.push_back(s);
        if (m.mode == LeapMode::Buffer && m.gradient == r.gradient && m.threads == r.threads) {
            PlotSeries search;
            const double searchMs = leapscope::mean(m.leapMs);
            std::snprintf(label, sizeof label, "buffer's search (%.0f%%)",
                          100.0 * searchMs / m.mean());
            search.label = label;
            search.colour = colour(m.mode);
            search.dashed = true;
            for (size_t f = 0; f < m.leapMs.size(); ++f) {
                search.points.push_back({double(f + 1), m.leapMs[f]});
            }
            series.push_back(search);
        }
    }
    const std::string title = "leapscope bench: " + std::to_string(r.width) + " x " +
                              std::to_string(r.height) + ", " + std::to_string(r.threads) +
                              " threads, " + r.machine;
    PlotAxes axes;
    axes.xLog = axes.yLog = false;
    axes.yFromZero = true;
    const std::string yLabel = "ms per frame (median of " + std::to_string(r.repeat) + ")";
    writePlot(file, {title, "view along the path", yLabel}, series, axes);
}

std::string machineDescription() {
    std::string model = "unknown CPU";
    std::ifstream cpu("/proc/cpuinfo");
    for (std::string line; std::getline(cpu, line);) {
        if (line.rfind("model name", 0) == 0) {
            const size_t c = line.find(':');
            if (c != std::string::npos) model = line.substr(c + 2);
            break;
        }
    }
    std::ostringstream m;
    m << model << ", " << std::thread::hardware_concurrency() << " hardware threads";
    return m.str();
}

}  // namespace leapscope
