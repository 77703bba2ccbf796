// The Dear ImGui overlay of the fly-through window: statistics, the settings panels and the
// help. The panels edit the GUI's copy of the view settings and report a change, on which
// fly_app.cpp hands the copy to the render worker.
#pragma once

#include "app/fly/keys.h"
#include "app/fly/render_worker.h"
#include "renderer/raycaster.h"
#include "renderer/transfer_function.h"

#include <string>
#include <vector>

namespace leapscope {

struct ViewSettings {
    RenderSettings render;
    TransferFunction tf;            // the valid function the worker renders with
    std::vector<TfPoint> tfPoints;  // being edited; may be invalid for a moment (tfError)
    std::string tfError;
    int tfPreset = 0;  // index into overlayPresetNames(): scene, colon, bone
    double fovDeg = 70.0;
    bool verify = false, showDiff = false;
    bool adaptive = true;
    double targetMs = 50.0;
    int baseScale = 1;  // 1, 2 or 4
};

// What the overlay shows but does not edit.
struct OverlayStatus {
    double guiFps = 0.0, guiFrameMs = 0.0;
    const FrameResult* frame = nullptr;  // the frame on screen, null before the first
    int fullWidth = 0, fullHeight = 0;   // the 3-D view in framebuffer pixels
    double renderFps = 0.0;              // frames delivered by the worker per second
    bool autopilotAvailable = true;
    std::string navigationNote;  // e.g. why there is no autopilot
    bool recording = false;
    size_t recordedPoses = 0;
    bool playing = false;
    double playSeconds = 0.0, playDuration = 0.0;
    double speedMmPerS = 0.0;
    std::string message;  // the last action's result
    bool messageIsError = false;
    bool recordingMovie = false;  // F7
    int movieFrames = 0;
    double movieFps = 30.0;
};

const std::vector<const char*>& overlayPresetNames();

// Draws the settings window. Returns true when a setting the worker uses changed (the caller
// then submits a new request).
bool drawSettings(ViewSettings& view, PilotState& pilot);

// Draws the statistics window for the frame on screen. The caller draws it after taking the
// newest frame from the worker, so the numbers describe the image they sit on.
void drawStats(const ViewSettings& view, const PilotState& pilot, const OverlayStatus& status);

// The help window listing every key (keyHelp()); `open` is cleared when it is closed.
void drawHelp(bool& open);

}  // namespace leapscope
