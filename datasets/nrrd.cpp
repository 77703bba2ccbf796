// NRRD reading and writing (http://teem.sourceforge.net/nrrd/format.html), the subset described
// in volume_io.h.
#include "datasets/detail/io_common.h"

#include <cmath>
#include <cstdio>
#include <map>
#include <memory>
#include <optional>
#include <utility>

namespace leapscope {

using namespace detail;

namespace {

constexpr const char* kSupportedTypes = "leapscope reads uint8, uint16, int16 and float";

struct TypeName {
    const char* name;
    std::optional<VoxelType> type;  // empty: a valid NRRD type that leapscope does not read
};

// Every spelling the NRRD format defines, so that a valid but unsupported type gets a message
// saying so rather than "unknown".
const TypeName kTypeNames[] = {
    {"uchar", VoxelType::U8},
    {"unsigned char", VoxelType::U8},
    {"uint8", VoxelType::U8},
    {"uint8_t", VoxelType::U8},
    {"ushort", VoxelType::U16},
    {"unsigned short", VoxelType::U16},
    {"unsigned short int", VoxelType::U16},
    {"uint16", VoxelType::U16},
    {"uint16_t", VoxelType::U16},
    {"short", VoxelType::I16},
    {"short int", VoxelType::I16},
    {"signed short", VoxelType::I16},
    {"signed short int", VoxelType::I16},
    {"int16", VoxelType::I16},
    {"int16_t", VoxelType::I16},
    {"float", VoxelType::F32},
    {"signed char", {}},
    {"int8", {}},
    {"int8_t", {}},
    {"int", {}},
    {"signed int", {}},
    {"int32", {}},
    {"int32_t", {}},
    {"uint", {}},
    {"unsigned int", {}},
    {"uint32", {}},
    {"uint32_t", {}},
    {"longlong", {}},
    {"long long", {}},
    {"long long int", {}},
    {"signed long long", {}},
    {"signed long long int", {}},
    {"int64", {}},
    {"int64_t", {}},
    {"ulonglong", {}},
    {"unsigned long long", {}},
    {"unsigned long long int", {}},
    {"uint64", {}},
    {"uint64_t", {}},
    {"double", {}},
    {"block", {}},
};

VoxelType parseType(const fs::path& file, std::string_view value) {
    std::string norm;
    for (auto w : splitWords(value)) {
        if (!norm.empty()) norm += ' ';
        norm += toLower(w);
    }
    for (const TypeName& t : kTypeNames) {
        if (norm != t.name) continue;
        if (!t.type) fail(file, "unsupported type '" + norm + "' (" + kSupportedTypes + ")");
        return *t.type;
    }
    fail(file, "unknown type " + quoteForMessage(value) + " (" + kSupportedTypes + ")");
}

const char* typeNameForWriting(VoxelType type) {
    switch (type) {
        case VoxelType::U8:
            return "uint8";
        case VoxelType::U16:
            return "uint16";
        case VoxelType::I16:
            return "int16";
        case VoxelType::F32:
            return "float";
    }
    return "uint8";
}

// Header fields by identifier, lower case with spaces removed ("data file" and "datafile" are
// the same field).
class Fields {
  public:
    void add(const fs::path& file, std::string_view key, std::string_view value) {
        std::string id;
        for (char c : toLower(key)) {
            if (c != ' ') id += c;
        }
        if (!values_.emplace(id, std::string(value)).second) {
            fail(file, "field '" + std::string(trim(key)) + "' appears twice");
        }
    }
    const std::string* find(const std::string& id) const {
        const auto it = values_.find(id);
        return it == values_.end() ? nullptr : &it->second;
    }
    const std::string& require(const fs::path& file, const std::string& id,
                               const char* name) const {
        const std::string* v = find(id);
        if (!v) fail(file, std::string("required field '") + name + "' is missing");
        return *v;
    }

