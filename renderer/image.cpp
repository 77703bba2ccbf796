#include "renderer/image.h"

#include <OpenImageIO/imageio.h>
#include <unistd.h>

#include <algorithm>
#include <atomic>
#include <cmath>
#include <stdexcept>
#include <string>

namespace leapscope {

namespace {
auto createWriter(const std::filesystem::path& path) {
    auto out = OIIO::ImageOutput::create(path.string());
    if (!out) {
        throw std::runtime_error(path.string() + ": no image writer for this file type (" +
                                 OIIO::geterror() + ")");
    }
    return out;
}
}  // namespace

std::filesystem::path temporaryBeside(const std::filesystem::path& target,
                                      const std::string& suffix) {
    static std::atomic<uint64_t> counter{0};
    const std::string tag =
        ".tmp" + std::to_string(::getpid()) + "-" + std::to_string(counter++) + suffix;
    constexpr size_t kMaxName = 255;  // bytes, NAME_MAX on Linux file systems
    std::string name = target.filename().string();
    const size_t room = kMaxName - 1 - tag.size();  // "." + name + tag
    if (name.size() > room) name.resize(room);
    return target.parent_path() / ("." + name + tag);
}

void checkImageWriter(const std::filesystem::path& path) { createWriter(path); }

void writeImage(const Image& image, const std::filesystem::path& path, glm::vec3 background) {
    namespace fs = std::filesystem;
    if (image.width <= 0 || image.height <= 0) {
        throw std::runtime_error(path.string() + ": cannot write an empty image");
    }
    std::vector<unsigned char> rgb(static_cast<size_t>(image.width) * image.height * 3);
    for (size_t i = 0; i < image.pixels.size(); ++i) {
        const glm::vec4 p = image.pixels[i];
        for (int c = 0; c < 3; ++c) {
            const float v = p[c] + (1.0f - p.a) * background[c];
            rgb[3 * i + c] = static_cast<unsigned char>(std::lround(std::clamp(v, 0.0f, 1.0f) * 255.0f));
        }
    }
    // Same folder, same extension (OpenImageIO picks the format from it).
    const fs::path tmp = temporaryBeside(path, path.extension().string());
    auto out = createWriter(path);
    OIIO::ImageSpec spec(image.width, image.height, 3, OIIO::TypeDesc::UINT8);
    if (!out->open(tmp.string(), spec) || !out->write_image(OIIO::TypeDesc::UINT8, rgb.data()) ||
        !out->close()) {
        const std::string err = out->geterror();
        std::error_code ec;
        fs::remove(tmp, ec);
        throw std::runtime_error(path.string() + ": cannot write image: " + err);
    }
    std::error_code ec;
    fs::rename(tmp, path, ec);
    if (ec) {
        fs::remove(tmp, ec);
        throw std::runtime_error(path.string() + ": cannot write image: " + ec.message());
    }
}

}  // namespace leapscope
