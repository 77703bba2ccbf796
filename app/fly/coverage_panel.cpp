#include "app/fly/coverage_panel.h"

#include <imgui.h>
#include <tbb/task_arena.h>

#include <chrono>

namespace leapscope {

namespace {

const ImVec4 kRed(1.0f, 0.25f, 0.2f, 1.0f);
const ImVec4 kGreen(0.4f, 1.0f, 0.4f, 1.0f);
constexpr std::array<uint8_t, 4> kTint = {40, 110, 255, 120};  // blue: the wall is reddish
constexpr double kRegionsEverySeconds = 3.0;

const char* passName(int pass) {
    return pass == kReviewPass ? "review" : pass == kBackwardPass ? "backward" : "forward";
}

}  // namespace

CoveragePanel::CoveragePanel(std::shared_ptr<const WallSurface> wall) {
    if (wall) coverage_ = std::make_unique<FlyCoverage>(std::move(wall));
}

void CoveragePanel::mark(const FrameResult& frame, int pass) {
    if (coverage_ && frame.depth.width > 0 && frame.error.empty()) {
        coverage_->mark(frame.camera, frame.depth, pass);
    }
}

void CoveragePanel::wantNextRegion() {
    if (!coverage_) return;
    nextWanted_ = true;
    nextAfter_ = coverage_->generation();
}

bool CoveragePanel::nextRegionReady() {
    if (!nextWanted_ || !coverage_->regionsSince(nextAfter_, settings_.minRegionMm2)) return false;
    nextWanted_ = false;
    return true;
}

void CoveragePanel::visiting(size_t region) {
    const RegionTour& tour = coverage_->tour();
    visiting_ = tour.regions()[region];
    visitingIndex_ = region;
    visitingCount_ = tour.regions().size();
}

void CoveragePanel::update(double now) {
    if (!coverage_) return;
    coverage_->takeRegions();
    const double minArea = settings_.minRegionMm2;
    const bool stale = !coverage_->regionsSince(coverage_->generation(), minArea);
    const bool newThreshold = !coverage_->regionsSince(0, minArea);  // or none found yet
    const bool due = nextWanted_ ? !coverage_->regionsSince(nextAfter_, minArea)
                                 : stale && (newThreshold || now - lastFound_ >= kRegionsEverySeconds);
    if (due && !coverage_->computing()) {
        coverage_->computeRegions(minArea);
        lastFound_ = now;
    }
}

void CoveragePanel::drawTint(const FlyLayout& layout, const FrameResult* frame) {
    if (!coverage_ || !settings_.tint || !frame || frame->depth.width == 0) return;
    if (!tintValid_ || frame->requestId != tintFrame_ ||
        coverage_->generation() != tintGeneration_) {
        const auto t0 = std::chrono::steady_clock::now();
        // A full-size 768 x 800 frame's tint at every pixel takes about as long as its render;
        // every other pixel each way is a quarter of that, and the translucent tint needs no more.
        const int step = frame->depth.width * frame->depth.height > 512 * 512 ? 2 : 1;
        TintImage t;
        tbb::this_task_arena::isolate(
            [&] { t = unseenTint(frame->camera, frame->depth, coverage_->map(), kTint, step); });
        tint_.upload(t.rgba, t.width, t.height);
        tintMs_ = std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t0)
                      .count();
        tintValid_ = true;
        tintFrame_ = frame->requestId;
        tintGeneration_ = coverage_->generation();
    }
    const ViewRect& r = layout.view3d;
    ImGui::GetBackgroundDrawList()->AddImage(tint_.imguiId(), ImVec2(float(r.x), float(r.y)),
                                             ImVec2(float(r.x + r.width), float(r.y + r.height)));
}

bool CoveragePanel::drawWindow(int pass) {
    ImGui::SetNextWindowPos(ImVec2(8, 560), ImGuiCond_FirstUseEver);
    ImGui::SetNextWindowBgAlpha(0.55f);
    ImGui::Begin("coverage", nullptr, ImGuiWindowFlags_AlwaysAutoResize);
    bool next = false;
    if (!coverage_) {
        ImGui::TextColored(kRed, "coverage unavailable: no lumen found");
    } else {
        const CoverageFigures& f = coverage_->figures();
        ImGui::Text("seen %.1f%% of %.0f cm^2 of wall", 100.0 * f.total,
                    coverage_->map().surface().totalAreaMm2() / 100.0);
        ImGui::Text("forward %.1f%%, backward %.1f%%, review %.1f%%", 100.0 * f.forward,
                    100.0 * f.backward, 100.0 * f.review);
        ImGui::Text("counting for: %s; marking %.1f ms/frame", passName(pass), coverage_->markMs());
        drawRegions();
        next = ImGui::Button("next missed region (N)");
        ImGui::Checkbox("tint unseen wall (T)", &settings_.tint);
        if (settings_.tint) {
            ImGui::SameLine();
            ImGui::TextDisabled("%.0f ms", tintMs_);
        }
    }
    ImGui::End();
    return next;
}

void CoveragePanel::drawRegions() {
    ImGui::SetNextItemWidth(160);
    ImGui::SliderFloat("min. region", &settings_.minRegionMm2, 10.0f, 1000.0f, "%.0f mm^2",
                       ImGuiSliderFlags_Logarithmic | ImGuiSliderFlags_AlwaysClamp);
    if (coverage_->haveRegions()) {
        ImGui::Text("missed regions: %zu (found in %.0f ms)%s", coverage_->tour().regions().size(),
                    coverage_->regionsMs(), coverage_->computing() ? ", finding again..." : "");
    } else {
        ImGui::TextUnformatted("missed regions: finding...");
    }
    if (!visiting_) return;
    const double share = coverage_->map().seenShare(*visiting_);
    ImGui::TextColored(share >= 0.5 ? kGreen : kRed, "region %zu of %zu: %.0f%% seen now%s",
                       visitingIndex_ + 1, visitingCount_, 100.0 * share,
                       share >= 0.5 ? ", counts as seen" : "");
}

}  // namespace leapscope
