#include "app/fly/slice_panel.h"

#include <glm/geometric.hpp>
#include <imgui.h>
#include <tbb/task_arena.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <exception>

namespace leapscope {

namespace {

ImU32 colourOf(SliceOrientation o, int alpha = 255) {
    const std::array<uint8_t, 3> c = sliceColour(o);
    return IM_COL32(c[0], c[1], c[2], alpha);
}

ImVec2 im(const glm::dvec2& p) { return ImVec2(float(p.x), float(p.y)); }

bool samePlane(const SlicePlane& a, const SlicePlane& b) {
    return a.center == b.center && a.right == b.right && a.down == b.down && a.pixelMm == b.pixelMm;
}

// Text with a dark shadow, readable on any grey.
void shadowedText(ImDrawList* dl, const glm::dvec2& at, ImU32 colour, const char* text) {
    dl->AddText(im(at + glm::dvec2(1.0)), IM_COL32(0, 0, 0, 220), text);
    dl->AddText(im(at), colour, text);
}

constexpr double kDirectionLineMm = 15.0;  // the view direction drawn in a slice
constexpr double kFovEdgeMm = 40.0;        // the field of view's edges drawn in a slice

}  // namespace

const std::vector<const char*>& sliceWindowPresetNames() {
    static const std::vector<const char*> names{"lung / air (W 1500, L -200)",
                                                "soft tissue (W 400, L 40)", "bone (W 2000, L 500)",
                                                "(dragged)"};
    return names;
}

SliceMouse sliceMouseFromImGui() {
    const ImGuiIO& io = ImGui::GetIO();
    SliceMouse m;
    m.pos = {io.MousePos.x, io.MousePos.y};
    m.free = !io.WantCaptureMouse;
    m.leftPressed = ImGui::IsMouseClicked(ImGuiMouseButton_Left);
    m.leftDouble = ImGui::IsMouseDoubleClicked(ImGuiMouseButton_Left);
    m.leftClickReleased = ImGui::IsMouseReleased(ImGuiMouseButton_Left) &&
                          io.MouseDragMaxDistanceSqr[ImGuiMouseButton_Left] < 9.0f;
    m.pressPos = {io.MouseClickedPos[ImGuiMouseButton_Left].x,
                  io.MouseClickedPos[ImGuiMouseButton_Left].y};
    m.wheel = io.MouseWheel;
    m.rightDown = ImGui::IsMouseDown(ImGuiMouseButton_Right);
    m.delta = {io.MouseDelta.x, io.MouseDelta.y};
    return m;
}

void SlicePanel::setCamera(const Camera& camera) {
    if (followCamera_) focus_ = camera.eye;
}

std::optional<glm::dvec3> SlicePanel::pointUnder(const FlyLayout& layout,
                                                 const glm::dvec2& pos) const {
    if (!settings_.show) return std::nullopt;
    for (int i = 0; i < kSliceViews; ++i) {
        const ViewRect& r = layout.slices[i];
        const View& v = views_[i];
        if (r.empty() || !v.sampled || !r.contains(pos.x, pos.y)) continue;
        return slicePointMm(v.plane, v.width, v.height, viewToImage(r, v.width, v.height, pos));
    }
    return std::nullopt;
}

CameraMove SlicePanel::handleMouse(const FlyLayout& layout, const FrameResult* frame,
                                   const SliceMouse& m, double now, double doubleClickTime,
                                   std::string& message) {
    message.clear();
    if (m.free && settings_.show) {
        for (int i = 0; i < kSliceViews; ++i) {
            const ViewRect& r = layout.slices[i];
            const View& v = views_[i];
            if (r.empty() || !v.sampled || !r.contains(m.pos.x, m.pos.y)) continue;
            // Whole notches page; a touchpad's fractions add up to them.
            wheel_ += m.wheel;
            const double pages = std::trunc(wheel_);
            if (pages != 0.0) {
                wheel_ -= pages;
                focus_ += pages * pageStepMm(volume_, v.plane.normal()) * v.plane.normal();
                followCamera_ = false;
            }
            if (m.rightDown && (m.delta.x != 0.0 || m.delta.y != 0.0)) {
                settings_.window = dragWindow(settings_.window, m.delta.x, m.delta.y);
                settings_.preset = int(sliceWindowPresetNames().size()) - 1;
            }
            if (m.leftPressed) {
                const glm::dvec2 xy = viewToImage(r, v.width, v.height, m.pos);
                clicks_.press({i, slicePointMm(v.plane, v.width, v.height, xy)}, now, m.leftDouble);
            }
        }
        if (m.leftClickReleased && layout.view3d.contains(m.pressPos.x, m.pressPos.y) &&
            layout.view3d.contains(m.pos.x, m.pos.y)) {
            if (!frame || frame->depth.width == 0) {
                message = "no surface to point at in this frame (verification frames have none)";
            } else {
                const std::optional<glm::ivec2> px =
                    pixelUnder(layout.view3d, frame->depth.width, frame->depth.height, m.pressPos);
                const std::optional<glm::dvec3> p =
                    px ? surfacePointAt(frame->camera, frame->depth, *px) : std::nullopt;
                if (!p) {
                    message = "nothing visible under the cursor: the slices stay";
                } else {
                    focus_ = *p;
                    followCamera_ = false;
                    char text[160];
                    std::snprintf(text, sizeof text,
                                  "slices at the surface point (%.1f, %.1f, %.1f) mm, %.1f mm "
                                  "from the camera (C: back to the camera)",
                                  p->x, p->y, p->z, glm::length(*p - frame->camera.eye));
                    message = text;
                }
            }
        }
    }
    if (const std::optional<SliceClicks::Click> c = clicks_.takeDouble()) {
        return {CameraMove::Kind::LookAt, c->pointMm};
    }
    if (const std::optional<SliceClicks::Click> c = clicks_.takeSingle(now, doubleClickTime)) {
        return {CameraMove::Kind::MoveTo, c->pointMm};
    }
    return {};
}

bool SlicePanel::updateView(View& v, const SlicePlane& plane, int width, int height) {
    const bool resample =
        !v.sampled || width != v.width || height != v.height || !samePlane(plane, v.plane);
    if (resample) {
        tbb::this_task_arena::isolate([&] { v.values = reslice(volume_, plane, width, height); });
        v.plane = plane;
        v.width = width;
        v.height = height;
        v.sampled = true;
    }
    if (resample || v.window.width != settings_.window.width ||
        v.window.level != settings_.window.level) {
        std::vector<uint8_t> rgba;
        toRgba8(windowed(v.values, width, height, settings_.window), rgba);
        v.texture.upload(rgba, width, height);
        v.texture.setNearest();
        v.window = settings_.window;
    }
    return resample;
}

void SlicePanel::draw(const FlyLayout& layout, const FrameResult* frame, const Camera& camera,
                      const glm::dvec2& mouse) {
    if (!settings_.show) return;
    // A camera the slices cannot be set up for (its up along its view) skips this frame's
    // slices and says why in the panel; the window goes on.
    try {
        error_.clear();
        drawSlices(layout, frame, camera, mouse);
    } catch (const std::exception& e) {
        error_ = e.what();
    }
}

void SlicePanel::drawSlices(const FlyLayout& layout, const FrameResult* frame, const Camera& camera,
                            const glm::dvec2& mouse) {
    if (frame && settings_.linesIn3d && frame->depth.width > 0) drawLinesOver3d(layout, *frame);
    // At most about 80 resamplings a second (12 ms apart: every frame at 60 Hz, every other one
    // at the loop's 120): the render worker needs the cores more than the slices need more.
    using Clock = std::chrono::steady_clock;
    const Clock::time_point t0 = Clock::now();
    if (t0 - lastResample_ >= std::chrono::milliseconds(12)) {
        bool resampled = false;
        for (int i = 0; i < kSliceViews; ++i) {
            const ViewRect& r = layout.slices[i];
            if (r.empty()) continue;
            resampled |= updateView(views_[i],
                                    slicePlaneFor(kSliceViewOrder[i], volume_, focus_, camera,
                                                  r.width, r.height, settings_.zoom),
                                    r.width, r.height);
        }
        if (resampled) {
            lastResample_ = t0;
            resampleMs_ = std::chrono::duration<double, std::milli>(Clock::now() - t0).count();
        }
    }
    // The field of view's edges as the image on screen has them (a verification frame's
    // halves are half as wide).
    glm::ivec2 imageSize(layout.view3d.width, layout.view3d.height);
    if (frame && frame->width > 0) {
        imageSize = {frame->verified ? frame->width / 2 : frame->width, frame->height};
    }
    const CameraFrame cam(camera, std::max(imageSize.x, 1), std::max(imageSize.y, 1));
    for (int i = 0; i < kSliceViews; ++i) {
        if (!layout.slices[i].empty() && views_[i].sampled) {
            drawView(i, layout.slices[i], cam, mouse);
        }
    }
}

void SlicePanel::drawLinesOver3d(const FlyLayout& layout, const FrameResult& frame) {
    // Following the camera, the planes pass through the frame's own eye (so one frame's lines
    // are computed once), and the oblique plane, through the eye across the view, cuts nothing
    // the camera sees.
    std::vector<PlaneLine> planes;
    for (int i = 0; i < kSliceViews; ++i) {
        const SliceOrientation o = kSliceViewOrder[i];
        if (o == SliceOrientation::Oblique && (followCamera_ || !views_[i].sampled)) continue;
        const glm::dvec3 n = o == SliceOrientation::Oblique
                                 ? views_[i].plane.normal()
                                 : standardPlane(o, glm::dvec3(0.0), 1.0).normal();
        planes.push_back({followCamera_ ? frame.camera.eye : focus_, n, sliceColour(o)});
    }
    const bool same = frame.requestId == linesFrame_ && planes.size() == linesPlanes_.size() &&
                      std::equal(planes.begin(), planes.end(), linesPlanes_.begin(),
                                 [](const PlaneLine& a, const PlaneLine& b) {
                                     return a.point == b.point && a.normal == b.normal;
                                 });
    if (!same) {
        std::vector<uint8_t> rgba;
        tbb::this_task_arena::isolate(
            [&] { rgba = planeLinesOverlay(frame.camera, frame.depth, planes); });
        lines_.upload(rgba, frame.depth.width, frame.depth.height);
        linesFrame_ = frame.requestId;
        linesPlanes_ = planes;
    }
    const ViewRect& r = layout.view3d;
    ImGui::GetBackgroundDrawList()->AddImage(lines_.imguiId(), ImVec2(float(r.x), float(r.y)),
                                             ImVec2(float(r.x + r.width), float(r.y + r.height)));
}

void SlicePanel::drawView(int i, const ViewRect& r, const CameraFrame& cam,
                          const glm::dvec2& mouse) {
    ImDrawList* dl = ImGui::GetBackgroundDrawList();
    const View& v = views_[i];
    const SliceOrientation o = kSliceViewOrder[i];
    const glm::dvec2 lo(r.x, r.y), hi(r.x + r.width, r.y + r.height);
    dl->AddImage(v.texture.imguiId(), im(lo), im(hi));
    dl->PushClipRect(im(lo), im(hi), true);
    const auto toView = [&](const glm::dvec3& p) {
        return imageToView(r, v.width, v.height, sliceImagePosition(v.plane, v.width, v.height, p));
    };
    // The camera: its field of view's edges (the corner rays, projected), view direction, eye.
    const double w = cam.width(), h = cam.height();
    const glm::dvec2 eye = toView(cam.eye());
    for (const glm::dvec2 corner :
         {glm::dvec2(0, 0), glm::dvec2(w, 0), glm::dvec2(0, h), glm::dvec2(w, h)}) {
        glm::dvec3 origin, dir;
        cam.rayThrough(corner.x, corner.y, origin, dir);
        dl->AddLine(im(eye), im(toView(origin + kFovEdgeMm * dir)), IM_COL32(255, 255, 255, 110));
    }
    dl->AddLine(im(eye), im(toView(cam.eye() + kDirectionLineMm * cam.forward())),
                IM_COL32(255, 255, 255, 255), 2.0f);
    dl->AddCircleFilled(im(eye), 4.0f, IM_COL32(255, 255, 255, 255));
    if (!followCamera_) {  // the focus, where the slices cross
        const glm::dvec2 f = toView(focus_);
        dl->AddLine(im(f - glm::dvec2(7, 0)), im(f + glm::dvec2(7, 0)), colourOf(o), 1.5f);
        dl->AddLine(im(f - glm::dvec2(0, 7)), im(f + glm::dvec2(0, 7)), colourOf(o), 1.5f);
    }
    // Name, patient sides and what is under the cursor.
    const ImU32 text = IM_COL32(235, 235, 235, 255);
    char line[128];
    if (o == SliceOrientation::Oblique) {
        std::snprintf(line, sizeof line, "oblique  %.1f mm ahead",
                      glm::dot(focus_ - cam.eye(), cam.forward()));
    } else {
        const int axis = o == SliceOrientation::Axial ? 2 : o == SliceOrientation::Coronal ? 1 : 0;
        std::snprintf(line, sizeof line, "%s  %c %.1f mm", sliceOrientationName(o), "xyz"[axis],
                      focus_[axis]);
    }
    shadowedText(dl, lo + glm::dvec2(4, 2), colourOf(o), line);
    const glm::dvec2 mid = 0.5 * (lo + hi);
    shadowedText(dl, {lo.x + 3, mid.y - 7}, text, patientSide(-v.plane.right));
    shadowedText(dl, {hi.x - 11, mid.y - 7}, text, patientSide(v.plane.right));
    shadowedText(dl, {mid.x - 4, lo.y + 16}, text, patientSide(-v.plane.down));
    shadowedText(dl, {mid.x - 4, hi.y - 16}, text, patientSide(v.plane.down));
    if (const std::optional<glm::ivec2> px = pixelUnder(r, v.width, v.height, mouse)) {
        const float hu = v.values[size_t(px->y) * size_t(v.width) + size_t(px->x)];
        const glm::dvec3 p = slicePointMm(v.plane, v.width, v.height, glm::dvec2(*px) + 0.5);
        if (std::isnan(hu)) {
            std::snprintf(line, sizeof line, "outside the volume");
        } else {
            std::snprintf(line, sizeof line, "%.0f HU  (%.1f, %.1f, %.1f) mm", hu, p.x, p.y, p.z);
        }
        shadowedText(dl, {lo.x + 4, hi.y - 32}, text, line);
    }
    dl->PopClipRect();
    dl->AddRect(im(lo), im(hi), colourOf(o, 200));
}

void SlicePanel::drawSettings(const FlyLayout& layout) {
    const ViewRect& below = layout.slices[kSliceViews - 2];
    const float y = below.empty() ? 520.0f : float(below.y + below.height + 8);
    ImGui::SetNextWindowPos(ImVec2(below.empty() ? 8.0f : float(below.x + 8), y),
                            ImGuiCond_FirstUseEver);
    ImGui::SetNextWindowBgAlpha(0.55f);
    ImGui::Begin("slices", nullptr, ImGuiWindowFlags_AlwaysAutoResize);
    ImGui::Checkbox("slice views (Tab)", &settings_.show);
    ImGui::SameLine();
    ImGui::Checkbox("lines in 3-D", &settings_.linesIn3d);
    const std::vector<const char*>& names = sliceWindowPresetNames();
    if (ImGui::Combo("window", &settings_.preset, names.data(), int(names.size()))) {
        const char* keys[] = {"lung", "soft-tissue", "bone"};
        if (settings_.preset < 3) settings_.window = windowPreset(keys[settings_.preset]);
    }
    float wl[2] = {float(settings_.window.width), float(settings_.window.level)};
    if (ImGui::DragFloat2("W, L (HU)", wl, 2.0f, -3000.0f, 6000.0f, "%.0f")) {
        settings_.window = {std::max(1.0, double(wl[0])), double(wl[1])};
        settings_.preset = int(names.size()) - 1;
    }
    ImGui::SliderFloat("zoom", &settings_.zoom, 1.0f, 16.0f, "x%.1f", ImGuiSliderFlags_Logarithmic);
    ImGui::SliderFloat("width share", &settings_.share, 0.2f, 0.6f, "%.2f");
    if (followCamera_) {
        ImGui::TextUnformatted("focus: the camera");
    } else {
        ImGui::Text("focus: (%.1f, %.1f, %.1f) mm", focus_.x, focus_.y, focus_.z);
        ImGui::SameLine();
        if (ImGui::SmallButton("camera (C)")) followCamera_ = true;
    }
    ImGui::Text("last resampled in %.1f ms (4 views, windowed and uploaded)", resampleMs_);
    if (!error_.empty()) ImGui::TextColored(ImVec4(1.0f, 0.25f, 0.2f, 1.0f), "%s", error_.c_str());
    ImGui::TextDisabled("click 3-D: focus  click slice: move  double-click: turn");
    ImGui::TextDisabled("wheel: page  right drag: window/level");
    ImGui::End();
}

}  // namespace leapscope
