#include "app/coverage_command.h"

#include "app/command_options.h"
#include "app/scene.h"
#include "navigation/centerline.h"
#include "navigation/lumen.h"
#include "renderer/image.h"
#include "renderer/util/atomic_file.h"

#include <glm/geometric.hpp>
#include <nlohmann/json.hpp>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <ostream>

namespace leapscope {

namespace {

using Clock = std::chrono::steady_clock;
double msSince(Clock::time_point t0) {
    return std::chrono::duration<double, std::milli>(Clock::now() - t0).count();
}

uint8_t passesUpTo(size_t n) { return uint8_t((1u << n) - 1u); }  // passes 0 .. n-1

// The polyps' seen shares for `passes`: the wall within a work voxel of the polyp's sphere.
void addPolypShares(CoverageReport& r, const CoverageMap& map, uint8_t passes) {
    const glm::dvec3 sp = map.surface().grid().spacing;
    const double margin = std::max({sp.x, sp.y, sp.z});
    for (CoverageReport::Polyp& p : r.polyps) {
        p.seenShare.push_back(map.seenShareWithin(p.centerMm, p.radiusMm + margin, passes));
    }
}

// One pass: the path's poses, `rate` per second (the last at its end), rendered and marked.
int playPass(const Volume& volume, const Scene& scene, const RecordedPath& path, int pass,
             const CoverageRunOptions& o, CoverageMap& map, CoverageReport& r, std::ostream& err) {
    RenderSettings rs = scene.settings;
    rs.shading = false;  // the first-hit depth does not depend on shading
    const double t0 = path.poses.front().t, d = path.durationSeconds();
    const int frames = std::max(2, int(std::ceil(d * o.posesPerSecond)) + 1);
    Progress progress(err, "pass " + std::to_string(pass + 1) + ": " + o.pathNames[size_t(pass)]);
    const ProgressCallback report = progress.callback();
    Image image;
    DepthImage depth;
    for (int i = 0; i < frames; ++i) {
        const Camera c = cameraFromPose(samplePath(path, t0 + d * i / (frames - 1)));
        const Clock::time_point a = Clock::now();
        render(volume, scene.tf, c, o.width, o.height, rs, image, &depth);
        const Clock::time_point b = Clock::now();
        map.markFrame(c, depth, pass);
        r.renderMsPerFrame += std::chrono::duration<double, std::milli>(b - a).count();
        r.markMsPerFrame += msSince(b);
        report(double(i + 1) / frames);
    }
    return frames;
}

// --review: each missed region is looked at from the centreline, as a reader flying to it
// would, and what the view shows is marked as the review pass. A region larger than one view
// gets up to kReviewLooks looks, each at the part still unseen, until 90% of it is seen.
constexpr int kReviewLooks = 4;
void review(const Volume& volume, const Scene& scene, const std::vector<glm::dvec3>& line,
            const Lumen& lumen, const CoverageRunOptions& o, CoverageMap& map, CoverageReport& r,
            std::ostream& err) {
    RenderSettings rs = scene.settings;
    rs.shading = false;
    Progress progress(err, "reviewing " + std::to_string(r.missed.size()) + " missed regions");
    const ProgressCallback report = progress.callback();
    Image image;
    DepthImage depth;
    for (size_t i = 0; i < r.missed.size(); ++i) {
        bool visited = false;
        for (int look = 0; look < kReviewLooks && map.seenShare(r.missed[i]) < 0.9; ++look) {
            const MissedRegion rest = map.unseenPart(r.missed[i]);
            const std::optional<Camera> view =
                viewpointFor(rest, line, lumen.distance, o.coverage.viewDistanceMm, o.reviewFovDeg);
            if (!view) break;
            render(volume, scene.tf, *view, o.width, o.height, rs, image, &depth);
            if (map.markFrame(*view, depth, kReviewPass) == 0) break;  // nothing more to see
            visited = true;
        }
        r.regionsVisited += visited;
        report(double(i + 1) / r.missed.size());
    }
}

// CoverageReport::map.
Image unseenMap(const CoverageMap& map, const std::vector<MissedRegion>& missed, uint8_t passes) {
    const WallSurface& s = map.surface();
    glm::dvec3 lo(1e300), hi(-1e300);
    for (size_t e = 0; e < s.size(); ++e) {
        lo = glm::min(lo, s.centerMm(e));
        hi = glm::max(hi, s.centerMm(e));
    }
    Image img;
    if (s.size() == 0) return img;
    // Pixels of 1.5 work voxels, so every pixel over the wall holds elements, drawn 3 x 3.
    const glm::dvec3 sp = s.grid().spacing;
    const double px = 1.5 * std::max({sp.x, sp.y, sp.z});
    const int w = int((hi.x - lo.x) / px) + 1, h = int((hi.z - lo.z) / px) + 1;
    std::vector<double> all(size_t(w) * h, 0.0), unseen(size_t(w) * h, 0.0);
    const auto pixel = [&](const glm::dvec3& p) {
        return size_t((hi.z - p.z) / px) * w + size_t((p.x - lo.x) / px);
    };
    for (size_t e = 0; e < s.size(); ++e) {
        const size_t i = pixel(s.centerMm(e));
        all[i] += s.areaMm2(e);
        if (!map.seen(e, passes)) unseen[i] += s.areaMm2(e);
    }
    constexpr int kZoom = 3;
    img.resize(kZoom * w, kZoom * h);
    for (int y = 0; y < kZoom * h; ++y) {
        for (int x = 0; x < kZoom * w; ++x) {
            const size_t i = size_t(y / kZoom) * w + size_t(x / kZoom);
            if (all[i] <= 0.0) continue;
            const float u = float(unseen[i] / all[i]);
            img.at(x, y) =
                glm::vec4(0.55f + 0.45f * u, 0.55f * (1.0f - u), 0.55f * (1.0f - u), 1.0f);
        }
    }
    for (const MissedRegion& m : missed) {  // a ring of 5 mm radius
        for (int a = 0; a < 128; ++a) {
            const double phi = 2.0 * M_PI * a / 128;
            const int x = int(kZoom * ((m.centerMm.x - lo.x) / px + 5.0 / px * std::cos(phi)));
            const int y = int(kZoom * ((hi.z - m.centerMm.z) / px + 5.0 / px * std::sin(phi)));
            if (x >= 0 && y >= 0 && x < kZoom * w && y < kZoom * h) img.at(x, y) = glm::vec4(1.0f);
        }
    }
    return img;
}

}  // namespace

CoverageReport runCoverage(const Scene& scene, const CoverageRunOptions& o, std::ostream& err) {
    if (o.paths.empty() || o.paths.size() > 7 || o.paths.size() != o.pathNames.size()) {
        throw std::invalid_argument("coverage: 1 to 7 paths, each named");
    }
    CoverageReport r;
    err << "segmenting the lumen..." << std::flush;
    const Lumen lumen = segmentLumen(scene.volume);
    err << " " << lumen.voxelCount << " voxels\n";
    Clock::time_point t0 = Clock::now();
    auto surface = std::make_shared<const WallSurface>(lumen.distance);
    r.surfaceMs = msSince(t0);
    r.totalAreaMm2 = surface->totalAreaMm2();
    r.elements = surface->size();
    err << "wall: " << surface->size() << " surface elements, " << r.totalAreaMm2 / 100.0
        << " cm^2 (" << r.surfaceMs << " ms)\n";
    CoverageMap map(surface, o.coverage);
    if (scene.truth) {
        for (const ColonTruth::Polyp& p : scene.truth->polyps)
            r.polyps.push_back({p.centerMm, p.radiusMm, {}});
    }
    int frames = 0;
    for (size_t p = 0; p < o.paths.size(); ++p) {
        const int n = playPass(scene.volume, scene, o.paths[p], int(p), o, map, r, err);
        frames += n;
        r.passes.push_back({o.pathNames[p], n, map.coverage(passesUpTo(p + 1))});
        addPolypShares(r, map, passesUpTo(p + 1));
    }
    r.renderMsPerFrame /= frames;
    r.markMsPerFrame /= frames;
    t0 = Clock::now();
    r.missed = map.missedRegions(o.minRegionMm2, passesUpTo(o.paths.size()));
    r.regionsMs = msSince(t0);
    if (o.map) r.map = unseenMap(map, r.missed, passesUpTo(o.paths.size()));
    if (o.review) {
        const std::vector<glm::dvec3> line =
            scene.truth ? scene.truth->centerlineMm : extractCenterline(lumen);
        review(scene.volume, scene, line, lumen, o, map, r, err);
        r.reviewed = true;
        r.coverageAfterReview = map.coverage();
        addPolypShares(r, map, 0xff);
    }
    return r;
}

namespace {

void printReport(const CoverageReport& r, std::ostream& out) {
    char line[256];
    std::snprintf(line, sizeof line, "wall %.1f cm^2 in %zu surface elements\n",
                  r.totalAreaMm2 / 100.0, r.elements);
    out << line;
    for (size_t i = 0; i < r.passes.size(); ++i) {
        std::snprintf(line, sizeof line, "after pass %zu (%s, %d frames): %.1f%% seen\n", i + 1,
                      r.passes[i].path.c_str(), r.passes[i].frames, 100.0 * r.passes[i].coverage);
        out << line;
    }
    if (r.reviewed) {
        std::snprintf(line, sizeof line, "after review (%d of %zu regions visited): %.1f%% seen\n",
                      r.regionsVisited, r.missed.size(), 100.0 * r.coverageAfterReview);
        out << line;
    }
    out << r.missed.size() << " missed regions" << (r.missed.empty() ? "" : ", largest first:")
        << "\n";
    for (size_t i = 0; i < r.missed.size() && i < 20; ++i) {
        const MissedRegion& m = r.missed[i];
        std::snprintf(line, sizeof line, "  %3zu  %8.0f mm^2 at (%.1f, %.1f, %.1f) mm\n", i + 1,
                      m.areaMm2, m.centerMm.x, m.centerMm.y, m.centerMm.z);
        out << line;
    }
    if (r.missed.size() > 20) out << "  ... (" << r.missed.size() - 20 << " more in --json)\n";
    for (size_t i = 0; i < r.polyps.size(); ++i) {
        const CoverageReport::Polyp& p = r.polyps[i];
        out << "polyp " << i + 1 << " (" << p.radiusMm << " mm):";
        for (double s : p.seenShare) {
            if (std::isnan(s)) {
                out << " (no wall within reach of it)";
                break;
            }
            std::snprintf(line, sizeof line, " %.0f%%%s", 100.0 * s, s >= 0.5 ? " seen" : "");
            out << line;
        }
        out << "\n";
    }
    std::snprintf(line, sizeof line,
                  "times: surface %.0f ms, per frame render %.1f ms and marking %.2f ms, missed "
                  "regions %.0f ms\n",
                  r.surfaceMs, r.renderMsPerFrame, r.markMsPerFrame, r.regionsMs);
    out << line;
}

nlohmann::json reportJson(const CoverageReport& r) {
    using nlohmann::json;
    const auto vec = [](const glm::dvec3& v) { return json::array({v.x, v.y, v.z}); };
    json j;
    j["total_area_mm2"] = r.totalAreaMm2;
    j["passes"] = json::array();
    for (const CoverageReport::Pass& p : r.passes) {
        j["passes"].push_back({{"path", p.path}, {"frames", p.frames}, {"coverage", p.coverage}});
    }
    if (r.reviewed) {
        j["after_review"] = {{"coverage", r.coverageAfterReview},
                             {"regions_visited", r.regionsVisited}};
    }
    j["missed_regions"] = json::array();
    for (const MissedRegion& m : r.missed) {
        j["missed_regions"].push_back({{"area_mm2", m.areaMm2}, {"center_mm", vec(m.centerMm)}});
    }
    j["polyps"] = json::array();
    for (const CoverageReport::Polyp& p : r.polyps) {
        // After the last pass or the review; and after each, in order (NaN: no wall near it).
        std::vector<double> shares;
        for (double s : p.seenShare) shares.push_back(std::isnan(s) ? 0.0 : s);
        const double last = shares.empty() ? 0.0 : shares.back();
        j["polyps"].push_back({{"center_mm", vec(p.centerMm)},
                               {"radius_mm", p.radiusMm},
                               {"seen_share", last},
                               {"seen", last >= 0.5},
                               {"seen_shares", shares}});
    }
    j["times_ms"] = {{"surface", r.surfaceMs},
                     {"render_per_frame", r.renderMsPerFrame},
                     {"marking_per_frame", r.markMsPerFrame},
                     {"missed_regions", r.regionsMs}};
    return j;
}

struct CoverageCommand : Command {
    SceneOptions scene;
    std::vector<std::string> pathFiles;
    bool reverse = false, reviewRegions = false;
    double rate = 10.0, viewDistance = 50.0, minRegion = 100.0, fov = 0.0;
    std::string jsonPath, mapPath;

