#include "datasets/detail/io_common.h"

#include <glm/geometric.hpp>
#include <glm/matrix.hpp>
#include <zlib.h>

#include <unistd.h>

#include <algorithm>
#include <bit>
#include <cerrno>
#include <charconv>
#include <climits>
#include <cmath>
#include <cstring>
#include <memory>
#include <new>
#include <numbers>
#include <sstream>
#include <stdexcept>

namespace leapscope::detail {

void fail(const fs::path& file, const std::string& problem) {
    throw VolumeFileError(file, problem);
}

ByteOrder nativeByteOrder() {
    return std::endian::native == std::endian::big ? ByteOrder::Big : ByteOrder::Little;
}

std::string_view trim(std::string_view s) {
    const char* ws = " \t\r\n\f\v";
    const size_t b = s.find_first_not_of(ws);
    if (b == std::string_view::npos) return {};
    return s.substr(b, s.find_last_not_of(ws) - b + 1);
}

std::string toLower(std::string_view s) {
    std::string out(s);
    for (char& c : out) c = (c >= 'A' && c <= 'Z') ? char(c - 'A' + 'a') : c;
    return out;
}

std::vector<std::string_view> splitWords(std::string_view s) {
    std::vector<std::string_view> words;
    size_t i = 0;
    while (i < s.size()) {
        while (i < s.size() && (s[i] == ' ' || s[i] == '\t')) ++i;
        size_t j = i;
        while (j < s.size() && s[j] != ' ' && s[j] != '\t') ++j;
        if (j > i) words.push_back(s.substr(i, j - i));
        i = j;
    }
    return words;
}

std::string quoteForMessage(std::string_view s) {
    std::string out;
    for (char c : s.substr(0, 60)) out += (c >= 32 && c < 127) ? c : '?';
    if (s.size() > 60) out += "...";
    return "'" + out + "'";
}

std::string formatDouble(double v) {
    char buf[64];
    const auto r = std::to_chars(buf, buf + sizeof(buf), v);
    return std::string(buf, r.ptr);
}

int64_t parseInt(const fs::path& file, std::string_view what, std::string_view word) {
    int64_t v = 0;
    const char* end = word.data() + word.size();
    const char* b = word.data();
    if (b != end && *b == '+') ++b;
    const auto r = std::from_chars(b, end, v);
    if (r.ec == std::errc::result_out_of_range) {
        fail(file, std::string(what) + " value " + quoteForMessage(word) + " is too large");
    }
    if (r.ec != std::errc() || r.ptr != end || b == end) {
        fail(file, std::string(what) + " value " + quoteForMessage(word) + " is not an integer");
    }
    return v;
}

double parseDouble(const fs::path& file, std::string_view what, std::string_view word) {
    double v = 0.0;
    const char* end = word.data() + word.size();
    const char* b = word.data();
    if (b != end && *b == '+') ++b;
    const auto r = std::from_chars(b, end, v);
    if (r.ec != std::errc() || r.ptr != end || b == end) {
        fail(file, std::string(what) + " value " + quoteForMessage(word) + " is not a number");
    }
    return v;
}

std::vector<double> parseDoubles(const fs::path& file, std::string_view what, std::string_view text,
                                 size_t n) {
    const auto words = splitWords(text);
    if (words.size() != n) {
        fail(file, std::string(what) + " " + std::string(trim(text)) + " needs " +
                       std::to_string(n) + " values");
    }
    std::vector<double> out;
    for (auto w : words) out.push_back(parseDouble(file, what, w));
    return out;
}

void checkSizes(const fs::path& file, std::string_view what, const glm::i64vec3& dims) {
    for (int a = 0; a < 3; ++a) {
        if (dims[a] <= 0) {
            fail(file, std::string(what) + " " + std::to_string(dims.x) + " " +
                           std::to_string(dims.y) + " " + std::to_string(dims.z) +
                           " must all be positive");
        }
    }
}

uint64_t checkedByteCount(const fs::path& file, const glm::i64vec3& dims, VoxelType type) {
    uint64_t n = voxelTypeSize(type);
    for (int a = 0; a < 3; ++a) {
        // int64 as well as uint64: Volume indexes voxels with int64_t.
        if (__builtin_mul_overflow(n, uint64_t(dims[a]), &n) || n > uint64_t(INT64_MAX)) {
            fail(file, "sizes " + std::to_string(dims.x) + " " + std::to_string(dims.y) + " " +
                           std::to_string(dims.z) + " of " + std::to_string(voxelTypeSize(type)) +
                           "-byte voxels overflow a 64-bit byte count");
        }
    }
    return n;
}

void checkSpacing(const fs::path& file, std::string_view what, const glm::dvec3& spacing) {
    for (int a = 0; a < 3; ++a) {
        if (!(spacing[a] >= kMinSpacingMm && spacing[a] <= kMaxSpacingMm)) {
            fail(file, std::string(what) + " " + formatDouble(spacing.x) + " " +
                           formatDouble(spacing.y) + " " + formatDouble(spacing.z) +
                           " must be between " + formatDouble(kMinSpacingMm) + " and " +
                           formatDouble(kMaxSpacingMm) + " mm");
        }
    }
}

namespace {

// Direction cosines off by less than this are taken as exact (writers that go through a
// rotation matrix leave rounding noise; DICOM-derived ones hold six decimals).
constexpr double kAxisTolerance = 1e-6;

// "i", "i and k", "i, j and k".
std::string axisList(const glm::bvec3& axes) {
    std::vector<std::string> names;
    for (int a = 0; a < 3; ++a) {
        if (axes[a]) names.push_back(std::string(1, "ijk"[a]));
    }
    std::string out;
    for (size_t n = 0; n < names.size(); ++n) {
        out += (n == 0 ? "" : n + 1 == names.size() ? " and " : ", ") + names[n];
    }
    return out;
}

bool isDiagonal(const glm::dmat3& axes) {
    for (int c = 0; c < 3; ++c) {
        for (int r = 0; r < 3; ++r) {
            if (r != c && !(std::abs(axes[c][r]) <= kAxisTolerance)) return false;
        }
    }
    return true;
}

// An axis-aligned grid: the axes that point backwards are reversed, the volume's direction is
// exactly the identity.
void placeDiagonal(VolumeGeometry& g, const glm::dmat3& axes, const glm::i64vec3& dims) {
    for (int a = 0; a < 3; ++a) {
        g.flip[a] = axes[a][a] < 0.0;
        // The first stored voxel becomes the last.
        if (g.flip[a]) g.placement.origin[a] -= double(dims[a] - 1) * g.placement.spacing[a];
    }
    if (g.flip.x || g.flip.y || g.flip.z) {
        const bool one = int(g.flip.x) + int(g.flip.y) + int(g.flip.z) == 1;
        g.notes.push_back("index axis " + axisList(g.flip) + (one ? " runs" : " run") +
                          " against the LPS world's axes in the file and " +
                          (one ? "was" : "were") +
                          " reversed on load; every voxel keeps its world position");
    }
}

// A mirrored grid (determinant -1) becomes a rotation by reversing axis k.
void reverseK(VolumeGeometry& g, glm::dmat3& d, const glm::i64vec3& dims) {
    g.placement.origin += double(dims.z - 1) * g.placement.spacing.z * d[2];
    d[2] = -d[2];
    g.flip.z = true;
    g.notes.push_back(
        "the file's grid is mirrored (its direction matrix has determinant -1): index axis k was "
        "reversed on load to make it a rotation; every voxel keeps its world position");
}

// Axes i and j span rectangular slices; axis k steps from slice to slice obliquely.
[[maybe_unused]] void placeSheared(VolumeGeometry& g, const glm::dmat3& d,
                                   const glm::i64vec3& dims) {
    SliceStack stack;
    stack.row = glm::normalize(d[0]);
    stack.col = glm::normalize(d[1] - glm::dot(d[1], stack.row) * stack.row);
    stack.pixelMm = {g.placement.spacing.x, g.placement.spacing.y};
    const glm::dvec3 step = g.placement.spacing.z * d[2];
    stack.corner.reserve(size_t(dims.z));
    for (int64_t k = 0; k < dims.z; ++k)
        stack.corner.push_back(g.placement.origin + double(k) * step);
    g.shearStepMm = glm::dot(step, glm::cross(stack.row, stack.col));
    g.shear = std::move(stack);
}

}  // namespace

VolumeGeometry placeGrid(const fs::path& file, std::string_view what, const glm::dmat3& axes,
                         const glm::dvec3& spacing, const glm::dvec3& origin,
                         const glm::i64vec3& dims) {
    const std::string shown(what);
    for (int c = 0; c < 3; ++c) {
        if (!std::isfinite(origin[c])) fail(file, "the origin is not finite");
        for (int r = 0; r < 3; ++r) {
            if (!std::isfinite(axes[c][r])) fail(file, shown + " is not finite");
        }
    }
    VolumeGeometry g;
    g.placement.spacing = spacing;
    g.placement.origin = origin;
    if (isDiagonal(axes)) {
        placeDiagonal(g, axes, dims);
        return g;
    }
    glm::dmat3 d = axes;
    const double cosIJ = glm::dot(d[0], d[1]);
    if (!(std::abs(cosIJ) <= kAxisTolerance)) {
        const double degrees = std::acos(std::clamp(cosIJ, -1.0, 1.0)) * 180.0 / std::numbers::pi;
        fail(file, shown + ": axes i and j are " + formatDouble(std::round(degrees * 1e3) / 1e3) +
                       " degrees apart, not orthogonal; leapscope cannot resample such a grid");
    }
    const double det = glm::determinant(d);
    if (!(std::abs(det) > kAxisTolerance)) {
        fail(file, shown + " is degenerate: axis k lies in the plane of axes i and j");
    }
    if (det < 0.0) reverseK(g, d, dims);
    if (std::abs(glm::dot(d[0], d[2])) <= kAxisTolerance &&
        std::abs(glm::dot(d[1], d[2])) <= kAxisTolerance) {
        // Kept as written, so that a saved direction reads back to the same doubles; the
        // volume re-orthonormalises it.
        try {
            checkedRotation(d);
        } catch (const std::invalid_argument& e) {
            fail(file, shown + ": " + e.what());
        }
        g.placement.direction = d;
        return g;
    }
    placeSheared(g, d, dims);
    return g;
}

std::string FilePattern::format(int64_t number) const {
    const std::string digits = std::to_string(number < 0 ? -number : number);
    const std::string sign = number < 0 ? "-" : "";
    const size_t pad = size_t(width) > sign.size() + digits.size()
                           ? size_t(width) - sign.size() - digits.size()
                           : 0;
    const std::string body =
        zeroPad ? sign + std::string(pad, '0') + digits : std::string(pad, ' ') + sign + digits;
    return prefix + body + suffix;
}

std::optional<FilePattern> parseFilePattern(const fs::path& file, std::string_view what,
                                            std::string_view text) {
    const std::string bad = std::string(what) + " " + quoteForMessage(text);
    FilePattern p;
    bool found = false;
    for (size_t i = 0; i < text.size(); ++i) {
        std::string& out = found ? p.suffix : p.prefix;
        if (text[i] != '%') {
            out += text[i];
            continue;
        }
        if (i + 1 < text.size() && text[i + 1] == '%') {
            out += '%';
            ++i;
            continue;
        }
        size_t j = i + 1;
        const bool zeroPad = j < text.size() && text[j] == '0';
        if (zeroPad) ++j;
        const size_t digits = j;
        while (j < text.size() && text[j] >= '0' && text[j] <= '9') ++j;
        if (j >= text.size() || text[j] != 'd' || j - digits > 2) {
            fail(file, bad +
                           " is not a file name pattern: its one conversion must be %d, "
                           "optionally with a width like %03d");
        }
        if (found) fail(file, bad + " has more than one %d; a pattern numbers files once");
        p.zeroPad = zeroPad;
        p.width = j > digits ? std::stoi(std::string(text.substr(digits, j - digits))) : 0;
        if (p.width > 32) fail(file, bad + " pads the file number to more than 32 characters");
        found = true;
        i = j;
    }
    if (!found) return std::nullopt;
    return p;
}

std::vector<int64_t> patternNumbers(const fs::path& file, std::string_view what, int64_t min,
                                    int64_t max, int64_t step) {
    const std::string range = std::string(what) + " numbers " + std::to_string(min) + " to " +
                              std::to_string(max) + " by " + std::to_string(step);
    constexpr int64_t kLimit = int64_t(1) << 31;  // printf's %d takes an int
    for (int64_t v : {min, max, step}) {
        if (v <= -kLimit || v >= kLimit) fail(file, range + ": numbers must fit in an int");
    }
    if (step == 0) fail(file, range + ": the step must not be 0");
    if ((max - min) != 0 && (max - min > 0) != (step > 0)) {
        fail(file, range + ": the step goes away from the last number");
    }
    const uint64_t count = uint64_t((max - min) / step) + 1;
    if (count > kMaxDataFiles) {
        fail(file, range + " name " + std::to_string(count) + " files, more than the " +
                       std::to_string(kMaxDataFiles) + " leapscope reads");
    }
    std::vector<int64_t> numbers;
    for (uint64_t n = 0; n < count; ++n) numbers.push_back(min + int64_t(n) * step);
    return numbers;
}

void checkPieceCount(const fs::path& file, std::string_view what, const glm::i64vec3& dims,
                     int pieceDims, uint64_t files) {
    const std::string sizes =
        std::to_string(dims.x) + " " + std::to_string(dims.y) + " " + std::to_string(dims.z);
    const std::string named = std::string(what) + " names " + std::to_string(files) + " file" +
                              (files == 1 ? "" : "s") + " but the sizes " + sizes;
    if (pieceDims == 1 || pieceDims == 2) {
        const uint64_t need = uint64_t(dims.z) * (pieceDims == 1 ? uint64_t(dims.y) : 1);
        if (files != need) {
            fail(file, named + " need " + std::to_string(need) + " (one per " +
                           (pieceDims == 1 ? "row" : "slice") + ")");
        }
        return;
    }
    if (pieceDims != 3) {
        fail(file, std::string(what) + " pieces of " + std::to_string(pieceDims) +
                       " dimensions do not fit a 3-D volume (1, 2 or 3)");
    }
    if (files == 0 || files > uint64_t(dims.z) || uint64_t(dims.z) % files != 0) {
        fail(file, named + " need a number of files that divides the " + std::to_string(dims.z) +
                       " slices (slabs of whole slices)");
    }
}

namespace {

struct FileCloser {
    void operator()(std::FILE* f) const { std::fclose(f); }
};
using FilePtr = std::unique_ptr<std::FILE, FileCloser>;

uint64_t fileSizeOrFail(const fs::path& reported, const fs::path& file, const char* what) {
    std::error_code ec;
    const auto status = fs::status(file, ec);
    if (ec || !fs::exists(status)) fail(reported, std::string(what) + " does not exist");
    if (fs::is_directory(status)) fail(reported, std::string(what) + " is a folder, not a file");
    const uint64_t size = fs::file_size(file, ec);
    if (ec) fail(reported, std::string(what) + " cannot be read: " + ec.message());
    return size;
}

FilePtr openForReading(const fs::path& reported, const fs::path& file, const char* what) {
    FilePtr f(std::fopen(file.c_str(), "rb"));
    if (!f) fail(reported, std::string(what) + " cannot be opened: " + std::strerror(errno));
    return f;
}

void seekOrFail(const fs::path& reported, std::FILE* f, uint64_t offset) {
    if (offset > uint64_t(INT64_MAX) || fseeko(f, off_t(offset), SEEK_SET) != 0) {
        fail(reported, "cannot seek to byte " + std::to_string(offset));
    }
}

void swapBytes(std::byte* p, uint64_t count, size_t elem) {
    if (elem == 2) {
        for (uint64_t i = 0; i < count; ++i, p += 2) std::swap(p[0], p[1]);
    } else if (elem == 4) {
        for (uint64_t i = 0; i < count; ++i, p += 4) {
            std::swap(p[0], p[3]);
            std::swap(p[1], p[2]);
        }
    }
}

std::string dataWhere(const DataLayout& layout) {
    if (layout.attached) return "the file has";
    return "data file '" + layout.file.string() + "' has";
}

// Appended to messages about the bytes of a detached data file, so that with several of them
// the message names the one at fault.
std::string inDataFile(const DataLayout& layout) {
    return layout.attached ? "" : " in data file '" + layout.file.string() + "'";
}

void readRaw(const fs::path& header, std::FILE* f, std::byte* dst, uint64_t bytes,
             const std::string& where) {
    constexpr uint64_t kChunk = uint64_t(64) << 20;
    for (uint64_t done = 0; done < bytes;) {
        const size_t n = size_t(std::min(kChunk, bytes - done));
        const size_t got = std::fread(dst + done, 1, n, f);
        if (got != n) {
            fail(header, "data ended after " + std::to_string(done + got) + " of " +
                             std::to_string(bytes) + " bytes" + where +
                             " (file changed while reading?)");
        }
        done += n;
    }
}

// Inflates a zlib or gzip stream of at most `streamBytes` bytes into dst, discarding `skip` bytes
// first; returns the bytes the stream took. The output must be exactly skip + bytes long:
// shorter and longer streams are errors, and the writes never go past dst + bytes. `where` ends
// every message.
uint64_t inflateInto(const fs::path& header, std::FILE* f, uint64_t streamBytes, uint64_t skip,
                     std::byte* dst, uint64_t bytes, const std::string& where) {
    constexpr size_t kChunk = size_t(1) << 20;
    std::vector<unsigned char> in(kChunk);
    std::vector<unsigned char> scratch(64 << 10);
    z_stream zs{};
    if (inflateInit2(&zs, 15 + 32) != Z_OK) fail(header, "cannot start zlib");
    struct End {
        z_stream* zs;
        ~End() { inflateEnd(zs); }
    } end{&zs};

    const uint64_t total = skip + bytes;
    uint64_t remaining = streamBytes;
    uint64_t produced = 0;  // inflated bytes so far, skipped ones included
    const auto describe = [&] {
        return std::to_string(produced > skip ? produced - skip : 0) + " of " +
               std::to_string(bytes) + " bytes";
    };
    // Phase 1 fills skip + data; phase 2 (produced == total) only checks that the stream ends.
    for (;;) {
        if (zs.avail_in == 0 && remaining > 0) {
            const size_t n = size_t(std::min<uint64_t>(kChunk, remaining));
            if (std::fread(in.data(), 1, n, f) != n) {
                fail(header, "compressed data ended early" + where);
            }
            zs.next_in = in.data();
            zs.avail_in = uInt(n);
            remaining -= n;
        }
        const bool checkingEnd = produced >= total;
        if (checkingEnd) {
            zs.next_out = scratch.data();
            zs.avail_out = 1;
        } else if (produced < skip) {
            zs.next_out = scratch.data();
            zs.avail_out = uInt(std::min<uint64_t>(scratch.size(), skip - produced));
        } else {
            zs.next_out = reinterpret_cast<Bytef*>(dst + (produced - skip));
            zs.avail_out = uInt(std::min<uint64_t>(UINT_MAX, total - produced));
        }
        const uInt before = zs.avail_out;
        const int ret = inflate(&zs, Z_NO_FLUSH);
        produced += before - zs.avail_out;
        if (produced > total) {
            fail(header, "compressed data hold more than the " + std::to_string(bytes) +
                             " bytes the header describes" + where);
        }
        if (ret == Z_STREAM_END) {
            if (produced == total) return streamBytes - remaining - zs.avail_in;
            if (zs.avail_in == 0 && remaining == 0) {
                fail(header, "compressed data end after " + describe() + " (too short)" + where);
            }
            // Another gzip member follows (concatenated streams, as pigz may write).
            if (inflateReset(&zs) != Z_OK) fail(header, "cannot restart zlib");
            continue;
        }
        if (ret == Z_BUF_ERROR && zs.avail_in == 0 && remaining == 0) {
            fail(header, "compressed data are truncated after " + describe() + where);
        }
        if (ret != Z_OK && ret != Z_BUF_ERROR) {
            fail(header, std::string("compressed data are corrupt after ") + describe() +
                             " (zlib: " + (zs.msg ? zs.msg : "error") + ")" + where);
        }
    }
}

}  // namespace

HeaderText readHeaderText(const fs::path& file) {
    HeaderText h;
    h.fileSize = fileSizeOrFail(file, file, "file");
    FilePtr f = openForReading(file, file, "file");
    const size_t n = size_t(std::min<uint64_t>(h.fileSize, kMaxHeaderBytes));
    h.text.resize(n);
    if (std::fread(h.text.data(), 1, n, f.get()) != n) fail(file, "cannot read the header");
    h.wholeFile = n == h.fileSize;
    return h;
}

bool LineCursor::next(std::string_view& line, bool atEnd) {
    if (pos_ >= text_.size()) return false;
    const size_t nl = text_.find('\n', pos_);
    if (nl == std::string_view::npos) {
        if (!atEnd) return false;
        line = text_.substr(pos_);
        pos_ = text_.size();
    } else {
        line = text_.substr(pos_, nl - pos_);
        pos_ = nl + 1;
    }
    if (!line.empty() && line.back() == '\r') line.remove_suffix(1);
    ++lineNumber_;
    return true;
}

fs::path resolveDataFile(const fs::path& header, const std::string& name) {
    if (name.empty()) fail(header, "data file name is empty");
    // The system would read the name only up to a NUL byte: every name of a numbered pattern
    // could then be the one file before it (a fuzzed header made 444,444 such names).
    if (name.find('\0') != std::string::npos) {
        fail(header, "data file name " + quoteForMessage(name) + " holds a NUL byte");
    }
    const std::string quoted = "data file '" + name + "'";
    std::error_code ec;
    const fs::path dir = fs::absolute(header, ec).parent_path();
    const fs::path named(name);
    const fs::path candidate = named.is_absolute() ? named : dir / named;
    // weakly_canonical follows symlinks and folds "..", so a link or a "../" cannot escape.
    const fs::path canonDir = fs::weakly_canonical(dir, ec);
    if (ec) fail(header, "cannot resolve the header's folder: " + ec.message());
    const fs::path canon = fs::weakly_canonical(candidate, ec);
    if (ec) fail(header, quoted + " cannot be resolved: " + ec.message());
    auto d = canonDir.begin();
    auto c = canon.begin();
    for (; d != canonDir.end() && c != canon.end() && *d == *c; ++d, ++c) {
    }
    // A trailing empty component (a path ending in '/') is not a real difference.
    const bool dirDone = d == canonDir.end() || (std::next(d) == canonDir.end() && d->empty());
    if (!dirDone || c == canon.end()) fail(header, quoted + " is outside the header's folder");
    const auto status = fs::status(canon, ec);
    if (ec || !fs::exists(status)) fail(header, quoted + " does not exist");
    if (!fs::is_regular_file(status)) fail(header, quoted + " is not a regular file");
    return canon;
}

namespace {

// Where one piece's bytes start in its file and, compressed, how many the stream may take.
struct PieceRead {
    uint64_t start = 0;
    uint64_t streamBytes = 0;
};

// Checks a piece of `bytes` voxel bytes against its file, before anything is allocated.
PieceRead checkPiece(const fs::path& header, const DataLayout& layout, uint64_t bytes) {
    const uint64_t size = fileSizeOrFail(header, layout.file, "data file");
    if (layout.offset > size) {
        fail(header, "data start at byte " + std::to_string(layout.offset) + " but " +
                         dataWhere(layout) + " only " + std::to_string(size) + " bytes");
    }
    const uint64_t avail = size - layout.offset;
    const std::string after = layout.attached ? " after the header"
                              : layout.offset > 0
                                  ? " after skipping " + std::to_string(layout.offset)
                                  : "";
    PieceRead read{layout.offset, 0};
    if (!layout.compressed) {
        if (layout.fromEnd ? avail < bytes : avail != bytes) {
            fail(header, "data needs " + std::to_string(bytes) + " bytes but " + dataWhere(layout) +
                             " " + std::to_string(avail) + after);
        }
        if (layout.fromEnd) read.start = size - bytes;
        return read;
    }
    if (layout.compressedSize && *layout.compressedSize > avail) {
        fail(header, "compressed data size " + std::to_string(*layout.compressedSize) +
                         " exceeds the " + std::to_string(avail) + " bytes " +
                         (layout.attached ? "after the header"
                                          : "of data file '" + layout.file.string() + "'" + after));
    }
    // The stream says where it ends: a stated size may be short of it (ITK once wrote sizes
    // modulo 2^32), so it may take every byte left.
    read.streamBytes = avail;
    if (avail == 0)
        fail(header, "compressed data are missing (0 bytes" + after + ")" + inDataFile(layout));
    uint64_t need = 0;
    if (__builtin_add_overflow(bytes, layout.skipInflated, &need) ||
        (need - 1) / kMaxDeflateRatio >= avail) {
        fail(header, std::to_string(avail) + " bytes of compressed data cannot inflate to the " +
                         std::to_string(bytes) + " bytes the header describes" +
                         inDataFile(layout));
    }
    return read;
}

Volume allocateVolume(const fs::path& header, const VolumeGrid& grid, const GridPlacement& p,
                      uint64_t bytes) {
    try {
        return Volume(grid.type, grid.dims, p.spacing, p.origin, p.direction);
    } catch (const std::invalid_argument& e) {
        fail(header, e.what());
    } catch (const std::bad_alloc&) {
        fail(header, "cannot allocate " + std::to_string(bytes) + " bytes for the voxels");
    }
}

void readPiece(const fs::path& header, const DataLayout& layout, const PieceRead& read,
               std::byte* dst, uint64_t bytes, std::vector<std::string>& notes) {
    FilePtr f = openForReading(header, layout.file, "data file");
    seekOrFail(header, f.get(), read.start);
    if (!layout.compressed) {
        readRaw(header, f.get(), dst, bytes, inDataFile(layout));
        return;
    }
    const uint64_t used = inflateInto(header, f.get(), read.streamBytes, layout.skipInflated, dst,
                                      bytes, inDataFile(layout));
    if (layout.compressedSize && used != *layout.compressedSize) {
        notes.push_back("the header's compressed data size, " +
                        std::to_string(*layout.compressedSize) + " bytes, disagrees with the " +
                        std::to_string(used) +
                        "-byte compressed stream; the stream was read to its end");
    }
}

// Checks every piece against its file, then allocates the volume and fills it.
Volume readVolumeData(const fs::path& header, const std::vector<DataLayout>& pieces,
                      const VolumeGrid& grid, const GridPlacement& placement,
                      std::vector<std::string>& notes) {
    checkSizes(header, "sizes", grid.dims);
    checkSpacing(header, "spacing", placement.spacing);
    const uint64_t bytes = checkedByteCount(header, grid.dims, grid.type);
    if (pieces.empty() || bytes % pieces.size() != 0) {
        fail(header,
             "the data cannot be split into " + std::to_string(pieces.size()) + " equal pieces");
    }
    const uint64_t pieceBytes = bytes / pieces.size();
    std::vector<PieceRead> reads;
    reads.reserve(pieces.size());
    for (const DataLayout& piece : pieces) reads.push_back(checkPiece(header, piece, pieceBytes));

    // Only now, with every byte known to be backed by a file, allocate.
    Volume volume = allocateVolume(header, grid, placement, bytes);
    auto* dst = static_cast<std::byte*>(volume.rawData());
    for (size_t i = 0; i < pieces.size(); ++i) {
        readPiece(header, pieces[i], reads[i], dst + i * pieceBytes, pieceBytes, notes);
    }
    if (pieces[0].byteOrder != nativeByteOrder()) {
        swapBytes(dst, uint64_t(volume.voxelCount()), voxelTypeSize(grid.type));
    }
    volume.sanitize();
    return volume;
}

}  // namespace

// Resamples the slices of a sheared grid onto a regular one; air (the smallest voxel value) fills
// what no slice covers.
Volume resampleSheared(const fs::path& header, const Volume& slices, const SliceStack& stack,
                       double stepMm, std::vector<std::string>& notes) {
    double lo = 0.0, hi = 0.0;
    slices.valueRange(lo, hi);
    std::string note;
    try {
        Volume out = resampleSliceStack(slices, stack, stepMm, lo, ProgressCallback(), note);
        notes.push_back(note);
        return out;
    } catch (const std::invalid_argument& e) {
        fail(header, std::string("cannot resample the sheared grid: ") + e.what());
    } catch (const std::bad_alloc&) {
        fail(header, "cannot allocate the resampled grid");
    }
}

LoadedVolume loadVolumeData(const fs::path& header, const std::vector<DataLayout>& pieces,
                            const VolumeGrid& grid, VolumeGeometry geometry, const char* format) {
    LoadedVolume out{Volume(), format, {}, std::move(geometry.notes)};
    out.volume = readVolumeData(header, pieces, grid, geometry.placement, out.notes);
    const glm::bvec3 flip = geometry.flip;
    if (flip.x || flip.y || flip.z) flipAxes(out.volume, flip);
    if (geometry.shear) {
        out.volume =
            resampleSheared(header, out.volume, *geometry.shear, geometry.shearStepMm, out.notes);
    }
    return out;
}

void flipAxes(Volume& volume, const glm::bvec3& flip) {
    const size_t e = voxelTypeSize(volume.type());
    const glm::i64vec3 n = volume.dims();
    auto* p = static_cast<std::byte*>(volume.rawData());
    const size_t row = size_t(n.x) * e;
    const size_t slice = row * size_t(n.y);
    for (int64_t k = 0; k < n.z; ++k) {
        for (int64_t j = 0; j < n.y; ++j) {
            std::byte* r = p + size_t(k) * slice + size_t(j) * row;
            for (int64_t i = 0; flip.x && i < n.x / 2; ++i) {
                std::swap_ranges(r + size_t(i) * e, r + size_t(i + 1) * e,
                                 r + size_t(n.x - 1 - i) * e);
            }
        }
        for (int64_t j = 0; flip.y && j < n.y / 2; ++j) {
            std::byte* s = p + size_t(k) * slice;
            std::swap_ranges(s + size_t(j) * row, s + size_t(j + 1) * row,
                             s + size_t(n.y - 1 - j) * row);
        }
    }
    for (int64_t k = 0; flip.z && k < n.z / 2; ++k) {
        std::swap_ranges(p + size_t(k) * slice, p + size_t(k + 1) * slice,
                         p + size_t(n.z - 1 - k) * slice);
    }
}

void writeVolumeData(StagedFile& out, const Volume& volume, ByteOrder order, Stream stream,
                     int level) {
    constexpr size_t kChunk = size_t(1) << 20;  // a multiple of every voxel size
    const size_t elem = voxelTypeSize(volume.type());
    const bool swap = order != nativeByteOrder() && elem > 1;
    const auto* src = static_cast<const std::byte*>(volume.rawData());
    const uint64_t bytes = volume.byteCount();
    std::vector<std::byte> buf(swap ? kChunk : 0);

    z_stream zs{};
    std::vector<unsigned char> zout;
    if (stream != Stream::Raw) {
        const int bits = stream == Stream::Gzip ? 15 + 16 : 15;
        if (deflateInit2(&zs, std::clamp(level, 1, 9), Z_DEFLATED, bits, 8, Z_DEFAULT_STRATEGY) !=
            Z_OK) {
            fail(out.target(), "cannot start zlib");
        }
        zout.resize(kChunk);
    }
    struct End {
        z_stream* zs;
        bool active;
        ~End() {
            if (active) deflateEnd(zs);
        }
    } end{&zs, stream != Stream::Raw};

    uint64_t done = 0;
    do {
        const size_t n = size_t(std::min<uint64_t>(kChunk, bytes - done));
        const std::byte* chunk = src + done;
        if (swap) {
            std::memcpy(buf.data(), chunk, n);
            swapBytes(buf.data(), n / elem, elem);
            chunk = buf.data();
        }
        done += n;
        if (stream == Stream::Raw) {
            out.write(chunk, n);
            continue;
        }
        zs.next_in = reinterpret_cast<Bytef*>(const_cast<std::byte*>(chunk));
        zs.avail_in = uInt(n);
        const int flush = done == bytes ? Z_FINISH : Z_NO_FLUSH;
        int ret = Z_OK;
        do {
            zs.next_out = zout.data();
            zs.avail_out = uInt(zout.size());
            ret = deflate(&zs, flush);
            if (ret == Z_STREAM_ERROR) fail(out.target(), "zlib compression failed");
            out.write(zout.data(), zout.size() - zs.avail_out);
        } while (zs.avail_out == 0 || (flush == Z_FINISH && ret != Z_STREAM_END));
    } while (done < bytes);
}

void stageVolume(OutputSet& outputs, const Volume& volume, const fs::path& file,
                 const fs::path& dataFile, const std::string& header, Stream stream,
                 const VolumeSaveOptions& options) {
    if (!dataFile.empty()) {
        checkVolumeSave(file, options);
        const fs::path old = replacedDataFile(file, options);
        writeVolumeData(outputs.stage(dataFile), volume, options.byteOrder, stream,
                        options.compressionLevel);
        outputs.stage(file).write(header);
        if (!old.empty()) outputs.retire(old);
        return;
    }
    StagedFile& out = outputs.stage(file);
    out.write(header);
    writeVolumeData(out, volume, options.byteOrder, stream, options.compressionLevel);
}

}  // namespace leapscope::detail
