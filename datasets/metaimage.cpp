// MetaImage reading and writing (ITK's MetaIO text header, "Key = Value" lines ending with
// ElementDataFile), the subset described in volume_io.h.
#include "datasets/detail/io_common.h"

#include <glm/geometric.hpp>

#include <algorithm>
#include <cctype>
#include <cmath>
#include <cstring>
#include <map>
#include <utility>

namespace leapscope {

using namespace detail;

namespace {

constexpr const char* kSupportedTypes =
    "leapscope reads MET_UCHAR, MET_USHORT, MET_SHORT and MET_FLOAT";

VoxelType parseElementType(const fs::path& file, const std::string& value) {
    if (value == "MET_UCHAR") return VoxelType::U8;
    if (value == "MET_USHORT") return VoxelType::U16;
    if (value == "MET_SHORT") return VoxelType::I16;
    if (value == "MET_FLOAT") return VoxelType::F32;
    if (value.starts_with("MET_")) {
        fail(file, "unsupported ElementType '" + value + "' (" + kSupportedTypes + ")");
    }
    fail(file, "unknown ElementType " + quoteForMessage(value) + " (" + kSupportedTypes + ")");
}

const char* elementTypeName(VoxelType type) {
    switch (type) {
        case VoxelType::U8:
            return "MET_UCHAR";
        case VoxelType::U16:
            return "MET_USHORT";
        case VoxelType::I16:
            return "MET_SHORT";
        case VoxelType::F32:
            return "MET_FLOAT";
    }
    return "MET_UCHAR";
}

// Fields keyed by lower-case name; `name` keeps the spelling for messages.
class Fields {
  public:
    void add(const fs::path& file, std::string_view key, std::string_view value) {
        if (!values_.emplace(toLower(key), std::string(value)).second) {
            fail(file, "field '" + std::string(key) + "' appears twice");
        }
    }
    const std::string* find(const char* key) const {
        const auto it = values_.find(toLower(key));
        return it == values_.end() ? nullptr : &it->second;
    }
    // The first of several synonyms that is present. Two present with different values are
    // an error: which one a reader takes differs between readers.
    const std::string* findAny(const fs::path& file, std::initializer_list<const char*> keys,
                               const char** found = nullptr) const {
        const std::string* first = nullptr;
        const char* firstKey = nullptr;
        for (const char* k : keys) {
            const std::string* v = find(k);
            if (!v) continue;
            if (!first) {
                first = v;
                firstKey = k;
            } else if (*v != *first) {
                fail(file, std::string("fields '") + firstKey + "' and '" + k +
                               "' mean the same but differ (" + quoteForMessage(*first) + ", " +
                               quoteForMessage(*v) + "): give one");
            }
        }
        if (first && found) *found = firstKey;
        return first;
    }
    const std::string& require(const fs::path& file, const char* key) const {
        const std::string* v = find(key);
        if (!v) fail(file, std::string("required field '") + key + "' is missing");
        return *v;
    }

    // The file names after "ElementDataFile = LIST".
    std::vector<std::string> listNames;

