#include "app/findings_command.h"

#include "app/command_options.h"
#include "app/findings.h"
#include "app/scene.h"
#include "datasets/colon_cache.h"
#include "renderer/util/atomic_file.h"

#include <nlohmann/json.hpp>

#include <cstdio>
#include <filesystem>
#include <ostream>
#include <stdexcept>

namespace leapscope {

namespace {

namespace fs = std::filesystem;
using nlohmann::json;

constexpr const char* kFindingsFooter =
    R"(Lists each finding of a findings file (see README.md, "Findings"): its number, position
(mm, patient LPS), distance along the centreline from the rectum, size (the measured largest
diameter) and category (C-RADS: under 6 mm, 6 to 9 mm, 10 mm or more), note and key image.
--check matches the findings against the ground-truth polyps of the synthetic colon: a finding
within a polyp's radius plus 2 mm of its centre found it (one within reach of several, the
one whose surface is nearest); it prints the polyps found (with the findings and their sizes against the true
diameter), those missed, the false marks and a summary. The truth is the built-in colon's, or
with --scene that of the scene's generated colon; a scene without one is refused (exit 2).
Examples:
  leapscope findings leapscope-colon.findings.json
  leapscope findings --check leapscope-colon.findings.json --json check.json
  leapscope findings --check ct.findings.json --scene colon-seed2.json
)";

// "1 polyp", "2 polyps".
std::string count(size_t n, const std::string& noun) {
    return std::to_string(n) + " " + noun + (n == 1 ? "" : "s");
}

std::string point(const glm::dvec3& p) {
    char s[96];
    std::snprintf(s, sizeof s, "(%.1f, %.1f, %.1f) mm", p.x, p.y, p.z);
    return s;
}

void printListing(const fs::path& file, const Findings& all, std::ostream& out) {
    out << file.string() << ": " << all.findings.size() << " finding"
        << (all.findings.size() == 1 ? "" : "s") << (all.volume.empty() ? "" : " in " + all.volume)
        << "\n";
    for (const Finding& f : all.findings) {
        out << "  " << f.number << ": at " << point(f.positionMm);
        if (f.centerlineMm) {
            char s[64];
            std::snprintf(s, sizeof s, ", %.0f mm from the rectum", *f.centerlineMm);
            out << s;
        }
        out << ", " << sizeText(f);
        // As JSON spells it: one line, whatever the note holds.
        if (!f.note.empty()) out << ", note " << json(f.note).dump();
        if (!f.keyImage.empty()) {
            std::error_code ec;
            const bool present = fs::is_regular_file(file.parent_path() / f.keyImage, ec);
            out << ", key image " << f.keyImage << (present ? "" : " (missing)");
        }
        out << "\n";
    }
}

// The built-in colon's truth from the cache without its volume when it is there; else the
// colon (or the scene) is loaded.
ColonTruth loadTruth(const std::string& sceneFile, std::ostream& err) {
    if (sceneFile.empty()) {
        if (std::optional<ColonTruth> cached = cachedColonTruth(ColonParams{})) return *cached;
    }
    Scene s = loadSceneOrColon(sceneFile, "", err);
    if (!s.truth) {
        throw std::runtime_error(sceneFile +
                                 " has no ground truth: only a scene whose volume is the "
                                 "colon generator has polyps to check against");
    }
    return std::move(*s.truth);
}

// A finding's number and size, for the check's report.
// A number the check returned: always one of the findings.
const Finding& byNumber(const Findings& all, int number) {
    if (const Finding* f = all.find(number)) return *f;
    throw std::logic_error("findings check: no finding " + std::to_string(number));
}

