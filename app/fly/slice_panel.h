// The slice views of the fly-through window, drawn with Dear ImGui: four slices through the focus
// point (slice_views.h) beside the 3-D view, with the camera, its view direction and the edges
// of its field of view in each, the HU and position under the cursor, window/level presets and
// dragging, and the lines where the slices cut the surface drawn over the 3-D view.
//
// A slice is resampled only when its plane or its size changed (while flying, every frame: the
// planes pass through the moving camera; at most every 12 ms), and re-windowed when only the
// window changed. The slices' parallel work runs isolated from the render worker's tasks, so
// the window never waits for a render.
#pragma once

#include "app/fly/gl_texture.h"
#include "app/fly/render_worker.h"
#include "app/fly/slice_views.h"
#include "renderer/reslice.h"
#include "renderer/volume.h"

#include <glm/vec2.hpp>
#include <glm/vec3.hpp>

#include <array>
#include <chrono>
#include <cstdint>
#include <optional>
#include <string>
#include <vector>

namespace leapscope {

struct SliceViewSettings {
    bool show = true;       // Tab
    bool linesIn3d = true;  // the planes' lines over the 3-D view
    int preset = 0;         // index into sliceWindowPresetNames(); the last is "dragged"
    WindowLevel window = windowPreset("lung");
    float zoom = 1.0f;   // 1: the whole volume across each view
    float share = 0.4f;  // of the window's width the slices may take (flyLayout)
};

// "lung / air", "soft tissue", "bone", "(dragged)".
const std::vector<const char*>& sliceWindowPresetNames();

// What a click in a slice asks of the camera.
struct CameraMove {
    enum class Kind { None, MoveTo, LookAt } kind = Kind::None;
    glm::dvec3 pointMm{0.0};
};

// The mouse this frame, in window coordinates.
struct SliceMouse {
    glm::dvec2 pos{-1.0};
    bool free = false;               // not over an ImGui window (which then has the mouse)
    bool leftPressed = false;        // this frame
    bool leftDouble = false;         // this press is a double click's second
    bool leftClickReleased = false;  // released this frame without having been dragged
    glm::dvec2 pressPos{-1.0};       // where the left button went down
    float wheel = 0.0f;              // notches: > 0 away from the viewer (along normal())
    bool rightDown = false;
    glm::dvec2 delta{0.0};  // movement since the last frame
};
// ImGui's mouse state (after ImGui::NewFrame).
SliceMouse sliceMouseFromImGui();

class SlicePanel {
  public:
    explicit SlicePanel(const Volume& volume) : volume_(volume) {}

    SliceViewSettings& settings() { return settings_; }
    const glm::dvec3& focus() const { return focus_; }
    bool focusOnCamera() const { return followCamera_; }
    void followCamera() { followCamera_ = true; }
    // The slices to `p` (a finding), until the camera is followed again.
    void focusOn(const glm::dvec3& p) {
        focus_ = p;
        followCamera_ = false;
    }
    // The world point under window position `pos` in a slice view shown, if any.
    std::optional<glm::dvec3> pointUnder(const FlyLayout& layout, const glm::dvec2& pos) const;
    // Called every frame: the focus is the camera's position while it follows the camera.
    void setCamera(const Camera& camera);

    // This frame's mouse. A click in the 3-D view sets the focus to the surface point under it
    // (the depth of `frame`, the frame on screen, may be null); wheel and right drag page and
    // window the slices; clicks in a slice come back as a camera move (a single click once the
    // double-click time has passed). What happened goes to `message` (empty: nothing to say).
    CameraMove handleMouse(const FlyLayout& layout, const FrameResult* frame,
                           const SliceMouse& mouse, double now, double doubleClickTime,
                           std::string& message);

    // Resamples what changed and draws the slices, and the lines over the 3-D view, into the
    // background draw list, after the 3-D image.
    void draw(const FlyLayout& layout, const FrameResult* frame, const Camera& camera,
              const glm::dvec2& mouse);

    // The slices' settings window.
    void drawSettings(const FlyLayout& layout);

  private:
    struct View {
        SlicePlane plane;
        int width = 0, height = 0;
        std::vector<float> values;  // HU, NaN outside the volume
        WindowLevel window{0.0, 0.0};
        bool sampled = false;
        GlTexture texture;
    };
    // Returns whether the view was resampled.
    bool updateView(View& v, const SlicePlane& plane, int width, int height);
    void drawSlices(const FlyLayout& layout, const FrameResult* frame, const Camera& camera,
                    const glm::dvec2& mouse);
    // `cam`: the camera for the 3-D image's size, whose field of view the view draws.
    void drawView(int i, const ViewRect& r, const CameraFrame& cam, const glm::dvec2& mouse);
    void drawLinesOver3d(const FlyLayout& layout, const FrameResult& frame);

    const Volume& volume_;
    SliceViewSettings settings_;
    glm::dvec3 focus_{0.0};
    bool followCamera_ = true;
    std::array<View, kSliceViews> views_;
    SliceClicks clicks_;
    std::string error_;        // why this frame's slices could not be drawn
    double wheel_ = 0.0;       // wheel movement not yet a whole page
    double resampleMs_ = 0.0;  // the last frame that resampled
    std::chrono::steady_clock::time_point lastResample_{};
    // The lines over the 3-D view and what they were computed for.
    GlTexture lines_;
    uint64_t linesFrame_ = 0;
    std::vector<PlaneLine> linesPlanes_;
};

}  // namespace leapscope
