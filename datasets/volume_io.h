// Reading and writing scalar volumes as NRRD, MetaImage and NIfTI files (DICOM input: dicom.h).
//
// Supported: 3-D volumes of u8, u16, i16 and f32 voxels, x fastest, either byte order, raw or
// zlib-compressed data, attached or detached headers. The world is patient LPS in mm (as DICOM
// and ITK): voxel (i, j, k) is at origin + direction * (ijk * spacing), the direction a rotation.
//   NRRD (.nrrd attached, .nhdr detached): magic NRRD0001..NRRD0005; encodings raw and gzip
//   ("gz"); "data file"/"datafile" naming one file, "LIST [SUBDIM]" with the names on the lines
//   after it, or "FORMAT MIN MAX STEP [SUBDIM]" with a printf pattern like slice%03d.raw (one
//   file per slice, per row or per slab); "line skip" and "byte skip" (-1: the data end the
//   file, raw only) in every data file. Placement from "space directions" (any rotation times
//   the spacing) and "space origin" in space left-posterior-superior, right-anterior-superior,
//   left-anterior-superior (converted to LPS), 3D-right-handed (taken as LPS) or 3D-left-handed
//   (z negated, with a note); or from the axis-aligned "spacings" and "axis mins". Saving writes
//   space left-posterior-superior, and for a rotated volume its exact spacing and direction
//   beside the space directions as key/value pairs.
//   MetaImage (.mhd detached, .mha attached): ElementDataFile a file name, LOCAL, "LIST [1D|2D|3D]"
//   with the names on the lines after it, or a pattern "slice%03d.raw [MIN [MAX [STEP]]]" (one
//   file per slice); ElementType MET_UCHAR, MET_USHORT, MET_SHORT, MET_FLOAT; CompressedData
//   (zlib; a CompressedDataSize short of the stream is overruled by the stream, with a note);
//   ElementSpacing or ElementSize; Offset, Origin or Position; BinaryDataByteOrderMSB or
//   ElementByteOrderMSB; HeaderSize (in every data file); TransformMatrix, Rotation or
//   Orientation, the direction of index axis i first, as ITK writes it; AnatomicalOrientation,
//   checked against the direction (RAI is the identity).
//   In both, a direction with determinant -1 (a mirrored grid) has index axis k reversed on load,
//   and an axis-aligned axis that points backwards is reversed, each keeping every voxel's world
//   position, with a note. A sheared grid (axis k oblique to the rectangular slices of i and j)
//   is resampled onto a regular one (detail/resample.h), with a note; slices that are not
//   rectangular are refused.
//   NIfTI-1 and NIfTI-2 (.nii, .nii.gz; datasets/nifti.h has the rules), through libnifti2: one
//   file, raw or gzip; 3-D (extra dimensions of 1 allowed); uint8, uint16, int16 and float32
//   kept, other integer and float types converted; placed by the sform, else the qform, else
//   pixdim, converted from RAS to LPS, rotated grids kept as rotations, a left-handed grid
//   reversed along i; scl_slope and scl_inter applied. Saving writes NIfTI-1 (NIfTI-2 for an
//   axis beyond 32767 voxels) with sform and qform, gzip-compressed for .nii.gz.
//
// Loading validates the header before allocating anything: dimension count, positive sizes,
// element type, finite positive spacing, the byte count in 64 bits with overflow checks, the bytes
// the file holds (raw data must match exactly; compressed data must inflate to exactly the
// expected size, and the allocation is refused when the compressed size could not possibly hold
// it), and that a referenced data file resolves (following symlinks) to a file inside the header's
// folder. f32 volumes are sanitized after loading (see renderer/volume.h); sanitizedVoxels() of
// the result tells how many voxels changed.
//
// Saving is atomic (renderer/util/atomic_file.h): a failed or interrupted save never leaves a
// partial file under the target name; for detached formats the new data file, under a name the
// old header does not use (detachedDataFile), is renamed first, then the header, and the old
// data file is removed last: a kill at any moment leaves the old pair or the new one. The savers
// taking an OutputSet stage their files into it for the caller to publish with the command's other
// outputs.
//
// Every failure throws FileError naming the file and the problem: VolumeFileError for what is
// wrong with a volume file or its name (a header, data, a detached data file that must not be
// replaced), plain FileError for what the file system refuses (a full disk, a missing folder).
#pragma once

#include "renderer/util/atomic_file.h"
#include "renderer/util/file_error.h"
#include "renderer/util/progress.h"
#include "renderer/volume.h"

#include <filesystem>
#include <stdexcept>
#include <string>
#include <vector>

