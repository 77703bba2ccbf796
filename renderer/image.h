// A float RGBA image (premultiplied colour over a transparent background) and PNG output.
#pragma once

#include <glm/vec3.hpp>
#include <glm/vec4.hpp>

#include <filesystem>
#include <string>
#include <vector>

namespace leapscope {

struct Image {
    int width = 0, height = 0;
    std::vector<glm::vec4> pixels;  // row-major, y down

    void resize(int w, int h) {
        width = w;
        height = h;
        pixels.assign(static_cast<size_t>(w) * h, glm::vec4(0.0f));
    }
    glm::vec4& at(int x, int y) { return pixels[static_cast<size_t>(y) * width + x]; }
    const glm::vec4& at(int x, int y) const { return pixels[static_cast<size_t>(y) * width + x]; }
};

// Writes the image composited over `background` as 8-bit RGB, in the format the extension names
// (PNG, JPEG, TIFF, EXR, ... whatever OpenImageIO supports). Atomic: the image goes to a
// temporary file in the same folder and is renamed over the target only when complete.
// Throws std::runtime_error naming the file on failure.
void writeImage(const Image& image, const std::filesystem::path& path,
                glm::vec3 background = glm::vec3(0.0f));

// A fresh name for the temporary file of an atomic save of `target`: in the same folder (so the
// rename cannot cross file systems), hidden, unique in this process and among processes, ending
// in `suffix` (an image writer picks its format from it). The target's name is kept as far as
// the file system's 255-byte name limit allows, so a target of any valid name can be saved.
std::filesystem::path temporaryBeside(const std::filesystem::path& target,
                                      const std::string& suffix = ".tmp");

// Throws writeImage()'s std::runtime_error when no writer handles the path's extension, so
// commands that work long before they write can fail first.
void checkImageWriter(const std::filesystem::path& path);

}  // namespace leapscope
