#include "app/scene.h"

#include "app/volume_info.h"
#include "datasets/colon_cache.h"
#include "datasets/fields.h"
#include "renderer/util/json_reader.h"

#include <glm/geometric.hpp>

#include <algorithm>
#include <cmath>
#include <new>
#include <stdexcept>

namespace leapscope {

namespace {

std::string colonCacheNote(const std::string& problem) {
    const std::string note =
        "the colon was generated in memory and will be generated again next time: the cache "
        "could not be written (";
    return note + problem + "; set LEAPSCOPE_CACHE_DIR to a writable folder)";
}

// Optional keys: the value when the object has the key, else the fallback.
double numberOr(const JsonValue& o, const char* key, double lo, double hi, double fallback) {
    return o.has(key) ? o[key].number(lo, hi) : fallback;
}

int64_t integerOr(const JsonValue& o, const char* key, int64_t lo, int64_t hi, int64_t fallback) {
    return o.has(key) ? o[key].integer(lo, hi) : fallback;
}

glm::dvec3 vec3Or(const JsonValue& o, const char* key, glm::dvec3 fallback) {
    return o.has(key) ? o[key].vec3() : fallback;
}

glm::i64vec3 dimsOr(const JsonValue& o, const char* key, glm::i64vec3 fallback) {
    if (!o.has(key)) return fallback;
    const JsonValue v = o[key];
    const glm::dvec3 d = v.vec3();
    glm::i64vec3 n;
    for (int a = 0; a < 3; ++a) {
        if (d[a] != std::floor(d[a]) || d[a] < 1 || d[a] > 65536) {
            v.fail("must be 3 whole numbers from 1 to 65536");
        }
        n[a] = static_cast<int64_t>(d[a]);
    }
    return n;
}

glm::dvec3 spacingOr(const JsonValue& o, glm::dvec3 fallback) {
    const glm::dvec3 s = vec3Or(o, "spacing", fallback);
    for (int a = 0; a < 3; ++a) {
        if (!(s[a] > 0.0)) o["spacing"].fail("must be 3 positive numbers (mm)");
    }
    return s;
}

void readVolumeFile(const JsonValue& v, const std::filesystem::path& sceneFile,
                    const VolumeLoadOptions& options, Scene& scene) {
    v.expectKeys({"file", "series"});
    const JsonValue f = v["file"];
    std::filesystem::path p = f.string();
    if (p.is_relative()) p = sceneFile.parent_path() / p;
    VolumeLoadOptions load = options;
    if (v.has("series")) {
        // Checked even when --series overrides it: a broken scene file stays broken.
        const JsonValue s = v["series"];
        const std::string uid = s.string();
        if (uid.empty()) s.fail("must name a DICOM series (its Series Instance UID)");
        if (load.seriesUid.empty()) load.seriesUid = uid;
    }
    try {
        setSceneVolume(scene, readVolumeInput(p, load), p.string());
    } catch (const std::bad_alloc&) {
        throw;  // for the command line's out-of-memory message
    } catch (const std::exception& e) {
        f.fail(e.what());  // VolumeFileError: "<volume file>: <problem>"
    }
}

void readColonGenerator(const JsonValue& v, Scene& scene, const ProgressCallback& progress) {
    v.expectKeys({"generator", "seed", "dims", "spacing"});
    ColonParams p;
    p.seed = static_cast<uint64_t>(integerOr(v, "seed", 0, int64_t(1) << 62, 1));
    p.dims = dimsOr(v, "dims", p.dims);
    p.spacing = spacingOr(v, p.spacing);
    std::string cacheProblem;
    SyntheticColon colon;
    try {
        colon = loadCachedColon(p, progress, &cacheProblem);
    } catch (const std::invalid_argument& e) {  // e.g. the extent; name the scene and key
        v.fail(e.what());
    }
    if (!cacheProblem.empty()) scene.notes.push_back(colonCacheNote(cacheProblem));
    scene.volume = std::move(colon.volume);
    scene.truth = std::move(colon.truth);
    scene.makeField = [p] { return std::make_unique<ColonField>(p); };
}

// The analytic generators (datasets/synthetic.h); false for a name that is none of them.
bool readAnalyticGenerator(const JsonValue& v, const std::string& g, Scene& scene) {
    if (g == "sphere") {
        v.expectKeys({"generator", "dims", "center", "radius"});
        const glm::i64vec3 d = dimsOr(v, "dims", {64, 64, 64});
        const glm::dvec3 center = vec3Or(v, "center", (glm::dvec3(d) - 1.0) * 0.5);
        const double radius =
            numberOr(v, "radius", 0.0, 1e6, 0.35 * double(std::min({d.x, d.y, d.z})));
        scene.volume = makeSphere(d, center, radius);
        scene.makeField = [=] { return std::make_unique<SphereField>(center, radius); };
    } else if (g == "single_voxel") {
        v.expectKeys({"generator", "dims", "index"});
        const glm::i64vec3 d = dimsOr(v, "dims", {32, 32, 32});
        const glm::i64vec3 i = glm::i64vec3(vec3Or(v, "index", glm::dvec3(d / int64_t(2))));
        for (int a = 0; a < 3; ++a) {
            if (i[a] < 0 || i[a] >= d[a]) v["index"].fail("must lie inside dims");
        }
        scene.volume = makeSingleVoxel(d, i);
    } else if (g == "thin_sheet") {
        v.expectKeys({"generator", "dims", "axis", "index"});
        const glm::i64vec3 d = dimsOr(v, "dims", {32, 32, 32});
        const int axis = integerOr(v, "axis", 0, 2, 2);
        const int index = integerOr(v, "index", 0, d[axis] - 1, d[axis] / 2);
        scene.volume = makeThinSheet(d, axis, index);
    } else if (g == "ramp") {
        v.expectKeys({"generator", "dims", "gradient"});
        const glm::dvec3 gradient = vec3Or(v, "gradient", {0.0, 0.0, 1.0});
        scene.volume = makeLinearRamp(dimsOr(v, "dims", {32, 32, 32}), gradient);
        scene.makeField = [=] { return std::make_unique<LinearRampField>(gradient); };
    } else if (g == "marschner_lobb") {
        v.expectKeys({"generator", "dims"});
        MarschnerLobbParams p;
        p.dims = dimsOr(v, "dims", p.dims);
        scene.volume = makeMarschnerLobb(p);
        scene.makeField = [=] { return std::make_unique<MarschnerLobbField>(p); };
    } else {
        return false;
    }
    return true;
}

void readVolume(const JsonValue& v, const std::filesystem::path& sceneFile, Scene& scene,
                const VolumeLoadOptions& options) {
    if (v.has("file")) {
        readVolumeFile(v, sceneFile, options, scene);
        return;
    }
    if (!v.has("generator")) v.fail("needs \"file\" or \"generator\"");
    const std::string g = v["generator"].string();
    if (!options.seriesUid.empty()) {
        v.fail("series " + options.seriesUid + " was asked for, but this scene's volume is " +
               "the generator '" + g + "': only DICOM input has series");
    }
    scene.volumeDescription = "generator " + g;
    if (g == "colon") {
        readColonGenerator(v, scene, options.progress);
    } else {
        bool known = false;
        try {
            known = readAnalyticGenerator(v, g, scene);
        } catch (const std::invalid_argument& e) {  // e.g. Marschner-Lobb on 1 voxel an axis
            v.fail(e.what());
        }
        if (!known) {
            v["generator"].fail("unknown generator '" + g +
                                "' (choose colon, sphere, single_voxel, thin_sheet, ramp, "
                                "marschner_lobb)");
        }
    }
}

TransferFunction readTransferFunction(const JsonValue& t) {
    if (t.has("preset")) {
        t.expectKeys({"preset"});
        const JsonValue preset = t["preset"];
        try {
            return transferFunctionPreset(preset.string());
        } catch (const std::invalid_argument& e) {
            preset.fail(e.what());
        }
    }
    t.expectKeys({"points"});
    if (!t.has("points")) t.fail("needs \"points\" or \"preset\"");
    const JsonValue pts = t["points"];
    if (!pts.isArray() || pts.size() == 0) pts.fail("must be a non-empty array");
    std::vector<TfPoint> out;
    for (size_t i = 0; i < pts.size(); ++i) {
        const JsonValue p = pts[i];
        if (!p.isArray() || p.size() != 5) p.fail("must be [value, r, g, b, a]");
        double v[5];
        for (size_t c = 0; c < 5; ++c) {
            if (!p[c].isNumber()) p.fail("must be 5 numbers [value, r, g, b, a]");
            v[c] = p[c].number();
        }
        out.push_back({v[0], glm::vec4(v[1], v[2], v[3], v[4])});
    }
    try {
        return TransferFunction(out);
    } catch (const std::invalid_argument& e) {
        pts.fail(e.what());
    }
}

Camera readCamera(const JsonValue& r) {
    r.expectKeys({"projection", "eye", "look_at", "up", "fov_deg", "height_mm"});
    Camera c;
    const std::string proj = r.has("projection") ? r["projection"].string() : "perspective";
    if (proj == "perspective") {
        c.projection = Projection::Perspective;
        if (r.has("height_mm")) r["height_mm"].fail("only for an orthographic camera");
        c.fovYDeg = numberOr(r, "fov_deg", 0.1, 179.0, 60.0);
    } else if (proj == "orthographic") {
        c.projection = Projection::Orthographic;
        if (r.has("fov_deg")) r["fov_deg"].fail("only for a perspective camera");
        c.orthoHeightMm = r["height_mm"].number(1e-6, 1e9);
    } else {
        r["projection"].fail("must be \"perspective\" or \"orthographic\", got \"" + proj + "\"");
    }
    c.eye = r["eye"].vec3();
    c.lookAt = r["look_at"].vec3();
    c.up = vec3Or(r, "up", {0.0, 1.0, 0.0});
    try {
        CameraFrame check(c, 1, 1);  // degenerate views fail here, with the reason
    } catch (const std::invalid_argument& e) {
        r.fail(e.what());
    }
    return c;
}

// r[key], when given, as parse() names it into out; a name parse() refuses fails naming the key.
template <typename E>
void readChoice(const JsonValue& r, const char* key, E (*parse)(const std::string&), E& out) {
    if (!r.has(key)) return;
    const JsonValue v = r[key];
    try {
        out = parse(v.string());
    } catch (const std::invalid_argument& e) {
        v.fail(e.what());
    }
}

void readRender(const JsonValue& r, RenderSettings& s) {
    r.expectKeys({"step_mm", "reference_step_mm", "shading", "gradient", "sampling", "leap",
                  "early_termination", "max_dilation_voxels"});
    s.stepMm = numberOr(r, "step_mm", 1e-4, 1e4, s.stepMm);
    s.referenceStepMm = numberOr(r, "reference_step_mm", 1e-4, 1e4, s.referenceStepMm);
    s.shading = r.has("shading") && r["shading"].boolean();  // not asked for: no gradient work
    readChoice(r, "gradient", parseGradientFilter, s.gradient);
    readChoice(r, "sampling", parseSampleFilter, s.sampling);
    readChoice(r, "leap", parseLeapMode, s.leap);
    s.earlyTermination =
        static_cast<float>(numberOr(r, "early_termination", 0.01, 1.0, s.earlyTermination));
    s.maxDilationVoxels = numberOr(r, "max_dilation_voxels", 0.01, 16.0, s.maxDilationVoxels);
}

}  // namespace

Scene loadScene(const std::filesystem::path& file, const VolumeLoadOptions& volume) {
    // A regular file of valid JSON without repeated keys, else FileError naming it.
    const JsonFile json(file);
    const JsonValue root = json.root();
    root.expectKeys({"volume", "transfer_function", "camera", "image", "render"});
    Scene s;
    readVolume(root["volume"], file, s, volume);
    s.tf = readTransferFunction(root["transfer_function"]);
    s.camera = readCamera(root["camera"]);
    if (root.has("image")) {
        const JsonValue img = root["image"];
        img.expectKeys({"width", "height"});
        s.width = integerOr(img, "width", 1, 16384, s.width);
        s.height = integerOr(img, "height", 1, 16384, s.height);
    }
    s.settings.shading = false;
    if (root.has("render")) readRender(root["render"], s.settings);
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
    s.makeField = [p] { return std::make_unique<ColonField>(p); };
    s.volumeDescription = "built-in synthetic colon (seed 1, 512x512x361 at 0.7 mm)";
    s.tf = transferFunctionPreset("colon");
    s.camera = cameraOnCenterline(s.truth->centerlineMm, 0.15, 20.0, 70.0);
    s.settings.stepMm = 0.35;
    s.settings.shading = true;
    return s;
}

void setSceneVolume(Scene& scene, LoadedVolume loaded, const std::string& input) {
    scene.volume = std::move(loaded.volume);
    scene.volumeDescription = input;
    scene.seriesUid = loaded.seriesUid;
    for (const std::string& n : loaded.notes) scene.notes.push_back(input + ": " + n);
}

const std::vector<glm::dvec3>& Scene::truthCenterline() const {
    if (!truth) {
        throw std::invalid_argument(volumeDescription + " has no ground-truth centreline");
    }
    return truth->centerlineMm;
}

}  // namespace leapscope
