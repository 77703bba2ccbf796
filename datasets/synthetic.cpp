// Small analytic scenes and the colon truth JSON. The colon generator is in colon.cpp.
#include "datasets/synthetic.h"

#include "datasets/fields.h"
#include "renderer/util/file_error.h"
#include "renderer/util/json_reader.h"

#include <nlohmann/json.hpp>

#include <cmath>
#include <limits>
#include <numbers>
#include <stdexcept>
#include <string>

namespace leapscope {

namespace {

void checkIndex(const glm::i64vec3& dims, const glm::i64vec3& index) {
    for (int a = 0; a < 3; ++a) {
        if (index[a] < 0 || index[a] >= dims[a]) {
            throw std::invalid_argument("voxel index " + std::to_string(index[a]) + " on axis " +
                                        std::to_string(a) + " is outside 0.." +
                                        std::to_string(dims[a] - 1));
        }
    }
}

// Calls f(i, j, k) for every voxel, x fastest.
template <typename F>
void forEachVoxel(const glm::i64vec3& n, F&& f) {
    for (int64_t k = 0; k < n.z; ++k) {
        for (int64_t j = 0; j < n.y; ++j) {
            for (int64_t i = 0; i < n.x; ++i) f(i, j, k);
        }
    }
}

// The field at every voxel, world coordinates being the voxel's index.
Volume sampleField(const ScalarField& field, const glm::i64vec3& dims, VoxelType type) {
    Volume v(type, dims);
    forEachVoxel(dims, [&](int64_t i, int64_t j, int64_t k) {
        v.setValue(i, j, k, field.value(glm::dvec3(double(i), double(j), double(k))));
    });
    v.sanitize();
    return v;
}

}  // namespace

Volume makeSingleVoxel(glm::i64vec3 dims, glm::i64vec3 index, double value, VoxelType type) {
    Volume v(type, dims);
    checkIndex(dims, index);
    v.setValue(index.x, index.y, index.z, value);
    v.sanitize();
    return v;
}

Volume makeThinSheet(glm::i64vec3 dims, int axis, int64_t index, double value, VoxelType type) {
    Volume v(type, dims);
    if (axis < 0 || axis > 2) {
        throw std::invalid_argument("sheet axis " + std::to_string(axis) + " is not 0, 1 or 2");
    }
    glm::i64vec3 at(0);
    at[axis] = index;
    checkIndex(dims, at);
    forEachVoxel(dims, [&](int64_t i, int64_t j, int64_t k) {
        if (glm::i64vec3(i, j, k)[axis] == index) v.setValue(i, j, k, value);
    });
    v.sanitize();
    return v;
}

Volume makeSphere(glm::i64vec3 dims, glm::dvec3 centerVoxels, double radiusVoxels, double value,
                  VoxelType type) {
    return sampleField(SphereField(centerVoxels, radiusVoxels, value), dims, type);
}

Volume makeLinearRamp(glm::i64vec3 dims, glm::dvec3 gradient, double offset, VoxelType type) {
    return sampleField(LinearRampField(gradient, offset), dims, type);
}

double marschnerLobb(glm::dvec3 p, double fM, double alpha) {
    constexpr double pi = std::numbers::pi;
    const double r = std::sqrt(p.x * p.x + p.y * p.y);
    const double rhoR = std::cos(2.0 * pi * fM * std::cos(pi * r / 2.0));
    return (1.0 - std::sin(pi * p.z / 2.0) + alpha * (1.0 + rhoR)) / (2.0 * (1.0 + alpha));
}

Volume makeMarschnerLobb(const MarschnerLobbParams& params) {
    const glm::i64vec3 n = params.dims;
    if (n.x < 2 || n.y < 2 || n.z < 2) {
        throw std::invalid_argument("the Marschner-Lobb volume needs at least 2 voxels per axis");
    }
    const glm::dvec3 spacing = 2.0 / (glm::dvec3(n) - 1.0);
    Volume v(VoxelType::F32, n, spacing, glm::dvec3(-1.0));
    float* out = v.data<float>();
    // Positions as -1 + 2 i / (n - 1) rather than origin + i * spacing, so that the end samples
    // are exactly +-1.
    const auto coord = [](int64_t i, int64_t count) {
        return -1.0 + 2.0 * double(i) / double(count - 1);
    };
    const MarschnerLobbField field(params);
    forEachVoxel(n, [&](int64_t i, int64_t j, int64_t k) {
        const glm::dvec3 p(coord(i, n.x), coord(j, n.y), coord(k, n.z));
        out[v.index(i, j, k)] = float(field.value(p));
    });
    v.sanitize();
    return v;
}

// ---- Truth JSON ------------------------------------------------------------------------------

namespace {

nlohmann::json pointJson(const std::filesystem::path& file, const std::string& where,
                         const glm::dvec3& p) {
    for (int a = 0; a < 3; ++a) {
        if (!std::isfinite(p[a])) throw FileError(file, where + " is not finite");
    }
    return nlohmann::json::array({p.x, p.y, p.z});
}

}  // namespace

void writeColonTruthJson(const ColonTruth& truth, StagedFile& out) {
    const std::filesystem::path& file = out.target();
    nlohmann::json centerline = nlohmann::json::array();
    for (size_t i = 0; i < truth.centerlineMm.size(); ++i) {
        centerline.push_back(
            pointJson(file, "centerline_mm[" + std::to_string(i) + "]", truth.centerlineMm[i]));
    }
    nlohmann::json polyps = nlohmann::json::array();
    for (size_t i = 0; i < truth.polyps.size(); ++i) {
        const auto& p = truth.polyps[i];
        const std::string where = "polyps[" + std::to_string(i) + "]";
        if (!std::isfinite(p.radiusMm)) throw FileError(file, where + ".radius_mm is not finite");
        polyps.push_back({{"center_mm", pointJson(file, where + ".center_mm", p.centerMm)},
                          {"radius_mm", p.radiusMm}});
    }
    nlohmann::json j = {{"centerline_mm", centerline}, {"polyps", polyps}};
    if (const auto& c = truth.cacheCheck) {
        j["cache_check"] = {{"dims", {c->dims.x, c->dims.y, c->dims.z}},
                            {"spacing", pointJson(file, "cache_check.spacing", c->spacing)},
                            {"volume_crc32", c->volumeCrc32},
                            {"truth_crc32", c->truthCrc32}};
    }
    out.write(j.dump() + "\n");
}

void writeColonTruthJson(const ColonTruth& truth, const std::filesystem::path& file) {
    StagedFile out(file);
    writeColonTruthJson(truth, out);
    out.publish();
}

ColonTruth readColonTruthJson(const std::filesystem::path& file) {
    const JsonFile json(file);
    const JsonValue root = json.root();
    // "cache_check" is the colon cache's own key (truth files of `make-colon` have none).
    root.expectKeys({"centerline_mm", "polyps", "cache_check"});
    const bool checked = root.has("cache_check");
    const JsonValue centerline = root["centerline_mm"];
    const JsonValue polyps = root["polyps"];
    const size_t pointCount = centerline.size(), polypCount = polyps.size();  // both arrays
    ColonTruth truth;
    truth.centerlineMm.reserve(pointCount);
    for (size_t i = 0; i < pointCount; ++i) truth.centerlineMm.push_back(centerline[i].vec3());
    truth.polyps.reserve(polypCount);
    for (size_t i = 0; i < polypCount; ++i) {
        const JsonValue p = polyps[i];
        p.expectKeys({"center_mm", "radius_mm"});
        const JsonValue radius = p["radius_mm"];
        const double r = radius.number();
        if (!(r > 0.0)) radius.fail("must be finite and positive");
        truth.polyps.push_back({p["center_mm"].vec3(), r});
    }
    if (checked) {
        const JsonValue c = root["cache_check"];
        c.expectKeys({"dims", "spacing", "volume_crc32", "truth_crc32"});
        ColonTruth::CacheCheck check;
        const JsonValue dims = c["dims"];
        if (dims.size() != 3) dims.fail("must be an array of 3 numbers");
        for (size_t a = 0; a < 3; ++a) {
            check.dims[int(a)] = dims[a].integer(1, std::numeric_limits<int64_t>::max());
        }
        check.spacing = c["spacing"].vec3();
        constexpr int64_t kMaxCrc = 0xffffffff;
        check.volumeCrc32 = uint32_t(c["volume_crc32"].integer(0, kMaxCrc));
        check.truthCrc32 = uint32_t(c["truth_crc32"].integer(0, kMaxCrc));
        truth.cacheCheck = check;
    }
    return truth;
}

}  // namespace leapscope
