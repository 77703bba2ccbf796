#include "datasets/volume_io.h"

#include "datasets/detail/io_common.h"
#include "datasets/dicom.h"
#include "datasets/nifti.h"

#include <fstream>
#include <string_view>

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

namespace {

namespace fs = std::filesystem;

// What a detached data file's name ends in, for the header `file` (empty: not a detached kind).
std::string dataSuffix(const fs::path& file, bool compress) {
    const std::string ext = detail::toLower(file.extension().string());
    if (ext == ".nhdr") return compress ? ".raw.gz" : ".raw";
    if (ext == ".mhd") return compress ? ".zraw" : ".raw";
    return {};
}

// The two names a save of `file` chooses between: NAME + suffix and NAME.1 + suffix.
fs::path dataName(const fs::path& file, const std::string& suffix, bool alternate) {
    return file.parent_path() / (file.stem().string() + (alternate ? ".1" : "") + suffix);
}

bool samePath(const fs::path& a, const fs::path& b) {
    return !a.empty() && a.lexically_normal() == b.lexically_normal();
}

// The one data file the header at `file` names now, as a path beside it; empty when there is no
// such header, it names none (attached data) or several (a list or a pattern), or it cannot be
// read. Reads the fields (at most 64 KB) line by line, as the loaders find them.
fs::path namedDataFile(const fs::path& file) {
    const bool nrrd = detail::toLower(file.extension().string()) == ".nhdr";
    std::ifstream in(file, std::ios::binary);
    std::string line;
    for (size_t read = 0; read < 65536 && std::getline(in, line); read += line.size() + 1) {
        std::string_view l = line;
        if (!l.empty() && l.back() == '\r') l.remove_suffix(1);
        std::string_view value;
        bool found = false;
        if (nrrd) {
            if (l.empty()) break;  // the end of the header
            for (const std::string_view key : {"data file:", "datafile:"}) {
                if (l.substr(0, key.size()) == key) {
                    value = l.substr(key.size());
                    found = true;
                }
            }
        } else if (const size_t eq = l.find('='); eq != std::string_view::npos) {
            found = detail::trim(l.substr(0, eq)) == "ElementDataFile";
            value = l.substr(eq + 1);
        }
        if (!found) continue;
        value = detail::trim(value);
        if (value.empty() || value == "LOCAL" || value.substr(0, 4) == "LIST" ||
            value.find('%') != std::string_view::npos) {
            return {};
        }
        return file.parent_path() / std::string(value);
    }
    return {};
}

// A header other than `file` that names `data`: one of the names leapscope would pair with it
// (the same stem as `file`, or as `data`, in either detached format). Empty when none does.
fs::path otherHeaderNaming(const fs::path& file, const fs::path& data, const std::string& suffix) {
    std::string dataStem = data.filename().string();
    dataStem.resize(dataStem.size() - suffix.size());
    for (const std::string& stem : {file.stem().string(), dataStem}) {
        for (const char* ext : {".nhdr", ".mhd"}) {
            const fs::path header = file.parent_path() / (stem + ext);
            if (!samePath(header, file) && samePath(namedDataFile(header), data)) return header;
        }
    }
    return {};
}

}  // namespace

std::filesystem::path detachedDataFile(const std::filesystem::path& file,
                                       const VolumeSaveOptions& options) {
    const std::string suffix = dataSuffix(file, options.compress);
    if (suffix.empty()) return {};
    const fs::path first = dataName(file, suffix, false);
    return samePath(namedDataFile(file), first) ? dataName(file, suffix, true) : first;
}

std::filesystem::path replacedDataFile(const std::filesystem::path& file,
                                       const VolumeSaveOptions& options) {
    const fs::path written = detachedDataFile(file, options);
    if (written.empty()) return {};
    const fs::path named = namedDataFile(file);
    for (const bool compress : {false, true}) {
        const std::string suffix = dataSuffix(file, compress);
        for (const bool alternate : {false, true}) {
            const fs::path own = dataName(file, suffix, alternate);
            if (samePath(named, own) && !samePath(named, written) &&
                otherHeaderNaming(file, own, suffix).empty()) {
                return own;
            }
        }
    }
    return {};  // none, the one being written, not a name leapscope gives, or shared
}

void checkVolumeSave(const std::filesystem::path& file, const VolumeSaveOptions& options) {
    const fs::path data = detachedDataFile(file, options);
    std::error_code ec;
    if (data.empty() || !fs::exists(data, ec)) return;
    if (!fs::exists(file, ec)) {
        detail::fail(file, "its data file '" + data.string() +
                               "' exists already and may belong to another volume: not replacing "
                               "it (remove it, or choose another name)");
    }
    // The header is there and does not name this file: it is left over from a save that was
    // interrupted, unless another header names it.
    const fs::path other = otherHeaderNaming(file, data, dataSuffix(file, options.compress));
    if (!other.empty()) {
        detail::fail(file, "its data file '" + data.string() + "' belongs to '" + other.string() +
                               "': not replacing it (remove it, or choose another name)");
    }
}

}  // namespace leapscope
