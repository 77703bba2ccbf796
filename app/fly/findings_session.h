// The reader's findings in the fly-through window as plain data, without a window: the file they
// are kept in, the marking and measuring tool the clicks go to, selection, notes, and where the
// camera goes to look at a finding. findings_panel.cpp draws it with Dear ImGui.
//
// Marking: F arms the tool; the next click on the wall (the 3-D view's surface point, or a
// point in a slice) places a finding there, and the two clicks after it are the ends of its
// largest diameter (Esc leaves it unmeasured). M measures the selected finding again. Every
// change is saved at once (atomically, with its key image first), so a finding is never lost
// to a crash; a save that fails keeps the findings in memory and is tried again on the next
// change and on exit.
#pragma once

#include "app/findings.h"
#include "renderer/camera.h"
#include "renderer/image.h"
#include "renderer/volume.h"

#include <glm/vec3.hpp>

#include <filesystem>
#include <optional>
#include <string>
#include <vector>

namespace leapscope {

class FindingsSession {
  public:
    // `file`: where the findings are kept; `volume`: what is read (for the file); `centerline`:
    // for the distance from the rectum (may be empty).
    FindingsSession(std::filesystem::path file, std::string volume,
                    std::vector<glm::dvec3> centerline);

    // Reads the file when there is one (readFindings' FileError otherwise: the caller stops
    // before it could overwrite it). Returns the number of findings read.
    size_t load();

    const std::filesystem::path& file() const { return file_; }
    const Findings& findings() const { return findings_; }
    const Finding* finding(int number) const;

    // ---- The tool -----------------------------------------------------------------------------
    enum class Step { Idle, Mark, FirstEnd, SecondEnd };
    Step step() const { return step_; }
    bool armed() const { return step_ != Step::Idle; }
    void startMarking();              // F
    bool startMeasuring(int number);  // M; false when there is no such finding
    void cancel();                    // Esc: a mark made stays, unmeasured
    // What the next click does, for the window's message line; empty when idle.
    std::string prompt() const;
    // The finding being marked or measured (0: none), and the measurement's first end while the
    // tool waits for the second.
    int active() const { return active_; }
    std::optional<glm::dvec3> pendingEnd() const { return pendingEnd_; }

    // A click at world point p with the tool armed, seen from `camera`. Returns the number of
    // the finding it marked or measured (its key image is then due), 0 when idle.
    int click(const glm::dvec3& p, const Camera& camera);

    // ---- Editing ------------------------------------------------------------------------------
    int selected() const { return selected_; }
    void select(int number) { selected_ = finding(number) ? number : 0; }
    bool setNote(int number, const std::string& note);
    bool setKeyImage(int number, const std::string& fileName);
    // The key image goes too, with the next save (if it has leapscope's name for it).
    bool remove(int number);

    // ---- Saving -------------------------------------------------------------------------------
    // Writes the file atomically (FileError on failure; the findings stay, still unsaved).
    void save();
    bool unsaved() const { return unsaved_; }
    std::filesystem::path keyImagePath(int number) const;

  private:
    Finding* mutableFinding(int number);
    void changed() { unsaved_ = true; }

    std::filesystem::path file_;
    std::vector<glm::dvec3> centerline_;
    Findings findings_;
    Step step_ = Step::Idle;
    int active_ = 0, selected_ = 0;
    std::optional<glm::dvec3> pendingEnd_;
    bool unsaved_ = false;
    std::vector<std::string> staleImages_;  // key images of deleted findings, for the next save
};

// Keeps finding `number` after a mark or a measurement: its key image (app/key_image.h) from
// `view3d`, the 3-D view it was marked in as `camera` saw it, written atomically beside the
// findings file, then the file. Returns what to tell the reader; sets `ok` false when a save
// failed (the finding then stays in memory, unsaved). Throws nothing.
std::string keepFinding(FindingsSession& session, int number, const Image& view3d,
                        const Camera& camera, const Volume& volume, bool& ok);

// Saves the findings if they have unsaved changes (on exit); returns the problem, empty when
// all is saved.
std::string saveIfUnsaved(FindingsSession& session);

// Where the camera goes to look at a finding: the view it was marked from; without one, the
// centreline point nearest to it, looking at it (the up as near +z, the head, as it allows).
// nullopt without either.
std::optional<Camera> viewOfFinding(const Finding& finding,
                                    const std::vector<glm::dvec3>& centerline, double fovDeg);

}  // namespace leapscope
