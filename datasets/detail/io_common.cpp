#include "datasets/detail/io_common.h"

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
#include <sstream>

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

void readRaw(const fs::path& header, std::FILE* f, std::byte* dst, uint64_t bytes) {
    constexpr uint64_t kChunk = uint64_t(64) << 20;
    for (uint64_t done = 0; done < bytes;) {
        const size_t n = size_t(std::min(kChunk, bytes - done));
        const size_t got = std::fread(dst + done, 1, n, f);
        if (got != n) {
            fail(header, "data ended after " + std::to_string(done + got) + " of " +
                             std::to_string(bytes) + " bytes (file changed while reading?)");
        }
        done += n;
    }
}

// Inflates a zlib or gzip stream of `streamBytes` bytes into dst, discarding `skip` bytes first.
// The output must be exactly skip + bytes long: shorter and longer streams are errors, and the
// writes never go past dst + bytes.
void inflateInto(const fs::path& header, std::FILE* f, uint64_t streamBytes, uint64_t skip,
                 std::byte* dst, uint64_t bytes) {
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
            if (std::fread(in.data(), 1, n, f) != n) fail(header, "compressed data ended early");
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
                             " bytes the header describes");
        }
        if (ret == Z_STREAM_END) {
            if (produced == total) return;
            if (zs.avail_in == 0 && remaining == 0) {
                fail(header, "compressed data end after " + describe() + " (too short)");
            }
            // Another gzip member follows (concatenated streams, as pigz may write).
            if (inflateReset(&zs) != Z_OK) fail(header, "cannot restart zlib");
            continue;
        }
        if (ret == Z_BUF_ERROR && zs.avail_in == 0 && remaining == 0) {
            fail(header, "compressed data are truncated after " + describe());
        }
        if (ret != Z_OK && ret != Z_BUF_ERROR) {
            fail(header, std::string("compressed data are corrupt after ") + describe() +
                             " (zlib: " + (zs.msg ? zs.msg : "error") + ")");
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

Volume readVolumeData(const fs::path& header, const DataLayout& layout, VoxelType type,
                      const glm::i64vec3& dims, const glm::dvec3& spacing,
                      const glm::dvec3& origin) {
    checkSizes(header, "sizes", dims);
    checkSpacing(header, "spacing", spacing);
    const uint64_t bytes = checkedByteCount(header, dims, type);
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
    uint64_t start = layout.offset;
    uint64_t streamBytes = 0;
    if (!layout.compressed) {
        if (layout.fromEnd ? avail < bytes : avail != bytes) {
            fail(header, "data needs " + std::to_string(bytes) + " bytes but " + dataWhere(layout) +
                             " " + std::to_string(avail) + after);
        }
        if (layout.fromEnd) start = size - bytes;
    } else {
        streamBytes = avail;
        if (layout.compressedSize) {
            if (*layout.compressedSize > avail) {
                fail(header,
                     "compressed data size " + std::to_string(*layout.compressedSize) +
                         " exceeds the " + std::to_string(avail) + " bytes " +
                         (layout.attached ? "after the header"
                                          : "of data file '" + layout.file.string() + "'" + after));
            }
            streamBytes = *layout.compressedSize;
        }
        if (streamBytes == 0) fail(header, "compressed data are missing (0 bytes" + after + ")");
        uint64_t need = 0;
        if (__builtin_add_overflow(bytes, layout.skipInflated, &need) ||
            (need - 1) / kMaxDeflateRatio >= streamBytes) {
            fail(header, std::to_string(streamBytes) +
                             " bytes of compressed data cannot inflate to the " +
                             std::to_string(bytes) + " bytes the header describes");
        }
    }

    // Only now, with the size known to be backed by the file, allocate.
    Volume volume;
    try {
        volume = Volume(type, dims, spacing, origin);
    } catch (const std::invalid_argument& e) {
        fail(header, e.what());
    } catch (const std::bad_alloc&) {
        fail(header, "cannot allocate " + std::to_string(bytes) + " bytes for the voxels");
    }
    FilePtr f = openForReading(header, layout.file, "data file");
    seekOrFail(header, f.get(), start);
    auto* dst = static_cast<std::byte*>(volume.rawData());
    if (layout.compressed) {
        inflateInto(header, f.get(), streamBytes, layout.skipInflated, dst, bytes);
    } else {
        readRaw(header, f.get(), dst, bytes);
    }
    if (layout.byteOrder != nativeByteOrder()) {
        swapBytes(dst, uint64_t(volume.voxelCount()), voxelTypeSize(type));
    }
    volume.sanitize();
    return volume;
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
        writeVolumeData(outputs.stage(dataFile), volume, options.byteOrder, stream,
                        options.compressionLevel);
        outputs.stage(file).write(header);
        return;
    }
    StagedFile& out = outputs.stage(file);
    out.write(header);
    writeVolumeData(out, volume, options.byteOrder, stream, options.compressionLevel);
}

}  // namespace leapscope::detail