    CLI::App* add(CLI::App& root) override {
        CLI::App* app = root.add_subcommand(
            "coverage",
            "How much of the colon wall flights show: coverage after each path, the missed "
            "regions, polyps seen (headless)");
        scene.add(app);
        app->add_option("--path", pathFiles,
                        "A recorded path to play (repeat for more passes, up to 7); default: the "
                        "built-in colon's shipped path, else the scene's centreline")
            ->check(CLI::ExistingFile);
        app->add_flag("--reverse", reverse, "Also fly each path back (its retrograde flight)");
        app->add_flag("--review", reviewRegions,
                      "Then visit each missed region from the centreline and count what it shows");
        app->add_option("--rate", rate, "Frames per second of path time (default 10)")
            ->check(numberIn(0.1, 1000.0));
        app->add_option("--fov", fov,
                        "Field of view in degrees for every pose, overriding the paths' (and of "
                        "the review's looks)")
            ->check(numberIn(1.0, 179.0));
        app->add_option("--view-distance", viewDistance,
                        "Wall farther than this (mm) does not count as seen (default 50)")
            ->check(numberIn(1.0, 10000.0));
        app->add_option("--min-region", minRegion,
                        "Smallest missed region to list, mm^2 (default 100)")
            ->check(numberIn(0.0, 1e9));
        app->add_option("--json", jsonPath, "Write the report as JSON");
        app->add_option("--map", mapPath,
                        "Write a picture of the unseen wall (a coronal projection, red where it "
                        "was not seen)");
        return app;
    }

