// DICOM input through GDCM: a folder of files (any names, nested folders, other files ignored),
// a DICOMDIR, or one file (single- or multi-frame).
//
// Series. A folder usually holds several (scout, axial, reformats, other phases). scanDicom()
// lists them. readDicom() reads the one options.seriesUid names, or by default the CT (else MR)
// series with the most images that forms a volume; several equally good candidates are an
// error that lists them.
//
// Geometry comes from the tags that define it: slices are sorted by Image Position (Patient)
// projected on the slice normal of Image Orientation (Patient) (never by file name or Instance
// Number), the step between slices comes from those positions, the in-plane spacing from Pixel
// Spacing. A tilted gantry or unequal steps are resampled onto a regular grid (see
// detail/resample.h) with a note. World coordinates are DICOM's patient coordinates (LPS, mm).
//
// Values are Hounsfield units (Rescale Slope and Intercept), i16 when every value is an integer
// in range, else f32. Pixel Padding Value, and the -2000 / -3024 outside-the-field fill of many
// scanners, become air (-1024 HU).
//
// Every failure throws VolumeFileError naming the file or the series and the problem.
#pragma once

#include "datasets/volume_io.h"

#include <glm/ext/vector_int3_sized.hpp>
#include <glm/mat3x3.hpp>
#include <glm/vec3.hpp>

#include <cstdint>
#include <filesystem>
#include <string>
#include <vector>

namespace leapscope {

struct DicomSeriesSummary {
    std::string uid;
    std::string modality;     // "CT", "MR", ...
    std::string description;  // Series Description, may be empty
    int64_t images = 0;       // files (or frames) of the series
    glm::i64vec3 dims{0};     // columns, rows, slices
    glm::dvec3 spacing{0.0};  // mm: pixel spacing and the typical step between slices
    // Columns: the row direction, the column direction and the slice normal (world, LPS).
    glm::dmat3 orientation{1.0};
    // Empty when the series forms a volume; else why not ("one image", "images of different
    // sizes", ...).
    std::string problem;
};

struct DicomScan {
    std::vector<DicomSeriesSummary> series;  // ordered by modality, then images (most first)
    int64_t files = 0;                       // files looked at
    int64_t ignoredFiles = 0;                // not DICOM, or DICOM without an image
};

// Lists the series under a folder, DICOMDIR or file. Throws VolumeFileError when there is no
// image at all.
DicomScan scanDicom(const std::filesystem::path& input, const ProgressCallback& progress = {});

// Reads one series as a volume (see the header comment for the rules).
LoadedVolume readDicom(const std::filesystem::path& input,
                       const VolumeLoadOptions& options = VolumeLoadOptions());

// True for a folder, a file named DICOMDIR, or a file with the DICM preamble: what readVolume()
// hands to readDicom().
bool isDicomInput(const std::filesystem::path& input);

}  // namespace leapscope
