#include "datasets/volume_io.h"

#include "datasets/detail/io_common.h"
#include "datasets/dicom.h"
#include "datasets/nifti.h"

namespace leapscope {

namespace {

enum class Format { Nrrd, MetaImage, Nifti, Unknown };

Format formatFor(const std::filesystem::path& file) {
    // Before the extension: ".nii.gz" is two of them.
    if (isNiftiFileName(file)) return Format::Nifti;
    const std::string ext = detail::toLower(file.extension().string());
    if (ext == ".nrrd" || ext == ".nhdr") return Format::Nrrd;
    if (ext == ".mhd" || ext == ".mha") return Format::MetaImage;
    return Format::Unknown;
}

Format formatOf(const std::filesystem::path& file) {
    const Format f = formatFor(file);
    if (f != Format::Unknown) return f;
    const std::string ext = detail::toLower(file.extension().string());
    if (ext == ".hdr" || ext == ".img") {
        detail::fail(file,
                     "NIfTI and Analyze .hdr/.img pairs are not supported (leapscope reads "
                     "single-file .nii and .nii.gz)");
    }
    detail::fail(file, "unknown volume file extension " + detail::quoteForMessage(ext) +
                           " (leapscope reads .nrrd, .nhdr, .mhd, .mha, .nii and .nii.gz files, "
                           "and DICOM files and folders)");
}

LoadedVolume readByFormat(const std::filesystem::path& file) {
    switch (formatOf(file)) {
        case Format::Nrrd:
            return readNrrd(file);
        case Format::MetaImage:
            return readMetaImage(file);
        case Format::Nifti:
        case Format::Unknown:
            break;
    }
    return readNifti(file);
}

}  // namespace

LoadedVolume readVolume(const std::filesystem::path& file, const VolumeLoadOptions& options) {
    LoadedVolume loaded;
    // A name with a volume file's extension is that format, even when it is a folder (which
    // that reader refuses); anything else that is a folder or has the DICOM preamble is DICOM.
    if (formatFor(file) == Format::Unknown && isDicomInput(file)) {
        loaded = readDicom(file, options);
    } else {
        loaded = readByFormat(file);
        if (options.progress) options.progress(1.0);
    }
    if (const int64_t n = loaded.volume.sanitizedVoxels(); n > 0) {
        loaded.notes.push_back(std::to_string(n) +
                               " f32 voxels were not finite or beyond +-1e18 and were clamped "
                               "(NaN and -Inf to -1e18, +Inf to +1e18)");
    }
    return loaded;
}

Volume loadVolume(const std::filesystem::path& file) { return readVolume(file).volume; }
Volume loadNrrd(const std::filesystem::path& file) { return readNrrd(file).volume; }
Volume loadMetaImage(const std::filesystem::path& file) { return readMetaImage(file).volume; }

void saveVolume(const Volume& volume, const std::filesystem::path& file,
                const VolumeSaveOptions& options, OutputSet& outputs) {
    switch (formatOf(file)) {
        case Format::Nrrd:
            return saveNrrd(volume, file, options, outputs);
        case Format::MetaImage:
            return saveMetaImage(volume, file, options, outputs);
        case Format::Nifti:
        case Format::Unknown:  // formatOf() throws first
            return saveNifti(volume, file, options, outputs);
    }
}

void saveVolume(const Volume& volume, const std::filesystem::path& file,
                const VolumeSaveOptions& options) {
    OutputSet outputs;
    saveVolume(volume, file, options, outputs);
    outputs.publish();
}

std::filesystem::path detachedDataFile(const std::filesystem::path& file,
                                       const VolumeSaveOptions& options) {
    const std::string ext = detail::toLower(file.extension().string());
    const std::string stem = file.stem().string();
    const std::filesystem::path dir = file.parent_path();
    if (ext == ".nhdr") return dir / (stem + (options.compress ? ".raw.gz" : ".raw"));
    if (ext == ".mhd") return dir / (stem + (options.compress ? ".zraw" : ".raw"));
    return {};
}

void checkVolumeSave(const std::filesystem::path& file, const VolumeSaveOptions& options) {
    const std::filesystem::path data = detachedDataFile(file, options);
    std::error_code ec;
    if (!data.empty() && std::filesystem::exists(data, ec) && !std::filesystem::exists(file, ec)) {
        detail::fail(file, "its data file '" + data.string() +
                               "' exists already and may belong to another volume: not replacing "
                               "it (remove it, or choose another name)");
    }
}

}  // namespace leapscope
