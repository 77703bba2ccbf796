// The coverage of the fly-through window, drawn with Dear ImGui: a window with the share of the
// wall seen (in all and per pass), the marking time, the missed regions above a threshold and
// the one being visited, and the tint of the unseen wall over the 3-D view (coverage_view.h has
// the logic).
//
// Every frame the window takes from the render worker with a first-hit depth is marked. The
// missed regions are found off the window's thread: when N or the button asks for the next one,
// when the threshold changes, and otherwise at most every 3 s while the seen wall changes. The
// tint is recomputed only for a new frame or a change in what is seen.
#pragma once

#include "app/fly/coverage_view.h"
#include "app/fly/gl_texture.h"
#include "app/fly/render_worker.h"
#include "app/fly/slice_views.h"

#include <cstdint>
#include <memory>
#include <optional>

namespace leapscope {

struct CoverageViewSettings {
    bool tint = false;             // T: the unseen wall tinted in the 3-D view
    float minRegionMm2 = 100.0f;  // missed regions smaller than this are not listed
};

class CoveragePanel {
  public:
    // `wall` null: no lumen, so no coverage (the window says so).
    explicit CoveragePanel(std::shared_ptr<const WallSurface> wall);

    bool available() const { return coverage_ != nullptr; }
    FlyCoverage* coverage() { return coverage_.get(); }
    const FlyCoverage* coverage() const { return coverage_.get(); }
    CoverageViewSettings& settings() { return settings_; }

    // Marks the frame just taken for `pass`, unless it has no depth (a verification frame).
    void mark(const FrameResult& frame, int pass);

    // N: the next missed region is wanted, among the regions found from what is seen now.
    void wantNextRegion();
    // True once, when the regions wantNextRegion() waits for are in the tour.
    bool nextRegionReady();
    // The region N went to (its index in the tour), reported on until the next one.
    void visiting(size_t region);

    // Takes regions found and starts finding them when due; every frame, before drawing.
    void update(double nowSeconds);
    // The tint over the 3-D view for the frame on screen (null before the first).
    void drawTint(const FlyLayout& layout, const FrameResult* frame);
    // The coverage window; returns whether its "next missed region" button was pressed.
    bool drawWindow(int pass);

  private:
    void drawRegions();

    std::unique_ptr<FlyCoverage> coverage_;
    CoverageViewSettings settings_;
    // N's wait: for regions found at this generation or later.
    bool nextWanted_ = false;
    uint64_t nextAfter_ = 0;
    double lastFound_ = -1e9;  // when the last search for regions started (seconds)
    // The visited region (a copy: the tour's list is replaced when the regions are found again).
    std::optional<MissedRegion> visiting_;
    size_t visitingIndex_ = 0, visitingCount_ = 0;
    // The tint and what it was computed for.
    GlTexture tint_;
    bool tintValid_ = false;
    uint64_t tintFrame_ = 0, tintGeneration_ = 0;
    double tintMs_ = 0.0;
};

}  // namespace leapscope
