// Findings: what a reader marks on the wall while reading a scan (a polyp, its largest
// diameter, a note), kept in a versioned JSON file with a key image each, and, for the synthetic
// colon, matched against the ground-truth polyps (a practice case with an answer key).
//
//   {"format": "leapscope-findings", "version": 1,
//    "volume": "colon (synthetic, seed 1)",                  (what was read; informational)
//    "findings": [
//      {"number": 1,
//       "position_mm": [x, y, z],                            (world mm, on the wall)
//       "measure_mm": [[x, y, z], [x, y, z]],                (optional: the diameter's two ends)
//       "size_mm": 7.4,                                      (with measure_mm: their distance)
//       "category": "small",                                 (from size_mm, see below)
//       "centerline_mm": 412.0,                              (optional: from the rectum)
//       "note": "sessile, fold 12",
//       "view": {"position": [x, y, z], "orientation": [w, x, y, z], "fov_deg": 70},
//                                                             (optional: the camera that marked it)
//       "key_image": "colon.findings-001.png"}               (optional: beside the file)
//    ]}
//
// Numbers are unique and positive; findings are listed in the order they were marked.
#pragma once

#include "datasets/synthetic.h"
#include "navigation/recorded_path.h"

#include <glm/vec3.hpp>

#include <filesystem>
#include <optional>
#include <string>
#include <vector>

namespace leapscope {

constexpr int kFindingsVersion = 1;

// The size categories of CT colonography reporting (C-RADS): diminutive polyps (under 6 mm) are
// not reported alone, small ones (6 to 9 mm) are followed up, large ones (10 mm and more) go to
// colonoscopy. A size is rounded to the nearest 0.1 mm before it is categorised, as it is shown.
enum class SizeCategory { Unmeasured, Diminutive, Small, Large };
SizeCategory sizeCategory(std::optional<double> sizeMm);
// "unmeasured", "diminutive", "small", "large"; and "not measured", "under 6 mm", "6 to 9 mm",
// "10 mm or more" for people.
const char* sizeCategoryName(SizeCategory c);
const char* sizeCategoryText(SizeCategory c);

struct Finding {
    int number = 0;
    glm::dvec3 positionMm{0.0};
    std::optional<std::pair<glm::dvec3, glm::dvec3>> measureMm;  // the largest diameter
    std::optional<double> centerlineMm;  // distance along the centreline from the rectum
    std::string note;
    std::optional<PathPose> view;  // the camera it was marked from (t unused)
    std::string keyImage;          // file name in the findings file's folder; empty for none

    std::optional<double> sizeMm() const;  // the measurement's length
    SizeCategory category() const { return sizeCategory(sizeMm()); }
};

// "7.4 mm (6 to 9 mm)", or "not measured": how a finding's size is shown everywhere.
std::string sizeText(const Finding& finding);

struct Findings {
    std::string volume;  // what was read, for the reader of the file
    std::vector<Finding> findings;

    int nextNumber() const;     // one past the highest number
    Finding* find(int number);  // null when there is none
    const Finding* find(int number) const;
};

// Writing validates like reading (a written file always reads back) and is atomic
// (renderer/util/atomic_file.h). Reading checks every value (renderer/util/json_reader.h): the
// format, a known version, no unknown or repeated key, finite positions, numbers unique and in
// [1, 99999], size_mm and category present exactly with measure_mm and agreeing with it (to
// 0.05 mm), a unit orientation, fov_deg in (0, 180), a key_image that is a plain file name (no
// folder part, no "..", so it can never point outside the findings file's folder). Both throw
// FileError naming the file and the problem, e.g. "f.json: findings[2].size_mm: must be ...".
void writeFindings(const Findings& findings, const std::filesystem::path& file);
Findings readFindings(const std::filesystem::path& file);

// Where a volume's findings go by default: beside the volume ("ct.nrrd" -> "ct.findings.json",
// a DICOM folder "scans/ct" -> "scans/ct.findings.json", a scene file's generated volume beside
// the scene file); the built-in colon's in the current folder as "leapscope-colon.findings.json".
// `input` is the scene file or volume the user named, empty for the built-in colon.
std::filesystem::path defaultFindingsFile(const std::filesystem::path& input);

// Key image file names: "<findings file stem>-<number, 3 digits>.png", e.g.
// "colon.findings-001.png" for colon.findings.json.
std::string keyImageName(const std::filesystem::path& findingsFile, int number);

// The distance along a centreline polyline from its rectal end to the point of it nearest to p
// (the nearest point on a segment, not only a vertex). The rectal end is the lower of the two
// ends (smaller z: LPS, z to the head); the synthetic colon's centreline runs caecum to rectum,
// so that is its last point. nullopt for a line of fewer than two points.
std::optional<double> distanceFromRectumMm(const std::vector<glm::dvec3>& centerlineMm,
                                           const glm::dvec3& p);

// A finding matches a polyp when it lies within the polyp's radius plus kMatchMarginMm of its
// centre; a finding within reach of several matches the nearest (the one whose surface, at its
// radius from the centre, is nearest: a mark on a large polyp's wall may be nearer the centre of
// a small polyp beside it than its own).
constexpr double kMatchMarginMm = 2.0;
struct FindingsCheck {
    struct PolypResult {
        ColonTruth::Polyp polyp;
        std::vector<int> findings;  // the numbers that matched it; empty: missed
    };
    std::vector<PolypResult> polyps;  // in the truth's order
    std::vector<int> falseMarks;      // findings that match no polyp
    int found() const;
    int missed() const;
};
FindingsCheck checkFindings(const Findings& findings, const ColonTruth& truth);

}  // namespace leapscope