  private:
    std::map<std::string, std::string> values_;
};

bool parseBool(const fs::path& file, const char* key, const std::string& value) {
    const std::string v = toLower(value);
    if (v == "true" || v == "1") return true;
    if (v == "false" || v == "0") return false;
    fail(file, std::string(key) + " value " + quoteForMessage(value) + " must be True or False");
}

glm::dvec3 parseVec3(const fs::path& file, const char* key, const std::string& value) {
    const auto v = parseDoubles(file, key, value, 3);
    return {v[0], v[1], v[2]};
}

bool isListValue(std::string_view value) {
    const auto words = splitWords(value);
    return !words.empty() && toLower(words[0]) == "list";
}

// The header's fields up to ElementDataFile, MetaImage's last field. Leaves `cursor` on the line
// after it, where attached data start.
Fields readFields(const fs::path& file, const HeaderText& h, LineCursor& cursor) {
    std::string_view line;
    Fields fields;
    bool sawDataFile = false;
    while (!sawDataFile && cursor.next(line, h.wholeFile)) {
        if (trim(line).empty()) continue;
        const size_t eq = line.find('=');
        if (eq == std::string_view::npos) {
            fail(file, "line " + std::to_string(cursor.lineNumber()) + " " + quoteForMessage(line) +
                           " is not 'Key = Value'");
        }
        const std::string_view key = trim(line.substr(0, eq));
        fields.add(file, key, trim(line.substr(eq + 1)));
        sawDataFile = toLower(key) == "elementdatafile";
    }
    if (!sawDataFile) {
        if (!h.wholeFile) fail(file, "no ElementDataFile field within the first 1 MiB");
        fail(file, "required field 'ElementDataFile' is missing");
    }
    // MetaImage readers stop at ElementDataFile: in a detached header, a field after it would be
    // silently ignored (a spacing, say), so it is refused. After LOCAL the data follow; after
    // LIST, the data files' names, one a line.
    const std::string where = toLower(*fields.find("ElementDataFile"));
    if (where == "local") return fields;
    const bool list = isListValue(where);
    while (cursor.next(line, h.wholeFile)) {
        if (trim(line).empty()) continue;
        if (list) {
            fields.listNames.emplace_back(trim(line));
            continue;
        }
        fail(file, "line " + std::to_string(cursor.lineNumber()) + " " + quoteForMessage(line) +
                       " follows ElementDataFile, where MetaImage readers stop reading: "
                       "move it before ElementDataFile");
    }
    if (list && !h.wholeFile) fail(file, "the header does not end within the first 1 MiB");
    return fields;
}

// The voxel grid: a 3-D image of one binary channel, its sizes and its element type.
VolumeGrid parseGrid(const fs::path& file, const Fields& fields) {
    if (const std::string* ot = fields.find("ObjectType"); ot && toLower(*ot) != "image") {
        fail(file, "ObjectType " + quoteForMessage(*ot) +
                       " is not supported (leapscope reads "
                       "Image)");
    }
    const std::string& ndims = fields.require(file, "NDims");
    if (parseInt(file, "NDims", ndims) != 3) {
        fail(file, "NDims " + ndims + " is not supported (leapscope reads 3-D volumes)");
    }
    VolumeGrid grid;
    const std::string& dimText = fields.require(file, "DimSize");
    const auto dimWords = splitWords(dimText);
    if (dimWords.size() != 3) fail(file, "DimSize " + dimText + " needs 3 values");
    for (int a = 0; a < 3; ++a) grid.dims[a] = parseInt(file, "DimSize", dimWords[a]);
    checkSizes(file, "DimSize", grid.dims);
    grid.type = parseElementType(file, fields.require(file, "ElementType"));
    checkedByteCount(file, grid.dims, grid.type);
    if (const std::string* ch = fields.find("ElementNumberOfChannels")) {
        if (parseInt(file, "ElementNumberOfChannels", *ch) != 1) {
            fail(file, "ElementNumberOfChannels " + *ch +
                           " is not supported (leapscope reads "
                           "one channel)");
        }
    }
    if (const std::string* bd = fields.find("BinaryData")) {
        if (!parseBool(file, "BinaryData", *bd)) {
            fail(file, "BinaryData = False (ASCII voxels) is not supported");
        }
    }
    return grid;
}

// The patient side an index axis comes from, ITK's AnatomicalOrientation letters: in the LPS
// world an axis along +x runs from the right (R) to the left, along +y from anterior (A), along
// +z from inferior (I).
constexpr const char* kOrientationLetters = "RLAPIS";  // +x, -x, +y, -y, +z, -z

// The code ITK writes for a direction: each index axis' largest world component.
std::string orientationCode(const glm::dmat3& axes) {
    std::string code;
    for (int c = 0; c < 3; ++c) {
        int w = 0;
        for (int r = 1; r < 3; ++r) {
            if (std::abs(axes[c][r]) > std::abs(axes[c][w])) w = r;
        }
        code += kOrientationLetters[2 * w + (axes[c][w] < 0.0 ? 1 : 0)];
    }
    return code;
}

// ITK derives AnatomicalOrientation from the direction and reads the direction from
// TransformMatrix alone, so a code only restates it: one that contradicts the matrix is refused,
// as which of the two the writer meant cannot be told. '?' leaves an axis unknown.
void checkOrientation(const fs::path& file, std::string_view code, const glm::dmat3& axes,
                      const std::string& matrixShown) {
    const std::string shown = "AnatomicalOrientation " + quoteForMessage(code);
    if (code.size() != 3) {
        fail(file, shown + " must be three letters, one each of R/L, A/P and I/S (like RAI)");
    }
    bool used[3] = {false, false, false};
    for (int c = 0; c < 3; ++c) {
        const char letter = char(std::toupper(static_cast<unsigned char>(code[size_t(c)])));
        if (letter == '?') continue;
        const char* at = std::strchr(kOrientationLetters, letter);
        if (!at || letter == '\0') {
            fail(file, shown + " has the letter '" + std::string(1, letter) +
                           "'; its letters are R/L, A/P and I/S (or ? for unknown)");
        }
        const int w = int(at - kOrientationLetters) / 2;
        const double sign = (at - kOrientationLetters) % 2 == 0 ? 1.0 : -1.0;
        if (used[w]) fail(file, shown + " names one patient axis twice");
        used[w] = true;
        const double largest =
            std::max({std::abs(axes[c][0]), std::abs(axes[c][1]), std::abs(axes[c][2])});
        if (!(sign * axes[c][w] >= largest - 1e-6)) {
            fail(file, shown + " disagrees with " + matrixShown + " (ITK writes " +
                           orientationCode(axes) +
                           " for it); leapscope takes the direction from the matrix, as ITK "
                           "does, and refuses the contradiction");
        }
    }
}

// The direction: TransformMatrix (or its synonyms), the identity without one. ITK writes the
// direction of index axis i first, then j's, then k's.
glm::dmat3 parseDirection(const fs::path& file, const Fields& fields, std::string& shown) {
    glm::dmat3 axes(1.0);
    const char* key = "TransformMatrix";
    shown = "the identity direction (there is no TransformMatrix)";
    const std::string* m =
        fields.findAny(file, {"TransformMatrix", "Rotation", "Orientation"}, &key);
    if (!m) return axes;
    const auto v = parseDoubles(file, key, *m, 9);
    shown = std::string(key) + " " + *m;
    for (int c = 0; c < 3; ++c) {
        for (int r = 0; r < 3; ++r) axes[c][r] = v[size_t(3 * c + r)];
        const double length = glm::length(axes[c]);
        if (!(std::abs(length - 1.0) <= 1e-6)) {
            fail(file, shown + ": the direction of index axis " + std::string(1, "ijk"[c]) +
                           " has length " + formatDouble(length) + ", not 1");
        }
    }
    return axes;
}

// Spacing, origin and direction.
VolumeGeometry parseGeometry(const fs::path& file, const Fields& fields, const glm::i64vec3& dims) {
    // ElementSize (a voxel's extent) stands in for a missing ElementSpacing; with both, the
    // spacing is the spacing (they differ legitimately when voxels leave gaps).
    const char* spacingKey = "ElementSpacing";
    const std::string* s = fields.find("ElementSpacing");
    if (!s && (s = fields.find("ElementSize"))) spacingKey = "ElementSize";
    glm::dvec3 spacing(1.0);
    if (s) spacing = parseVec3(file, spacingKey, *s);
    checkSpacing(file, spacingKey, spacing);

    glm::dvec3 origin(0.0);
    const char* originKey = "Offset";
    if (const std::string* o = fields.findAny(file, {"Offset", "Origin", "Position"}, &originKey)) {
        origin = parseVec3(file, originKey, *o);
        for (int a = 0; a < 3; ++a) {
            if (!std::isfinite(origin[a])) fail(file, std::string(originKey) + " is not finite");
        }
    }
    std::string matrixShown;  // for messages: the field and its value
    const glm::dmat3 axes = parseDirection(file, fields, matrixShown);
    if (const std::string* code = fields.find("AnatomicalOrientation")) {
        checkOrientation(file, trim(*code), axes, matrixShown);
    }
    return placeGrid(file, matrixShown, axes, spacing, origin, dims);
}

// Byte order and compression, the same for every data file.
DataLayout parseEncoding(const fs::path& file, const Fields& fields) {
    DataLayout layout;
    const bool msb = [&] {
        const char* key = "BinaryDataByteOrderMSB";
        const std::string* v =
            fields.findAny(file, {"BinaryDataByteOrderMSB", "ElementByteOrderMSB"}, &key);
        return v && parseBool(file, key, *v);
    }();
    layout.byteOrder = msb ? ByteOrder::Big : ByteOrder::Little;
    if (const std::string* c = fields.find("CompressedData")) {
        layout.compressed = parseBool(file, "CompressedData", *c);
    }
    return layout;
}

// HeaderSize skips a foreign header in each data file; -1 means "the data are the last bytes",
// which only has a meaning for raw data.
void applyHeaderSize(const fs::path& file, const Fields& fields, DataLayout& layout) {
    const std::string* hs = fields.find("HeaderSize");
    if (!hs) return;
    const int64_t n = parseInt(file, "HeaderSize", *hs);
    if (n < -1) fail(file, "HeaderSize " + *hs + " must be -1 or more");
    if (n == -1 && layout.compressed) fail(file, "HeaderSize = -1 needs uncompressed data");
    if (n == -1) {
        layout.fromEnd = true;
    } else {
        layout.offset = uint64_t(n);
    }
}

// "ElementDataFile = LIST [1D|2D|3D]" with the names on the lines after it; MetaIO's default
// is one file per slice.
std::vector<fs::path> listedFiles(const fs::path& file, const Fields& fields,
                                  const std::string& value, const glm::i64vec3& dims) {
    const auto words = splitWords(value);
    int pieceDims = 2;
    if (words.size() > 1) {
        const std::string d = toLower(words[1]);
        if (words.size() > 2 ||
            (d != "1" && d != "2" && d != "3" && d != "1d" && d != "2d" && d != "3d")) {
            fail(file, "ElementDataFile " + quoteForMessage(value) +
                           " must be LIST, LIST 2D or LIST 3D (the dimension of each file)");
        }
        pieceDims = d[0] - '0';
    }
    if (fields.listNames.empty()) {
        fail(file, "ElementDataFile = LIST is not followed by file names (one a line)");
    }
    checkPieceCount(file, "ElementDataFile LIST", dims, pieceDims, fields.listNames.size());
    std::vector<fs::path> files;
    for (const std::string& name : fields.listNames) files.push_back(resolveDataFile(file, name));
    return files;
}

bool isInteger(std::string_view w) {
    if (!w.empty() && (w[0] == '-' || w[0] == '+')) w.remove_prefix(1);
    return !w.empty() && w.find_first_not_of("0123456789") == std::string_view::npos;
}

// "ElementDataFile = slice%03d.raw [MIN [MAX [STEP]]]", one file per slice: MetaIO numbers
// them from 1 by 1 unless told. The numbers are the trailing words, so the pattern may hold
// spaces.
std::vector<fs::path> numberedFiles(const fs::path& file, const std::string& value,
                                    const glm::i64vec3& dims) {
    const auto words = splitWords(value);
    size_t numbers = 0;
    while (numbers < 3 && numbers + 1 < words.size() &&
           isInteger(words[words.size() - 1 - numbers])) {
        ++numbers;
    }
    std::string_view text = value;
    if (numbers > 0) {
        const char* firstNumber = words[words.size() - numbers].data();
        text = trim(text.substr(0, size_t(firstNumber - value.data())));
    }
    const auto pattern = parseFilePattern(file, "ElementDataFile", text);
    if (!pattern) fail(file, "ElementDataFile " + quoteForMessage(value) + " has no %d to number");
    std::vector<int64_t> n;
    for (size_t i = words.size() - numbers; i < words.size(); ++i) {
        n.push_back(parseInt(file, "ElementDataFile", words[i]));
    }
    const int64_t min = n.size() > 0 ? n[0] : 1;
    const int64_t max = n.size() > 1 ? n[1] : min + dims.z - 1;
    const int64_t step = n.size() > 2 ? n[2] : max >= min ? 1 : -1;
    const std::vector<int64_t> numbersUsed =
        patternNumbers(file, "ElementDataFile", min, max, step);
    checkPieceCount(file, "ElementDataFile pattern", dims, 2, numbersUsed.size());
    std::vector<fs::path> files;
    for (int64_t k : numbersUsed) files.push_back(resolveDataFile(file, pattern->format(k)));
    return files;
}

// Where the data are: after the header (from `headerEnd`, for ElementDataFile = LOCAL) or in
// the data files named, one piece of the volume each.
std::vector<DataLayout> parseLayout(const fs::path& file, const Fields& fields,
                                    const glm::i64vec3& dims, uint64_t headerEnd) {
    DataLayout base = parseEncoding(file, fields);
    const std::string& dataFile = fields.require(file, "ElementDataFile");
    std::vector<fs::path> files;
    if (isListValue(dataFile)) {
        files = listedFiles(file, fields, dataFile, dims);
    } else if (dataFile.find('%') != std::string::npos) {
        files = numberedFiles(file, dataFile, dims);
    } else if (toLower(dataFile) != "local") {
        files = {resolveDataFile(file, dataFile)};
    }
    // The compressed size describes one stream: of the data after the header or in one file.
    if (const std::string* cs = fields.find("CompressedDataSize"); cs && base.compressed) {
        const int64_t n = parseInt(file, "CompressedDataSize", *cs);
        if (n < 0) fail(file, "CompressedDataSize " + *cs + " must not be negative");
        if (files.size() <= 1) base.compressedSize = uint64_t(n);
    }
    if (files.empty()) {
        base.file = file;
        base.offset = headerEnd;
        return {base};
    }
    std::vector<DataLayout> pieces;
    for (const fs::path& f : files) {
        DataLayout layout = base;
        layout.file = f;
        layout.attached = false;
        applyHeaderSize(file, fields, layout);
        pieces.push_back(std::move(layout));
    }
    return pieces;
}

}  // namespace

LoadedVolume readMetaImage(const fs::path& file) {
    const HeaderText h = readHeaderText(file);
    LineCursor cursor(h.text);
    const Fields fields = readFields(file, h, cursor);
    const VolumeGrid grid = parseGrid(file, fields);
    VolumeGeometry g = parseGeometry(file, fields, grid.dims);
    const std::vector<DataLayout> pieces = parseLayout(file, fields, grid.dims, cursor.offset());
    // Everything is checked; loadVolumeData checks the bytes against the files, then allocates.
    return loadVolumeData(file, pieces, grid, std::move(g), "MetaImage");
}

void saveMetaImage(const Volume& volume, const fs::path& file, const VolumeSaveOptions& options,
                   OutputSet& outputs) {
    if (volume.voxelCount() <= 0) fail(file, "cannot save an empty volume");
    const fs::path dataFile = detachedDataFile(file, options);  // empty: attached
    const glm::i64vec3 n = volume.dims();
    const GridPlacement& p = volume.placement();
    const auto f = [](double v) { return formatDouble(v); };
    const auto triple = [&](const glm::dvec3& v) { return f(v.x) + " " + f(v.y) + " " + f(v.z); };

    std::string header = "ObjectType = Image\nNDims = 3\nBinaryData = True\n";
    header += options.byteOrder == ByteOrder::Big ? "BinaryDataByteOrderMSB = True\n"
                                                  : "BinaryDataByteOrderMSB = False\n";
    header += options.compress ? "CompressedData = True\n" : "CompressedData = False\n";
    // As ITK writes it: the direction of index axis i first, then j's, then k's.
    header += "TransformMatrix = " + triple(p.direction[0]) + " " + triple(p.direction[1]) + " " +
              triple(p.direction[2]) + "\n";
    header += "Offset = " + triple(p.origin) + "\n";
    header += "CenterOfRotation = 0 0 0\n";
    header += "AnatomicalOrientation = " + orientationCode(p.direction) + "\n";
    header += "ElementSpacing = " + triple(p.spacing) + "\n";
    header += "DimSize = " + std::to_string(n.x) + " " + std::to_string(n.y) + " " +
              std::to_string(n.z) + "\n";
    header += std::string("ElementType = ") + elementTypeName(volume.type()) + "\n";

    header += "ElementDataFile = " +
              (dataFile.empty() ? std::string("LOCAL") : dataFile.filename().string()) + "\n";
    stageVolume(outputs, volume, file, dataFile, header,
                options.compress ? Stream::Zlib : Stream::Raw, options);
}

void saveMetaImage(const Volume& volume, const fs::path& file, const VolumeSaveOptions& options) {
    OutputSet outputs;
    saveMetaImage(volume, file, options, outputs);
    outputs.publish();
}

}  // namespace leapscope
