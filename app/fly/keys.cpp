#include "app/fly/keys.h"

#include <algorithm>
#include <cmath>

namespace leapscope {

FlyAction actionForKey(Key key) {
    switch (key) {
        case Key::Space:
            return FlyAction::ToggleAutopilot;
        case Key::R:
            return FlyAction::ReverseDirection;
        case Key::Plus:
            return FlyAction::SpeedUp;
        case Key::Minus:
            return FlyAction::SpeedDown;
        case Key::L:
            return FlyAction::CycleLeapMode;
        case Key::V:
            return FlyAction::ToggleVerification;
        case Key::F5:
            return FlyAction::ToggleRecording;
        case Key::F6:
            return FlyAction::PlayPath;
        case Key::F12:
        case Key::P:
            return FlyAction::Screenshot;
        case Key::H:
        case Key::F1:
            return FlyAction::ToggleHelp;
        case Key::Tab:
            return FlyAction::ToggleSlices;
        case Key::C:
            return FlyAction::FocusOnCamera;
        case Key::N:
            return FlyAction::NextMissedRegion;
        case Key::T:
            return FlyAction::ToggleTint;
        case Key::F:
            return FlyAction::MarkFinding;
        case Key::M:
            return FlyAction::MeasureFinding;
        case Key::Escape:
            return FlyAction::Quit;
        case Key::F7:
            return FlyAction::ToggleMovie;
        default:
            return FlyAction::None;  // movement keys act while held, not on press
    }
}

bool applyPilotAction(PilotState& pilot, FlyAction action) {
    switch (action) {
        case FlyAction::ToggleAutopilot:
            pilot.autopilot = !pilot.autopilot;
            return true;
        case FlyAction::ReverseDirection:
            pilot.reverse = !pilot.reverse;
            return true;
        case FlyAction::SpeedUp:
            pilot.speedScale = std::min(pilot.speedScale * kSpeedStep, kMaxSpeedScale);
            return true;
        case FlyAction::SpeedDown:
            pilot.speedScale = std::max(pilot.speedScale / kSpeedStep, kMinSpeedScale);
            return true;
        default:
            return false;
    }
}

LeapMode nextLeapMode(LeapMode mode) {
    switch (mode) {
        case LeapMode::None:
            return LeapMode::Buffer;
        case LeapMode::Buffer:
            return LeapMode::Oracle;
        case LeapMode::Oracle:
            return LeapMode::None;
    }
    return LeapMode::Buffer;
}

namespace {

float axis(bool positive, bool negative) {
    return (positive ? 1.0f : 0.0f) - (negative ? 1.0f : 0.0f);
}

// Axis value that turns `deg` degrees in dt at full rate `rate`, clamped to [-1, 1].
float dragAxis(double deg, double dt, double rate) {
    if (dt <= 0.0 || rate <= 0.0 || !std::isfinite(deg)) return 0.0f;
    return static_cast<float>(std::clamp(deg / (rate * dt), -1.0, 1.0));
}

}  // namespace

FlightInput flightInputFromKeys(const HeldKeys& k, double mouseDx, double mouseDy, double dtSeconds,
                                double turnDegPerS, PilotState& pilot) {
    FlightInput in;
    in.forward = axis(k[Key::W], k[Key::S]);
    in.strafe = axis(k[Key::D], k[Key::A]);
    // yaw > 0 turns left, pitch > 0 looks up (flight.h); dragging right turns right and
    // dragging down looks down, as mouse look does in games.
    in.yaw = std::clamp(axis(k[Key::Left], k[Key::Right]) -
                            dragAxis(mouseDx * kMouseDegPerPixel, dtSeconds, turnDegPerS),
                        -1.0f, 1.0f);
    in.pitch = std::clamp(axis(k[Key::Up], k[Key::Down]) -
                              dragAxis(mouseDy * kMouseDegPerPixel, dtSeconds, turnDegPerS),
                          -1.0f, 1.0f);
    in.roll = axis(k[Key::E], k[Key::Q]);
    const bool manual =
        in.forward != 0 || in.strafe != 0 || in.yaw != 0 || in.pitch != 0 || in.roll != 0;
    if (manual) pilot.autopilot = false;
    in.autopilot = pilot.autopilot;
    in.reverse = pilot.reverse;
    in.speedScale = pilot.speedScale;
    return in;
}

const std::vector<KeyHelp>& keyHelp() {
    static const std::vector<KeyHelp> help{
        {"W / S", "fly forward / back"},
        {"A / D", "strafe left / right"},
        {"Arrows, mouse drag", "look around"},
        {"Q / E", "roll left / right"},
        {"Space", "autopilot on / off (manual keys take over)"},
        {"R", "reverse the autopilot's direction"},
        {"+ / -", "faster / slower"},
        {"L", "cycle leap mode: none, buffer, oracle"},
        {"V", "verification: leap buffer left, plain ray casting right"},
        {"F5", "record a path / stop and save it (leapscope-path-NNN.json)"},
        {"F6", "play the last recorded path (or --path, or the colon's default path) / stop"},
        {"F7", "record a movie of the 3-D view / stop and save it (leapscope-movie-NNN.mp4)"},
        {"F12 or P", "screenshot of the window (leapscope-shot-NNN.png)"},
        {"Tab", "slice views beside the 3-D view on / off"},
        {"Click (3-D view)", "slices to the surface point under the cursor"},
        {"Click (slice)", "camera to that point of the lumen, same direction"},
        {"Double-click (slice)", "camera turns toward that point"},
        {"Wheel (slice)", "page through the slices"},
        {"Right drag (slice)", "window (left/right) and level (up/down)"},
        {"C", "slices follow the camera again"},
        {"N", "camera to the next missed region (largest first), looking at it"},
        {"T", "tint the wall not seen yet on / off"},
        {"F", "mark a finding: click it on the wall, then the two ends of its diameter"},
        {"M", "measure the selected finding again (two clicks)"},
        {"H or F1", "this help"},
        {"Esc", "cancel marking; else quit"},
    };
    return help;
}

}  // namespace leapscope
