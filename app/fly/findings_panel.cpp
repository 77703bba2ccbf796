#include "app/fly/findings_panel.h"

#include <glm/geometric.hpp>
#include <imgui.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstring>

namespace leapscope {

namespace {

const ImVec4 kRed(1.0f, 0.25f, 0.2f, 1.0f);
const ImVec4 kGreen(0.4f, 1.0f, 0.4f, 1.0f);
const ImVec4 kYellow(1.0f, 0.9f, 0.2f, 1.0f);
const ImU32 kMarkColour = IM_COL32(255, 230, 50, 255);
const ImU32 kHiddenColour = IM_COL32(255, 230, 50, 90);  // behind the wall the view shows
// A mark counts as in sight when it is no farther than the surface the frame shows at its pixel
// plus this (the surface point of a click lies within a sample step of it).
constexpr double kInSightMm = 2.0;

// The size alone, for the list's size column and the measurement's label.
std::string sizeOnly(const Finding& f) {
    const std::optional<double> size = f.sizeMm();
    if (!size) return "-";
    char text[32];
    std::snprintf(text, sizeof text, "%.1f mm", *size);
    return text;
}

// World points -> the 3-D view's window coordinates, as the frame on screen sees them.
class ViewProjection {
  public:
    ViewProjection(const ViewRect& r, const FrameResult& frame)
        : r_(r), frame_(frame), cam_(frame.camera, frame.width, frame.height) {}

    std::optional<ImVec2> at(const glm::dvec3& p) const {
        const std::optional<glm::dvec2> xy = cam_.imagePosition(p);
        if (!xy) return std::nullopt;
        return ImVec2(float(r_.x + xy->x * r_.width / frame_.width),
                      float(r_.y + xy->y * r_.height / frame_.height));
    }
    // Whether p is not hidden behind the surface the frame shows at its pixel.
    bool inSight(const glm::dvec3& p) const {
        const DepthImage& d = frame_.depth;
        const std::optional<glm::dvec2> xy = cam_.imagePosition(p);
        if (!xy || d.width != frame_.width || d.height != frame_.height) return true;
        const int x = int(std::floor(xy->x)), y = int(std::floor(xy->y));
        if (x < 0 || y < 0 || x >= d.width || y >= d.height) return false;
        const double t = d.t[size_t(y) * d.width + x];
        return glm::length(p - frame_.camera.eye) <= t + kInSightMm;
    }

