// NRRD reading and writing (http://teem.sourceforge.net/nrrd/format.html), the subset described
// in volume_io.h.
#include "datasets/detail/io_common.h"

#include <glm/geometric.hpp>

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
// the same field); key/value pairs by their key; the file names after "data file: LIST".
class Fields {
  public:
    void add(const fs::path& file, std::string_view key, std::string_view value) {
        if (!values_.emplace(identifier(key), std::string(value)).second) {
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
    void addKeyValue(std::string_view key, std::string_view value) {
        keyValues_.emplace(std::string(key), std::string(value));
    }
    const std::string* findKeyValue(const std::string& key) const {
        const auto it = keyValues_.find(key);
        return it == keyValues_.end() ? nullptr : &it->second;
    }
    std::vector<std::string> listNames;

    static std::string identifier(std::string_view key) {
        std::string id;
        for (char c : toLower(key)) {
            if (c != ' ') id += c;
        }
        return id;
    }

  private:
    std::map<std::string, std::string> values_;
    std::map<std::string, std::string> keyValues_;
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

// Advances past `lines` newlines from the layout's offset; the NRRD "line skip".
uint64_t skipLines(const fs::path& header, const DataLayout& layout, int64_t lines) {
    uint64_t offset = layout.offset;
    if (lines == 0) return offset;
    const std::string where = layout.attached ? "" : " in data file '" + layout.file.string() + "'";
    std::unique_ptr<std::FILE, int (*)(std::FILE*)> f(std::fopen(layout.file.c_str(), "rb"),
                                                      &std::fclose);
    if (!f || fseeko(f.get(), off_t(offset), SEEK_SET) != 0) {
        fail(header, "cannot read the data for 'line skip'" + where);
    }
    for (int c; lines > 0 && (c = std::fgetc(f.get())) != EOF; ++offset) {
        if (c == '\n') --lines;
    }
    if (lines > 0) fail(header, "line skip passes the end of the data" + where);
    return offset;
}

// A named "space" as the world (patient LPS) sees it: the sign of each world axis.
struct NamedSpace {
    glm::dvec3 toWorld{1.0};
    bool named = false;
    std::string note;
};

bool spaceIs(const std::string& name, std::initializer_list<const char*> spellings) {
    for (const char* s : spellings) {
        if (name == s) return true;
    }
    return false;
}

// "space" (teem's names and their equivalent spellings, in any case) and "space dimension".
NamedSpace parseSpace(const fs::path& file, const Fields& fields) {
    if (const std::string* sd = fields.find("spacedimension")) {
        if (parseInt(file, "space dimension", trim(*sd)) != 3) {
            fail(file, "space dimension " + std::string(trim(*sd)) +
                           " is not supported (leapscope reads 3-D volumes only)");
        }
    }
    NamedSpace space;
    const std::string* value = fields.find("space");
    if (!value) return space;
    const std::string name = toLower(trim(*value));
    const std::string shown = "space " + quoteForMessage(trim(*value));
    space.named = true;
    if (spaceIs(name,
                {"left-posterior-superior", "left posterior superior", "leftposteriorsuperior",
                 "lps", "3d-right-handed", "3d right handed", "3drighthanded"})) {
        return space;
    }
    if (spaceIs(name, {"right-anterior-superior", "right anterior superior",
                       "rightanteriorsuperior", "ras"})) {
        space.toWorld = {-1.0, -1.0, 1.0};
    } else if (spaceIs(name, {"left-anterior-superior", "left anterior superior",
                              "leftanteriorsuperior", "las"})) {
        space.toWorld = {1.0, -1.0, 1.0};
    } else if (spaceIs(name, {"3d-left-handed", "3d left handed", "3dlefthanded"})) {
        space.toWorld = {1.0, 1.0, -1.0};
        space.note =
            "the file's space is 3D-left-handed; it was read as the right-handed world "
            "with z negated";
    } else if (spaceIs(name, {"scanner-xyz"})) {
        fail(file, shown +
                       " (scanner coordinates) is not supported: leapscope needs patient "
                       "coordinates (left-posterior-superior, right-anterior-superior, "
                       "left-anterior-superior) or a 3D-right-handed space");
    } else if (name.ends_with("time") || name.ends_with("xyzt") ||
               spaceIs(name, {"rast", "last", "lpst"})) {
        fail(file, shown + " has a time axis; leapscope reads 3-D volumes in a 3-D space");
    } else {
        fail(file, "unknown " + shown +
                       " (leapscope reads left-posterior-superior, right-anterior-superior, "
                       "left-anterior-superior, 3D-right-handed and 3D-left-handed)");
    }
    return space;
}

// Rotated grids saved by leapscope carry their exact spacing and direction as key/value pairs as
// well: "space directions" hold their products, from which neither comes back to the bit. They
// are taken only when they give exactly those space directions.
void takeExactAxes(const fs::path& file, const Fields& fields,
                   const std::vector<glm::dvec3>& directions, glm::dmat3& axes,
                   glm::dvec3& spacing) {
    const std::string* s = fields.findKeyValue("leapscope_spacing");
    const std::string* d = fields.findKeyValue("leapscope_direction");
    if (!s || !d) return;
    glm::dvec3 exactSpacing;
    glm::dmat3 exactAxes;
    try {
        const auto sv = parseDoubles(file, "leapscope_spacing", *s, 3);
        const auto dv = parseVectors(file, "leapscope_direction", *d);
        if (dv.size() != 3) return;
        for (int a = 0; a < 3; ++a) {
            if (!dv[size_t(a)]) return;
            exactSpacing[a] = sv[size_t(a)];
            exactAxes[a] = *dv[size_t(a)];
        }
        checkedRotation(exactAxes);
    } catch (const std::exception&) {
        return;  // not leapscope's, or edited: the space directions say it all
    }
    for (int a = 0; a < 3; ++a) {
        if (exactAxes[a] * exactSpacing[a] != directions[size_t(a)]) return;
    }
    axes = exactAxes;
    spacing = exactSpacing;
}

// Spacing and direction from "space directions", in the world.
VolumeGeometry placeDirections(const fs::path& file, const Fields& fields, const NamedSpace& space,
                               const glm::dvec3& origin, const glm::i64vec3& dims) {
    const std::string& text = *fields.find("spacedirections");
    const auto v = parseVectors(file, "space directions", text);
    if (v.size() != 3) {
        fail(file, "space directions " + quoteForMessage(text) + " needs 3 vectors");
    }
    std::vector<glm::dvec3> directions;
    glm::dvec3 spacing;
    for (int a = 0; a < 3; ++a) {
        if (!v[size_t(a)]) {
            fail(file, "space directions is 'none' for axis " + std::to_string(a) +
                           "; leapscope needs 3 spatial axes");
        }
        directions.push_back(*v[size_t(a)]);
        // An axis-aligned vector's length is its one entry, exactly.
        spacing[a] = glm::length(directions.back());
    }
    checkSpacing(file, "space directions", spacing);
    glm::dmat3 axes;
    for (int a = 0; a < 3; ++a) axes[a] = directions[size_t(a)] / spacing[a];
    if (!space.named || space.toWorld == glm::dvec3(1.0)) {
        takeExactAxes(file, fields, directions, axes, spacing);
    }
    for (int a = 0; a < 3; ++a) axes[a] *= space.toWorld;
    return placeGrid(file, "space directions " + std::string(trim(text)), axes, spacing, origin,
                     dims);
}

// Where the grid is: "space directions" and "space origin" in a named space, or the
// axis-aligned "spacings" and "axis mins".
VolumeGeometry parseGeometry(const fs::path& file, const Fields& fields, const glm::i64vec3& dims) {
    const std::string* spacings = fields.find("spacings");
    const bool directions = fields.find("spacedirections") != nullptr;
    if (spacings && directions) {
        fail(file, "both 'spacings' and 'space directions' are given; NRRD allows only one");
    }
    const NamedSpace space = parseSpace(file, fields);
    const std::string* axisMins = fields.find("axismins");
    if (space.named && (spacings || axisMins)) {
        fail(file, std::string("'") + (spacings ? "spacings" : "axis mins") +
                       "' cannot place a grid in a named space; NRRD uses 'space directions' "
                       "and 'space origin' there");
    }
    glm::dvec3 origin(0.0);
    if (const std::string* so = fields.find("spaceorigin")) {
        const auto v = parseVectors(file, "space origin", *so);
        if (v.size() != 1 || !v[0]) {
            fail(file, "space origin " + quoteForMessage(*so) + " needs one vector like (0,0,0)");
        }
        origin = *v[0] * space.toWorld;
    } else if (axisMins) {
        const auto v = parseDoubles(file, "axis mins", *axisMins, 3);
        origin = {v[0], v[1], v[2]};
    }
    VolumeGeometry g;
    if (directions) {
        g = placeDirections(file, fields, space, origin, dims);
    } else {
        glm::dvec3 spacing(1.0);
        if (spacings) {
            const auto v = parseDoubles(file, "spacings", *spacings, 3);
            spacing = {v[0], v[1], v[2]};
        }
        checkSpacing(file, "spacings", spacing);
        g = placeGrid(file, "spacings", glm::dmat3(1.0), spacing, origin, dims);
    }
    if (!space.note.empty()) g.notes.insert(g.notes.begin(), space.note);
    return g;
}

bool isListValue(std::string_view value) {
    const auto words = splitWords(value);
    return !words.empty() && toLower(words[0]) == "list";
}

// The file names that follow "data file: LIST", one a line, up to a blank line or the end.
void readListNames(const fs::path& file, const HeaderText& h, LineCursor& cursor, Fields& fields) {
    std::string_view line;
    bool blankLine = false;
    while (cursor.next(line, h.wholeFile)) {
        if (trim(line).empty()) {
            blankLine = true;
            break;
        }
        fields.listNames.emplace_back(trim(line));
    }
    if (!blankLine && !h.wholeFile) fail(file, "the header does not end within the first 1 MiB");
}

// The magic line, then the fields up to the blank line that separates an attached header from
// its data (or, after "data file: LIST", the file names). Leaves `cursor` after that blank line,
// where attached data start.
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
            fields.addKeyValue(line.substr(0, pair), line.substr(pair + 2));
            continue;
        }
        if (colon == std::string_view::npos) {
            if (line.back() != ':') {
                fail(file, "line " + std::to_string(cursor.lineNumber()) + " " +
                               quoteForMessage(line) + " is not 'field: value'");
            }
            fields.add(file, line.substr(0, line.size() - 1), "");
            continue;
        }
        const std::string_view key = line.substr(0, colon), value = trim(line.substr(colon + 2));
        fields.add(file, key, value);
        // "data file: LIST" ends the fields: file names follow.
        if (Fields::identifier(key) == "datafile" && isListValue(value)) {
            readListNames(file, h, cursor, fields);
            return fields;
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

// The detached data files in order, and the dimension of the piece each holds (0: one file
// holds everything).
struct DataFiles {
    std::vector<fs::path> files;
    int pieceDims = 0;
};

// "data file: LIST [SUBDIM]" with the names on the lines after it.
DataFiles listedFiles(const fs::path& file, const Fields& fields, const glm::i64vec3& dims) {
    const auto words = splitWords(*fields.find("datafile"));
    if (words.size() > 2) {
        fail(file, "data file " + quoteForMessage(*fields.find("datafile")) +
                       " must be LIST or LIST SUBDIM");
    }
    DataFiles out;
    out.pieceDims = words.size() == 2 ? int(parseInt(file, "data file LIST", words[1])) : 2;
    if (fields.listNames.empty()) {
        fail(file,
             "data file LIST is not followed by file names (one a line, up to the end of "
             "the header)");
    }
    checkPieceCount(file, "data file LIST", dims, out.pieceDims, fields.listNames.size());
    for (const std::string& name : fields.listNames) {
        out.files.push_back(resolveDataFile(file, name));
    }
    return out;
}

// "data file: FORMAT MIN MAX STEP [SUBDIM]", FORMAT a printf pattern like slice%03d.raw.
DataFiles numberedFiles(const fs::path& file, const std::string& value, const glm::i64vec3& dims) {
    const auto words = splitWords(value);
    const auto pattern = parseFilePattern(file, "data file", words[0]);
    if (!pattern) {
        fail(file, "data file " + quoteForMessage(value) +
                       " is neither a file name nor a pattern like slice%03d.raw MIN MAX STEP");
    }
    if (words.size() != 4 && words.size() != 5) {
        fail(file, "data file " + quoteForMessage(value) +
                       " needs MIN MAX STEP [SUBDIM] after the pattern");
    }
    const int64_t min = parseInt(file, "data file MIN", words[1]);
    const int64_t max = parseInt(file, "data file MAX", words[2]);
    const int64_t step = parseInt(file, "data file STEP", words[3]);
    DataFiles out;
    out.pieceDims = words.size() == 5 ? int(parseInt(file, "data file SUBDIM", words[4])) : 2;
    const std::vector<int64_t> numbers = patternNumbers(file, "data file", min, max, step);
    checkPieceCount(file, "data file pattern", dims, out.pieceDims, numbers.size());
    for (int64_t n : numbers) out.files.push_back(resolveDataFile(file, pattern->format(n)));
    return out;
}

DataFiles dataFiles(const fs::path& file, const Fields& fields, const glm::i64vec3& dims) {
    const std::string* value = fields.find("datafile");
    if (!value) return {};
    if (isListValue(*value)) return listedFiles(file, fields, dims);
    const auto words = splitWords(*value);
    // teem takes a value of several words with a '%' for a pattern; one word is a name.
    if (words.size() > 1 && words[0].find('%') != std::string_view::npos) {
        return numberedFiles(file, *value, dims);
    }
    return {{resolveDataFile(file, std::string(trim(*value)))}, 0};
}

// "line skip" then "byte skip", which NRRD applies to each data file: where `layout`'s data
// start in its file.
void skipToData(const fs::path& file, const Fields& fields, DataLayout& layout) {
    if (const std::string* ls = fields.find("lineskip")) {
        const int64_t lines = parseInt(file, "line skip", trim(*ls));
        if (lines < 0) fail(file, "line skip " + *ls + " must not be negative");
        layout.offset = skipLines(file, layout, lines);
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

// Where the data are: after the header (from `headerEnd`), or in the data files "data file"
// names, one piece of the volume each.
std::vector<DataLayout> locateData(const fs::path& file, const Fields& fields,
                                   const glm::i64vec3& dims, uint64_t headerEnd,
                                   const DataLayout& encoding) {
    const DataFiles named = dataFiles(file, fields, dims);
    std::vector<DataLayout> pieces;
    if (named.files.empty()) {
        DataLayout layout = encoding;
        layout.file = file;
        layout.offset = headerEnd;
        skipToData(file, fields, layout);
        return {layout};
    }
    for (const fs::path& dataFile : named.files) {
        DataLayout layout = encoding;
        layout.file = dataFile;
        layout.attached = false;
        layout.offset = 0;
        skipToData(file, fields, layout);
        pieces.push_back(std::move(layout));
    }
    return pieces;
}

std::string vectorText(const glm::dvec3& v) {
    std::string out = "(";
    out += formatDouble(v.x) + "," + formatDouble(v.y) + "," + formatDouble(v.z) + ")";
    return out;
}

// "space directions" and "space origin" in LPS, and for a rotated grid the exact spacing and
// direction that takeExactAxes() reads back.
std::string placementFields(const GridPlacement& p) {
    std::string out = "space directions:";
    for (int a = 0; a < 3; ++a) {
        out += ' ';
        out += vectorText(p.direction[a] * p.spacing[a]);
    }
    out += "\nkinds: domain domain domain\n";
    return out;
}

std::string exactAxesFields(const GridPlacement& p) {
    if (p.axisAligned()) return "";
    const auto f = [](double v) { return formatDouble(v); };
    return "leapscope_spacing:=" + f(p.spacing.x) + " " + f(p.spacing.y) + " " + f(p.spacing.z) +
           "\nleapscope_direction:=" + vectorText(p.direction[0]) + " " +
           vectorText(p.direction[1]) + " " + vectorText(p.direction[2]) + "\n";
}

}  // namespace

LoadedVolume readNrrd(const fs::path& file) {
    const HeaderText h = readHeaderText(file);
    LineCursor cursor(h.text);
    const Fields fields = readFields(file, h, cursor);
    const VolumeGrid grid = parseGrid(file, fields);
    DataLayout encoding;
    parseEncoding(file, fields, grid.type, encoding);
    VolumeGeometry g = parseGeometry(file, fields, grid.dims);
    const std::vector<DataLayout> pieces =
        locateData(file, fields, grid.dims, cursor.offset(), encoding);
    // Everything is checked; loadVolumeData checks the bytes against the files, then allocates.
    return loadVolumeData(file, pieces, grid, std::move(g), "NRRD");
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
    const GridPlacement& p = volume.placement();

    std::string header = "NRRD0004\n# Written by leapscope\n";
    header += std::string("type: ") + typeNameForWriting(volume.type()) + "\n";
    header += "dimension: 3\nspace: left-posterior-superior\n";
    header += "sizes: " + std::to_string(n.x) + " " + std::to_string(n.y) + " " +
              std::to_string(n.z) + "\n";
    header += placementFields(p);
    if (voxelTypeSize(volume.type()) > 1) {
        header += options.byteOrder == ByteOrder::Big ? "endian: big\n" : "endian: little\n";
    }
    header += options.compress ? "encoding: gzip\n" : "encoding: raw\n";
    header += "space origin: " + vectorText(p.origin) + "\n";
    header += exactAxesFields(p);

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
