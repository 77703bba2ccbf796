// Text drawn into images (charts, key images) with OpenImageIO's text rendering, which needs a
// TrueType font: DejaVu Sans (Debian's fonts-dejavu-core) or $LEAPSCOPE_FONT.
#pragma once

#include "renderer/image.h"

#include <glm/vec3.hpp>

#include <string>

namespace leapscope {

// The font text is drawn with: $LEAPSCOPE_FONT, else DejaVu Sans where Debian or Arch put it;
// empty when there is none (images then have no text).
std::string fontPath();

// Draws `text` in opaque `colour` with its baseline at y, starting at x, `size` pixels high,
// clipped to the image. Draws nothing without a font.
void drawText(Image& image, int x, int y, const std::string& text, int size, glm::vec3 colour);

}  // namespace leapscope
