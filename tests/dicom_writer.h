// Writes DICOM series for the tests with GDCM's writer: one CT image per slice of a volume, in
// the volume's world geometry, with the variations real archives hold (shuffled file names,
// reversed Instance Numbers, rescale, unsigned pixels, tilt, unequal spacing, compression).
#pragma once

#include "renderer/volume.h"

#include <filesystem>
#include <functional>
#include <string>
#include <vector>

namespace leapscope::test {

enum class DicomEncoding { ExplicitLittle, ImplicitLittle, ExplicitBig, Rle, JpegLossless };

struct DicomWriteOptions {
    std::string seriesUid = "1.2.826.0.1.3680043.9.7623.1.1";
    std::string modality = "CT";
    std::string description = "axial";
    DicomEncoding encoding = DicomEncoding::ExplicitLittle;
    // Stored value = (HU - intercept) / slope, in unsigned or signed 16-bit pixels.
    double slope = 1.0, intercept = 0.0;
    bool unsignedPixels = false;
    int bitsStored = 16;
    bool shuffleNames = true;      // file names in a random order (fixed seed)
    bool reverseInstances = true;  // Instance Number counting down along the normal
    // Slice k's position: the volume's, plus k * tiltShiftMm (world) ...
    glm::dvec3 tiltShiftMm{0.0};
    // ... or, when not empty, corner of slice 0 + along[k] * normal (unequal spacing).
    std::vector<double> along;
    std::vector<int> skipSlices;  // slices not written (a missing slice)
    int paddingValue = 0;         // Pixel Padding Value, written when hasPadding
    bool hasPadding = false;
    // In-plane content of slice k shifted by shiftPixels(k) columns (for a tilted series that
    // shows the same anatomy): stored pixel (i, j) = volume voxel (i + shift, j, k).
    std::function<int(int)> shiftPixels;
};

// Writes the whole volume as one multi-frame Enhanced CT file (per-frame positions in its
// functional groups, as GDCM's writer makes them).
void writeDicomMultiFrame(const Volume& volume, const std::filesystem::path& file,
                          const DicomWriteOptions& options = {});

// A DICOM file without pixel data (a DICOMDIR-like index, a structured report): the reader must
// skip it.
void writeDicomWithoutPixels(const std::filesystem::path& file);

// Two RGB images in one series: not grey values.
void writeDicomColourSeries(const std::filesystem::path& dir, const std::string& seriesUid);

// Writes the slices of `volume` (any voxel type; values are HU) as files in `dir`; returns the
// file names written.
std::vector<std::filesystem::path> writeDicomSeries(const Volume& volume,
                                                    const std::filesystem::path& dir,
                                                    const DicomWriteOptions& options = {});

}  // namespace leapscope::test
