// The fly-through window's controls as plain data, independent of GLFW: fly_app.cpp translates
// window events into Key values, and everything below (which key does what, the FlightInput a
// frame's held keys and mouse drag produce) is unit-tested without a window.
#pragma once

#include "navigation/flight.h"
#include "renderer/raycaster.h"

#include <array>
#include <cstddef>
#include <vector>

namespace leapscope {

enum class Key {
    W,
    S,
    A,
    D,
    Q,
    E,
    Up,
    Down,
    Left,
    Right,
    Space,
    R,
    Plus,
    Minus,
    L,
    V,
    F5,
    F6,
    F12,
    P,
    H,
    F1,
    Tab,
    C,
    N,
    T,
    F,
    M,
    Escape,
    F7,
    Count
};

// What a key press does (held movement keys are read separately, every frame).
enum class FlyAction {
    None,
    ToggleAutopilot,     // Space
    ReverseDirection,    // R
    SpeedUp,             // +
    SpeedDown,           // -
    CycleLeapMode,       // L: none -> buffer -> oracle -> none
    ToggleVerification,  // V
    ToggleRecording,     // F5
    PlayPath,            // F6
    Screenshot,          // F12, P
    ToggleHelp,          // H, F1
    ToggleSlices,        // Tab: the slice views beside the 3-D view
    FocusOnCamera,       // C: the slices follow the camera again
    NextMissedRegion,    // N: the camera to the next missed region of the wall
    ToggleTint,          // T: the unseen wall tinted in the 3-D view
    MarkFinding,         // F: the next click marks a finding, the two after it measure it
    MeasureFinding,      // M: the next two clicks measure the selected finding again
    Quit,                // Esc
    ToggleMovie,         // F7: record the 3-D view to leapscope-movie-NNN.mp4 / stop
};

FlyAction actionForKey(Key key);

// Which keys are held this frame.
class HeldKeys {
  public:
    void set(Key k, bool down) { down_[static_cast<size_t>(k)] = down; }
    bool operator[](Key k) const { return down_[static_cast<size_t>(k)]; }

  private:
    std::array<bool, static_cast<size_t>(Key::Count)> down_{};
};

// The pilot's switches the keys toggle. speedScale multiplies FlightSettings::speedMmPerS.
struct PilotState {
    bool autopilot = true;
    bool reverse = false;
    float speedScale = 1.0f;
};

constexpr float kSpeedStep = 1.25f;  // one +/- press
constexpr float kMinSpeedScale = 0.05f, kMaxSpeedScale = 20.0f;
constexpr double kMouseDegPerPixel = 0.25;  // look sensitivity of a mouse drag

// Applies Space, R, + and -; other actions leave the pilot alone and return false.
bool applyPilotAction(PilotState& pilot, FlyAction action);

LeapMode nextLeapMode(LeapMode mode);

// One frame's FlightInput from the held keys and the mouse drag (pixels this frame; x right,
// y down). W/S forward/back, A/D strafe, arrows look, Q/E roll. Manual input (a movement key
// or a drag) switches the autopilot off: the pilot takes over where the camera is. A drag of
// dx pixels turns by dx * kMouseDegPerPixel degrees, expressed as the axis value that turns
// that far in dtSeconds at turnDegPerS (clamped to the axis range [-1, 1]).
FlightInput flightInputFromKeys(const HeldKeys& keys, double mouseDx, double mouseDy,
                                double dtSeconds, double turnDegPerS, PilotState& pilot);

// Every key, for the help overlay.
struct KeyHelp {
    const char* keys;
    const char* what;
};
const std::vector<KeyHelp>& keyHelp();

}  // namespace leapscope
