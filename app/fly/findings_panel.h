// The findings of the fly-through window, drawn with Dear ImGui (findings_session.h has the
// logic): a window listing them (number, distance from the rectum, size and category, note),
// with the marking and measuring buttons, the note of the selected finding, and for the
// synthetic colon an answer key (found and missed polyps, false marks) shown on request; and
// the marks and measurements drawn over the 3-D view.
#pragma once

#include "app/fly/findings_session.h"
#include "app/fly/render_worker.h"
#include "app/fly/slice_views.h"
#include "datasets/synthetic.h"

#include <glm/vec2.hpp>

#include <optional>
#include <vector>

namespace leapscope {

class FindingsPanel {
  public:
    // `truth`: the synthetic colon's, for the answer key (null for a real scan).
    FindingsPanel(FindingsSession& session, const ColonTruth* truth)
        : session_(session), truth_(truth) {}

    // What the reader asked for in the window this frame.
    struct Asked {
        bool mark = false;     // the mark button (as F)
        bool measure = false;  // the measure button (as M)
        int goTo = 0;          // a finding selected in the list: fly to it
        bool edited = false;   // a note or a deletion changed the findings: save them
    };
    Asked drawWindow();

    // The findings' marks and measurements, and the measurement being drawn (from its first end
    // to the mouse), over the 3-D view as the frame on screen sees it.
    void drawOver3d(const FlyLayout& layout, const FrameResult* frame, const glm::dvec2& mouse);

  private:
    void drawList(Asked& asked);
    void drawSelected(Asked& asked);
    void drawAnswerKey();

    FindingsSession& session_;
    const ColonTruth* truth_;
    bool showAnswers_ = false;
    int editing_ = 0;             // the finding whose note is in noteText_
    std::vector<char> noteText_;  // ImGui edits a fixed buffer
};

}  // namespace leapscope
