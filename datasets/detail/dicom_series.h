// Internal to leapscope_datasets: the DICOM series of an input, from GDCM's tag scanner, and the
// geometry of each (datasets/dicom.h has the rules).
#pragma once

#include "datasets/detail/resample.h"
#include "datasets/dicom.h"

#include <cstdint>
#include <filesystem>
#include <string>
#include <vector>

namespace leapscope::detail {

// One image file of a series, as the scanner read it.
struct DicomSlice {
    std::string file;
    glm::dvec3 position{0.0};             // Image Position (Patient), mm
    double along = 0.0;                   // position projected on the series' slice normal
    int64_t frames = 1;                   // Number of Frames
    int64_t frame = 0;                    // which of them this slice is (multi-frame files)
    uintmax_t bytes = 0;                  // file size when scanned (a file that changes is refused)
    double slope = 1.0, intercept = 0.0;  // Rescale Slope and Intercept (1 and 0 when absent)
};

struct DicomSeries {
    DicomSeriesSummary summary;
    std::vector<DicomSlice> slices;  // sorted by `along`
    SliceStack stack;                // row, col, pixel spacing, one corner per slice
    bool multiFrame = false;         // one file holding every slice
    std::vector<std::string> notes;  // for the user, when this series is read
};

struct DicomInput {
    std::vector<DicomSeries> series;
    int64_t files = 0, ignoredFiles = 0;
    // Files whose header GDCM's reader cannot get through without aborting (a damaged or
    // truncated file): left out of the scan, and counted in ignoredFiles too.
    std::vector<std::string> brokenFiles;
};

// Scans every file under `input` (see dicom.h for what an input is).
DicomInput scanDicomInput(const std::filesystem::path& input, const ProgressCallback& progress);

// The series options.seriesUid names, or the default rule's pick; `why` says why it was picked.
const DicomSeries& chooseSeries(const std::filesystem::path& input, const DicomInput& scanned,
                                const std::string& seriesUid, std::string& why);

}  // namespace leapscope::detail
