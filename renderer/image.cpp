#include "renderer/image.h"

#include "renderer/util/atomic_file.h"
#include "renderer/util/file_error.h"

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

}  // namespace

void checkImageWriter(const std::filesystem::path& path) { createWriter(path); }

void writeImage(const Image& image, StagedFile& file, glm::vec3 background) {
    const std::filesystem::path& path = file.target();
    if (image.width <= 0 || image.height <= 0) throw FileError(path, "cannot write an empty image");
    std::vector<unsigned char> rgb(static_cast<size_t>(image.width) * image.height * 3);
    for (size_t i = 0; i < image.pixels.size(); ++i) {
        const glm::vec4 p = image.pixels[i];
        for (int c = 0; c < 3; ++c) {
            const float v = p[c] + (1.0f - p.a) * background[c];
            rgb[3 * i + c] =
                static_cast<unsigned char>(std::lround(std::clamp(v, 0.0f, 1.0f) * 255.0f));
        }
    }
    // The writer for the target's type, writing the temporary (whose name ends the same way).
    auto out = createWriter(path);
    OIIO::ImageSpec spec(image.width, image.height, 3, OIIO::TypeDesc::UINT8);
    if (!out->open(file.temporary().string(), spec) ||
        !out->write_image(OIIO::TypeDesc::UINT8, rgb.data()) || !out->close()) {
        throw FileError(path, "cannot write image: " + out->geterror());
    }
    file.finish();
}

void writeImage(const Image& image, const std::filesystem::path& path, glm::vec3 background) {
    StagedFile file(path, path.extension().string());
    writeImage(image, file, background);
    file.publish();
}

}  // namespace leapscope