    int threads() const override { return scene.threads; }

    int run(std::ostream& out, std::ostream& err) override {
        checkOutput(jsonPath, false);
        checkOutput(mapPath, true);
        if (pathFiles.size() * (reverse ? 2 : 1) > 7) {
            throw CLI::ValidationError("--path", "at most 7 passes (with --reverse: 3 paths)");
        }
        Scene s = scene.load(err);
        if (scene.size.empty()) s.width = s.height = 256;
        CoverageRunOptions o = options(s, err);
        const CoverageReport r = runCoverage(s, o, err);
        printReport(r, out);
        OutputSet outputs;  // the report and the map, all or nothing
        if (!jsonPath.empty()) outputs.stage(jsonPath).write(reportJson(r).dump(2) + "\n");
        if (!mapPath.empty()) writeImage(r.map, stageImage(outputs, mapPath));
        outputs.publish();
        for (const std::string& p : {jsonPath, mapPath}) {
            if (!p.empty()) out << "wrote " << p << "\n";
        }
        return kExitOk;
    }

    CoverageRunOptions options(const Scene& s, std::ostream& err) const {
        CoverageRunOptions o;
        for (const std::string& f : pathFiles) {
            o.paths.push_back(readRecordedPath(f));
            o.pathNames.push_back(f);
        }
        if (o.paths.empty()) {
            o.paths.push_back(defaultScenePath(scene, s, err));
            o.pathNames.push_back(scene.scene.empty() ? "the shipped path" : "the centreline");
        }
        if (fov > 0.0) {
            for (RecordedPath& p : o.paths) {
                for (PathPose& pose : p.poses) pose.fovDeg = fov;
            }
        }
        if (reverse) {
            for (size_t i = 0, n = o.paths.size(); i < n; ++i) {
                o.paths.push_back(reversedPath(o.paths[i]));
                o.pathNames.push_back(o.pathNames[i] + ", reversed");
            }
        }
        o.posesPerSecond = rate;
        o.width = s.width;
        o.height = s.height;
        o.coverage.viewDistanceMm = viewDistance;
        o.minRegionMm2 = minRegion;
        o.review = reviewRegions;
        o.reviewFovDeg = fov > 0.0 ? fov : o.paths.front().poses.front().fovDeg;
        o.map = !mapPath.empty();
        return o;
    }
};

}  // namespace

std::unique_ptr<Command> makeCoverageCommand() { return std::make_unique<CoverageCommand>(); }

}  // namespace leapscope
