#include "app/findings.h"

#include "renderer/util/atomic_file.h"
#include "renderer/util/file_error.h"
#include "renderer/util/json_reader.h"

#include <glm/geometric.hpp>
#include <nlohmann/json.hpp>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <limits>
#include <map>
#include <utility>

namespace leapscope {

namespace {

namespace fs = std::filesystem;

constexpr int kMaxFindingNumber = 99999;
// Positions and lengths beyond 1000 km are no body's; the bound keeps every difference finite.
constexpr double kMaxMm = 1e9;
// How far a file's size_mm may be from its measurement's length: half the 0.1 mm it is shown to.
constexpr double kSizeToleranceMm = 0.05;

// What is wrong with a finding, as the file would hold it: the key path inside the finding
// ("view.orientation") and the problem.
struct Problem {
    std::string key, message;
};

bool withinRange(const glm::dvec3& p) {
    return std::abs(p.x) <= kMaxMm && std::abs(p.y) <= kMaxMm && std::abs(p.z) <= kMaxMm;
}

std::optional<std::string> keyImageProblem(const std::string& name) {
    if (name.empty()) return "must name a file (leave the key out for none)";
    if (name.find('/') != std::string::npos || name.find('\\') != std::string::npos) {
        return "must be a file name in the findings file's folder, without a folder part";
    }
    if (name.find("..") != std::string::npos) return "must not contain \"..\"";
    if (name == ".") return "must name a file";
    for (const char c : name) {
        if (static_cast<unsigned char>(c) < 0x20) return "must not contain control characters";
    }
    return std::nullopt;
}

// The checks the writer and the reader share (the reader's JsonValue checks catch most of these
// first, with the value in the message).
std::optional<Problem> checkFinding(const Finding& f) {
    if (f.number < 1 || f.number > kMaxFindingNumber) {
        return Problem{"number", "must be in [1, " + std::to_string(kMaxFindingNumber) + "]"};
    }
    if (!withinRange(f.positionMm)) return Problem{"position_mm", "must be numbers within +-1e9"};
    if (f.measureMm && !(withinRange(f.measureMm->first) && withinRange(f.measureMm->second))) {
        return Problem{"measure_mm", "must be numbers within +-1e9"};
    }
    if (f.centerlineMm && !(*f.centerlineMm >= 0.0 && *f.centerlineMm <= kMaxMm)) {
        return Problem{"centerline_mm", "must be in [0, 1e9]"};
    }
    if (f.view) {
        if (const auto p = checkPose(*f.view)) return Problem{"view." + p->key, p->message};
    }
    if (!f.keyImage.empty()) {
        if (const auto m = keyImageProblem(f.keyImage)) return Problem{"key_image", *m};
    }
    return std::nullopt;
}

// A string as JSON: escaped, and invalid UTF-8 (a note pasted from anywhere) replaced by U+FFFD
// rather than refused, so that a save never fails for it.
std::string jsonString(const std::string& s) {
    return nlohmann::json(s).dump(-1, ' ', false, nlohmann::json::error_handler_t::replace);
}

std::string vecText(const glm::dvec3& v) {
    // std::string first: GCC 12 warns (-Wrestrict, falsely) for "[" + a temporary.
    return std::string("[") + jsonNumber(v.x) + ", " + jsonNumber(v.y) + ", " + jsonNumber(v.z) +
           "]";
}

// One finding as an object of the file, a few keys a line. Numbers by jsonNumber, strings by
// jsonString.
std::string findingText(const Finding& f) {
    std::string t = "    {\"number\": " + std::to_string(f.number) +
                    ",\n     \"position_mm\": " + vecText(f.positionMm);
    if (f.measureMm) {
        // Shown to 0.1 mm; kept to 0.01 mm, well within what the reader accepts.
        const double size = std::round(*f.sizeMm() * 100.0) / 100.0;
        t += ",\n     \"measure_mm\": [" + vecText(f.measureMm->first) + ", " +
             vecText(f.measureMm->second) + "],\n     \"size_mm\": " + jsonNumber(size) +
             ", \"category\": " + jsonString(sizeCategoryName(f.category()));
    }
    if (f.centerlineMm) t += ",\n     \"centerline_mm\": " + jsonNumber(*f.centerlineMm);
    if (!f.note.empty()) t += ",\n     \"note\": " + jsonString(f.note);
    if (f.view) t += ",\n     \"view\": " + poseJsonText(*f.view, false);
    if (!f.keyImage.empty()) t += ",\n     \"key_image\": " + jsonString(f.keyImage);
    return t + "}";
}

// The value at a key path inside `j` ("view.orientation"), for a Problem's key.
JsonValue at(JsonValue j, const std::string& path) {
    size_t begin = 0;
    while (begin <= path.size()) {
        const size_t end = std::min(path.find('.', begin), path.size());
        j = j[path.substr(begin, end - begin).c_str()];
        begin = end + 1;
    }
    return j;
}

// size_mm and category: both present exactly with measure_mm, agreeing with it.
void checkSize(const JsonValue& j, const Finding& f) {
    for (const char* key : {"size_mm", "category"}) {
        if (j.has(key) && !f.measureMm) j[key].fail("is given without measure_mm");
        if (!j.has(key) && f.measureMm) j.fail(std::string("measure_mm needs \"") + key + "\"");
    }
    if (!f.measureMm) return;
    const JsonValue size = j["size_mm"];
    const double given = size.number(0.0, kMaxMm), measured = *f.sizeMm();
    if (!(std::abs(given - measured) <= kSizeToleranceMm)) {
        char m[160];
        std::snprintf(m, sizeof m, "is %g mm, but the ends of measure_mm are %.2f mm apart", given,
                      measured);
        size.fail(m);
    }
    const JsonValue category = j["category"];
    const std::string want = sizeCategoryName(f.category());
    if (category.string() != want) {
        category.fail("must be \"" + want + "\" for " + jsonNumber(measured) + " mm (got \"" +
                      category.string() + "\")");
    }
}

Finding readFinding(const JsonValue& j) {
    j.expectKeys({"number", "position_mm", "measure_mm", "size_mm", "category", "centerline_mm",
                  "note", "view", "key_image"});
    Finding f;
    f.number = int(j["number"].integer(1, kMaxFindingNumber));
    f.positionMm = j["position_mm"].vec3(-kMaxMm, kMaxMm);
    if (j.has("measure_mm")) {
        const JsonValue m = j["measure_mm"];
        if (!m.isArray() || m.size() != 2) m.fail("must be two points [[x, y, z], [x, y, z]]");
        f.measureMm =
            std::make_pair(m[size_t(0)].vec3(-kMaxMm, kMaxMm), m[size_t(1)].vec3(-kMaxMm, kMaxMm));
    }
    checkSize(j, f);
    if (j.has("centerline_mm")) f.centerlineMm = j["centerline_mm"].number(0.0, kMaxMm);
    if (j.has("note")) f.note = j["note"].string();
    if (j.has("view")) f.view = readPoseJson(j["view"], false);
    if (j.has("key_image")) {
        // Here too when empty: the writer leaves the key out for no image.
        const JsonValue k = j["key_image"];
        f.keyImage = k.string();
        if (const auto m = keyImageProblem(f.keyImage)) k.fail(*m);
    }
    if (const auto p = checkFinding(f)) at(j, p->key).fail(p->message);
    return f;
}

// One polyline walked from its rectal end (header): the lower end first.
std::vector<glm::dvec3> fromRectum(const std::vector<glm::dvec3>& line) {
    if (line.back().z <= line.front().z) return {line.rbegin(), line.rend()};
    return line;
}

}  // namespace

SizeCategory sizeCategory(std::optional<double> sizeMm) {
    if (!sizeMm || !std::isfinite(*sizeMm)) return SizeCategory::Unmeasured;
    const double shown = std::round(*sizeMm * 10.0) / 10.0;
    if (shown < 6.0) return SizeCategory::Diminutive;
    if (shown < 10.0) return SizeCategory::Small;
    return SizeCategory::Large;
}

namespace {
// Each category's name in files and its text for people, in the enum's order.
struct CategoryWords {
    const char *name, *text;
};
constexpr CategoryWords kCategoryWords[] = {{"unmeasured", "not measured"},
                                            {"diminutive", "under 6 mm"},
                                            {"small", "6 to 9 mm"},
                                            {"large", "10 mm or more"}};
}  // namespace

const char* sizeCategoryName(SizeCategory c) { return kCategoryWords[int(c)].name; }
const char* sizeCategoryText(SizeCategory c) { return kCategoryWords[int(c)].text; }

std::optional<double> Finding::sizeMm() const {
    if (!measureMm) return std::nullopt;
    return glm::length(measureMm->second - measureMm->first);
}

int Findings::nextNumber() const {
    int highest = 0;
    for (const Finding& f : findings) highest = std::max(highest, f.number);
    return highest + 1;
}

const Finding* Findings::find(int number) const {
    for (const Finding& f : findings) {
        if (f.number == number) return &f;
    }
    return nullptr;
}

Finding* Findings::find(int number) {
    return const_cast<Finding*>(std::as_const(*this).find(number));
}

std::string sizeText(const Finding& f) {
    const std::optional<double> size = f.sizeMm();
    if (!size) return sizeCategoryText(SizeCategory::Unmeasured);
    char s[64];
    std::snprintf(s, sizeof s, "%.1f mm (%s)", *size, sizeCategoryText(f.category()));
    return s;
}

void writeFindings(const Findings& findings, const fs::path& file) {
    std::map<int, size_t> seen;  // number -> index
    std::string text = "{\n  \"format\": \"leapscope-findings\",\n  \"version\": " +
                       std::to_string(kFindingsVersion) +
                       ",\n  \"volume\": " + jsonString(findings.volume) + ",\n  \"findings\": [";
    for (size_t i = 0; i < findings.findings.size(); ++i) {
        const Finding& f = findings.findings[i];
        const std::string where = "findings[" + std::to_string(i) + "].";
        if (const auto p = checkFinding(f)) {
            throw FileError(file, where + p->key + ": cannot write: " + p->message);
        }
        if (const auto [it, fresh] = seen.emplace(f.number, i); !fresh) {
            throw FileError(file, where + "number: cannot write: " + std::to_string(f.number) +
                                      " is also findings[" + std::to_string(it->second) +
                                      "]'s number");
        }
        text += (i == 0 ? "\n" : ",\n") + findingText(f);
    }
    text += findings.findings.empty() ? "]\n}\n" : "\n  ]\n}\n";
    writeFileAtomic(file, text);
}

Findings readFindings(const fs::path& file) {
    const JsonFile json(file);
    const JsonValue root = json.root();
    root.expectKeys({"format", "version", "volume", "findings"});
    expectFormat(root, "leapscope-findings", kFindingsVersion);
    Findings out;
    if (root.has("volume")) out.volume = root["volume"].string();
    const JsonValue list = root["findings"];
    std::map<int, size_t> seen;  // number -> index
    for (size_t i = 0; i < list.size(); ++i) {
        Finding f = readFinding(list[i]);
        if (const auto [it, fresh] = seen.emplace(f.number, i); !fresh) {
            list[i]["number"].fail(std::to_string(f.number) + " is also findings[" +
                                   std::to_string(it->second) + "]'s number");
        }
        out.findings.push_back(std::move(f));
    }
    return out;
}

fs::path defaultFindingsFile(const fs::path& input) {
    if (input.empty()) return "leapscope-colon.findings.json";
    fs::path p = input;
    if (!p.has_filename()) p = p.parent_path();  // "scans/ct/"
    std::string name = p.filename().string();
    std::error_code ec;
    if (!fs::is_directory(p, ec)) {
        const std::string gz = ".nii.gz";
        const bool niiGz = name.size() > gz.size() && name.ends_with(gz);
        name = niiGz ? name.substr(0, name.size() - gz.size()) : p.stem().string();
    }
    return p.parent_path() / (name + ".findings.json");
}

std::string keyImageName(const fs::path& findingsFile, int number) {
    char digits[16];
    std::snprintf(digits, sizeof digits, "%03d", number);
    return findingsFile.stem().string() + "-" + digits + ".png";
}

std::optional<double> distanceFromRectumMm(const std::vector<glm::dvec3>& centerlineMm,
                                           const glm::dvec3& p) {
    if (centerlineMm.size() < 2) return std::nullopt;
    const std::vector<glm::dvec3> line = fromRectum(centerlineMm);
    double arc = 0.0, best = std::numeric_limits<double>::infinity(), bestArc = 0.0;
    for (size_t i = 0; i + 1 < line.size(); ++i) {
        const glm::dvec3 a = line[i], ab = line[i + 1] - a;
        const double len2 = glm::dot(ab, ab);
        const double u = len2 > 0.0 ? std::clamp(glm::dot(p - a, ab) / len2, 0.0, 1.0) : 0.0;
        const double d = glm::length(a + u * ab - p);
        if (d < best) {
            best = d;
            bestArc = arc + u * std::sqrt(len2);
        }
        arc += std::sqrt(len2);
    }
    return bestArc;
}

int FindingsCheck::found() const {
    return int(std::count_if(polyps.begin(), polyps.end(),
                             [](const PolypResult& p) { return !p.findings.empty(); }));
}

int FindingsCheck::missed() const { return int(polyps.size()) - found(); }

FindingsCheck checkFindings(const Findings& findings, const ColonTruth& truth) {
    FindingsCheck check;
    for (const ColonTruth::Polyp& p : truth.polyps) check.polyps.push_back({p, {}});
    for (const Finding& f : findings.findings) {
        // Of the polyps within reach, the one whose surface is nearest: a mark on a large
        // polyp's wall is nearer a small neighbour's centre than its own.
        FindingsCheck::PolypResult* match = nullptr;
        double nearest = std::numeric_limits<double>::infinity();
        for (FindingsCheck::PolypResult& r : check.polyps) {
            const double d = glm::length(f.positionMm - r.polyp.centerMm);
            if (d <= r.polyp.radiusMm + kMatchMarginMm && d - r.polyp.radiusMm < nearest) {
                nearest = d - r.polyp.radiusMm;
                match = &r;
            }
        }
        if (match) {
            match->findings.push_back(f.number);
        } else {
            check.falseMarks.push_back(f.number);
        }
    }
    return check;
}

}  // namespace leapscope