void printCheck(const Findings& all, const FindingsCheck& c, std::ostream& out) {
    char line[160];
    out << "found " << c.found() << " of " << count(c.polyps.size(), "polyp") << ":\n";
    for (size_t i = 0; i < c.polyps.size(); ++i) {
        const FindingsCheck::PolypResult& p = c.polyps[i];
        if (p.findings.empty()) continue;
        std::snprintf(line, sizeof line, "  polyp %zu at %s, %.1f mm across:", i + 1,
                      point(p.polyp.centerMm).c_str(), 2.0 * p.polyp.radiusMm);
        out << line;
        for (size_t k = 0; k < p.findings.size(); ++k) {
            out << (k == 0 ? " " : "; ") << "finding " << p.findings[k] << ", "
                << sizeText(byNumber(all, p.findings[k]));
        }
        out << "\n";
    }
    out << "missed " << count(c.missed(), "polyp") << (c.missed() > 0 ? ":" : "") << "\n";
    for (size_t i = 0; i < c.polyps.size(); ++i) {
        const FindingsCheck::PolypResult& p = c.polyps[i];
        if (!p.findings.empty()) continue;
        std::snprintf(line, sizeof line, "  polyp %zu at %s, %.1f mm across\n", i + 1,
                      point(p.polyp.centerMm).c_str(), 2.0 * p.polyp.radiusMm);
        out << line;
    }
    out << count(c.falseMarks.size(), "false mark") << (c.falseMarks.empty() ? "" : ":") << "\n";
    for (int n : c.falseMarks) {
        const Finding& f = byNumber(all, n);
        out << "  finding " << n << " at " << point(f.positionMm) << ", " << sizeText(f) << "\n";
    }
    out << "summary: " << c.found() << " of " << count(c.polyps.size(), "polyp") << " found, "
        << c.missed() << " missed, " << count(c.falseMarks.size(), "false mark") << "\n";
}

json sizeJson(const Finding& f) { return f.sizeMm() ? json(*f.sizeMm()) : json(nullptr); }

json checkJson(const std::string& file, const Findings& all, const FindingsCheck& c) {
    const auto vec = [](const glm::dvec3& v) { return json::array({v.x, v.y, v.z}); };
    json j;
    j["findings_file"] = file;
    j["polyps"] = json::array();
    for (const FindingsCheck::PolypResult& p : c.polyps) {
        json matched = json::array();
        for (int n : p.findings) {
            matched.push_back({{"number", n}, {"size_mm", sizeJson(byNumber(all, n))}});
        }
        j["polyps"].push_back({{"center_mm", vec(p.polyp.centerMm)},
                               {"diameter_mm", 2.0 * p.polyp.radiusMm},
                               {"found", !p.findings.empty()},
                               {"findings", matched}});
    }
    j["false_marks"] = json::array();
    for (int n : c.falseMarks) {
        const Finding& f = byNumber(all, n);
        j["false_marks"].push_back(
            {{"number", n}, {"position_mm", vec(f.positionMm)}, {"size_mm", sizeJson(f)}});
    }
    j["summary"] = {{"polyps", c.polyps.size()},
                    {"found", c.found()},
                    {"missed", c.missed()},
                    {"false_marks", c.falseMarks.size()}};
    return j;
}

struct FindingsCommand : Command {
    std::string file, scene, jsonPath;
    bool check = false;

    CLI::App* add(CLI::App& root) override {
        CLI::App* app = root.add_subcommand(
            "findings",
            "List a findings file; with --check, match it against the synthetic colon's polyps");
        app->add_option("file", file, "Findings file (JSON, as the window saves it)")->required();
        CLI::Option* c = app->add_flag(
            "--check", check,
            "Match the findings against the ground-truth polyps: found, missed, false marks");
        app->add_option("--scene", scene,
                        "With --check: a scene whose volume is the colon generator, for its "
                        "truth (default: the built-in colon)")
            ->needs(c);
        app->add_option("--json", jsonPath, "With --check: write the check as JSON here")->needs(c);
        app->footer(kFindingsFooter);
        return app;
    }

    int run(std::ostream& out, std::ostream& err) override {
        checkOutput(jsonPath, false);
        for (const std::string& input : {file, scene}) {
            std::error_code ec;
            if (!jsonPath.empty() && !input.empty() &&
                fs::weakly_canonical(jsonPath, ec) == fs::weakly_canonical(input, ec)) {
                throw CLI::ValidationError("--json", jsonPath +
                                                         " is an input of the check: it "
                                                         "would be overwritten");
            }
        }
        const Findings all = readFindings(file);
        if (!check) {
            printListing(file, all, out);
            return kExitOk;
        }
        const FindingsCheck c = checkFindings(all, loadTruth(scene, err));
        out << file << " against the ground truth of "
            << (scene.empty() ? "the built-in colon" : scene) << ":\n";
        printCheck(all, c, out);
        if (!jsonPath.empty()) {
            writeFileAtomic(jsonPath, checkJson(file, all, c).dump(2) + "\n");
            out << "wrote " << jsonPath << "\n";
        }
        return kExitOk;
    }
};

}  // namespace

std::unique_ptr<Command> makeFindingsCommand() { return std::make_unique<FindingsCommand>(); }

}  // namespace leapscope
