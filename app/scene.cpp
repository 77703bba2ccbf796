#include "app/scene.h"

#include "datasets/colon_cache.h"
#include "datasets/volume_io.h"

#include <glm/geometric.hpp>
#include <nlohmann/json.hpp>

#include <algorithm>
#include <cmath>
#include <fstream>
#include <initializer_list>
#include <limits>
#include <sstream>

namespace leapscope {

namespace {

std::string colonCacheNote(const std::string& problem) {
    return "the colon was generated in memory and will be generated again next time: the cache "
           "could not be written (" + problem + "; set LEAPSCOPE_CACHE_DIR to a writable folder)";
}

using nlohmann::json;

// A JSON object being read, with the path of keys that led to it for error messages.
class Reader {
public:
    Reader(const json& j, std::string path, const std::string& file)
        : j_(j), path_(std::move(path)), file_(file) {
        if (!j_.is_object()) fail("must be an object");
    }

    [[noreturn]] void fail(const std::string& problem) const {
        throw SceneError(file_ + ": " + (path_.empty() ? "" : path_ + ": ") + problem);
    }
    [[noreturn]] void failKey(const std::string& key, const std::string& problem) const {
        throw SceneError(file_ + ": " + name(key) + ": " + problem);
    }
    std::string name(const std::string& key) const { return path_.empty() ? key : path_ + "." + key; }

