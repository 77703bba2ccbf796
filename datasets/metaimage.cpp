// MetaImage reading and writing (ITK's MetaIO text header, "Key = Value" lines ending with
// ElementDataFile), the subset described in volume_io.h.
#include "datasets/detail/io_common.h"

#include <cmath>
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
    // silently ignored (a spacing, say), so it is refused. After LOCAL the data follow.
    if (toLower(*fields.find("ElementDataFile")) != "local") {
        while (cursor.next(line, h.wholeFile)) {
            if (trim(line).empty()) continue;
            fail(file, "line " + std::to_string(cursor.lineNumber()) + " " + quoteForMessage(line) +
                           " follows ElementDataFile, where MetaImage readers stop reading: "
                           "move it before ElementDataFile");
        }
    }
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

// Spacing, origin and reversed axes. TransformMatrix may only flip axes: Volume is axis-aligned.
VolumeGeometry parseGeometry(const fs::path& file, const Fields& fields, const glm::i64vec3& dims) {
    VolumeGeometry g;
    // ElementSize (a voxel's extent) stands in for a missing ElementSpacing; with both, the
    // spacing is the spacing (they differ legitimately when voxels leave gaps).
    const char* spacingKey = "ElementSpacing";
    const std::string* s = fields.find("ElementSpacing");
    if (!s && (s = fields.find("ElementSize"))) spacingKey = "ElementSize";
    if (s) g.spacing = parseVec3(file, spacingKey, *s);
    checkSpacing(file, spacingKey, g.spacing);

    const char* originKey = "Offset";
    if (const std::string* o = fields.findAny(file, {"Offset", "Origin", "Position"}, &originKey)) {
        g.origin = parseVec3(file, originKey, *o);
        for (int a = 0; a < 3; ++a) {
            if (!std::isfinite(g.origin[a])) {
                fail(file, std::string(originKey) + " is not finite");
            }
        }
    }

    const char* matrixKey = "TransformMatrix";
    const std::string* m =
        fields.findAny(file, {"TransformMatrix", "Rotation", "Orientation"}, &matrixKey);
    if (!m) return g;
    const auto v = parseDoubles(file, matrixKey, *m, 9);
    for (int r = 0; r < 3; ++r) {
        for (int c = 0; c < 3; ++c) {
            const double x = v[size_t(3 * r + c)];
            const bool ok = r == c ? std::abs(std::abs(x) - 1.0) <= 1e-6 : std::abs(x) <= 1e-6;
            if (!ok) {
                fail(file, std::string(matrixKey) + " " + *m +
                               " is a rotation; leapscope "
                               "reads axis-aligned volumes only");
            }
        }
        // A backwards axis is read reversed: the first stored voxel becomes the last.
        g.flip[r] = v[size_t(4 * r)] < 0.0;
        if (g.flip[r]) g.origin[r] -= double(dims[r] - 1) * g.spacing[r];
    }
    return g;
}

// Byte order, compression and where the data are: after the header (from `headerEnd`, for
// ElementDataFile = LOCAL) or in the one data file named.
DataLayout parseLayout(const fs::path& file, const Fields& fields, uint64_t headerEnd) {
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
    if (const std::string* cs = fields.find("CompressedDataSize"); cs && layout.compressed) {
        const int64_t n = parseInt(file, "CompressedDataSize", *cs);
        if (n < 0) fail(file, "CompressedDataSize " + *cs + " must not be negative");
        layout.compressedSize = uint64_t(n);
    }

    const std::string& dataFile = fields.require(file, "ElementDataFile");
    if (toLower(dataFile) == "local") {
        layout.file = file;
        layout.offset = headerEnd;
        return layout;
    }
    const auto words = splitWords(dataFile);
    if (!words.empty() && toLower(words[0]) == "list") {
        fail(file, "ElementDataFile LIST is not supported (leapscope reads one data file)");
    }
    if (words.size() > 1 && words[0].find('%') != std::string_view::npos) {
        fail(file, "ElementDataFile patterns like " + quoteForMessage(dataFile) +
                       " are not supported (leapscope reads one data file)");
    }
    layout.file = resolveDataFile(file, dataFile);
    layout.attached = false;
    // HeaderSize skips a foreign header in the data file; -1 means "the data are the last
    // bytes", which only has a meaning for raw data.
    if (const std::string* hs = fields.find("HeaderSize")) {
        const int64_t n = parseInt(file, "HeaderSize", *hs);
        if (n < -1) fail(file, "HeaderSize " + *hs + " must be -1 or more");
        if (n == -1 && layout.compressed) fail(file, "HeaderSize = -1 needs uncompressed data");
        if (n == -1) {
            layout.fromEnd = true;
        } else {
            layout.offset = uint64_t(n);
        }
    }
    return layout;
}

}  // namespace

LoadedVolume readMetaImage(const fs::path& file) {
    const HeaderText h = readHeaderText(file);
    LineCursor cursor(h.text);
    const Fields fields = readFields(file, h, cursor);
    const VolumeGrid grid = parseGrid(file, fields);
    const VolumeGeometry g = parseGeometry(file, fields, grid.dims);
    const DataLayout layout = parseLayout(file, fields, cursor.offset());
    // Everything is checked; readVolumeData checks the bytes against the file, then allocates.
    Volume volume = readVolumeData(file, layout, grid.type, grid.dims, g.spacing, g.origin);
    if (g.flip.x || g.flip.y || g.flip.z) flipAxes(volume, g.flip);
    return LoadedVolume{std::move(volume), "MetaImage", {}, {}};
}

void saveMetaImage(const Volume& volume, const fs::path& file, const VolumeSaveOptions& options,
                   OutputSet& outputs) {
    if (volume.voxelCount() <= 0) fail(file, "cannot save an empty volume");
    const fs::path dataFile = detachedDataFile(file, options);  // empty: attached
    const glm::i64vec3 n = volume.dims();
    const glm::dvec3 s = volume.spacing();
    const glm::dvec3 o = volume.origin();
    const auto f = [](double v) { return formatDouble(v); };

    std::string header = "ObjectType = Image\nNDims = 3\nBinaryData = True\n";
    header += options.byteOrder == ByteOrder::Big ? "BinaryDataByteOrderMSB = True\n"
                                                  : "BinaryDataByteOrderMSB = False\n";
    header += options.compress ? "CompressedData = True\n" : "CompressedData = False\n";
    header += "TransformMatrix = 1 0 0 0 1 0 0 0 1\n";
    header += "Offset = " + f(o.x) + " " + f(o.y) + " " + f(o.z) + "\n";
    header += "CenterOfRotation = 0 0 0\n";
    header += "ElementSpacing = " + f(s.x) + " " + f(s.y) + " " + f(s.z) + "\n";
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