  private:
    std::map<std::string, std::string> values_;
};

// "(x,y,z)" vectors and "none" words, as in "space directions" and "space origin".
std::vector<std::optional<glm::dvec3>> parseVectors(const fs::path& file, const char* what,
                                                    std::string_view s) {
    std::vector<std::optional<glm::dvec3>> out;
    size_t i = 0;
    while (i < s.size()) {
        if (s[i] == ' ' || s[i] == '\t') {
            ++i;
            continue;
        }
        if (s[i] != '(') {
            size_t j = i;
            while (j < s.size() && s[j] != ' ' && s[j] != '\t') ++j;
            if (toLower(s.substr(i, j - i)) != "none") {
                fail(file, std::string(what) + " value " + quoteForMessage(s.substr(i, j - i)) +
                               " is not a vector like (1,0,0)");
            }
            out.push_back(std::nullopt);
            i = j;
            continue;
        }
        const size_t close = s.find(')', i);
        if (close == std::string_view::npos) {
            fail(file, std::string(what) + " " + quoteForMessage(s) + " has an unclosed '('");
        }
        std::string inner(s.substr(i + 1, close - i - 1));
        for (char& c : inner) c = c == ',' ? ' ' : c;
        const auto v = parseDoubles(file, what, inner, 3);
        out.push_back(glm::dvec3(v[0], v[1], v[2]));
        i = close + 1;
    }
    return out;
}

// Advances past `lines` newlines from `offset`; the NRRD "line skip".
uint64_t skipLines(const fs::path& header, const fs::path& file, uint64_t offset, int64_t lines) {
    if (lines == 0) return offset;
    std::unique_ptr<std::FILE, int (*)(std::FILE*)> f(std::fopen(file.c_str(), "rb"), &std::fclose);
    if (!f || fseeko(f.get(), off_t(offset), SEEK_SET) != 0) {
        fail(header, "cannot read the data file for 'line skip'");
    }
    for (int c; lines > 0 && (c = std::fgetc(f.get())) != EOF; ++offset) {
        if (c == '\n') --lines;
    }
    if (lines > 0) fail(header, "line skip passes the end of the data");
    return offset;
}

// Spacing and origin from "spacings" or "space directions", "space origin" or "axis mins".
VolumeGeometry parseGeometry(const fs::path& file, const Fields& fields, const glm::i64vec3& dims) {
    VolumeGeometry g;
    const std::string* spacings = fields.find("spacings");
    const std::string* directions = fields.find("spacedirections");
    if (spacings && directions) {
        fail(file, "both 'spacings' and 'space directions' are given; NRRD allows only one");
    }
    if (const std::string* sd = fields.find("spacedimension")) {
        if (parseInt(file, "space dimension", trim(*sd)) != 3) {
            fail(file, "space dimension " + std::string(trim(*sd)) +
                           " is not supported "
                           "(leapscope reads 3-D volumes only)");
        }
    }
    if (spacings) {
        const auto v = parseDoubles(file, "spacings", *spacings, 3);
        g.spacing = {v[0], v[1], v[2]};
    } else if (directions) {
        const auto v = parseVectors(file, "space directions", *directions);
        if (v.size() != 3) {
            fail(file, "space directions " + quoteForMessage(*directions) + " needs 3 vectors");
        }
        for (int a = 0; a < 3; ++a) {
            if (!v[a]) {
                fail(file, "space directions is 'none' for axis " + std::to_string(a) +
                               "; leapscope needs 3 spatial axes");
            }
            const glm::dvec3 d = *v[a];
            const std::string shown = std::string("(") + formatDouble(d.x) + "," +
                                      formatDouble(d.y) + "," + formatDouble(d.z) + ")";
            for (int b = 0; b < 3; ++b) {
                // Writers that go through a rotation matrix leave rounding noise off the
                // diagonal; anything larger is a real rotation.
                if (b != a && !(std::abs(d[b]) <= 1e-6 * std::abs(d[a]))) {
                    fail(file, "space directions are rotated or sheared (axis " +
                                   std::to_string(a) + " is " + shown +
                                   "); leapscope reads axis-aligned volumes only");
                }
            }
            g.spacing[a] = std::abs(d[a]);
            g.flip[a] = d[a] < 0.0;
        }
    }
    checkSpacing(file, spacings ? "spacings" : "space directions", g.spacing);

    if (const std::string* so = fields.find("spaceorigin")) {
        const auto v = parseVectors(file, "space origin", *so);
        if (v.size() != 1 || !v[0]) {
            fail(file, "space origin " + quoteForMessage(*so) + " needs one vector like (0,0,0)");
        }
        g.origin = *v[0];
    } else if (const std::string* am = fields.find("axismins")) {
        const auto v = parseDoubles(file, "axis mins", *am, 3);
        g.origin = {v[0], v[1], v[2]};
    }
    for (int a = 0; a < 3; ++a) {
        if (!std::isfinite(g.origin[a])) fail(file, "the origin is not finite");
        // A backwards axis is read reversed: the first stored voxel becomes the last.
        if (g.flip[a]) g.origin[a] -= double(dims[a] - 1) * g.spacing[a];
    }
    return g;
}

// The magic line, then the fields up to the blank line that separates an attached header from
// its data. Leaves `cursor` after that blank line, where attached data start.
Fields readFields(const fs::path& file, const HeaderText& h, LineCursor& cursor) {
    std::string_view line;
    if (!cursor.next(line, h.wholeFile) || line.size() != 8 || line.substr(0, 7) != "NRRD000" ||
        line[7] < '1' || line[7] > '5') {
        fail(file, "not a NRRD file: the first line is " +
                       quoteForMessage(line.substr(0, std::min<size_t>(line.size(), 40))) +
                       ", expected NRRD0001 to NRRD0005");
    }
    Fields fields;
    bool blankLine = false;
    while (cursor.next(line, h.wholeFile)) {
        if (line.empty()) {
            blankLine = true;
            break;
        }
        if (line[0] == '#') continue;
        const size_t colon = line.find(": ");
        const size_t pair = line.find(":=");
        if (pair != std::string_view::npos && (colon == std::string_view::npos || pair < colon)) {
            continue;  // a key/value pair: free-form metadata
        }
        if (colon == std::string_view::npos) {
            if (line.back() != ':') {
                fail(file, "line " + std::to_string(cursor.lineNumber()) + " " +
                               quoteForMessage(line) + " is not 'field: value'");
            }
            fields.add(file, line.substr(0, line.size() - 1), "");
        } else {
            const std::string_view key = line.substr(0, colon),
                                   value = trim(line.substr(colon + 2));
            fields.add(file, key, value);
            // "data file: LIST" is followed by file names, not fields; refused in locateData.
            const auto words = splitWords(value);
            if (fields.find("datafile") && !words.empty() && toLower(words[0]) == "list") break;
        }
    }
    if (!blankLine && !fields.find("datafile")) {
        if (!h.wholeFile) fail(file, "the header does not end within the first 1 MiB");
        fail(file, "the header has no blank line before the data and no 'data file' field");
    }
    return fields;
}

// Element type, dimension and sizes.
VolumeGrid parseGrid(const fs::path& file, const Fields& fields) {
    VolumeGrid grid;
    grid.type = parseType(file, fields.require(file, "type", "type"));
    const std::string& dimension = fields.require(file, "dimension", "dimension");
    if (parseInt(file, "dimension", trim(dimension)) != 3) {
        fail(file, "dimension " + dimension + " is not supported (leapscope reads 3-D volumes)");
    }
    const std::string& sizesText = fields.require(file, "sizes", "sizes");
    const auto sizeWords = splitWords(sizesText);
    if (sizeWords.size() != 3) fail(file, "sizes " + sizesText + " needs 3 values");
    for (int a = 0; a < 3; ++a) grid.dims[a] = parseInt(file, "sizes", sizeWords[a]);
    checkSizes(file, "sizes", grid.dims);
    checkedByteCount(file, grid.dims, grid.type);
    return grid;
}

// "encoding" (raw or gzip) and "endian" (required for voxels of more than one byte).
void parseEncoding(const fs::path& file, const Fields& fields, VoxelType type, DataLayout& layout) {
    const std::string encoding = toLower(trim(fields.require(file, "encoding", "encoding")));
    if (encoding == "gzip" || encoding == "gz") {
        layout.compressed = true;
    } else if (encoding == "ascii" || encoding == "text" || encoding == "txt" ||
               encoding == "hex" || encoding == "bzip2" || encoding == "bz2" || encoding == "zrl") {
        fail(file, "encoding '" + encoding + "' is not supported (leapscope reads raw and gzip)");
    } else if (encoding != "raw") {
        fail(file,
             "unknown encoding " + quoteForMessage(encoding) + " (leapscope reads raw and gzip)");
    }
    if (const std::string* endian = fields.find("endian")) {
        const std::string e = toLower(trim(*endian));
        if (e != "little" && e != "big") {
            fail(file, "endian " + quoteForMessage(*endian) + " must be 'little' or 'big'");
        }
        layout.byteOrder = e == "big" ? ByteOrder::Big : ByteOrder::Little;
    } else if (voxelTypeSize(type) > 1) {
        fail(file, std::string("required field 'endian' is missing (type ") +
                       typeNameForWriting(type) + " has more than one byte)");
    }
}

// Where the data are: after the header (from `headerEnd`), or in the one file "data file"
// names; then "line skip" and "byte skip".
void locateData(const fs::path& file, const Fields& fields, uint64_t headerEnd,
                DataLayout& layout) {
    layout.file = file;
    layout.offset = headerEnd;
    if (const std::string* dataFile = fields.find("datafile")) {
        const auto words = splitWords(*dataFile);
        if (!words.empty() && toLower(words[0]) == "list") {
            fail(file, "data file LIST is not supported (leapscope reads one data file)");
        }
        if (words.size() > 1 && words[0].find('%') != std::string_view::npos) {
            fail(file, "data file formats like " + quoteForMessage(*dataFile) +
                           " are not supported (leapscope reads one data file)");
        }
        layout.file = resolveDataFile(file, std::string(trim(*dataFile)));
        layout.attached = false;
        layout.offset = 0;
    }
    if (const std::string* ls = fields.find("lineskip")) {
        const int64_t lines = parseInt(file, "line skip", trim(*ls));
        if (lines < 0) fail(file, "line skip " + *ls + " must not be negative");
        layout.offset = skipLines(file, layout.file, layout.offset, lines);
    }
    if (const std::string* bs = fields.find("byteskip")) {
        const int64_t skip = parseInt(file, "byte skip", trim(*bs));
        if (skip < -1) fail(file, "byte skip " + *bs + " must be -1 or more");
        if (skip == -1 && layout.compressed) {
            fail(file,
                 "byte skip -1 needs raw encoding (the data size is unknown when "
                 "compressed)");
        }
        // With gzip the NRRD format skips bytes of the inflated stream, not of the file.
        if (skip == -1) {
            layout.fromEnd = true;
        } else if (layout.compressed) {
            layout.skipInflated = uint64_t(skip);
        } else {
            layout.offset += uint64_t(skip);
        }
    }
}

}  // namespace

LoadedVolume readNrrd(const fs::path& file) {
    const HeaderText h = readHeaderText(file);
    LineCursor cursor(h.text);
    const Fields fields = readFields(file, h, cursor);
    const VolumeGrid grid = parseGrid(file, fields);
    DataLayout layout;
    parseEncoding(file, fields, grid.type, layout);
    const VolumeGeometry g = parseGeometry(file, fields, grid.dims);
    locateData(file, fields, cursor.offset(), layout);
    // Everything is checked; readVolumeData checks the bytes against the file, then allocates.
    Volume volume = readVolumeData(file, layout, grid.type, grid.dims, g.spacing, g.origin);
    if (g.flip.x || g.flip.y || g.flip.z) flipAxes(volume, g.flip);
    return LoadedVolume{std::move(volume), "NRRD", {}, {}};
}

void saveNrrd(const Volume& volume, const fs::path& file, bool gzip) {
    VolumeSaveOptions options;
    options.compress = gzip;
    saveNrrd(volume, file, options);
}

void saveNrrd(const Volume& volume, const fs::path& file, const VolumeSaveOptions& options,
              OutputSet& outputs) {
    if (volume.voxelCount() <= 0) fail(file, "cannot save an empty volume");
    const fs::path dataFile = detachedDataFile(file, options);  // empty: attached
    const glm::i64vec3 n = volume.dims();
    const glm::dvec3 s = volume.spacing();
    const glm::dvec3 o = volume.origin();
    const auto f = [](double v) { return formatDouble(v); };

    std::string header = "NRRD0004\n# Written by leapscope\n";
    header += std::string("type: ") + typeNameForWriting(volume.type()) + "\n";
    header += "dimension: 3\nspace dimension: 3\n";
    header += "sizes: " + std::to_string(n.x) + " " + std::to_string(n.y) + " " +
              std::to_string(n.z) + "\n";
    header += "space directions: (" + f(s.x) + ",0,0) (0," + f(s.y) + ",0) (0,0," + f(s.z) + ")\n";
    header += "kinds: domain domain domain\n";
    if (voxelTypeSize(volume.type()) > 1) {
        header += options.byteOrder == ByteOrder::Big ? "endian: big\n" : "endian: little\n";
    }
    header += options.compress ? "encoding: gzip\n" : "encoding: raw\n";
    header += "space origin: (" + f(o.x) + "," + f(o.y) + "," + f(o.z) + ")\n";

    header += dataFile.empty() ? "\n" : "data file: " + dataFile.filename().string() + "\n";
    stageVolume(outputs, volume, file, dataFile, header,
                options.compress ? Stream::Gzip : Stream::Raw, options);
}

void saveNrrd(const Volume& volume, const fs::path& file, const VolumeSaveOptions& options) {
    OutputSet outputs;
    saveNrrd(volume, file, options, outputs);
    outputs.publish();
}

}  // namespace leapscope