    // Every key must be one of `allowed`.
    void only(std::initializer_list<const char*> allowed) const {
        for (auto it = j_.begin(); it != j_.end(); ++it) {
            bool ok = false;
            for (const char* a : allowed) ok = ok || it.key() == a;
            if (!ok) {
                std::string list;
                for (const char* a : allowed) list += std::string(list.empty() ? "" : ", ") + a;
                failKey(it.key(), "unknown key (expected one of: " + list + ")");
            }
        }
    }
    bool has(const std::string& key) const { return j_.contains(key); }
    Reader object(const std::string& key) const {
        if (!has(key)) failKey(key, "missing");
        return Reader(j_.at(key), name(key), file_);
    }
    double number(const std::string& key, double lo, double hi) const {
        if (!has(key)) failKey(key, "missing");
        const json& v = j_.at(key);
        if (!v.is_number()) failKey(key, "must be a number");
        const double x = v.get<double>();
        if (!(x >= lo && x <= hi)) {
            std::ostringstream m;
            m << "must be in [" << lo << ", " << hi << "], got " << x;
            failKey(key, m.str());
        }
        return x;
    }
    double number(const std::string& key, double lo, double hi, double fallback) const {
        return has(key) ? number(key, lo, hi) : fallback;
    }
    int64_t integer(const std::string& key, int64_t lo, int64_t hi, int64_t fallback) const {
        if (!has(key)) return fallback;
        const json& v = j_.at(key);
        if (!v.is_number_integer()) failKey(key, "must be an integer");
        constexpr uint64_t kMaxInt64 = uint64_t(std::numeric_limits<int64_t>::max());
        if (v.is_number_unsigned() && v.get<uint64_t>() > kMaxInt64) {
            failKey(key, "must be in [" + std::to_string(lo) + ", " + std::to_string(hi) +
                             "], got " + std::to_string(v.get<uint64_t>()));
        }
        const int64_t x = v.get<int64_t>();
        if (x < lo || x > hi) {
            std::ostringstream m;
            m << "must be in [" << lo << ", " << hi << "], got " << x;
            failKey(key, m.str());
        }
        return x;
    }
    bool boolean(const std::string& key, bool fallback) const {
        if (!has(key)) return fallback;
        if (!j_.at(key).is_boolean()) failKey(key, "must be true or false");
        return j_.at(key).get<bool>();
    }
    std::string string(const std::string& key) const {
        if (!has(key)) failKey(key, "missing");
        if (!j_.at(key).is_string()) failKey(key, "must be a string");
        return j_.at(key).get<std::string>();
    }
    glm::dvec3 vec3(const std::string& key) const {
        if (!has(key)) failKey(key, "missing");
        const json& v = j_.at(key);
        if (!v.is_array() || v.size() != 3) failKey(key, "must be an array of 3 numbers");
        glm::dvec3 r;
        for (int a = 0; a < 3; ++a) {
            if (!v[a].is_number() || !std::isfinite(v[a].get<double>())) {
                failKey(key, "must be an array of 3 finite numbers");
            }
            r[a] = v[a].get<double>();
        }
        return r;
    }
    glm::dvec3 vec3(const std::string& key, glm::dvec3 fallback) const {
        return has(key) ? vec3(key) : fallback;
    }
    const json& raw(const std::string& key) const { return j_.at(key); }

private:
    const json& j_;
    std::string path_;
    const std::string& file_;
};

glm::i64vec3 dimsOf(const Reader& r, const std::string& key, glm::i64vec3 fallback) {
    if (!r.has(key)) return fallback;
    const glm::dvec3 d = r.vec3(key);
    glm::i64vec3 n;
    for (int a = 0; a < 3; ++a) {
        if (d[a] != std::floor(d[a]) || d[a] < 1 || d[a] > 65536) {
            r.failKey(key, "must be 3 whole numbers from 1 to 65536");
        }
        n[a] = static_cast<int64_t>(d[a]);
    }
    return n;
}

glm::dvec3 spacingOf(const Reader& r, glm::dvec3 fallback) {
    const glm::dvec3 s = r.vec3("spacing", fallback);
    for (int a = 0; a < 3; ++a) {
        if (!(s[a] > 0.0)) r.failKey("spacing", "must be 3 positive numbers (mm)");
    }
    return s;
}

void readVolume(const Reader& r, const std::filesystem::path& sceneFile, Scene& scene,
                const ProgressCallback& progress) {
    if (r.has("file")) {
        r.only({"file"});
        std::filesystem::path p = r.string("file");
        if (p.is_relative()) p = sceneFile.parent_path() / p;
        try {
            scene.volume = loadVolume(p);
        } catch (const std::exception& e) {  // VolumeFileError: "<volume file>: <problem>"
            r.failKey("file", e.what());
        }
        scene.volumeDescription = p.string();
        return;
    }
    if (!r.has("generator")) r.fail("needs \"file\" or \"generator\"");
    const std::string g = r.string("generator");
    scene.volumeDescription = "generator " + g;
    if (g == "colon") {
        r.only({"generator", "seed", "dims", "spacing"});
        ColonParams p;
        p.seed = static_cast<uint64_t>(r.integer("seed", 0, int64_t(1) << 62, 1));
        p.dims = dimsOf(r, "dims", p.dims);
        p.spacing = spacingOf(r, p.spacing);
        std::string cacheProblem;
        SyntheticColon colon;
        try {
            colon = loadCachedColon(p, progress, &cacheProblem);
        } catch (const std::invalid_argument& e) {  // e.g. the extent; name the scene and key
            r.fail(e.what());
        }
        if (!cacheProblem.empty()) scene.notes.push_back(colonCacheNote(cacheProblem));
        scene.volume = std::move(colon.volume);
        scene.truth = std::move(colon.truth);
    } else if (g == "sphere") {
        r.only({"generator", "dims", "center", "radius"});
        const glm::i64vec3 d = dimsOf(r, "dims", {64, 64, 64});
        scene.volume = makeSphere(d, r.vec3("center", (glm::dvec3(d) - 1.0) * 0.5),
                                  r.number("radius", 0.0, 1e6, 0.35 * double(std::min({d.x, d.y, d.z}))));
    } else if (g == "single_voxel") {
        r.only({"generator", "dims", "index"});
        const glm::i64vec3 d = dimsOf(r, "dims", {32, 32, 32});
        const glm::i64vec3 i = glm::i64vec3(r.vec3("index", glm::dvec3(d / int64_t(2))));
        for (int a = 0; a < 3; ++a) {
            if (i[a] < 0 || i[a] >= d[a]) r.failKey("index", "must lie inside dims");
        }
        scene.volume = makeSingleVoxel(d, i);
    } else if (g == "thin_sheet") {
        r.only({"generator", "dims", "axis", "index"});
        const glm::i64vec3 d = dimsOf(r, "dims", {32, 32, 32});
        const int axis = r.integer("axis", 0, 2, 2);
        const int index = r.integer("index", 0, d[axis] - 1, d[axis] / 2);
        scene.volume = makeThinSheet(d, axis, index);
    } else if (g == "ramp") {
        r.only({"generator", "dims", "gradient"});
        scene.volume = makeLinearRamp(dimsOf(r, "dims", {32, 32, 32}),
                                      r.vec3("gradient", {0.0, 0.0, 1.0}));
    } else if (g == "marschner_lobb") {
        r.only({"generator", "dims"});
        MarschnerLobbParams p;
        p.dims = dimsOf(r, "dims", p.dims);
        scene.volume = makeMarschnerLobb(p);
    } else {
        r.failKey("generator", "unknown generator '" + g +
                                   "' (choose colon, sphere, single_voxel, thin_sheet, ramp, marschner_lobb)");
    }
}

TransferFunction readTransferFunction(const Reader& r) {
    if (r.has("preset")) {
        r.only({"preset"});
        try {
            return transferFunctionPreset(r.string("preset"));
        } catch (const std::invalid_argument& e) {
            r.failKey("preset", e.what());
        }
    }
    r.only({"points"});
    if (!r.has("points")) r.fail("needs \"points\" or \"preset\"");
    const json& pts = r.raw("points");
    if (!pts.is_array() || pts.empty()) r.failKey("points", "must be a non-empty array");
    std::vector<TfPoint> out;
    for (size_t i = 0; i < pts.size(); ++i) {
        const json& p = pts[i];
        const std::string where = "points[" + std::to_string(i) + "]";
        if (!p.is_array() || p.size() != 5) r.failKey(where, "must be [value, r, g, b, a]");
        double v[5];
        for (int c = 0; c < 5; ++c) {
            if (!p[c].is_number()) r.failKey(where, "must be 5 numbers [value, r, g, b, a]");
            v[c] = p[c].get<double>();
        }
        out.push_back({v[0], glm::vec4(v[1], v[2], v[3], v[4])});
    }
    try {
        return TransferFunction(out);
    } catch (const std::invalid_argument& e) {
        r.failKey("points", e.what());
    }
}

Camera readCamera(const Reader& r) {
    r.only({"projection", "eye", "look_at", "up", "fov_deg", "height_mm"});
    Camera c;
    const std::string proj = r.has("projection") ? r.string("projection") : "perspective";
    if (proj == "perspective") {
        c.projection = Projection::Perspective;
        if (r.has("height_mm")) r.failKey("height_mm", "only for an orthographic camera");
        c.fovYDeg = r.number("fov_deg", 0.1, 179.0, 60.0);
    } else if (proj == "orthographic") {
        c.projection = Projection::Orthographic;
        if (r.has("fov_deg")) r.failKey("fov_deg", "only for a perspective camera");
        c.orthoHeightMm = r.number("height_mm", 1e-6, 1e9);
    } else {
        r.failKey("projection", "must be \"perspective\" or \"orthographic\", got \"" + proj + "\"");
    }
    c.eye = r.vec3("eye");
    c.lookAt = r.vec3("look_at");
    c.up = r.vec3("up", {0.0, 1.0, 0.0});
    try {
        CameraFrame check(c, 1, 1);  // degenerate views fail here, with the reason
    } catch (const std::invalid_argument& e) {
        r.fail(e.what());
    }
    return c;
}

void readRender(const Reader& r, RenderSettings& s) {
    r.only({"step_mm", "reference_step_mm", "shading", "leap", "early_termination",
            "max_dilation_voxels"});
    s.stepMm = r.number("step_mm", 1e-4, 1e4, s.stepMm);
    s.referenceStepMm = r.number("reference_step_mm", 1e-4, 1e4, s.referenceStepMm);
    s.shading = r.boolean("shading", false);  // not asked for: no gradient work
    if (r.has("leap")) {
        try {
            s.leap = parseLeapMode(r.string("leap"));
        } catch (const std::invalid_argument& e) {
            r.failKey("leap", e.what());
        }
    }
    s.earlyTermination = static_cast<float>(r.number("early_termination", 0.01, 1.0, s.earlyTermination));
    s.maxDilationVoxels = r.number("max_dilation_voxels", 0.01, 16.0, s.maxDilationVoxels);
}

}  // namespace

Scene loadScene(const std::filesystem::path& file, const ProgressCallback& progress) {
    const std::string f = file.string();
    // A regular file only: a named pipe would block until something writes to it.
    std::error_code ec;
    if (!std::filesystem::is_regular_file(file, ec)) {
        throw SceneError(f + ": cannot read the scene: not a regular file");
    }
    std::ifstream in(file);
    if (!in) throw SceneError(f + ": cannot open the scene file");
    json j;
    // JSON lets a key repeat (the last one wins); in a scene that is a mistake to report.
    std::vector<std::vector<std::string>> keys;  // per open object
    const json::parser_callback_t noRepeats = [&](int, json::parse_event_t event, json& parsed) {
        if (event == json::parse_event_t::object_start) keys.emplace_back();
        if (event == json::parse_event_t::object_end) keys.pop_back();
        if (event == json::parse_event_t::key) {
            const std::string& key = parsed.get_ref<const std::string&>();
            if (std::find(keys.back().begin(), keys.back().end(), key) != keys.back().end()) {
                throw SceneError(f + ": key \"" + key + "\" appears twice in one object");
            }
            keys.back().push_back(key);
        }
        return true;
    };
    try {
        j = json::parse(in, noRepeats);
    } catch (const json::exception& e) {  // syntax, and numbers beyond double (1e400)
        throw SceneError(f + ": not valid JSON: " + e.what());
    }
    const Reader root(j, "", f);
    root.only({"volume", "transfer_function", "camera", "image", "render"});
    Scene s;
    readVolume(root.object("volume"), file, s, progress);
    s.tf = readTransferFunction(root.object("transfer_function"));
    s.camera = readCamera(root.object("camera"));
    if (root.has("image")) {
        const Reader img = root.object("image");
        img.only({"width", "height"});
        s.width = img.integer("width", 1, 16384, s.width);
        s.height = img.integer("height", 1, 16384, s.height);
    }
    s.settings.shading = false;
    if (root.has("render")) readRender(root.object("render"), s.settings);
    return s;
}

Camera cameraOnCenterline(const std::vector<glm::dvec3>& c, double fraction, double aheadMm,
                          double fovDeg) {
    if (c.size() < 2) throw std::invalid_argument("centreline needs at least 2 points");
    // Arc-length position of the eye, then the point aheadMm further along.
    std::vector<double> s(c.size(), 0.0);
    for (size_t i = 1; i < c.size(); ++i) s[i] = s[i - 1] + glm::length(c[i] - c[i - 1]);
    auto at = [&](double arc) {
        arc = std::clamp(arc, 0.0, s.back());
        size_t i = std::upper_bound(s.begin(), s.end(), arc) - s.begin();
        i = std::clamp<size_t>(i, 1, c.size() - 1);
        const double seg = s[i] - s[i - 1];
        const double t = seg > 0.0 ? (arc - s[i - 1]) / seg : 0.0;
        return c[i - 1] + t * (c[i] - c[i - 1]);
    };
    const double arc = std::clamp(fraction, 0.0, 1.0) * s.back();
    Camera cam;
    cam.projection = Projection::Perspective;
    cam.eye = at(arc);
    cam.lookAt = at(arc + aheadMm);
    if (glm::length(cam.lookAt - cam.eye) < 1e-6) cam.lookAt = at(arc - aheadMm);
    const glm::dvec3 fwd = glm::normalize(cam.lookAt - cam.eye);
    // Any up not parallel to the view; the world axis most perpendicular to it.
    glm::dvec3 up(0, 0, 1);
    if (std::abs(fwd.z) > std::abs(fwd.y)) up = {0, 1, 0};
    cam.up = up;
    cam.fovYDeg = fovDeg;
    return cam;
}

Scene defaultColonScene(const ProgressCallback& progress) {
    Scene s;
    const ColonParams p;  // the default size: 512 x 512 x 361 at 0.7 mm
    std::string cacheProblem;
    SyntheticColon colon = loadCachedColon(p, progress, &cacheProblem);
    if (!cacheProblem.empty()) s.notes.push_back(colonCacheNote(cacheProblem));
    s.volume = std::move(colon.volume);
    s.truth = std::move(colon.truth);
    s.volumeDescription = "built-in synthetic colon (seed 1, 512x512x361 at 0.7 mm)";
    s.tf = transferFunctionPreset("colon");
    s.camera = cameraOnCenterline(s.truth->centerlineMm, 0.15, 20.0, 70.0);
    s.settings.stepMm = 0.35;
    s.settings.shading = true;
    return s;
}

}  // namespace leapscope
