#include "navigation/centerline.h"

#include "renderer/util/atomic_file.h"
#include "renderer/util/file_error.h"
#include "renderer/util/json_reader.h"

#include <glm/geometric.hpp>

#include <algorithm>
#include <cmath>
#include <limits>
#include <queue>
#include <stdexcept>
#include <string>
#include <utility>

namespace leapscope {

namespace {

constexpr double kInf = std::numeric_limits<double>::infinity();

// The lumen voxels as graph nodes (in increasing voxel index, so runs are reproducible), with
// the 26-neighbourhood's index offsets and step lengths.
struct LumenGraph {
    std::vector<int64_t> voxel;  // work-grid index of each node
    std::vector<int32_t> node;   // node of each work voxel, -1 outside the lumen
    int64_t offset[26];
    double length[26];  // mm
};

LumenGraph buildGraph(const Lumen& lumen) {
    const DistanceField& field = lumen.distance;
    LumenGraph g;
    g.node.assign(field.distanceMm.size(), -1);
    for (size_t v = 0; v < field.distanceMm.size(); ++v) {
        if (field.distanceMm[v] <= 0.0f) continue;
        if (g.voxel.size() >= size_t(std::numeric_limits<int32_t>::max())) {
            throw std::invalid_argument("centreline: the lumen has too many voxels; downsample");
        }
        g.node[v] = int32_t(g.voxel.size());
        g.voxel.push_back(int64_t(v));
    }
    int n = 0;
    for (int dk = -1; dk <= 1; ++dk) {
        for (int dj = -1; dj <= 1; ++dj) {
            for (int di = -1; di <= 1; ++di) {
                if (di == 0 && dj == 0 && dk == 0) continue;
                g.offset[n] = field.index(di, dj, dk);
                g.length[n] = glm::length(glm::dvec3(di, dj, dk) * field.grid.spacing);
                ++n;
            }
        }
    }
    return g;
}

// Shortest paths from `source` (Dijkstra with a binary heap); edge cost is the step length,
// times the mean of the two nodes' costs when nodeCost is given. Stops once `target` (if >= 0)
// is settled. Lumen voxels are never on the grid's faces, so every neighbour index is valid.
void shortestPaths(const LumenGraph& g, const std::vector<double>* nodeCost, int32_t source,
                   int32_t target, std::vector<double>& dist, std::vector<int32_t>* parent) {
    dist.assign(g.voxel.size(), kInf);
    if (parent) parent->assign(g.voxel.size(), -1);
    using Entry = std::pair<double, int32_t>;
    std::priority_queue<Entry, std::vector<Entry>, std::greater<Entry>> heap;
    dist[size_t(source)] = 0.0;
    heap.push({0.0, source});
    while (!heap.empty()) {
        const auto [d, u] = heap.top();
        heap.pop();
        if (d > dist[size_t(u)]) continue;
        if (u == target) break;
        const int64_t vu = g.voxel[size_t(u)];
        const double cu = nodeCost ? (*nodeCost)[size_t(u)] : 1.0;
        for (int n = 0; n < 26; ++n) {
            const int32_t v = g.node[size_t(vu + g.offset[n])];
            if (v < 0) continue;
            const double step =
                nodeCost ? g.length[n] * 0.5 * (cu + (*nodeCost)[size_t(v)]) : g.length[n];
            if (d + step < dist[size_t(v)]) {
                dist[size_t(v)] = d + step;
                if (parent) (*parent)[size_t(v)] = u;
                heap.push({d + step, v});
            }
        }
    }
}

int32_t farthest(const std::vector<double>& dist) {
    int32_t best = 0;
    for (size_t v = 0; v < dist.size(); ++v) {
        if (dist[v] != kInf && dist[v] > dist[size_t(best)]) best = int32_t(v);
    }
    return best;
}

std::vector<double> arcLengths(const std::vector<glm::dvec3>& p) {
    std::vector<double> s(p.size(), 0.0);
    for (size_t i = 1; i < p.size(); ++i) s[i] = s[i - 1] + glm::length(p[i] - p[i - 1]);
    return s;
}

void checkSettings(const CenterlineSettings& s) {
    if (!(std::isfinite(s.costPower) && s.costPower >= 0.0)) {
        throw std::invalid_argument("centreline: costPower must be finite and >= 0");
    }
    if (!(std::isfinite(s.costEpsilonMm) && s.costEpsilonMm > 0.0)) {
        throw std::invalid_argument("centreline: costEpsilonMm must be finite and > 0");
    }
    if (!(std::isfinite(s.smoothingMm) && s.smoothingMm >= 0.0)) {
        throw std::invalid_argument("centreline: smoothingMm must be finite and >= 0");
    }
    if (!(std::isfinite(s.sampleSpacingMm) && s.sampleSpacingMm > 0.0)) {
        throw std::invalid_argument("centreline: sampleSpacingMm must be finite and > 0");
    }
}

// Gaussian moving average over arc length with the lumen guard of the header comment.
std::vector<glm::dvec3> smooth(const std::vector<glm::dvec3>& p, const std::vector<double>& dfb,
                               const DistanceField& field, double widthMm) {
    if (widthMm <= 0.0 || p.size() < 3) return p;
    const std::vector<double> s = arcLengths(p);
    const double sigma = 0.5 * widthMm;
    const double voxel =
        std::max({field.grid.spacing.x, field.grid.spacing.y, field.grid.spacing.z});
    std::vector<glm::dvec3> out(p.size());
    size_t lo = 0;
    for (size_t i = 0; i < p.size(); ++i) {
        const double h = std::min({widthMm, s[i] - s.front(), s.back() - s[i]});
        while (s[lo] < s[i] - h) ++lo;
        // Each point weighs for the arc length around it, so diagonal steps do not count less.
        glm::dvec3 sum(0.0);
        double weights = 0.0;
        for (size_t j = lo; j < p.size() && s[j] <= s[i] + h; ++j) {
            const double ds = 0.5 * (s[std::min(j + 1, p.size() - 1)] - s[j > 0 ? j - 1 : 0]);
            const double u = (s[j] - s[i]) / sigma;
            const double w = std::exp(-0.5 * u * u) * std::max(ds, 1e-9);
            sum += w * p[j];
            weights += w;
        }
        const glm::dvec3 target = sum / weights;
        const double need = std::min(dfb[i], voxel);
        out[i] = p[i];
        glm::dvec3 move = target - p[i];
        for (int tries = 0; tries < 12; ++tries, move *= 0.5) {
            glm::i64vec3 v;
            const glm::dvec3 q = p[i] + move;
            if (field.nearestVoxel(q, v) && field.at(v.x, v.y, v.z) > 0.0f &&
                field.sample(q) >= need) {
                out[i] = q;
                break;
            }
        }
    }
    return out;
}

// The centre of the end cap at path[tip]: among points [lo, hi) whose inscribed ball, grown by
// one voxel for the voxel-centre distances, still reaches the tip, the one with the largest
// ball. Past the cap centre the ball stops reaching the tip; inside the cap the balls shrink
// toward it. (A point of another loop of the colon never qualifies: its ball would have to
// cross the wall between.)
size_t capCentre(const std::vector<glm::dvec3>& path, const std::vector<double>& dfb, size_t tip,
                 size_t lo, size_t hi, double voxel) {
    size_t best = tip;
    for (size_t i = lo; i < hi; ++i) {
        if (glm::length(path[i] - path[tip]) <= dfb[i] + voxel && dfb[i] > dfb[best]) best = i;
    }
    return best;
}

std::vector<glm::dvec3> resample(const std::vector<glm::dvec3>& p, double spacingMm) {
    const std::vector<double> s = arcLengths(p);
    const int64_t n = std::max<int64_t>(2, std::llround(s.back() / spacingMm) + 1);
    std::vector<glm::dvec3> out;
    out.reserve(size_t(n));
    size_t seg = 1;
    for (int64_t m = 0; m < n; ++m) {
        const double target = s.back() * double(m) / double(n - 1);
        while (seg + 1 < p.size() && s[seg] < target) ++seg;
        const double len = s[seg] - s[seg - 1];
        const double t = len > 0.0 ? std::clamp((target - s[seg - 1]) / len, 0.0, 1.0) : 0.0;
        out.push_back(p[seg - 1] + t * (p[seg] - p[seg - 1]));
    }
    out.back() = p.back();
    return out;
}

}  // namespace

std::vector<glm::dvec3> extractCenterline(const Volume& volume, const CenterlineSettings& settings,
                                          const ProgressCallback& progress) {
    checkSettings(settings);
    const Lumen lumen = segmentLumen(volume, settings.lumen, [&](double f) {
        if (progress) progress(0.5 * f);
    });
    return extractCenterline(lumen, settings, [&](double f) {
        if (progress) progress(0.5 + 0.5 * f);
    });
}

std::vector<glm::dvec3> extractCenterline(const Lumen& lumen, const CenterlineSettings& settings,
                                          const ProgressCallback& progress) {
    checkSettings(settings);
    const auto report = [&](double f) {
        if (progress) progress(f);
    };
    const DistanceField& field = lumen.distance;
    const LumenGraph g = buildGraph(lumen);
    const int32_t seed =
        g.node[size_t(field.index(lumen.seedVoxel.x, lumen.seedVoxel.y, lumen.seedVoxel.z))];
    if (seed < 0) throw std::invalid_argument("centreline: the lumen's seed is not in the lumen");
    report(0.1);

    // The ends: farthest from the seed along the lumen, then farthest from that end.
    std::vector<double> dist;
    shortestPaths(g, nullptr, seed, -1, dist, nullptr);
    const int32_t a = farthest(dist);
    report(0.35);
    shortestPaths(g, nullptr, a, -1, dist, nullptr);
    const int32_t b = farthest(dist);
    report(0.6);

    std::vector<double> cost(g.voxel.size());
    for (size_t v = 0; v < cost.size(); ++v) {
        const double d = field.distanceMm[size_t(g.voxel[v])];
        cost[v] = std::pow(1.0 / (d + settings.costEpsilonMm), settings.costPower);
    }
    std::vector<int32_t> parent;
    shortestPaths(g, &cost, a, b, dist, &parent);
    report(0.9);

    std::vector<glm::dvec3> path;
    std::vector<double> dfb;
    for (int32_t v = b; v >= 0; v = parent[size_t(v)]) {
        const int64_t w = g.voxel[size_t(v)];
        const glm::i64vec3 ijk(w % field.dims.x, (w / field.dims.x) % field.dims.y,
                               w / (field.dims.x * field.dims.y));
        path.push_back(field.grid.indexToWorld(glm::dvec3(ijk)));
        dfb.push_back(field.distanceMm[size_t(w)]);
    }
    std::reverse(path.begin(), path.end());
    std::reverse(dfb.begin(), dfb.end());
    if (path.size() < 2) {
        // A one-voxel lumen: a zero-length centreline is still two points.
        path.push_back(path.front());
        dfb.push_back(dfb.front());
    }

    if (settings.trimEnds && path.size() > 2) {
        const double voxel =
            std::max({field.grid.spacing.x, field.grid.spacing.y, field.grid.spacing.z});
        const size_t mid = path.size() / 2;
        const size_t first = capCentre(path, dfb, 0, 0, mid, voxel);
        const size_t last = capCentre(path, dfb, path.size() - 1, mid, path.size(), voxel);
        if (first < last) {
            path = std::vector<glm::dvec3>(path.begin() + ptrdiff_t(first),
                                           path.begin() + ptrdiff_t(last) + 1);
            dfb = std::vector<double>(dfb.begin() + ptrdiff_t(first),
                                      dfb.begin() + ptrdiff_t(last) + 1);
        }
    }
    std::vector<glm::dvec3> out =
        resample(smooth(path, dfb, field, settings.smoothingMm), settings.sampleSpacingMm);
    report(1.0);
    return out;
}

double polylineLengthMm(const std::vector<glm::dvec3>& points) {
    return points.empty() ? 0.0 : arcLengths(points).back();
}

PolylineDeviation deviationFromPolyline(const std::vector<glm::dvec3>& points,
                                        const std::vector<glm::dvec3>& polyline) {
    if (points.empty() || polyline.empty()) {
        throw std::invalid_argument("deviationFromPolyline needs at least one point in each");
    }
    PolylineDeviation out;
    for (const glm::dvec3& p : points) {
        double best = glm::length(p - polyline.front());
        for (size_t i = 1; i < polyline.size(); ++i) {
            const glm::dvec3 ab = polyline[i] - polyline[i - 1];
            const double len2 = glm::dot(ab, ab);
            const double t =
                len2 > 0.0 ? std::clamp(glm::dot(p - polyline[i - 1], ab) / len2, 0.0, 1.0) : 0.0;
            best = std::min(best, glm::length(p - (polyline[i - 1] + t * ab)));
        }
        out.meanMm += best;
        out.maxMm = std::max(out.maxMm, best);
    }
    out.meanMm /= double(points.size());
    return out;
}

void writeCenterlineJson(const std::vector<glm::dvec3>& points, const std::filesystem::path& file) {
    if (points.size() < 2) throw FileError(file, "points_mm: a centreline needs at least 2 points");
    std::string text = "{\n  \"points_mm\": [\n";
    for (size_t i = 0; i < points.size(); ++i) {
        const glm::dvec3& p = points[i];
        if (!(std::isfinite(p.x) && std::isfinite(p.y) && std::isfinite(p.z))) {
            throw FileError(
                file, "points_mm[" + std::to_string(i) + "]: cannot write a non-finite point");
        }
        text += "    [" + jsonNumber(p.x) + ", " + jsonNumber(p.y) + ", " + jsonNumber(p.z) +
                (i + 1 < points.size() ? "],\n" : "]\n");
    }
    text += "  ]\n}\n";
    writeFileAtomic(file, text);
}

std::vector<glm::dvec3> readCenterlineJson(const std::filesystem::path& file) {
    const JsonFile json(file);
    const JsonValue root = json.root();
    root.expectKeys({"points_mm"});
    const JsonValue list = root["points_mm"];
    if (list.size() < 2) list.fail("a centreline needs at least 2 points");
    std::vector<glm::dvec3> points;
    points.reserve(list.size());
    for (size_t i = 0; i < list.size(); ++i) points.push_back(list[i].vec3());
    return points;
}

}  // namespace leapscope