  private:
    const ViewRect& r_;
    const FrameResult& frame_;
    CameraFrame cam_;
};

}  // namespace

FindingsPanel::Asked FindingsPanel::drawWindow() {
    Asked asked;
    ImGui::SetNextWindowPos(ImVec2(340, 560), ImGuiCond_FirstUseEver);
    ImGui::SetNextWindowBgAlpha(0.55f);
    ImGui::Begin("findings", nullptr, ImGuiWindowFlags_AlwaysAutoResize);
    ImGui::Text("%zu in %s", session_.findings().findings.size(),
                session_.file().filename().string().c_str());
    if (session_.unsaved()) {
        ImGui::SameLine();
        ImGui::TextColored(kRed, "(not saved)");
    }
    asked.mark = ImGui::Button("mark (F)");
    ImGui::SameLine();
    if (session_.selected() == 0) ImGui::BeginDisabled();
    asked.measure = ImGui::Button("measure (M)");
    if (session_.selected() == 0) ImGui::EndDisabled();
    if (session_.armed()) ImGui::TextColored(kYellow, "%s", session_.prompt().c_str());
    drawList(asked);
    drawSelected(asked);
    if (truth_) drawAnswerKey();
    ImGui::End();
    return asked;
}

void FindingsPanel::drawList(Asked& asked) {
    const Findings& all = session_.findings();
    if (all.findings.empty()) {
        ImGui::TextDisabled("none yet: F, then click the wall");
        return;
    }
    if (!ImGui::BeginTable("list", 6, ImGuiTableFlags_RowBg | ImGuiTableFlags_SizingFixedFit))
        return;
    for (const char* h : {"#", "position (mm)", "from rectum", "size", "category", "note"})
        ImGui::TableSetupColumn(h);
    ImGui::TableHeadersRow();
    for (const Finding& f : all.findings) {
        ImGui::TableNextRow();
        ImGui::TableNextColumn();
        char label[16];
        std::snprintf(label, sizeof label, "%d", f.number);
        if (ImGui::Selectable(label, session_.selected() == f.number,
                              ImGuiSelectableFlags_SpanAllColumns)) {
            session_.select(f.number);
            asked.goTo = f.number;
        }
        ImGui::TableNextColumn();
        ImGui::Text("%.1f, %.1f, %.1f", f.positionMm.x, f.positionMm.y, f.positionMm.z);
        ImGui::TableNextColumn();
        if (f.centerlineMm)
            ImGui::Text("%.0f mm", *f.centerlineMm);
        else
            ImGui::TextDisabled("-");
        ImGui::TableNextColumn();
        ImGui::TextUnformatted(sizeOnly(f).c_str());
        ImGui::TableNextColumn();
        ImGui::TextUnformatted(sizeCategoryText(f.category()));
        ImGui::TableNextColumn();
        ImGui::TextUnformatted(f.note.c_str());
    }
    ImGui::EndTable();
}

// The selected finding: its note (saved when the field is left) and its deletion.
void FindingsPanel::drawSelected(Asked& asked) {
    const Finding* f = session_.finding(session_.selected());
    if (!f) return;
    if (editing_ != f->number) {
        editing_ = f->number;
        // Room for the whole note and as much again: a note read from a file is never cut.
        noteText_.assign(std::max<size_t>(1024, 2 * f->note.size() + 1), '\0');
        std::copy(f->note.begin(), f->note.end(), noteText_.begin());
    }
    ImGui::SetNextItemWidth(260);
    ImGui::InputText("note", noteText_.data(), noteText_.size());
    if (ImGui::IsItemDeactivatedAfterEdit() && session_.setNote(f->number, noteText_.data())) {
        asked.edited = true;
    }
    ImGui::SameLine();
    if (ImGui::Button("delete")) ImGui::OpenPopup("delete finding");
    if (ImGui::BeginPopup("delete finding")) {
        ImGui::Text("Delete finding %d and its key image?", f->number);
        if (ImGui::Button("delete it")) {
            session_.remove(f->number);
            editing_ = 0;
            asked.edited = true;
            ImGui::CloseCurrentPopup();
        }
        ImGui::SameLine();
        if (ImGui::Button("keep it")) ImGui::CloseCurrentPopup();
        ImGui::EndPopup();
    }
}

// The synthetic colon's answer key, hidden until asked for (it is a practice case).
void FindingsPanel::drawAnswerKey() {
    ImGui::Checkbox("show the answer key", &showAnswers_);
    if (!showAnswers_) return;
    const FindingsCheck check = checkFindings(session_.findings(), *truth_);
    ImGui::Text("%d of %zu polyps found, %zu false marks", check.found(), check.polyps.size(),
                check.falseMarks.size());
    for (size_t i = 0; i < check.polyps.size(); ++i) {
        const FindingsCheck::PolypResult& p = check.polyps[i];
        const double d = 2.0 * p.polyp.radiusMm;
        if (p.findings.empty()) {
            ImGui::TextColored(kRed, "polyp %zu, %.1f mm (%s): missed", i + 1, d,
                               sizeCategoryText(sizeCategory(d)));
        } else {
            ImGui::TextColored(kGreen, "polyp %zu, %.1f mm (%s): finding %d", i + 1, d,
                               sizeCategoryText(sizeCategory(d)), p.findings.front());
        }
    }
    for (int n : check.falseMarks) ImGui::TextColored(kYellow, "finding %d: no polyp there", n);
}

void FindingsPanel::drawOver3d(const FlyLayout& layout, const FrameResult* frame,
                               const glm::dvec2& mouse) {
    if (!frame || frame->width <= 0 || frame->rgba.empty()) return;
    const ViewProjection view(layout.view3d, *frame);
    ImDrawList* dl = ImGui::GetBackgroundDrawList();
    for (const Finding& f : session_.findings().findings) {
        const ImU32 colour = view.inSight(f.positionMm) ? kMarkColour : kHiddenColour;
        const std::optional<ImVec2> at = view.at(f.positionMm);
        const float width = f.number == session_.selected() ? 2.5f : 1.5f;
        if (f.measureMm) {
            const std::optional<ImVec2> a = view.at(f.measureMm->first);
            const std::optional<ImVec2> b = view.at(f.measureMm->second);
            if (a && b) {
                dl->AddLine(*a, *b, colour, width);
                dl->AddCircleFilled(*a, 3.0f, colour);
                dl->AddCircleFilled(*b, 3.0f, colour);
                const std::string text = sizeOnly(f);
                dl->AddText(ImVec2(b->x + 6.0f, b->y - 6.0f), colour, text.c_str());
            }
        }
        if (at) {
            dl->AddCircle(*at, 9.0f, colour, 24, width);
            char label[16];
            std::snprintf(label, sizeof label, "%d", f.number);
            dl->AddText(ImVec2(at->x + 10.0f, at->y + 4.0f), colour, label);
        }
    }
    // The measurement being made: from its first end to the mouse.
    if (const std::optional<glm::dvec3> first = session_.pendingEnd()) {
        const std::optional<ImVec2> a = view.at(*first);
        if (a && layout.view3d.contains(mouse.x, mouse.y)) {
            dl->AddLine(*a, ImVec2(float(mouse.x), float(mouse.y)), kMarkColour, 1.5f);
            dl->AddCircleFilled(*a, 3.0f, kMarkColour);
        }
    }
}

}  // namespace leapscope
