// What a volume input holds, as `leapscope info` and `leapscope series` print it, and the one way
// every command reads a volume input (readVolumeInput).
//
// Direction and orientation matrices are written row-major, as a reader of the 3x3 matrix sees
// it: element [r * 3 + c] is glm's m[c][r], so column c is the world direction (patient LPS) of
// the grid's index axis c (for a DICOM series: the row direction, the column direction, the
// slice normal).
#pragma once

#include "datasets/dicom.h"
#include "datasets/volume_io.h"

#include <array>
#include <filesystem>
#include <string>

namespace leapscope {

// Throws FileError "<input>: does not exist" for a missing input: the loaders would otherwise
// guess at a format from a name that names nothing.
void checkInputExists(const std::filesystem::path& input);

// Reads a volume file or DICOM input (readVolume(), which dispatches by format) with the series
// and progress of `options`. A series UID for input that has no series (NRRD, MetaImage, ...)
// throws VolumeFileError naming the input: a UID the user typed must never be ignored silently.
LoadedVolume readVolumeInput(const std::filesystem::path& input, const VolumeLoadOptions& options);

// The percentiles `info` reports, in percent.
constexpr std::array<int, 5> kInfoPercentiles = {1, 5, 50, 95, 99};

// Exact order statistics over every voxel. A percentile p is the nearest rank: the smallest
// voxel value with at least p% of the voxels at or below it (always a voxel's own value).
struct VoxelStatistics {
    double min = 0.0, max = 0.0;
    std::array<double, kInfoPercentiles.size()> percentiles{};
};

// One histogram pass for u8, u16 and i16 voxels, two for f32; no copy of the voxels.
VoxelStatistics voxelStatistics(const Volume& volume);

// `info --json`: {"format", "series_uid" (null unless DICOM), "dims", "type", "spacing",
// "origin", "direction" (row-major), "range": {"min", "max"}, "percentiles": {"p1", ...},
// "bytes", "notes"}, with a final newline.
std::string infoJson(const LoadedVolume& loaded, const VoxelStatistics& stats);
// `info`: one aligned line per property, with units.
std::string infoText(const std::string& input, const LoadedVolume& loaded,
                     const VoxelStatistics& stats);

// `series --json`: [{"series_uid", "modality", "description", "images", "dims", "spacing",
// "orientation" (row-major), "problem" (only when the series does not form a volume)}, ...],
// with a final newline.
std::string seriesJson(const DicomScan& scan);
// `series`: how many series and files, then a block of aligned lines per series.
std::string seriesText(const std::string& input, const DicomScan& scan);

}  // namespace leapscope
