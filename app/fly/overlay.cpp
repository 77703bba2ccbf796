#include "app/fly/overlay.h"

#include "app/scene.h"

#include <imgui.h>

#include <cmath>
#include <cstdio>
#include <exception>

namespace leapscope {

namespace {

const ImVec4 kRed(1.0f, 0.25f, 0.2f, 1.0f);
const ImVec4 kGreen(0.4f, 1.0f, 0.4f, 1.0f);

}  // namespace

void drawStats(const ViewSettings& view, const PilotState& pilot, const OverlayStatus& st) {
    ImGui::SetNextWindowPos(ImVec2(8, 8), ImGuiCond_FirstUseEver);
    ImGui::SetNextWindowBgAlpha(0.55f);
    ImGui::Begin("leapscope", nullptr, ImGuiWindowFlags_AlwaysAutoResize);
    ImGui::Text("window %.0f fps (%.1f ms), renders %.1f fps", st.guiFps, st.guiFrameMs,
                st.renderFps);
    const FrameResult* f = st.frame;
    if (!f) {
        ImGui::TextUnformatted("waiting for the first frame...");
    } else if (!f->error.empty()) {
        ImGui::TextColored(kRed, "render failed: %s", f->error.c_str());
    } else {
        const RenderStats& s = f->stats;
        ImGui::Text("frame %.1f ms: detect %.1f, fill %.1f, cast %.1f", s.totalMs, s.detectMs,
                    s.fillMs, s.castMs);
        ImGui::Text("leap mode %s, %.1f samples/ray", leapModeName(s.leap), s.samplesPerRay());
        const double rays = s.rays > 0 ? double(s.rays) : 1.0;
        ImGui::Text("rays leaped %.1f%%, limited %.1f%%", 100.0 * s.leapRays / rays,
                    100.0 * s.raysLimited / rays);
        if (!s.leapNote.empty()) ImGui::TextWrapped("note: %s", s.leapNote.c_str());
        ImGui::Text("render %dx%d of %dx%d%s", f->width, f->height, st.fullWidth, st.fullHeight,
                    f->scale > 1 ? " (moving: adaptive)" : "");
        if (f->verified) {
            ImGui::Text("plain: %.1f ms, %.1f samples/ray", f->plainStats.totalMs,
                        f->plainStats.samplesPerRay());
            const bool bad = f->differingPixels != 0 || f->totalDifferingPixels != 0;
            ImGui::TextColored(bad ? kRed : kGreen,
                               "verify: %lld pixels differ (total %lld over %lld frames)%s",
                               (long long)f->differingPixels, (long long)f->totalDifferingPixels,
                               (long long)f->verifiedFrames, bad ? "  FAIL" : "  exact");
            ImGui::TextUnformatted(view.showDiff ? "left: leap buffer | right: difference x16"
                                                 : "left: leap buffer | right: plain ray casting");
        }
    }
    ImGui::Text("%s%s, %.1f mm/s", pilot.autopilot ? "autopilot" : "manual flight",
                pilot.autopilot && pilot.reverse ? " (reverse)" : "", st.speedMmPerS);
    if (!st.navigationNote.empty()) ImGui::TextColored(kRed, "%s", st.navigationNote.c_str());
    if (st.recording) ImGui::TextColored(kRed, "REC %zu poses (F5 stops)", st.recordedPoses);
    if (st.recordingMovie) {
        ImGui::TextColored(kRed, "REC movie %d frames, %.1f s (F7 stops)", st.movieFrames,
                           st.movieFrames / st.movieFps);
    }
    if (st.playing)
        ImGui::Text("playing %.1f / %.1f s (F6 stops)", st.playSeconds, st.playDuration);
    if (!st.message.empty()) {
        ImGui::TextColored(st.messageIsError ? kRed : ImVec4(1, 1, 1, 1), "%s", st.message.c_str());
    }
    ImGui::TextDisabled("H or F1: keys");
    ImGui::End();
}

namespace {

// The transfer function's points, editable. Returns true when a valid edit is ready.
bool transferFunctionPanel(ViewSettings& view) {
    bool changed = false;
    const std::vector<const char*>& names = overlayPresetNames();
    if (ImGui::Combo("preset", &view.tfPreset, names.data(), int(names.size())) &&
        view.tfPreset > 0) {
        view.tfPoints = transferFunctionPreset(names[size_t(view.tfPreset)]).points();
        changed = true;
    }
    bool edited = false;
    int remove = -1;
    for (size_t i = 0; i < view.tfPoints.size(); ++i) {
        TfPoint& p = view.tfPoints[i];
        ImGui::PushID(int(i));
        ImGui::SetNextItemWidth(90);
        float v = float(p.value);
        if (ImGui::DragFloat("##value", &v, 2.0f, -4000.0f, 4000.0f, "%.0f HU")) {
            p.value = v;
            edited = true;
        }
        ImGui::SameLine();
        ImGui::SetNextItemWidth(200);
        edited |= ImGui::ColorEdit4("##rgba", &p.rgba[0], ImGuiColorEditFlags_AlphaBar);
        ImGui::SameLine();
        if (ImGui::SmallButton("x") && view.tfPoints.size() > 1) remove = int(i);
        ImGui::PopID();
    }
    if (remove >= 0) {
        view.tfPoints.erase(view.tfPoints.begin() + remove);
        edited = true;
    }
    if (ImGui::SmallButton("add point")) {
        TfPoint p = view.tfPoints.back();
        p.value += 100.0;
        view.tfPoints.push_back(p);
        edited = true;
    }
    if (edited) view.tfPreset = 0;
    if (edited || changed) {
        // An invalid function (values out of order) stays in the editor, named in red, and the
        // worker keeps the last valid one.
        try {
            view.tf = TransferFunction(view.tfPoints);
            view.tfError.clear();
            return true;
        } catch (const std::exception& e) {
            view.tfError = e.what();
        }
    }
    if (!view.tfError.empty()) ImGui::TextColored(kRed, "%s", view.tfError.c_str());
    return false;
}

}  // namespace

bool drawSettings(ViewSettings& view, PilotState& pilot) {
    bool changed = false;
    ImGui::SetNextWindowPos(ImVec2(8, 260), ImGuiCond_FirstUseEver);
    ImGui::SetNextWindowBgAlpha(0.55f);
    ImGui::Begin("settings", nullptr, ImGuiWindowFlags_AlwaysAutoResize);
    int leap = int(view.render.leap);
    const char* modes[] = {"none", "buffer", "oracle"};
    if (ImGui::Combo("leap mode (L)", &leap, modes, 3)) {
        view.render.leap = LeapMode(leap);
        changed = true;
    }
    changed |= ImGui::Checkbox("verification (V)", &view.verify);
    if (view.verify) {
        ImGui::SameLine();
        changed |= ImGui::Checkbox("show difference", &view.showDiff);
    }
    float step = float(view.render.stepMm);
    if (ImGui::SliderFloat("step (mm)", &step, 0.05f, 2.0f, "%.3f", ImGuiSliderFlags_Logarithmic)) {
        view.render.stepMm = step;
        changed = true;
    }
    changed |= ImGui::Checkbox("shading", &view.render.shading);
    float fov = float(view.fovDeg);
    if (ImGui::SliderFloat("field of view", &fov, 20.0f, 140.0f, "%.0f deg",
                           ImGuiSliderFlags_AlwaysClamp)) {
        view.fovDeg = fov;
        changed = true;
    }
    ImGui::SliderFloat("speed (+/-)", &pilot.speedScale, kMinSpeedScale, kMaxSpeedScale, "x%.2f",
                       ImGuiSliderFlags_Logarithmic);
    int scaleIndex = view.baseScale >= 4 ? 2 : view.baseScale >= 2 ? 1 : 0;
    const char* scales[] = {"full", "1/2", "1/4"};
    if (ImGui::Combo("resolution", &scaleIndex, scales, 3)) {
        view.baseScale = 1 << scaleIndex;
        changed = true;
    }
    changed |= ImGui::Checkbox("adaptive while moving", &view.adaptive);
    if (view.adaptive) {
        float target = float(view.targetMs);
        if (ImGui::SliderFloat("target", &target, 10.0f, 200.0f, "%.0f ms/frame")) {
            view.targetMs = target;
            changed = true;
        }
    }
    if (ImGui::CollapsingHeader("transfer function")) changed |= transferFunctionPanel(view);
    ImGui::End();
    return changed;
}

const std::vector<const char*>& overlayPresetNames() {
    static const std::vector<const char*> names{"(scene / edited)", "colon", "bone"};
    return names;
}

void drawHelp(bool& open) {
    if (!open) return;
    const ImGuiIO& io = ImGui::GetIO();
    ImGui::SetNextWindowPos(ImVec2(io.DisplaySize.x * 0.5f, io.DisplaySize.y * 0.5f),
                            ImGuiCond_Appearing, ImVec2(0.5f, 0.5f));
    ImGui::Begin("keys", &open, ImGuiWindowFlags_AlwaysAutoResize);
    if (ImGui::BeginTable("keys", 2)) {
        for (const KeyHelp& k : keyHelp()) {
            ImGui::TableNextRow();
            ImGui::TableNextColumn();
            ImGui::TextUnformatted(k.keys);
            ImGui::TableNextColumn();
            ImGui::TextUnformatted(k.what);
        }
        ImGui::EndTable();
    }
    ImGui::TextDisabled("Keys go to the flight unless an ImGui widget has the keyboard.");
    ImGui::End();
}

}  // namespace leapscope