namespace leapscope {

// A volume file leapscope cannot read or must not write; what() is "<file>: <problem>".
class VolumeFileError : public FileError {
  public:
    using FileError::FileError;
};

enum class ByteOrder { Little, Big };

struct VolumeSaveOptions {
    // NRRD: "encoding: gzip"; MetaImage: "CompressedData = True" (zlib stream).
    bool compress = false;
    ByteOrder byteOrder = ByteOrder::Little;
    // zlib level, 1 (fastest) to 9 (smallest); used when compress is set.
    int compressionLevel = 6;
};

// What a loader read, and what whoever reads the scan should know about it.
struct LoadedVolume {
    Volume volume;
    std::string format;     // "NRRD", "MetaImage", "NIfTI-1", "NIfTI-2", "DICOM"
    std::string seriesUid;  // DICOM: the series that was read; else empty
    // What the loader changed or assumed, one sentence each: an axis reversed, a grid
    // resampled, padding turned to air, voxels sanitized, files ignored.
    std::vector<std::string> notes;
};

struct VolumeLoadOptions {
    std::string seriesUid;      // DICOM: the series to read; empty takes the default rule
    ProgressCallback progress;  // may be empty
};

// Reads by extension (case-insensitive): .nrrd and .nhdr as NRRD, .mhd and .mha as MetaImage,
// .nii and .nii.gz as NIfTI.
// Adds a note when f32 voxels were sanitized.
LoadedVolume readVolume(const std::filesystem::path& file,
                        const VolumeLoadOptions& options = VolumeLoadOptions());
LoadedVolume readNrrd(const std::filesystem::path& file);
LoadedVolume readMetaImage(const std::filesystem::path& file);

// The volume of readVolume(), readNrrd(), readMetaImage(), without the notes.
Volume loadVolume(const std::filesystem::path& file);
Volume loadNrrd(const std::filesystem::path& file);
Volume loadMetaImage(const std::filesystem::path& file);

// Saves by extension as loadVolume reads it.
void saveVolume(const Volume& volume, const std::filesystem::path& file,
                const VolumeSaveOptions& options = VolumeSaveOptions());
void saveVolume(const Volume& volume, const std::filesystem::path& file,
                const VolumeSaveOptions& options, OutputSet& outputs);

// The data file a save of `file` writes beside its header (see saveNrrd and saveMetaImage), or
// an empty path when the data go into the header's own file. A detached header and its data are
// two files, renamed one after the other; so that a save interrupted between the two never
// leaves the old header naming new data, a save writes the name the header there does not name:
// NAME.raw, or NAME.1.raw when the header names NAME.raw (NAME.raw.gz and NAME.1.raw.gz
// compressed, NAME.zraw and NAME.1.zraw for MetaImage).
std::filesystem::path detachedDataFile(const std::filesystem::path& file,
                                       const VolumeSaveOptions& options);

// The data file the header at `file` names now, which a save of `file` makes obsolete and
// removes once the new header is in place; empty when there is none, it is the file the save
// writes, it is not one of the names above, or another header names it too.
std::filesystem::path replacedDataFile(const std::filesystem::path& file,
                                       const VolumeSaveOptions& options);

// Throws the VolumeFileError a save would throw for a file it must not replace: a detached data
// file that exists while its header does not belongs to something else (another format's
// header, the user's own data), as does one another header names. Re-saving a header over
// itself writes its other data name and then removes the old data file. Saves check this
// themselves; commands that work long before they save call it first.
void checkVolumeSave(const std::filesystem::path& file, const VolumeSaveOptions& options);

// A .nhdr target gets a detached data file beside it, NAME.raw or NAME.1.raw (NAME.raw.gz or
// NAME.1.raw.gz when compressed; detachedDataFile); any other extension gets an attached header.
void saveNrrd(const Volume& volume, const std::filesystem::path& file, bool gzip);
void saveNrrd(const Volume& volume, const std::filesystem::path& file,
              const VolumeSaveOptions& options = VolumeSaveOptions());
void saveNrrd(const Volume& volume, const std::filesystem::path& file,
              const VolumeSaveOptions& options, OutputSet& outputs);

// A .mhd target gets a detached data file beside it, NAME.raw or NAME.1.raw (NAME.zraw or
// NAME.1.zraw when compressed; detachedDataFile); any other extension (.mha) gets the data after
// the header (ElementDataFile = LOCAL).
void saveMetaImage(const Volume& volume, const std::filesystem::path& file,
                   const VolumeSaveOptions& options = VolumeSaveOptions());
void saveMetaImage(const Volume& volume, const std::filesystem::path& file,
                   const VolumeSaveOptions& options, OutputSet& outputs);

}  // namespace leapscope
