// NIfTI-1 and NIfTI-2 volumes (.nii, .nii.gz) through libnifti2, the format's reference library.
//
// Reading. One file holding header and data (magic "n+1" or "n+2"), raw or gzip-compressed (the
// content decides, not the name). Refused: .hdr/.img pairs and Analyze 7.5 headers, fewer than 3
// dimensions, a 4th to 7th dimension larger than 1 (time series, vectors). Voxel types: uint8,
// uint16, int16 and float32 are kept; int8 becomes int16 (exact); int32, uint32, int64, uint64
// and float64 become float32, with a note saying how many values were rounded; binary, complex,
// RGB and float128 are refused. Sizes, voxel offset and byte count are checked against the file
// before anything is allocated: a raw file must hold exactly offset + data bytes, a compressed one
// must be able to (kMaxDeflateRatio) and must inflate to exactly that length.
//
// Geometry. The sform when sform_code > 0, else the qform when qform_code > 0, else pixdim alone
// at the origin (with a note). NIfTI's world is RAS; leapscope's is LPS, so x and y of the origin
// and of the axes are negated. Units from xyzt_units: mm, metres and micrometres scaled to mm,
// unknown taken as mm (with a note). The affine's columns give the spacing (their lengths) and
// the direction (normalised). Axes off orthogonal by rounding (a cosine up to 1e-4) are
// re-orthonormalised, with a note above 1e-6. A left-handed affine (determinant < 0, as in
// radiological storage) has its voxels reversed along i, keeping every voxel's world position,
// with a note. An sform whose k axis is sheared against orthogonal i and j axes is a stack of
// slices for detail::resampleSliceStack(); i and j not orthogonal is refused. Non-finite affine
// entries are refused.
//
// Values. scl_slope and scl_inter are applied when the slope is finite, non-zero and not (1, 0);
// the result keeps the voxel type when every value is an integer in its range, becomes int16
// when an integer type's values fit there instead, else float32. A non-finite slope is ignored
// (with a note). f32 voxels follow Volume's non-finite policy (libnifti's own loader would zero
// them, so leapscope reads the data itself).
//
// Writing. NIfTI-1 (NIfTI-2 when an axis exceeds NIfTI-1's 32767 voxels), data at byte 352 (544),
// gzip-compressed as one stream when the name ends in .nii.gz (VolumeSaveOptions::compress is
// not consulted: the name decides, as every NIfTI reader expects). sform and qform both, code 1
// (scanner anatomical), in RAS, xyzt_units mm, no scaling, the byte order of the options. NIfTI-1
// stores the affine in float: positions read back within float rounding (about 1e-7 relative).
// Saves are atomic (renderer/util/atomic_file.h).
#pragma once

#include "datasets/volume_io.h"

#include <filesystem>

namespace leapscope {

// True when the name ends in .nii or .nii.gz (case-insensitive).
bool isNiftiFileName(const std::filesystem::path& file);

LoadedVolume readNifti(const std::filesystem::path& file);
Volume loadNifti(const std::filesystem::path& file);

void saveNifti(const Volume& volume, const std::filesystem::path& file,
               const VolumeSaveOptions& options = VolumeSaveOptions());
void saveNifti(const Volume& volume, const std::filesystem::path& file,
               const VolumeSaveOptions& options, OutputSet& outputs);

}  // namespace leapscope
