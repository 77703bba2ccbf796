// Internal to leapscope_datasets (datasets/detail/: included only by the module's own .cpp files
// and its tests): helpers shared by the NRRD and MetaImage readers and writers and the colon
// cache's file names. Header text parsing, safe data-file resolution, bounded data reading and
// compressed writing. Not part of the public API.
#pragma once

#include "datasets/detail/resample.h"
#include "datasets/volume_io.h"
#include "renderer/grid_placement.h"
#include "renderer/util/atomic_file.h"

#include <glm/mat3x3.hpp>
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

// Where the loaded volume's voxels are in the world: `placement` (a rotation) holds once the
// `flip` axes, stored backwards in the file, are reversed. A sheared grid is loaded as the
// `shear` stack of slices, which resampleSliceStack() makes regular (`placement` then holds the
// slices' spacing and first corner, axis-aligned). `notes` tell the user what the loader changed.
struct VolumeGeometry {
    GridPlacement placement;
    glm::bvec3 flip{false};
    std::optional<SliceStack> shear;
    double shearStepMm = 0.0;  // the resampled grid's step along the slices' normal
    std::vector<std::string> notes;
};

// The geometry of a grid whose voxel (i, j, k) is at origin + axes * (ijk * spacing), as a header
// states it: `axes` are its direction columns, of unit length (within 1e-6), in the world (LPS).
// A diagonal matrix (off-diagonal entries within 1e-6) is axis-aligned: its negative axes are
// reversed. A mirrored one (determinant -1) gets axis k reversed. One whose third axis is
// oblique to the first two is sheared. Throws VolumeFileError for non-finite values, a first
// two axes that are not orthogonal, and a degenerate matrix; `what`, the field and its value as
// the file has them, starts those messages.
VolumeGeometry placeGrid(const fs::path& file, std::string_view what, const glm::dmat3& axes,
                         const glm::dvec3& spacing, const glm::dvec3& origin,
                         const glm::i64vec3& dims);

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

// Where a volume's bytes are, or one piece of them, and how they are stored.
struct DataLayout {
    fs::path file;  // the header itself for attached data
    bool attached = true;
    uint64_t offset = 0;      // first byte of data, or of the compressed stream
    bool fromEnd = false;     // raw data are the file's last bytes (NRRD "byte skip: -1")
    bool compressed = false;  // zlib or gzip stream (detected from its first bytes)
    // The stream's size as the header states it (MetaImage CompressedDataSize): it must fit in
    // the file, but the stream itself says where it ends, as ITK and VTK read it.
    std::optional<uint64_t> compressedSize;
    uint64_t skipInflated = 0;  // inflated bytes to discard before the data
    ByteOrder byteOrder = ByteOrder::Little;
};

// A pattern naming more data files than this is refused.
constexpr uint64_t kMaxDataFiles = uint64_t(1) << 20;

// A printf-style name of numbered data files, "slice%03d.raw": one %d with an optional '0' flag
// and width; "%%" is a literal '%'.
struct FilePattern {
    std::string prefix, suffix;
    int width = 0;
    bool zeroPad = false;
    std::string format(int64_t number) const;
};
// Parses a pattern; nullopt when `text` holds no conversion at all. Throws VolumeFileError for
// other conversions, several of them, or a width over 32; `what` names the field.
std::optional<FilePattern> parseFilePattern(const fs::path& file, std::string_view what,
                                            std::string_view text);
// The file numbers min, min + step, ... up to max (step may be negative, not zero), at most
// kMaxDataFiles of them; throws VolumeFileError otherwise.
std::vector<int64_t> patternNumbers(const fs::path& file, std::string_view what, int64_t min,
                                    int64_t max, int64_t step);

// Checks that `files` data files of `pieceDims`-dimensional pieces make up the volume: one per
// row (1), one per slice (2), or slabs of equally many whole slices (3).
void checkPieceCount(const fs::path& file, std::string_view what, const glm::i64vec3& dims,
                     int pieceDims, uint64_t files);

// Reads the voxels from `pieces` (equal shares of the volume, in memory order), each checked
// against its file before anything is allocated, then makes the grid what `geometry` says:
// reverses the flagged axes and resamples a sheared grid. The notes are geometry's and the
// loader's own. `header` is the file named in error messages.
LoadedVolume loadVolumeData(const fs::path& header, const std::vector<DataLayout>& pieces,
                            const VolumeGrid& grid, VolumeGeometry geometry, const char* format);

// Resamples the slices of a sheared grid onto a regular one (resampleSliceStack) with its note;
// air (the smallest voxel value) fills what no slice covers. Failures name `file`.
Volume resampleSheared(const fs::path& file, const Volume& slices, const SliceStack& stack,
                       double stepMm, std::vector<std::string>& notes);

// Reverses the voxel order along the flagged axes, in place; for files whose axes run backwards
// (the caller has already moved the origin to the new first voxel and turned the directions).
void flipAxes(Volume& volume, const glm::bvec3& flip);

// Writes the voxels in the given byte order, raw or as a zlib (gzip=false) or gzip stream.
enum class Stream { Raw, Zlib, Gzip };
void writeVolumeData(StagedFile& out, const Volume& volume, ByteOrder order, Stream stream,
                     int level);

// Stages a volume's files into `outputs`: with a detached data file (dataFile not empty), the data
// file first, then `header`, so that published in staging order a header never names missing
// data, and the data file the old header named (replacedDataFile) is removed last; else `header`
// with the data after it in one file. `header` is the whole header text. Refuses
// (checkVolumeSave) a detached data file that belongs to something else.
void stageVolume(OutputSet& outputs, const Volume& volume, const fs::path& file,
                 const fs::path& dataFile, const std::string& header, Stream stream,
                 const VolumeSaveOptions& options);

}  // namespace leapscope::detail
