// The series of a DICOM input: every file scanned for the tags that group and place its images
// (GDCM's Scanner reads each file only up to the last of them), grouped by Series Instance UID,
// each series checked and put in order along its slice normal.
#include "datasets/detail/dicom_series.h"

#include "datasets/detail/child_process.h"
#include "datasets/detail/io_common.h"

#include <glm/geometric.hpp>

#include <gdcmImageHelper.h>
#include <gdcmReader.h>
#include <gdcmScanner.h>
#include <gdcmTrace.h>

#include <algorithm>
#include <cmath>
#include <map>
#include <span>
#include <sstream>
#include <system_error>

namespace leapscope::detail {

namespace {

const gdcm::Tag kSeriesUid(0x0020, 0x000e), kModality(0x0008, 0x0060), kDescription(0x0008, 0x103e),
    kPosition(0x0020, 0x0032), kOrientation(0x0020, 0x0037), kPixelSpacing(0x0028, 0x0030),
    kRows(0x0028, 0x0010), kColumns(0x0028, 0x0011), kFrames(0x0028, 0x0008),
    kSamples(0x0028, 0x0002), kPhotometric(0x0028, 0x0004), kIntercept(0x0028, 0x1052),
    kSlope(0x0028, 0x1053);

// GDCM reports what it cannot parse on stderr; leapscope says it in its own messages.
void quietGdcm() {
    gdcm::Trace::DebugOff();
    gdcm::Trace::WarningOff();
    gdcm::Trace::ErrorOff();
}

// The files of an input: a folder's regular files (recursively, without following links to
// folders), a DICOMDIR's folder, or the one file.
std::vector<std::string> inputFiles(const fs::path& input) {
    std::error_code ec;
    fs::path folder = input;
    if (!fs::is_directory(input, ec)) {
        if (!fs::is_regular_file(input, ec)) fail(input, "no such file or folder");
        if (toLower(input.filename().string()) != "dicomdir") return {input.string()};
        folder = input.parent_path().empty() ? fs::path(".") : input.parent_path();
    }
    std::vector<std::string> files;
    fs::recursive_directory_iterator it(folder, fs::directory_options::skip_permission_denied, ec);
    if (ec) fail(input, "cannot list the folder: " + ec.message());
    for (; it != fs::recursive_directory_iterator(); it.increment(ec)) {
        if (ec) fail(input, "cannot list the folder: " + ec.message());
        if (it->is_regular_file(ec)) files.push_back(it->path().string());
    }
    std::sort(files.begin(), files.end());  // the scan's order, not the slices'
    return files;
}

std::string value(const gdcm::Scanner& s, const std::string& file, const gdcm::Tag& t) {
    const char* v = s.GetValue(file.c_str(), t);
    return v ? std::string(trim(v)) : std::string();
}

// Backslash-separated numbers, exactly n of them; false otherwise.
bool numbers(const std::string& text, size_t n, std::vector<double>& out) {
    out.clear();
    std::string item;
    std::istringstream in(text);
    while (std::getline(in, item, '\\')) {
        const std::string t(trim(item));
        char* end = nullptr;
        const double v = std::strtod(t.c_str(), &end);
        if (t.empty() || *end != '\0' || !std::isfinite(v)) return false;
        out.push_back(v);
    }
    return out.size() == n;
}

// What every image of a series must share.
struct ImageKey {
    std::string uid, modality, description, orientation, pixelSpacing, photometric;
    int64_t rows = 0, columns = 0, samples = 1;
};

std::string sizeText(int64_t columns, int64_t rows) {
    return std::to_string(columns) + " x " + std::to_string(rows);
}

}  // namespace

namespace {

struct ScannedImage {
    ImageKey key;
    DicomSlice slice;
    std::string position;  // the raw tag, parsed once the series is known
};

// The images among the scanned files; the rest are counted as ignored.
std::vector<ScannedImage> scannedImages(const gdcm::Scanner& s,
                                        const std::vector<std::string>& files, DicomInput& out) {
    std::vector<ScannedImage> images;
    for (const std::string& f : files) {
        if (!s.IsKey(f.c_str()) || value(s, f, kRows).empty() || value(s, f, kColumns).empty() ||
            value(s, f, kSeriesUid).empty()) {
            ++out.ignoredFiles;
            continue;
        }
        ScannedImage im;
        im.key.uid = value(s, f, kSeriesUid);
        im.key.modality = value(s, f, kModality);
        im.key.description = value(s, f, kDescription);
        im.key.orientation = value(s, f, kOrientation);
        im.key.pixelSpacing = value(s, f, kPixelSpacing);
        im.key.photometric = value(s, f, kPhotometric);
        im.key.rows = std::atoll(value(s, f, kRows).c_str());
        im.key.columns = std::atoll(value(s, f, kColumns).c_str());
        const std::string samples = value(s, f, kSamples);
        im.key.samples = samples.empty() ? 1 : std::atoll(samples.c_str());
        const std::string frames = value(s, f, kFrames);
        im.slice.file = f;
        im.slice.frames = frames.empty() ? 1 : std::max<int64_t>(1, std::atoll(frames.c_str()));
        std::error_code ec;
        im.slice.bytes = fs::file_size(f, ec);
        im.position = value(s, f, kPosition);
        std::vector<double> v;
        if (numbers(value(s, f, kSlope), 1, v)) im.slice.slope = v[0];
        if (numbers(value(s, f, kIntercept), 1, v)) im.slice.intercept = v[0];
        images.push_back(std::move(im));
    }
    return images;
}

// Why the images of one series do not form a volume, or empty. Fills the stack's in-plane
// geometry from the first image.
std::string checkSameImages(const std::vector<ScannedImage>& images, DicomSeries& series) {
    const ImageKey& k = images.front().key;
    if (k.rows < 1 || k.rows > 65535 || k.columns < 1 || k.columns > 65535) {
        return "images of " + sizeText(k.columns, k.rows) + " pixels";
    }
    for (const ScannedImage& im : images) {
        const ImageKey& o = im.key;
        if (o.samples != 1 || (o.photometric != "MONOCHROME1" && o.photometric != "MONOCHROME2")) {
            return "colour images (" +
                   (o.photometric.empty() ? "no photometric interpretation" : o.photometric) +
                   "): not grey values";
        }
        if (images.size() > 1 && im.slice.frames > 1) {
            return "a multi-frame file (" + im.slice.file + ") among " +
                   std::to_string(images.size()) + " files of the series";
        }
        // Every frame holds at least a byte, compressed or not: a Number of Frames beyond the
        // file's size is false, and would cost memory for every claimed frame.
        if (uintmax_t(im.slice.frames) > im.slice.bytes) {
            return "Number of Frames " + std::to_string(im.slice.frames) + " in " + im.slice.file +
                   " is more than the file could hold";
        }
        if (o.pixelSpacing != k.pixelSpacing) {
            return "images of different pixel spacings (" + images.front().slice.file + " and " +
                   im.slice.file + ")";
        }
        if (im.key.rows != k.rows || im.key.columns != k.columns) {
            return "images of different sizes (" + sizeText(k.columns, k.rows) + " in " +
                   images.front().slice.file + ", " + sizeText(im.key.columns, im.key.rows) +
                   " in " + im.slice.file + ")";
        }
    }
    std::vector<double> iop, ps;
    if (!numbers(k.orientation, 6, iop)) return "no valid Image Orientation (Patient)";
    if (!numbers(k.pixelSpacing, 2, ps) || !(ps[0] >= kMinSpacingMm && ps[0] <= kMaxSpacingMm) ||
        !(ps[1] >= kMinSpacingMm && ps[1] <= kMaxSpacingMm)) {
        return "no valid Pixel Spacing (" + (k.pixelSpacing.empty() ? "none" : k.pixelSpacing) +
               ")";
    }
    for (const ScannedImage& im : images) {
        std::vector<double> other;
        if (!numbers(im.key.orientation, 6, other)) return "no valid Image Orientation (Patient)";
        for (int a = 0; a < 6; ++a) {
            if (std::abs(other[size_t(a)] - iop[size_t(a)]) > 1e-4) {
                return "images of different orientations (" + images.front().slice.file + " and " +
                       im.slice.file + ")";
            }
        }
    }
    const glm::dvec3 row(iop[0], iop[1], iop[2]), col(iop[3], iop[4], iop[5]);
    if (std::abs(glm::length(row) - 1.0) > 1e-3 || std::abs(glm::length(col) - 1.0) > 1e-3 ||
        std::abs(glm::dot(row, col)) > 1e-3) {
        return "Image Orientation (Patient) is not two orthogonal unit vectors";
    }
    // Orthonormalised: cosines are written with a few decimals.
    series.stack.row = glm::normalize(row);
    series.stack.col = glm::normalize(col - glm::dot(col, series.stack.row) * series.stack.row);
    series.stack.pixelMm = {ps[1], ps[0]};  // Pixel Spacing is (between rows, between columns)
    series.summary.dims = {k.columns, k.rows, 0};
    return {};
}

}  // namespace

namespace {

// Gaps up to this many typical steps are a missing slice that is interpolated across (with a
// note); larger ones mean the series is not one volume.
constexpr double kMaxGapSteps = 3.0;

std::string mm(double v) {
    std::ostringstream s;
    s.precision(4);
    s << v << " mm";
    return s.str();
}

// One multi-frame file (Enhanced CT and MR) keeps its geometry and rescale in functional groups:
// shared by every frame (5200,9229) or per frame (5200,9230). Each frame's Image Position
// (Patient) comes from its own group, so the frames go through the same ordering, step checks and
// resampling as the files of a single-frame series.
const gdcm::Tag kShared(0x5200, 0x9229), kPerFrame(0x5200, 0x9230), kPlanePosition(0x0020, 0x9113),
    kPlaneOrientation(0x0020, 0x9116), kPixelMeasures(0x0028, 0x9110),
    kValueTransform(0x0028, 0x9145);

// The first item of sequence `t` in `ds`, or null.
const gdcm::DataSet* firstItem(const gdcm::DataSet& ds, const gdcm::Tag& t) {
    if (!ds.FindDataElement(t)) return nullptr;
    const gdcm::SmartPointer<gdcm::SequenceOfItems> sq = ds.GetDataElement(t).GetValueAsSQ();
    if (!sq || sq->GetNumberOfItems() < 1) return nullptr;
    return &sq->GetItem(1).GetNestedDataSet();
}

std::string text(const gdcm::DataSet* ds, const gdcm::Tag& t) {
    if (!ds || !ds->FindDataElement(t)) return {};
    const gdcm::ByteValue* bv = ds->GetDataElement(t).GetByteValue();
    return bv ? std::string(trim(std::string(bv->GetPointer(), bv->GetLength()))) : std::string();
}

// A functional group's macro (`macro`, a sequence) from the frame's own group, else the shared one.
const gdcm::DataSet* group(const gdcm::DataSet* frame, const gdcm::DataSet* shared,
                           const gdcm::Tag& macro) {
    const gdcm::DataSet* d = frame ? firstItem(*frame, macro) : nullptr;
    return d ? d : shared ? firstItem(*shared, macro) : nullptr;
}

// Fills a multi-frame file's orientation, pixel spacing and rescale into its scanned image, and
// one slice per frame (with its position) into `frames`.
std::string readFrames(ScannedImage& im, std::vector<DicomSlice>& frames) {
    gdcm::Reader reader;
    reader.SetFileName(im.slice.file.c_str());
    if (!reader.ReadUpToTag(gdcm::Tag(0x7fe0, 0x0010))) return "unreadable multi-frame file";
    const gdcm::DataSet& ds = reader.GetFile().GetDataSet();
    const gdcm::DataSet* shared = firstItem(ds, kShared);
    if (!ds.FindDataElement(kPerFrame)) {
        return "multi-frame file without per-frame functional groups (no frame positions)";
    }
    const gdcm::SmartPointer<gdcm::SequenceOfItems> perFrame =
        ds.GetDataElement(kPerFrame).GetValueAsSQ();
    if (!perFrame || int64_t(perFrame->GetNumberOfItems()) != im.slice.frames) {
        return "multi-frame file whose per-frame functional groups do not match its Number of "
               "Frames";
    }
    const gdcm::DataSet* first = &perFrame->GetItem(1).GetNestedDataSet();
    im.key.orientation = text(group(first, shared, kPlaneOrientation), kOrientation);
    im.key.pixelSpacing = text(group(first, shared, kPixelMeasures), kPixelSpacing);
    std::vector<double> v;
    const gdcm::DataSet* rescale = group(first, shared, kValueTransform);
    if (numbers(text(rescale, kSlope), 1, v)) im.slice.slope = v[0];
    if (numbers(text(rescale, kIntercept), 1, v)) im.slice.intercept = v[0];
    for (int64_t k = 0; k < im.slice.frames; ++k) {
        const gdcm::DataSet* frame = &perFrame->GetItem(size_t(k + 1)).GetNestedDataSet();
        if (text(group(frame, shared, kPlaneOrientation), kOrientation) != im.key.orientation) {
            return "frames of different orientations in " + im.slice.file;
        }
        if (!numbers(text(group(frame, shared, kPlanePosition), kPosition), 3, v)) {
            return "frame " + std::to_string(k + 1) + " of " + im.slice.file +
                   " has no valid Image Position (Patient)";
        }
        DicomSlice s = im.slice;
        s.frame = k;
        s.position = {v[0], v[1], v[2]};
        frames.push_back(s);
    }
    return {};
}

// Sorts the slices along the normal and checks their steps; fills the summary's slice count and
// step. Returns why they do not form a volume, or empty.
std::string orderSlices(DicomSeries& series, std::vector<std::string>& notes) {
    const glm::dvec3 n = series.stack.normal();
    for (DicomSlice& s : series.slices) s.along = glm::dot(s.position, n);
    std::stable_sort(series.slices.begin(), series.slices.end(),
                     [](const DicomSlice& a, const DicomSlice& b) { return a.along < b.along; });
    const size_t count = series.slices.size();
    series.summary.dims.z = int64_t(count);
    if (count < 2) return "one image: not a volume";
    std::vector<double> steps;
    for (size_t k = 1; k < count; ++k) {
        const double step = series.slices[k].along - series.slices[k - 1].along;
        if (step < 1e-4) {
            return "two images at the same position (" + mm(series.slices[k].along) +
                   " along the normal): " + series.slices[k - 1].file + " and " +
                   series.slices[k].file;
        }
        steps.push_back(step);
    }
    std::vector<double> sorted = steps;
    std::nth_element(sorted.begin(), sorted.begin() + std::ptrdiff_t(sorted.size() / 2),
                     sorted.end());
    const double typical = sorted[sorted.size() / 2];
    if (typical > kMaxSpacingMm) return "slices " + mm(typical) + " apart";
    series.summary.spacing = {series.stack.pixelMm, typical};
    for (size_t k = 0; k < steps.size(); ++k) {
        if (steps[k] > kMaxGapSteps * typical) {
            return "slices missing: a gap of " + mm(steps[k]) + " between " +
                   series.slices[k].file + " and " + series.slices[k + 1].file +
                   " where the others are " + mm(typical) + " apart";
        }
        if (steps[k] > 1.5 * typical) {
            notes.push_back("a slice is missing between " + series.slices[k].file + " and " +
                            series.slices[k + 1].file + " (a gap of " + mm(steps[k]) +
                            " where the others are " + mm(typical) +
                            " apart): the volume is interpolated across it");
        }
    }
    for (const DicomSlice& s : series.slices) series.stack.corner.push_back(s.position);
    return {};
}

}  // namespace

namespace {

DicomSeries makeSeries(std::vector<ScannedImage> images) {
    DicomSeries series;
    const ImageKey& k = images.front().key;
    series.summary.uid = k.uid;
    series.summary.modality = k.modality;
    series.summary.description = k.description;
    series.summary.images = int64_t(images.size());
    const bool multiFrame = images.size() == 1 && images.front().slice.frames > 1;
    std::vector<DicomSlice> frames;
    if (multiFrame) {
        series.summary.images = images.front().slice.frames;
        series.summary.problem = readFrames(images.front(), frames);
        if (!series.summary.problem.empty()) return series;
    }
    series.summary.problem = checkSameImages(images, series);
    if (!series.summary.problem.empty()) return series;
    series.summary.orientation =
        glm::dmat3(series.stack.row, series.stack.col, series.stack.normal());
    if (multiFrame) {
        series.multiFrame = true;
        series.slices = std::move(frames);
    } else {
        for (const ScannedImage& im : images) {
            std::vector<double> p;
            if (!numbers(im.position, 3, p)) {
                series.summary.problem = "no valid Image Position (Patient) in " + im.slice.file;
                return series;
            }
            DicomSlice s = im.slice;
            s.position = {p[0], p[1], p[2]};
            series.slices.push_back(s);
        }
    }
    if (series.summary.problem.empty()) {
        series.summary.problem = orderSlices(series, series.notes);
    }
    int64_t zeroSlopes = 0;
    for (DicomSlice& slice : series.slices) {
        if (slice.slope == 0.0) {
            slice.slope = 1.0;
            ++zeroSlopes;
        }
    }
    if (zeroSlopes > 0) {
        series.notes.push_back(std::to_string(zeroSlopes) +
                               " images have a Rescale Slope of 0, taken as 1 (as GDCM does)");
    }
    return series;
}

// True when GDCM's reader gets through the headers of `files` (up to their pixel data, further
// than the tag scan and readFrames() read) without aborting, within 512 MB plus 8 times the
// largest file (headers need far less; a lying length makes GDCM fill whatever it says) and a
// minute of CPU; tried in a child process.
bool headersReadable(std::span<const std::string> files) {
    uint64_t largest = 0;
    for (const std::string& f : files) {
        std::error_code ec;
        const uintmax_t n = fs::file_size(f, ec);
        if (!ec) largest = std::max<uint64_t>(largest, n);
    }
    ChildLimits limits;
    limits.memoryBytes = (uint64_t(512) << 20) + 8 * largest;
    limits.cpuSeconds = 60;
    return returnsInChild(
        [files] {
            for (const std::string& f : files) {
                gdcm::Reader reader;
                reader.SetFileName(f.c_str());
                reader.ReadUpToTag(gdcm::Tag(0x7fe0, 0x0010));
            }
        },
        limits);
}

// Moves the files GDCM aborts on, or exceeds the limits on, from `files` to `broken`, halving the
// range each time: one child process for a folder of good files, about 2 log2(n) for each broken
// one.
void setAsideBrokenFiles(std::vector<std::string>& files, std::vector<std::string>& broken) {
    if (files.empty() || headersReadable(files)) return;
    std::vector<std::string> good;
    const auto split = [&](auto&& self, std::span<const std::string> range) -> void {
        if (range.size() == 1) {
            broken.push_back(range.front());
            return;
        }
        const size_t half = range.size() / 2;
        for (std::span<const std::string> part : {range.first(half), range.subspan(half)}) {
            if (headersReadable(part)) {
                good.insert(good.end(), part.begin(), part.end());
            } else {
                self(self, part);
            }
        }
    };
    split(split, files);
    files = std::move(good);
}

}  // namespace

DicomInput scanDicomInput(const fs::path& input, const ProgressCallback& progress) {
    quietGdcm();
    std::vector<std::string> files = inputFiles(input);
    const int64_t listed = int64_t(files.size());
    std::vector<std::string> broken;
    setAsideBrokenFiles(files, broken);
    if (files.empty() && !broken.empty() && listed == 1) {
        fail(input, "GDCM's reader stops on this file (it aborts, or asks for far more memory "
                    "than the file could need: a damaged or truncated DICOM file?)");
    }
    gdcm::Scanner scanner;
    for (const gdcm::Tag& t :
         {kSeriesUid, kModality, kDescription, kPosition, kOrientation, kPixelSpacing, kRows,
          kColumns, kFrames, kSamples, kPhotometric, kIntercept, kSlope}) {
        scanner.AddTag(t);
    }
    if (!files.empty() && !scanner.Scan(files)) fail(input, "the DICOM tag scan failed");
    DicomInput out;
    out.files = listed;
    out.ignoredFiles = int64_t(broken.size());
    out.brokenFiles = std::move(broken);
    std::map<std::string, std::vector<ScannedImage>> byUid;
    for (ScannedImage& im : scannedImages(scanner, files, out)) {
        byUid[im.key.uid].push_back(std::move(im));
    }
    if (byUid.empty()) {
        std::string why = "no DICOM image found (" + std::to_string(out.files) + " files looked at";
        if (out.files > 0) why += ", none of them a DICOM file with pixel data";
        if (!out.brokenFiles.empty()) {
            why += "; GDCM's reader stops on " + std::to_string(out.brokenFiles.size()) +
                   " of them: damaged or truncated DICOM files?";
        }
        fail(input, why + ")");
    }
    for (auto& [uid, images] : byUid) out.series.push_back(makeSeries(std::move(images)));
    std::stable_sort(out.series.begin(), out.series.end(),
                     [](const DicomSeries& a, const DicomSeries& b) {
                         if (a.summary.modality != b.summary.modality) {
                             return a.summary.modality < b.summary.modality;
                         }
                         return a.summary.images > b.summary.images;
                     });
    if (progress) progress(1.0);
    return out;
}

namespace {

std::string seriesLine(const DicomSeriesSummary& s) {
    std::string line = s.uid + " (" + (s.modality.empty() ? "?" : s.modality) + ", " +
                       std::to_string(s.images) + " images";
    if (!s.description.empty()) line += ", \"" + s.description + "\"";
    line += ")";
    if (!s.problem.empty()) line += ": " + s.problem;
    return line;
}

std::string listing(const DicomInput& scanned) {
    std::string text;
    for (const DicomSeries& s : scanned.series) text += "\n  " + seriesLine(s.summary);
    return text;
}

}  // namespace

const DicomSeries& chooseSeries(const fs::path& input, const DicomInput& scanned,
                                const std::string& seriesUid, std::string& why) {
    if (!seriesUid.empty()) {
        for (const DicomSeries& s : scanned.series) {
            if (s.summary.uid != seriesUid) continue;
            if (!s.summary.problem.empty()) fail(input, "series " + seriesLine(s.summary));
            why = "the series asked for";
            return s;
        }
        fail(input, "no series " + seriesUid + "; the series are:" + listing(scanned));
    }
    for (const char* modality : {"CT", "MR"}) {
        const DicomSeries* best = nullptr;
        std::vector<const DicomSeries*> ties;
        for (const DicomSeries& s : scanned.series) {
            if (s.summary.modality != modality || !s.summary.problem.empty()) continue;
            if (!best || s.summary.images > best->summary.images) {
                best = &s;
                ties.clear();
            } else if (s.summary.images == best->summary.images) {
                ties.push_back(&s);
            }
        }
        if (!best) continue;
        if (!ties.empty()) {
            std::string list = "\n  " + seriesLine(best->summary);
            for (const DicomSeries* t : ties) list += "\n  " + seriesLine(t->summary);
            fail(input, "several " + std::string(modality) + " series have the most images (" +
                            std::to_string(best->summary.images) +
                            "); choose one with --series UID:" + list);
        }
        why = "the " + std::string(modality) + " series with the most images";
        return *best;
    }
    fail(input, "no CT or MR series forms a volume; the series are:" + listing(scanned));
}

}  // namespace leapscope::detail
