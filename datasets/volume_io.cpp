#include "datasets/volume_io.h"

#include "datasets/detail/io_common.h"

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

Volume loadVolume(const std::filesystem::path& file) {
    return formatOf(file) == Format::Nrrd ? loadNrrd(file) : loadMetaImage(file);
}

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
