#include "app/text.h"

#include <OpenImageIO/imagebuf.h>
#include <OpenImageIO/imagebufalgo.h>

#include <cstdlib>
#include <filesystem>

namespace leapscope {

std::string fontPath() {
    if (const char* f = std::getenv("LEAPSCOPE_FONT")) return f;
    const char* candidates[] = {"/usr/share/fonts/truetype/dejavu/DejaVuSans.ttf",
                                "/usr/share/fonts/TTF/DejaVuSans.ttf"};
    for (const char* c : candidates) {
        if (std::filesystem::exists(c)) return c;
    }
    return "";
}

void drawText(Image& image, int x, int y, const std::string& text, int size, glm::vec3 colour) {
    const std::string font = fontPath();
    if (font.empty() || text.empty() || image.pixels.empty()) return;
    // OpenImageIO draws into its own buffer: the image goes there and back (RGBA floats both).
    const OIIO::ROI all(0, image.width, 0, image.height, 0, 1, 0, 4);
    OIIO::ImageBuf buf(OIIO::ImageSpec(image.width, image.height, 4, OIIO::TypeDesc::FLOAT));
    buf.set_pixels(all, OIIO::TypeDesc::FLOAT, image.pixels.data());
    const float ink[4] = {colour.r, colour.g, colour.b, 1.0f};
    OIIO::ImageBufAlgo::render_text(buf, x, y, text, size, font, ink);
    buf.get_pixels(all, OIIO::TypeDesc::FLOAT, image.pixels.data());
}

}  // namespace leapscope
