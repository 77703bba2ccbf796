#include "datasets/volume_io.h"

#include "datasets/detail/io_common.h"
#include "datasets/dicom.h"

namespace leapscope {

namespace {

enum class Format { Nrrd, MetaImage };

Format formatOf(const std::filesystem::path& file) {
    const std::string ext = detail::toLower(file.extension().string());
    if (ext == ".nrrd" || ext == ".nhdr") return Format::Nrrd;
    if (ext == ".mhd" || ext == ".mha") return Format::MetaImage;
    detail::fail(file, "unknown volume file extension " + detail::quoteForMessage(ext) +
                           " (leapscope reads .nrrd, .nhdr, .mhd and .mha)");
}

}  // namespace

LoadedVolume readVolume(const std::filesystem::path& file, const VolumeLoadOptions& options) {
    LoadedVolume loaded;
    if (isDicomInput(file)) {
        loaded = readDicom(file, options);
    } else {
        loaded = formatOf(file) == Format::Nrrd ? readNrrd(file) : readMetaImage(file);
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
    if (formatOf(file) == Format::Nrrd) {
        saveNrrd(volume, file, options, outputs);
    } else {
        saveMetaImage(volume, file, options, outputs);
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
