// An OpenGL texture holding an 8-bit RGBA image from the CPU, for Dear ImGui to draw: the 3-D
// view, the slice views and the lines over the 3-D view. Needs a current OpenGL context.
#pragma once

#include <GL/gl.h>
#include <imgui.h>

#include <cstdint>
#include <vector>

namespace leapscope {

class GlTexture {
  public:
    GlTexture() {
        glGenTextures(1, &id_);
        glBindTexture(GL_TEXTURE_2D, id_);
        glTexParameteri(GL_TEXTURE_2D, GL_TEXTURE_MIN_FILTER, GL_LINEAR);
        glTexParameteri(GL_TEXTURE_2D, GL_TEXTURE_MAG_FILTER, GL_LINEAR);  // smooth upscaling
        glTexParameteri(GL_TEXTURE_2D, GL_TEXTURE_WRAP_S, GL_CLAMP_TO_EDGE);
        glTexParameteri(GL_TEXTURE_2D, GL_TEXTURE_WRAP_T, GL_CLAMP_TO_EDGE);
    }
    ~GlTexture() { glDeleteTextures(1, &id_); }
    GlTexture(const GlTexture&) = delete;
    GlTexture& operator=(const GlTexture&) = delete;

    // `rgba` holds width * height * 4 bytes, row-major, y down.
    void upload(const std::vector<uint8_t>& rgba, int width, int height) {
        glBindTexture(GL_TEXTURE_2D, id_);
        glPixelStorei(GL_UNPACK_ALIGNMENT, 1);
        glTexImage2D(GL_TEXTURE_2D, 0, GL_RGBA8, width, height, 0, GL_RGBA, GL_UNSIGNED_BYTE,
                     rgba.data());
        width_ = width;
        height_ = height;
    }
    // Nearest-neighbour magnification: slices show their pixels as they are.
    void setNearest() {
        glBindTexture(GL_TEXTURE_2D, id_);
        glTexParameteri(GL_TEXTURE_2D, GL_TEXTURE_MAG_FILTER, GL_NEAREST);
    }
    bool empty() const { return width_ == 0 || height_ == 0; }
    ImTextureID imguiId() const {
        return reinterpret_cast<ImTextureID>(static_cast<intptr_t>(id_));
    }

  private:
    GLuint id_ = 0;
    int width_ = 0, height_ = 0;
};

}  // namespace leapscope
