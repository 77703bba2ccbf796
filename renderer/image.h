// A float RGBA image (premultiplied colour over a transparent background) and PNG output.
#pragma once

#include <glm/vec3.hpp>
#include <glm/vec4.hpp>

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <filesystem>
#include <string>
#include <vector>

namespace leapscope {

class OutputSet;
class StagedFile;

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

// One channel as 8 bits: clamped to [0, 1] and rounded. Every 8-bit output rounds this way (image
// files, the window's textures, movies), so each shows the same bytes.
inline uint8_t toByte(float v) {
    return static_cast<uint8_t>(std::lround(std::clamp(v, 0.0f, 1.0f) * 255.0f));
}
// Premultiplied float RGBA over black to 8-bit RGBA (alpha 255), and back (opaque).
void toRgba8(const Image& image, std::vector<uint8_t>& out);
Image fromRgba8(const uint8_t* rgba, int width, int height);

// Writes the image composited over `background` as 8-bit RGB, in the format the extension names
// (PNG, JPEG, TIFF, EXR, ... whatever OpenImageIO supports), atomically (util/atomic_file.h).
// Throws FileError naming the file on failure.
void writeImage(const Image& image, const std::filesystem::path& path,
                glm::vec3 background = glm::vec3(0.0f));
// The same into a staged output (stageImage()), which the caller publishes with a command's other
// outputs.
void writeImage(const Image& image, StagedFile& out, glm::vec3 background = glm::vec3(0.0f));

// One float channel per pixel (row-major, y down), e.g. HU or depths, unscaled: for formats that
// hold floats (.exr, .tif, .pfm); others round them to their own type. Atomic as writeImage.
void writeFloatImage(const std::vector<float>& values, int width, int height, StagedFile& out);

// An image output staged in `outputs`, its temporary named with the target's extension (a writer
// that opens the file by name picks its format from it).
StagedFile& stageImage(OutputSet& outputs, const std::filesystem::path& path);

// Throws writeImage()'s FileError when no writer handles the path's extension, so commands that
// work long before they write can fail first.
void checkImageWriter(const std::filesystem::path& path);

}  // namespace leapscope
