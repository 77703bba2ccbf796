#include "app/volume_info.h"

#include <nlohmann/json.hpp>

#include <algorithm>
#include <bit>
#include <cstdint>
#include <cstdio>
#include <sstream>
#include <system_error>
#include <type_traits>
#include <vector>

namespace leapscope {

namespace {

// Keys in the order the documentation lists them, not sorted.
using json = nlohmann::ordered_json;

// Order-preserving 32-bit keys: key(a) < key(b) exactly when a < b, so the order statistics of
// the keys are those of the values. Floats: flip every bit of a negative number (larger
// magnitudes then sort first), only the sign bit of a positive one. The volume's f32 voxels
// are sanitized, so there is no NaN to misplace.
uint32_t orderKey(uint8_t v) { return v; }
uint32_t orderKey(uint16_t v) { return v; }
uint32_t orderKey(int16_t v) { return static_cast<uint32_t>(int32_t(v) + 32768); }
uint32_t orderKey(float v) {
    const uint32_t b = std::bit_cast<uint32_t>(v);
    return (b & 0x80000000u) ? ~b : (b | 0x80000000u);
}

template <typename T>
double valueOfKey(uint32_t k) {
    if constexpr (std::is_same_v<T, float>) {
        return std::bit_cast<float>((k & 0x80000000u) ? (k & 0x7FFFFFFFu) : ~k);
    } else if constexpr (std::is_same_v<T, int16_t>) {
        return double(int32_t(k) - 32768);
    } else {
        return double(k);
    }
}

// The position, within a histogram, of the element at sorted position `rank`: the bin, with
// `rank` made relative to that bin.
uint32_t binOfRank(const std::vector<int64_t>& histogram, int64_t& rank) {
    uint32_t b = 0;
    while (rank >= histogram[b]) rank -= histogram[b++];
    return b;
}

// The values at 0-based positions `ranks` of the sorted voxels, exactly, without sorting or
// copying them (an f32 CT volume can be gigabytes): a histogram of the keys' high 16 bits finds
// each rank's bin, a second pass histograms the low 16 bits of the voxels in those bins only.
// 16-bit and 8-bit keys have no high bits, so they need the second pass alone.
template <typename T>
std::vector<double> valuesAtRanks(const T* v, int64_t n, const std::vector<int64_t>& ranks) {
    constexpr size_t kBins = 65536;
    std::vector<int64_t> high(kBins, 0);
    if constexpr (sizeof(T) <= 2) {
        high[0] = n;
    } else {
        for (int64_t i = 0; i < n; ++i) ++high[orderKey(v[i]) >> 16];
    }
    std::vector<uint32_t> bins(ranks.size());
    std::vector<int64_t> within(ranks);
    std::vector<int> slot(kBins, -1);  // a high bin's low histogram, or -1
    std::vector<std::vector<int64_t>> low;
    for (size_t q = 0; q < ranks.size(); ++q) {
        bins[q] = binOfRank(high, within[q]);
        if (slot[bins[q]] < 0) {
            slot[bins[q]] = static_cast<int>(low.size());
            low.emplace_back(kBins, 0);
        }
    }
    for (int64_t i = 0; i < n; ++i) {
        const uint32_t k = orderKey(v[i]);
        if (const int s = slot[k >> 16]; s >= 0) ++low[s][k & 0xFFFFu];
    }
    std::vector<double> values;
    for (size_t q = 0; q < ranks.size(); ++q) {
        const uint32_t lowBin = binOfRank(low[slot[bins[q]]], within[q]);
        values.push_back(valueOfKey<T>((bins[q] << 16) | lowBin));
    }
    return values;
}

json vec3Json(const glm::dvec3& v) { return {v.x, v.y, v.z}; }
json dimsJson(const glm::i64vec3& d) { return {d.x, d.y, d.z}; }

json rowMajor(const glm::dmat3& m) {
    json a = json::array();
    for (int r = 0; r < 3; ++r) {
        for (int c = 0; c < 3; ++c) a.push_back(m[c][r]);
    }
    return a;
}

std::string number(double v) {
    std::ostringstream s;
    s << v;
    return s.str();
}

std::string triple(const glm::dvec3& v, const char* unit) {
    return number(v.x) + " x " + number(v.y) + " x " + number(v.z) + " " + unit;
}

std::string bytesText(uint64_t bytes) {
    const char* units[] = {"KiB", "MiB", "GiB", "TiB"};
    std::string text = std::to_string(bytes) + " bytes";
    double scaled = double(bytes);
    int u = -1;
    while (scaled >= 1024.0 && u < 3) scaled /= 1024.0, ++u;
    if (u < 0) return text;
    char buf[32];
    std::snprintf(buf, sizeof buf, " (%.1f %s)", scaled, units[u]);
    return text + buf;
}

// One labelled line: labels padded so that the values line up.
void line(std::ostringstream& o, const std::string& label, const std::string& value) {
    std::string padded = label;
    padded.resize(std::max<size_t>(label.size() + 1, 13), ' ');
    o << padded << value << "\n";
}

// A 3x3 matrix as three rows under one label; fixed decimals keep the columns aligned, and
// rounding noise (6e-17) and negative zeros read as the 0 they are.
void matrixLines(std::ostringstream& o, const std::string& label, const glm::dmat3& m,
                 const std::string& remark) {
    for (int r = 0; r < 3; ++r) {
        std::string row;
        for (int c = 0; c < 3; ++c) {
            char buf[32];
            std::snprintf(buf, sizeof buf, "%10.6f", m[c][r]);
            std::string cell = buf;
            if (cell == " -0.000000") cell = "  0.000000";
            row += cell;
        }
        if (r == 0 && !remark.empty()) row += "   " + remark;
        line(o, r == 0 ? label : "", row);
    }
}

}  // namespace

void checkInputExists(const std::filesystem::path& input) {
    std::error_code ec;
    if (!std::filesystem::exists(input, ec)) throw FileError(input, "does not exist");
}

LoadedVolume readVolumeInput(const std::filesystem::path& input, const VolumeLoadOptions& options) {
    checkInputExists(input);
    LoadedVolume loaded = readVolume(input, options);
    if (!options.seriesUid.empty() && loaded.seriesUid.empty()) {
        throw VolumeFileError(input, "series " + options.seriesUid +
                                         " was asked for, but this is a " + loaded.format +
                                         " file: only DICOM input has series");
    }
    return loaded;
}

VoxelStatistics voxelStatistics(const Volume& volume) {
    const int64_t n = volume.voxelCount();
    VoxelStatistics stats;
    if (n <= 0) return stats;
    // Nearest rank: the ceil(p * n / 100)-th smallest value, at 0-based position rank - 1.
    std::vector<int64_t> ranks = {0, n - 1};
    for (int p : kInfoPercentiles) ranks.push_back(std::max<int64_t>((p * n + 99) / 100 - 1, 0));
    const std::vector<double> values = dispatchVoxelType(volume.type(), [&](auto* tag) {
        using T = std::remove_pointer_t<decltype(tag)>;
        return valuesAtRanks(volume.data<T>(), n, ranks);
    });
    stats.min = values[0];
    stats.max = values[1];
    for (size_t i = 0; i < kInfoPercentiles.size(); ++i) stats.percentiles[i] = values[i + 2];
    return stats;
}

std::string infoJson(const LoadedVolume& loaded, const VoxelStatistics& stats) {
    const Volume& v = loaded.volume;
    json j;
    j["format"] = loaded.format;
    j["series_uid"] = loaded.seriesUid.empty() ? json(nullptr) : json(loaded.seriesUid);
    j["dims"] = dimsJson(v.dims());
    j["type"] = voxelTypeName(v.type());
    j["spacing"] = vec3Json(v.spacing());
    j["origin"] = vec3Json(v.origin());
    j["direction"] = rowMajor(v.direction());
    j["range"] = {{"min", stats.min}, {"max", stats.max}};
    json p = json::object();
    for (size_t i = 0; i < kInfoPercentiles.size(); ++i) {
        p["p" + std::to_string(kInfoPercentiles[i])] = stats.percentiles[i];
    }
    j["percentiles"] = p;
    j["bytes"] = v.byteCount();
    j["notes"] = loaded.notes;
    return j.dump(2) + "\n";
}

std::string infoText(const std::string& input, const LoadedVolume& loaded,
                     const VoxelStatistics& stats) {
    const Volume& v = loaded.volume;
    std::ostringstream o;
    line(o, "input", input);
    line(o, "format", loaded.format);
    if (!loaded.seriesUid.empty()) line(o, "series", loaded.seriesUid);
    const glm::i64vec3 d = v.dims();
    line(o, "dims",
         std::to_string(d.x) + " x " + std::to_string(d.y) + " x " + std::to_string(d.z) +
             " voxels (" + std::to_string(v.voxelCount()) + ")");
    line(o, "voxel type", voxelTypeName(v.type()));
    line(o, "spacing", triple(v.spacing(), "mm"));
    const glm::dvec3 org = v.origin();
    line(o, "origin",
         "(" + number(org.x) + ", " + number(org.y) + ", " + number(org.z) +
             ") mm, the centre of the first voxel");
    matrixLines(o, "direction", v.direction(),
                v.placement().axisAligned() ? "axis-aligned"
                                            : "columns: the i, j, k axes in the world (LPS)");
    line(o, "range", number(stats.min) + " to " + number(stats.max));
    std::string p;
    for (size_t i = 0; i < kInfoPercentiles.size(); ++i) {
        p += (i ? ", p" : "p") + std::to_string(kInfoPercentiles[i]) + " " +
             number(stats.percentiles[i]);
    }
    line(o, "percentiles", p);
    line(o, "memory", bytesText(v.byteCount()));
    for (const std::string& n : loaded.notes) line(o, "note", n);
    return o.str();
}

std::string seriesJson(const DicomScan& scan) {
    json a = json::array();
    for (const DicomSeriesSummary& s : scan.series) {
        json j;
        j["series_uid"] = s.uid;
        j["modality"] = s.modality;
        j["description"] = s.description;
        j["images"] = s.images;
        j["dims"] = dimsJson(s.dims);
        j["spacing"] = vec3Json(s.spacing);
        j["orientation"] = rowMajor(s.orientation);
        if (!s.problem.empty()) j["problem"] = s.problem;
        a.push_back(std::move(j));
    }
    return a.dump(2) + "\n";
}

std::string seriesText(const std::string& input, const DicomScan& scan) {
    std::ostringstream o;
    o << input << ": " << scan.series.size() << " series in " << scan.files << " files looked at";
    if (scan.ignoredFiles > 0) {
        o << ", " << scan.ignoredFiles << " ignored (not DICOM, or DICOM without an image)";
    }
    o << "\n";
    for (const DicomSeriesSummary& s : scan.series) {
        o << "\n";
        line(o, "series", s.uid);
        line(o, "modality", s.modality);
        line(o, "description", s.description.empty() ? "(none)" : s.description);
        line(o, "images", std::to_string(s.images));
        line(o, "dims",
             std::to_string(s.dims.x) + " x " + std::to_string(s.dims.y) + " x " +
                 std::to_string(s.dims.z) + " (columns x rows x slices)");
        line(o, "spacing", triple(s.spacing, "mm"));
        matrixLines(o, "orientation", s.orientation, "columns: row, column, slice normal (LPS)");
        if (!s.problem.empty()) line(o, "problem", "not a volume: " + s.problem);
    }
    return o.str();
}

}  // namespace leapscope
