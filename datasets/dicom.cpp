// Reading a DICOM series' pixels (GDCM decodes every transfer syntax) into Hounsfield units, and
// placing them in the world (datasets/dicom.h has the rules).
#include "datasets/dicom.h"

#include "datasets/detail/dicom_series.h"
#include "datasets/detail/io_common.h"
#include "datasets/detail/resample.h"

#include <tbb/blocked_range.h>
#include <tbb/parallel_for.h>

#include <gdcmExplicitDataElement.h>
#include <gdcmImage.h>
#include <gdcmImageHelper.h>
#include <gdcmImplicitDataElement.h>
#include <gdcmPixelFormat.h>
#include <gdcmReader.h>

#include <algorithm>
#include <cmath>
#include <cstring>
#include <fstream>
#include <mutex>
#include <new>
#include <stdexcept>
#include <system_error>
#include <type_traits>

namespace leapscope {

namespace {

using detail::DicomSeries;
using detail::DicomSlice;
using detail::fail;
namespace fs = std::filesystem;

constexpr double kAirHu = -1024.0;
// CT values below this are not tissue or air but the scanner's fill outside its field of view
// (-2000, -2048, -3024 ...): they become air, so no wall appears where the field ends.
constexpr double kFillBelowHu = -1500.0;

// How one file's stored values become output values.
struct ValueMap {
    double slope = 1.0, intercept = 0.0;
    bool ct = true;
    bool padding = false;
    int64_t padLo = 0, padHi = 0;  // Pixel Padding Value .. Pixel Padding Range Limit (raw)
};

// Counts for the notes, per file and then summed.
struct ValueCounts {
    int64_t padded = 0, filled = 0, outOfRange = 0;
};

// A stored pixel as an integer: Bits Stored below Bits Allocated are masked off (shifted down
// when High Bit is not Bits Stored - 1), signed pixels are sign-extended from Bits Stored.
struct RawPixel {
    int bytes = 2, bitsStored = 16, shift = 0;
    bool isSigned = false;
    int64_t at(const char* buffer, int64_t n) const {
        uint64_t v = 0;
        std::memcpy(&v, buffer + n * bytes, size_t(bytes));  // little-endian host, as GDCM gives
        v >>= shift;
        const uint64_t mask = bitsStored >= 64 ? ~uint64_t(0) : (uint64_t(1) << bitsStored) - 1;
        v &= mask;
        if (isSigned && (v >> (bitsStored - 1)) & 1) return int64_t(v) - (int64_t(1) << bitsStored);
        return int64_t(v);
    }
};

}  // namespace

namespace {

RawPixel rawPixel(const fs::path& file, const gdcm::PixelFormat& pf) {
    if (pf.GetSamplesPerPixel() != 1) fail(file, "colour pixels: not grey values");
    const int allocated = pf.GetBitsAllocated(), stored = pf.GetBitsStored();
    if (allocated != 8 && allocated != 16 && allocated != 32) {
        fail(file, "unsupported Bits Allocated " + std::to_string(allocated));
    }
    if (stored < 1 || stored > allocated || pf.GetHighBit() + 1 < stored ||
        pf.GetHighBit() >= allocated) {
        fail(file, "inconsistent Bits Stored " + std::to_string(stored) + " / High Bit " +
                       std::to_string(pf.GetHighBit()));
    }
    RawPixel p;
    p.bytes = allocated / 8;
    p.bitsStored = stored;
    p.shift = pf.GetHighBit() + 1 - stored;
    p.isSigned = pf.GetPixelRepresentation() == 1;
    return p;
}

// Pixel Padding Value and Pixel Padding Range Limit, as stored (US or SS like the pixels).
void readPadding(const gdcm::DataSet& ds, const RawPixel& raw, ValueMap& map) {
    const auto read = [&](const gdcm::Tag& t, int64_t& out) {
        if (!ds.FindDataElement(t)) return false;
        const gdcm::ByteValue* bv = ds.GetDataElement(t).GetByteValue();
        if (!bv || bv->GetLength() < 2) return false;
        uint16_t v;
        std::memcpy(&v, bv->GetPointer(), 2);
        out = raw.isSigned ? int64_t(int16_t(v)) : int64_t(v);
        return true;
    };
    map.padding = read(gdcm::Tag(0x0028, 0x0120), map.padLo);
    map.padHi = map.padLo;
    if (map.padding && read(gdcm::Tag(0x0028, 0x0121), map.padHi) && map.padHi < map.padLo) {
        std::swap(map.padLo, map.padHi);
    }
}

// One stored value's output and what happened to it (kKept, kPadded, kFilled, kOutOfRange).
enum : uint8_t { kKept, kPadded, kFilled, kOutOfRange };

template <typename T>
uint8_t mapValue(int64_t v, const ValueMap& map, T& out) {
    double hu = double(v) * map.slope + map.intercept;
    uint8_t what = kKept;
    if (map.padding && v >= map.padLo && v <= map.padHi) {
        hu = map.ct ? kAirHu : 0.0;
        what = kPadded;
    } else if (map.ct && hu < kFillBelowHu) {
        hu = kAirHu;
        what = kFilled;
    }
    if constexpr (std::is_same_v<T, int16_t>) {
        if (!(hu >= -32768.0 && hu <= 32767.0) || hu != std::floor(hu)) {
            out = 0;
            return kOutOfRange;
        }
    }
    out = T(hu);
    return what;
}

void addCount(ValueCounts& c, uint8_t what, int64_t n) {
    if (what == kPadded) c.padded += n;
    if (what == kFilled) c.filled += n;
    if (what == kOutOfRange) c.outOfRange += n;
}

// Pixels of at most 16 bits go through a table of every stored bit pattern (4096 entries for
// the usual 12 bits): one load per pixel instead of the rescale and its checks.
template <typename T, typename Stored>
ValueCounts convertByTable(const char* buffer, int64_t count, const RawPixel& raw,
                           const ValueMap& map, T* out) {
    const uint32_t patterns = uint32_t(1) << raw.bitsStored;
    std::vector<T> table(patterns);
    std::vector<uint8_t> what(patterns);
    for (uint32_t r = 0; r < patterns; ++r) {
        const int64_t v = raw.isSigned && (r >> (raw.bitsStored - 1)) & 1
                              ? int64_t(r) - (int64_t(1) << raw.bitsStored)
                              : int64_t(r);
        what[r] = mapValue(v, map, table[r]);
    }
    int64_t seen[4] = {0, 0, 0, 0};
    const Stored* in = reinterpret_cast<const Stored*>(buffer);
    const uint32_t mask = patterns - 1;
    for (int64_t n = 0; n < count; ++n) {
        const uint32_t r = (uint32_t(in[n]) >> raw.shift) & mask;
        out[n] = table[r];
        ++seen[what[r]];
    }
    ValueCounts c;
    for (uint8_t w = kPadded; w <= kOutOfRange; ++w) addCount(c, w, seen[w]);
    return c;
}

template <typename T>
ValueCounts convert(const char* buffer, int64_t count, const RawPixel& raw, const ValueMap& map,
                    T* out) {
    if (raw.bytes == 1) return convertByTable<T, uint8_t>(buffer, count, raw, map, out);
    if (raw.bytes == 2) return convertByTable<T, uint16_t>(buffer, count, raw, map, out);
    ValueCounts c;
    for (int64_t n = 0; n < count; ++n) addCount(c, mapValue(raw.at(buffer, n), map, out[n]), 1);
    return c;
}

// GDCM pads uncompressed pixel data that a truncated file cuts short (with a warning, not a
// failure): the lengths of what it read must fit in the file.
// (The header's length counts the 128-byte preamble and "DICM" even when the file has neither;
// a deflated data set is longer than the file, and its decoder catches a truncation itself.)
void checkComplete(const gdcm::File& f, const fs::path& file, uintmax_t fileBytes) {
    const gdcm::TransferSyntax ts = f.GetHeader().GetDataSetTransferSyntax();
    if (ts == gdcm::TransferSyntax::DeflatedExplicitVRLittleEndian) return;
    const uint64_t dataSet = ts.IsImplicit()
                                 ? f.GetDataSet().GetLength<gdcm::ImplicitDataElement>()
                                 : f.GetDataSet().GetLength<gdcm::ExplicitDataElement>();
    const uint64_t header =
        uint64_t(f.GetHeader().GetFullLength()) - (f.GetHeader().GetPreamble().IsEmpty() ? 132 : 0);
    const uint64_t needed = header + dataSet;
    if (needed > fileBytes) {
        fail(file, "truncated: its data elements need " + std::to_string(needed) +
                       " bytes, the file has " + std::to_string(fileBytes));
    }
}

// The image of a file read up to its pixel data, as GDCM's ImageReader would make it. Reading
// stops after the pixel data: bytes after them (a copy still arriving, trailing junk) trip an
// assertion in Debian's GDCM that would abort the process.
gdcm::Image imageOf(const gdcm::File& f) {
    gdcm::Image image;
    const std::vector<unsigned int> d = gdcm::ImageHelper::GetDimensionsValue(f);
    image.SetNumberOfDimensions(d.size() > 2 && d[2] > 1 ? 3 : 2);
    for (unsigned a = 0; a < image.GetNumberOfDimensions(); ++a) image.SetDimension(a, d[a]);
    image.SetPixelFormat(gdcm::ImageHelper::GetPixelFormatValue(f));
    image.SetPhotometricInterpretation(gdcm::ImageHelper::GetPhotometricInterpretationValue(f));
    image.SetTransferSyntax(f.GetHeader().GetDataSetTransferSyntax());
    image.SetDataElement(f.GetDataSet().GetDataElement(gdcm::Tag(0x7fe0, 0x0010)));
    return image;
}

// Decodes one file into `out` (its frames' voxels, x fastest).
template <typename T>
ValueCounts readFile(const DicomSlice& slice, const DicomSeries& series, T* out) {
    const fs::path file = slice.file;
    gdcm::Reader reader;
    reader.SetFileName(slice.file.c_str());
    const gdcm::Tag kPixelData(0x7fe0, 0x0010);
    if (!reader.ReadUpToTag(kPixelData) ||
        !reader.GetFile().GetDataSet().FindDataElement(kPixelData)) {
        fail(file, "cannot be read as a DICOM image (truncated, or no pixel data)");
    }
    const gdcm::Image image = imageOf(reader.GetFile());
    const unsigned int* d = image.GetDimensions();
    const int64_t frames = image.GetNumberOfDimensions() > 2 ? int64_t(d[2]) : 1;
    const glm::i64vec3 dims = series.summary.dims;
    if (int64_t(d[0]) != dims.x || int64_t(d[1]) != dims.y || frames != slice.frames) {
        fail(file, "its pixel data are not the size its header says");
    }
    const RawPixel raw = rawPixel(file, image.GetPixelFormat());
    const int64_t count = dims.x * dims.y * frames;
    if (image.GetBufferLength() != uint64_t(count * raw.bytes)) {
        fail(file, "its pixel data are not the size its header says");
    }
    checkComplete(reader.GetFile(), file, slice.bytes);
    // Pixels as wide as the output are decoded into it and converted in place (the table reads
    // each pixel before writing it); others go through a buffer.
    std::vector<char> scratch;
    char* buffer = reinterpret_cast<char*>(out);
    if (size_t(raw.bytes) != sizeof(T)) {
        scratch.resize(size_t(count * raw.bytes));
        buffer = scratch.data();
    }
    if (!image.GetBuffer(buffer)) {
        fail(file, "its pixel data cannot be decoded (truncated, or an unsupported encoding)");
    }
    std::error_code ec;
    if (fs::file_size(file, ec) != slice.bytes) fail(file, "changed while being read");
    ValueMap map;
    map.slope = slice.slope;
    map.intercept = slice.intercept;
    map.ct = series.summary.modality == "CT";
    readPadding(reader.GetFile().GetDataSet(), raw, map);
    return convert(buffer, count, raw, map, out);
}

}  // namespace

namespace {

// The distinct files of a series in slice order, with the first slice each one holds.
std::vector<std::pair<const DicomSlice*, int64_t>> filesInOrder(const DicomSeries& series) {
    std::vector<std::pair<const DicomSlice*, int64_t>> files;
    for (size_t k = 0; k < series.slices.size(); ++k) {
        if (k == 0 || series.slices[k].file != series.slices[k - 1].file) {
            files.push_back({&series.slices[k], int64_t(k)});
        }
    }
    return files;
}

// A multi-frame file is decoded in its own frame order; puts its frames in slice order.
template <typename T>
void framesInSliceOrder(const DicomSeries& series, Volume& v) {
    bool ordered = true;
    for (size_t k = 0; k < series.slices.size(); ++k)
        ordered &= series.slices[k].frame == int64_t(k);
    if (ordered) return;
    const int64_t n = v.dims().x * v.dims().y;
    const std::vector<T> decoded(v.data<T>(), v.data<T>() + v.voxelCount());
    for (size_t k = 0; k < series.slices.size(); ++k) {
        std::copy_n(decoded.data() + series.slices[k].frame * n, n, v.data<T>() + int64_t(k) * n);
    }
}

// Reads every file of the series into a volume of type T (in parallel over files), placed with
// the series' first corner and typical step. Progress goes from `from` to `to`.
template <typename T>
Volume readSlices(const DicomSeries& series, const ProgressCallback& progress, double from,
                  double to, ValueCounts& counts) {
    const DicomSeriesSummary& s = series.summary;
    Volume v(VoxelTypeOf<T>::value, s.dims, s.spacing, series.stack.corner.front(), s.orientation);
    T* data = v.data<T>();
    const auto files = filesInOrder(series);
    std::mutex mutex;
    int64_t done = 0;
    tbb::parallel_for(tbb::blocked_range<size_t>(0, files.size(), 1), [&](const auto& r) {
        for (size_t f = r.begin(); f != r.end(); ++f) {
            const ValueCounts c =
                readFile(*files[f].first, series, data + files[f].second * s.dims.x * s.dims.y);
            std::lock_guard<std::mutex> lock(mutex);
            counts.padded += c.padded;
            counts.filled += c.filled;
            counts.outOfRange += c.outOfRange;
            ++done;
            if (progress && done < int64_t(files.size())) {
                progress(from + (to - from) * double(done) / double(files.size()));
            }
        }
    });
    if (series.multiFrame) framesInSliceOrder<T>(series, v);
    return v;
}

bool integral(double v) { return v == std::floor(v) && std::abs(v) < 1e6; }

// i16 when every file's rescale is integral and every value fits, else f32 (read again: the
// first pass's progress is the first half).
Volume readValues(const DicomSeries& series, const ProgressCallback& progress,
                  ValueCounts& counts) {
    bool integers = true;
    for (const DicomSlice& s : series.slices) {
        integers = integers && integral(s.slope) && integral(s.intercept);
    }
    if (integers) {
        Volume v = readSlices<int16_t>(series, progress, 0.0, 0.9, counts);
        if (counts.outOfRange == 0) return v;
        counts = ValueCounts{};
    }
    Volume v = readSlices<float>(series, progress, integers ? 0.9 : 0.0, 0.9, counts);
    v.sanitize();
    return v;
}

std::string countNote(int64_t n, const std::string& what) {
    return std::to_string(n) + " voxel" + (n == 1 ? " " : "s ") + what;
}

void addValueNotes(const ValueCounts& c, const DicomSeries& series, LoadedVolume& out) {
    const bool ct = series.summary.modality == "CT";
    if (c.padded > 0) {
        out.notes.push_back(countNote(c.padded, "held the Pixel Padding Value and became ") +
                            (ct ? "air (-1024 HU)" : "0"));
    }
    if (c.filled > 0) {
        out.notes.push_back(countNote(c.filled,
                                      "were below -1500 HU (the scanner's fill outside "
                                      "its field of view) and became air (-1024 HU)"));
    }
}

}  // namespace

// Before allocating: the files together must be able to hold the voxels. Compressed pixel data
// (JPEG lossless, RLE) cannot shrink below 1 / kMaxDeflateRatio of them, so a header claiming more
// than its files could hold is refused before the volume is allocated.
void checkFilesCanHold(const fs::path& input, const DicomSeries& series) {
    uintmax_t fileBytes = 0;
    for (const auto& f : filesInOrder(series)) fileBytes += f.first->bytes;
    const DicomSeriesSummary& s = series.summary;
    const double voxels = double(s.dims.x) * double(s.dims.y) * double(s.dims.z);
    if (voxels > double(detail::kMaxDeflateRatio) * double(fileBytes)) {
        fail(input, "series " + s.uid + ": its files (" + std::to_string(fileBytes) +
                        " bytes) cannot hold " + std::to_string(s.dims.x) + " x " +
                        std::to_string(s.dims.y) + " x " + std::to_string(s.dims.z) + " pixels");
    }
}

LoadedVolume readDicom(const fs::path& input, const VolumeLoadOptions& options) {
    const detail::DicomInput scanned = detail::scanDicomInput(input, {});
    std::string why;
    const DicomSeries& series = detail::chooseSeries(input, scanned, options.seriesUid, why);
    LoadedVolume out;
    out.format = "DICOM";
    out.seriesUid = series.summary.uid;
    const DicomSeriesSummary& s = series.summary;
    out.notes.push_back("series " + s.uid + " (" + s.modality + ", " + std::to_string(s.images) +
                        " images" + (s.description.empty() ? "" : ", \"" + s.description + "\"") +
                        "): " + why);
    const int64_t broken = int64_t(scanned.brokenFiles.size());
    if (scanned.ignoredFiles > broken) {
        out.notes.push_back(std::to_string(scanned.ignoredFiles - broken) + " of " +
                            std::to_string(scanned.files) +
                            " files ignored: not DICOM, or DICOM without an image");
    }
    if (broken > 0) {
        out.notes.push_back(std::to_string(broken) + " of " + std::to_string(scanned.files) +
                            " files ignored: GDCM's reader stops on them (it aborts, or asks for "
                            "far more memory than they could need: damaged or truncated DICOM "
                            "files?), e.g. " + scanned.brokenFiles.front());
    }
    checkFilesCanHold(input, series);
    try {
        ValueCounts counts;
        out.volume = readValues(series, options.progress, counts);
        addValueNotes(counts, series, out);
        out.notes.insert(out.notes.end(), series.notes.begin(), series.notes.end());
        if (series.multiFrame) {
            out.notes.push_back("one multi-frame file: its " + std::to_string(s.dims.z) +
                                " frames placed by their own positions (per-frame functional "
                                "groups)");
        }
        const detail::StackRegularity reg = detail::regularity(series.stack);
        if (!reg.regular) {
            std::string note;
            const double fill = s.modality == "CT" ? kAirHu : 0.0;
            out.volume = detail::resampleSliceStack(out.volume, series.stack, reg.typicalStepMm,
                                                    fill, {}, note);
            out.notes.push_back(note);
        }
    } catch (const std::invalid_argument& e) {  // the volume's own checks (sizes, spacing)
        fail(input, "series " + s.uid + ": " + e.what());
    } catch (const std::bad_alloc&) {
        fail(input, "series " + s.uid + ": not enough memory for " + std::to_string(s.dims.x) +
                        " x " + std::to_string(s.dims.y) + " x " + std::to_string(s.dims.z) +
                        " voxels");
    }
    if (options.progress) options.progress(1.0);
    return out;
}

DicomScan scanDicom(const fs::path& input, const ProgressCallback& progress) {
    const detail::DicomInput scanned = detail::scanDicomInput(input, progress);
    DicomScan out;
    out.files = scanned.files;
    out.ignoredFiles = scanned.ignoredFiles;
    for (const DicomSeries& s : scanned.series) out.series.push_back(s.summary);
    return out;
}

bool isDicomInput(const fs::path& input) {
    std::error_code ec;
    if (fs::is_directory(input, ec)) return true;
    if (detail::toLower(input.filename().string()) == "dicomdir") return true;
    std::ifstream in(input, std::ios::binary);
    char magic[132] = {};
    return in.read(magic, sizeof magic) && std::memcmp(magic + 128, "DICM", 4) == 0;
}

}  // namespace leapscope
