// Scene files (app/scene.cpp: loadScene): the input as scene.json, loaded, with whatever volume
// file it names among the scratch folder's (none: a named file is missing).
//
// Two kinds of valid scene are skipped, because what they cost is the user's to choose and not
// a fault: a generator of more than 2^18 voxels or the colon generator (seconds of work each,
// tested in datasets_*_test.cpp), and a volume file outside the scratch folder (an absolute path
// or one with "..": "/" would scan the machine for DICOM files). They are recognised with
// nlohmann::json, the parser under leapscope's strict reader; input it refuses is loaded as it is.
#include "app/scene.h"
#include "tests/fuzz/fuzz_target.h"

#include <nlohmann/json.hpp>

namespace {

bool costsTheUsersChoice(const uint8_t* data, size_t size) {
    const nlohmann::json j = nlohmann::json::parse(data, data + size, nullptr, false);
    if (j.is_discarded() || !j.is_object() || !j.contains("volume")) return false;
    const nlohmann::json& v = j["volume"];
    if (!v.is_object()) return false;
    if (v.contains("file") && v["file"].is_string()) {
        const std::string f = v["file"].get<std::string>();
        return f.empty() || f[0] == '/' || f.find("..") != std::string::npos;
    }
    if (!v.contains("generator")) return false;
    if (v["generator"] == "colon") return true;
    if (!v.contains("dims")) return false;  // the defaults are at most 64^3
    const nlohmann::json& d = v["dims"];
    if (!d.is_array() || d.size() != 3) return false;
    double voxels = 1.0;
    for (const nlohmann::json& n : d) {
        if (!n.is_number()) return false;
        voxels *= n.get<double>();
    }
    return !(voxels <= double(1 << 18));
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
    using namespace leapscope;
    if (costsTheUsersChoice(data, size)) return 0;
    fuzz::clearScratch();
    const fuzz::fs::path file = fuzz::writeScratch("scene.json", {data, size});
    fuzz::readsOrRefuses([&] { loadScene(file); });
    return 0;
}
