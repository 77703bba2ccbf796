#include "renderer/image.h"

#include "renderer/util/atomic_file.h"
#include "renderer/util/file_error.h"

#include <OpenImageIO/filesystem.h>
#include <OpenImageIO/imageio.h>

#include <algorithm>
#include <cmath>
#include <string>

namespace leapscope {

namespace {

auto createWriter(const std::filesystem::path& path) {
    auto out = OIIO::ImageOutput::create(path.string());
    if (!out) {
        throw FileError(path, "no image writer for this file type (" + OIIO::geterror() + ")");
    }
    return out;
}

// Throws unless `written` holds a whole image of the size written; `path` names the target.
void checkReadsBack(const std::filesystem::path& written, const std::filesystem::path& path,
                    int width, int height) {
    auto in = OIIO::ImageInput::open(written.string());
    if (!in) throw FileError(path, "cannot write image: the file written does not read back");
    const OIIO::ImageSpec& spec = in->spec();
    std::vector<unsigned char> pixels(size_t(spec.width) * spec.height * spec.nchannels);
    if (spec.width != width || spec.height != height ||
        !in->read_image(0, 0, 0, spec.nchannels, OIIO::TypeDesc::UINT8, pixels.data())) {
        throw FileError(path, "cannot write image: the file written does not read back whole (" +
                                  in->geterror() + ")");
    }
}

}  // namespace

void checkImageWriter(const std::filesystem::path& path) { createWriter(path); }

namespace {

// Encodes `pixels` (spec's size and channels, of `type`) in the target's format into `file`.
// OpenImageIO's writers do not all report a failed write (its PNG writer returns success for a
// file cut short by a full disk), so the file is encoded in memory and written by the staged
// file, whose writes report every failure.
void encode(StagedFile& file, const OIIO::ImageSpec& spec, OIIO::TypeDesc type,
            const void* pixels) {
    const std::filesystem::path& path = file.target();
    auto out = createWriter(path);
    if (out->supports("ioproxy")) {
        std::vector<unsigned char> encoded;
        OIIO::Filesystem::IOVecOutput memory(encoded);
        if (!out->set_ioproxy(&memory) || !out->open(path.string(), spec) ||
            !out->write_image(type, pixels) || !out->close()) {
            throw FileError(path, "cannot write image: " + out->geterror());
        }
        file.write(encoded.data(), encoded.size());
    } else {
        // A format written only to a named file: into the temporary (named with the same
        // extension), then read back whole, which a file cut short fails.
        if (!out->open(file.temporary().string(), spec) || !out->write_image(type, pixels) ||
            !out->close()) {
            throw FileError(path, "cannot write image: " + out->geterror());
        }
        checkReadsBack(file.temporary(), path, spec.width, spec.height);
    }
    file.finish();
}

}  // namespace

void toRgba8(const Image& image, std::vector<uint8_t>& out) {
    out.resize(image.pixels.size() * 4);
    for (size_t i = 0; i < image.pixels.size(); ++i) {
        for (int c = 0; c < 3; ++c) out[4 * i + c] = toByte(image.pixels[i][c]);
        out[4 * i + 3] = 255;
    }
}

Image fromRgba8(const uint8_t* rgba, int width, int height) {
    Image image;
    image.resize(width, height);
    for (size_t i = 0; i < image.pixels.size(); ++i) {
        const uint8_t* p = rgba + 4 * i;
        image.pixels[i] = glm::vec4(p[0] / 255.0f, p[1] / 255.0f, p[2] / 255.0f, 1.0f);
    }
    return image;
}

void writeImage(const Image& image, StagedFile& file, glm::vec3 background) {
    const std::filesystem::path& path = file.target();
    if (image.width <= 0 || image.height <= 0) throw FileError(path, "cannot write an empty image");
    std::vector<unsigned char> rgb(static_cast<size_t>(image.width) * image.height * 3);
    for (size_t i = 0; i < image.pixels.size(); ++i) {
        const glm::vec4 p = image.pixels[i];
        for (int c = 0; c < 3; ++c) {
            const float v = p[c] + (1.0f - p.a) * background[c];
            rgb[3 * i + c] = toByte(v);
        }
    }
    encode(file, OIIO::ImageSpec(image.width, image.height, 3, OIIO::TypeDesc::UINT8),
           OIIO::TypeDesc::UINT8, rgb.data());
}

void writeFloatImage(const std::vector<float>& values, int width, int height, StagedFile& file) {
    if (width <= 0 || height <= 0 || values.size() != size_t(width) * size_t(height)) {
        throw FileError(file.target(), "cannot write an empty or mis-sized image");
    }
    encode(file, OIIO::ImageSpec(width, height, 1, OIIO::TypeDesc::FLOAT), OIIO::TypeDesc::FLOAT,
           values.data());
}

StagedFile& stageImage(OutputSet& outputs, const std::filesystem::path& path) {
    return outputs.stage(path, path.extension().string());
}

void writeImage(const Image& image, const std::filesystem::path& path, glm::vec3 background) {
    OutputSet outputs;
    writeImage(image, stageImage(outputs, path), background);
    outputs.publish();
}

}  // namespace leapscope
