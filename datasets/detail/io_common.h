// Internal to leapscope_datasets (datasets/detail/: included only by the module's own .cpp files
// and its tests): helpers shared by the NRRD and MetaImage readers and writers and the colon
// cache's file names. Header text parsing, safe data-file resolution, bounded data reading and
// compressed writing. Not part of the public API.
#pragma once

#include "datasets/volume_io.h"
#include "renderer/util/atomic_file.h"

#include <glm/vec3.hpp>

#include <cstdint>
#include <cstdio>
#include <filesystem>
#include <optional>
#include <string>
#include <string_view>
#include <vector>

namespace leapscope::detail {

namespace fs = std::filesystem;

// Headers longer than this are refused, so a binary file mistaken for a header costs at most
// this much memory.
constexpr size_t kMaxHeaderBytes = size_t(1) << 20;

// Deflate cannot expand more than 1032:1; a compressed stream claiming more is refused before
// the volume is allocated.
constexpr uint64_t kMaxDeflateRatio = 1032;

[[noreturn]] void fail(const fs::path& file, const std::string& problem);

ByteOrder nativeByteOrder();

// Text helpers for "key: value" and "Key = Value" headers.
std::string_view trim(std::string_view s);
std::string toLower(std::string_view s);
std::vector<std::string_view> splitWords(std::string_view s);
// A line shown in a message: printable ASCII only, at most 60 characters.
std::string quoteForMessage(std::string_view s);
// Shortest text that reads back as the same double.
std::string formatDouble(double v);

// Strict number parsing: the whole word must be the number. `what` names the field in messages.
int64_t parseInt(const fs::path& file, std::string_view what, std::string_view word);
double parseDouble(const fs::path& file, std::string_view what, std::string_view word);
// Exactly n numbers separated by whitespace ("sizes 64 64 needs 3 values" otherwise).
std::vector<double> parseDoubles(const fs::path& file, std::string_view what, std::string_view text,
                                 size_t n);

// What a header says of the voxel grid: its sizes and the voxel type.
struct VolumeGrid {
    glm::i64vec3 dims{0};
    VoxelType type = VoxelType::U8;
};

// Where a header puts the voxels in the world: spacing and origin (mm), and the axes whose
// direction points backwards (flipAxes() reverses them on load).
struct VolumeGeometry {
    glm::dvec3 spacing{1.0};
    glm::dvec3 origin{0.0};
    glm::bvec3 flip{false};
};

// Positive sizes and their byte count with overflow checks.
void checkSizes(const fs::path& file, std::string_view what, const glm::i64vec3& dims);
uint64_t checkedByteCount(const fs::path& file, const glm::i64vec3& dims, VoxelType type);
void checkSpacing(const fs::path& file, std::string_view what, const glm::dvec3& spacing);

// Reads up to kMaxHeaderBytes from the start of the file (all of it when shorter).
struct HeaderText {
    std::string text;
    uint64_t fileSize = 0;
    bool wholeFile = false;  // text holds the entire file
};
HeaderText readHeaderText(const fs::path& file);

// Splits header text into lines; each line's end offset tells where the data begins.
class LineCursor {
  public:
    explicit LineCursor(std::string_view text) : text_(text) {}
    // False when no complete line is left (a trailing line without '\n' still counts when
    // `atEnd`, the file's end, is set). Strips "\r\n" and "\n".
    bool next(std::string_view& line, bool atEnd);
    uint64_t offset() const { return pos_; }
    int lineNumber() const { return lineNumber_; }

  private:
    std::string_view text_;
    size_t pos_ = 0;
    int lineNumber_ = 0;
};

// The data file named in a header, resolved against the header's folder. It must resolve,
// after following symlinks, to an existing regular file inside that folder.
fs::path resolveDataFile(const fs::path& header, const std::string& name);

// Where a volume's bytes are and how they are stored.
struct DataLayout {
    fs::path file;  // the header itself for attached data
    bool attached = true;
    uint64_t offset = 0;      // first byte of data, or of the compressed stream
    bool fromEnd = false;     // raw data are the file's last bytes (NRRD "byte skip: -1")
    bool compressed = false;  // zlib or gzip stream (detected from its first bytes)
    std::optional<uint64_t> compressedSize;  // bytes of the stream, when the header says
    uint64_t skipInflated = 0;               // inflated bytes to discard before the data
    ByteOrder byteOrder = ByteOrder::Little;
};

// Checks the layout against the file size, then allocates the volume and fills it. `header` is
// the file named in error messages.
Volume readVolumeData(const fs::path& header, const DataLayout& layout, VoxelType type,
                      const glm::i64vec3& dims, const glm::dvec3& spacing,
                      const glm::dvec3& origin);

// Reverses the voxel order along the flagged axes, in place; for files whose axis directions
// point backwards (the caller has already made the spacing positive and moved the origin to the
// new first voxel).
void flipAxes(Volume& volume, const glm::bvec3& flip);

// Writes the voxels in the given byte order, raw or as a zlib (gzip=false) or gzip stream.
enum class Stream { Raw, Zlib, Gzip };
void writeVolumeData(StagedFile& out, const Volume& volume, ByteOrder order, Stream stream,
                     int level);

// Stages a volume's files into `outputs`: with a detached data file (dataFile not empty), the data
// file first, then `header`, so that published in staging order a header never names missing
// data; else `header` with the data after it in one file. `header` is the whole header text.
// Refuses (checkVolumeSave) a detached data file that belongs to something else.
void stageVolume(OutputSet& outputs, const Volume& volume, const fs::path& file,
                 const fs::path& dataFile, const std::string& header, Stream stream,
                 const VolumeSaveOptions& options);

}  // namespace leapscope::detail
