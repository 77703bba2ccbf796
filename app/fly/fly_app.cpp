// The window and its loop, after the Dear ImGui GLFW + OpenGL3 example: init (GLFW, the
// window), backends (Dear ImGui), the loop (poll, NewFrame, panels, Render, RenderDrawData,
// swap), shutdown in reverse. Each stage is an object whose destructor undoes it, declared in
// runFly() in the example's order, so they are torn down in reverse however runFly() ends.
#include "app/fly/fly_app.h"

#include "app/bench.h"
#include "app/command_line.h"
#include "app/command_options.h"
#include "app/fly/coverage_panel.h"
#include "app/fly/findings_panel.h"
#include "app/fly/findings_session.h"
#include "app/fly/gl_texture.h"
#include "app/fly/keys.h"
#include "app/fly/movie_recorder.h"
#include "app/fly/navigation_setup.h"
#include "app/fly/numbered_file.h"
#include "app/fly/overlay.h"
#include "app/fly/render_worker.h"
#include "app/fly/slice_panel.h"
#include "app/fly/slice_views.h"
#include "app/soak.h"
#include "navigation/camera_path.h"
#include "navigation/default_path.h"
#include "navigation/recorded_path.h"
#include "renderer/image.h"
#include "renderer/util/atomic_file.h"

#define GLFW_INCLUDE_NONE
#include <GL/gl.h>
#include <GLFW/glfw3.h>
#include <imgui.h>
#include <imgui_impl_glfw.h>
#include <imgui_impl_opengl3.h>

#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <memory>
#include <optional>
#include <ostream>
#include <sstream>
#include <thread>

namespace leapscope {

namespace fs = std::filesystem;
using Clock = std::chrono::steady_clock;

namespace {

// ---- GLFW: the library and the window -------------------------------------------------------

int noDisplay(std::ostream& err, const std::string& why) {
    err << "leapscope fly: cannot open a window: " << why << ".\n"
        << "The fly-through needs a display (X11 or Wayland). Without one, use the headless\n"
        << "commands: 'leapscope render', 'leapscope verify', 'leapscope bench' (see\n"
        << "'leapscope --help'), or run the window under a virtual display: xvfb-run -a "
           "leapscope\n";
    return kExitBadInput;
}

bool hasDisplay() {
    const char* x = std::getenv("DISPLAY");
    const char* w = std::getenv("WAYLAND_DISPLAY");
    return (x && *x) || (w && *w);
}

// GLFW's description of its last error (GLFW 3.3 keeps it for glfwGetError).
std::string glfwErrorText() {
    const char* description = nullptr;
    glfwGetError(&description);
    return description ? description : "unknown error";
}

// glfwInit for the session, glfwTerminate at its end.
struct GlfwLibrary {
    const bool ok = glfwInit() == GLFW_TRUE;
    GlfwLibrary() = default;
    GlfwLibrary(const GlfwLibrary&) = delete;
    GlfwLibrary& operator=(const GlfwLibrary&) = delete;
    ~GlfwLibrary() {
        if (ok) glfwTerminate();
    }
};

bool keyFromGlfw(int k, Key& out) {
    switch (k) {
        case GLFW_KEY_SPACE:
            out = Key::Space;
            return true;
        case GLFW_KEY_R:
            out = Key::R;
            return true;
        case GLFW_KEY_EQUAL:
        case GLFW_KEY_KP_ADD:
            out = Key::Plus;
            return true;
        case GLFW_KEY_MINUS:
        case GLFW_KEY_KP_SUBTRACT:
            out = Key::Minus;
            return true;
        case GLFW_KEY_L:
            out = Key::L;
            return true;
        case GLFW_KEY_V:
            out = Key::V;
            return true;
        case GLFW_KEY_F5:
            out = Key::F5;
            return true;
        case GLFW_KEY_F6:
            out = Key::F6;
            return true;
        case GLFW_KEY_F7:
            out = Key::F7;
            return true;
        case GLFW_KEY_F12:
            out = Key::F12;
            return true;
        case GLFW_KEY_P:
            out = Key::P;
            return true;
        case GLFW_KEY_H:
            out = Key::H;
            return true;
        case GLFW_KEY_F1:
            out = Key::F1;
            return true;
        case GLFW_KEY_TAB:
            out = Key::Tab;
            return true;
        case GLFW_KEY_C:
            out = Key::C;
            return true;
        case GLFW_KEY_N:
            out = Key::N;
            return true;
        case GLFW_KEY_T:
            out = Key::T;
            return true;
        case GLFW_KEY_F:
            out = Key::F;
            return true;
        case GLFW_KEY_M:
            out = Key::M;
            return true;
        case GLFW_KEY_ESCAPE:
            out = Key::Escape;
            return true;
        default:
            return false;
    }
}

// The window with its OpenGL 3.3 core context, and the key presses GLFW reports to it.
class FlyWindow {
  public:
    // Null when the window cannot be created (why: glfwErrorText()).
    static std::unique_ptr<FlyWindow> open(int width, int height, bool vsync) {
        glfwWindowHint(GLFW_CONTEXT_VERSION_MAJOR, 3);
        glfwWindowHint(GLFW_CONTEXT_VERSION_MINOR, 3);
        glfwWindowHint(GLFW_OPENGL_PROFILE, GLFW_OPENGL_CORE_PROFILE);
        glfwWindowHint(GLFW_OPENGL_FORWARD_COMPAT, GLFW_TRUE);
        glfwWindowHint(GLFW_SCALE_TO_MONITOR, GLFW_FALSE);
        GLFWwindow* w = glfwCreateWindow(width, height, "leapscope", nullptr, nullptr);
        if (!w) return nullptr;
        glfwMakeContextCurrent(w);
        glfwSwapInterval(vsync ? 1 : 0);
        return std::unique_ptr<FlyWindow>(new FlyWindow(w));
    }
    ~FlyWindow() { glfwDestroyWindow(window_); }
    FlyWindow(const FlyWindow&) = delete;
    FlyWindow& operator=(const FlyWindow&) = delete;

    GLFWwindow* glfw() const { return window_; }
    bool shouldClose() const { return glfwWindowShouldClose(window_); }

    // The presses since the last call; GLFW reports them during glfwPollEvents.
    std::vector<Key> takePresses() {
        std::vector<Key> keys;
        keys.swap(presses_);
        return keys;
    }

    HeldKeys heldKeys() const {
        HeldKeys h;
        const std::pair<int, Key> map[] = {
            {GLFW_KEY_W, Key::W},        {GLFW_KEY_S, Key::S},       {GLFW_KEY_A, Key::A},
            {GLFW_KEY_D, Key::D},        {GLFW_KEY_Q, Key::Q},       {GLFW_KEY_E, Key::E},
            {GLFW_KEY_UP, Key::Up},      {GLFW_KEY_DOWN, Key::Down}, {GLFW_KEY_LEFT, Key::Left},
            {GLFW_KEY_RIGHT, Key::Right}};
        for (const auto& [g, k] : map) h.set(k, glfwGetKey(window_, g) == GLFW_PRESS);
        return h;
    }

  private:
    explicit FlyWindow(GLFWwindow* w) : window_(w) {
        glfwSetWindowUserPointer(window_, this);
        glfwSetKeyCallback(window_, onKey);  // before ImGui's backend, which chains to it
    }

    static void onKey(GLFWwindow* w, int key, int, int action, int) {
        Key k;
        if (!keyFromGlfw(key, k)) return;
        // Repeats only for the speed keys: holding + keeps speeding up, holding F12 must not.
        if (action == GLFW_PRESS ||
            (action == GLFW_REPEAT && (k == Key::Plus || k == Key::Minus))) {
            static_cast<FlyWindow*>(glfwGetWindowUserPointer(w))->presses_.push_back(k);
        }
    }

    GLFWwindow* window_;
    std::vector<Key> presses_;
};

// The back buffer (window plus overlay) as an Image, for screenshots.
Image readBackBuffer(int w, int h) {
    std::vector<uint8_t> px(size_t(w) * h * 4);
    glPixelStorei(GL_PACK_ALIGNMENT, 1);
    glReadBuffer(GL_BACK);
    glReadPixels(0, 0, w, h, GL_RGBA, GL_UNSIGNED_BYTE, px.data());
    Image img;
    img.resize(w, h);
    for (int y = 0; y < h; ++y) {
        for (int x = 0; x < w; ++x) {
            const uint8_t* p = &px[(size_t(h - 1 - y) * w + x) * 4];  // GL rows go up
            img.at(x, y) = glm::vec4(p[0] / 255.0f, p[1] / 255.0f, p[2] / 255.0f, 1.0f);
        }
    }
    return img;
}

// ---- Dear ImGui -----------------------------------------------------------------------------

// ImGui's layout, kept in the user's config folder; written atomically or not at all.
fs::path iniPath() {
    if (const char* x = std::getenv("XDG_CONFIG_HOME"); x && *x)
        return fs::path(x) / "leapscope" / "imgui.ini";
    if (const char* h = std::getenv("HOME"); h && *h)
        return fs::path(h) / ".config" / "leapscope" / "imgui.ini";
    return {};
}

// The saved layout, or "" when there is none to read. Only a regular file of a sane size is
// read: a FIFO in its place would block the window's start, /dev/zero would never end, and a
// folder, a symbolic-link loop or a path through a file simply has no layout.
std::string readLayout(const fs::path& ini) {
    constexpr uintmax_t kMaxLayoutBytes = uintmax_t(1) << 20;  // ImGui's are a few KB
    std::error_code ec;
    if (ini.empty() || !fs::is_regular_file(ini, ec)) return "";
    const uintmax_t size = fs::file_size(ini, ec);
    if (ec || size > kMaxLayoutBytes) return "";
    std::ifstream in(ini, std::ios::binary);
    std::stringstream text;
    text << in.rdbuf();
    return in ? text.str() : "";
}

// The context with the layout file (`ini`, none when empty) and the GLFW and OpenGL 3 backends.
class Gui {
  public:
    Gui(GLFWwindow* window, fs::path ini) : ini_(std::move(ini)) {
        IMGUI_CHECKVERSION();
        ImGui::CreateContext();
        ImGuiIO& io = ImGui::GetIO();
        io.IniFilename = nullptr;  // ImGui writes in place; we save atomically ourselves
        if (const std::string text = readLayout(ini_); !text.empty()) {
            ImGui::LoadIniSettingsFromMemory(text.c_str(), text.size());
        }
        ImGui::StyleColorsDark();
        ImGui_ImplGlfw_InitForOpenGL(window, true);
        ImGui_ImplOpenGL3_Init("#version 330 core");
    }
    ~Gui() {
        ImGui_ImplOpenGL3_Shutdown();
        ImGui_ImplGlfw_Shutdown();
        ImGui::DestroyContext();
    }
    Gui(const Gui&) = delete;
    Gui& operator=(const Gui&) = delete;

    // The layout when ImGui asks for a save, at most every 5 s (`elapsed`: seconds of flight).
    void saveLayoutWhenDue(double elapsed, std::ostream& err) {
        ImGuiIO& io = ImGui::GetIO();
        if (elapsed - lastSave_ > 5.0 && io.WantSaveIniSettings && !ini_.empty()) {
            saveLayout(err);
            io.WantSaveIniSettings = false;
            lastSave_ = elapsed;
        }
    }

    void saveLayout(std::ostream& err) const {
        if (ini_.empty()) return;
        // XDG_CONFIG_HOME may name a file, a read-only folder or a symbolic-link loop: the
        // folder that cannot be made is named, not the temporary file that then cannot be.
        const fs::path dir = ini_.parent_path();
        std::error_code ec;
        fs::create_directories(dir, ec);
        if (ec) {
            err << "leapscope fly: not saving the window layout: cannot create the folder '"
                << dir.string() << "': " << ec.message() << "\n";
            return;
        }
        try {
            writeFileAtomic(ini_.string(), ImGui::SaveIniSettingsToMemory());
        } catch (const std::exception& e) {
            err << "leapscope fly: not saving the window layout: " << e.what() << "\n";
        }
    }

  private:
    fs::path ini_;
    double lastSave_ = 0.0;
};

// ---- The flight's state and what the keys do -----------------------------------------------

bool sameView(const Camera& a, const Camera& b) {
    return a.eye == b.eye && a.lookAt == b.lookAt && a.up == b.up && a.fovYDeg == b.fovYDeg;
}

// Everything the loop keeps between frames.
struct FlyState {
    ViewSettings view;
    PilotState pilot;
    bool showHelp = false;
    bool quit = false;
    // Recording (F5) and playback (F6).
    bool recording = false;
    RecordedPath recorded;
    double recordSeconds = 0.0;
    RecordedPath playPath;
    bool havePlayPath = false, playing = false;
    double playSeconds = 0.0;
    bool screenshotWanted = false;
    bool movieToggleWanted = false;  // F7: FlyLoop starts or stops the movie
    // Since N took the camera to a missed region, until the autopilot is on again: frames count
    // for the review pass.
    bool reviewing = false;
    std::string message;
    bool messageIsError = false;
};

void say(FlyState& s, std::ostream& log, const std::string& m, bool error = false) {
    s.message = m;
    s.messageIsError = error;
    log << "leapscope fly: " << m << "\n";
}

// The panels the keys act on besides the flight.
struct FlyPanels {
    SlicePanel& slices;
    CoveragePanel& coverage;
    FindingsSession& findings;
};

void handleAction(FlyState& s, FlyAction a, const FlyNavigation& nav, const Camera& camera,
                  FlyPanels& panels, std::ostream& log) {
    SlicePanel& slices = panels.slices;
    CoveragePanel& coverage = panels.coverage;
    if (a == FlyAction::ToggleAutopilot && !nav.autopilotAvailable) {
        s.pilot.autopilot = false;
        say(s, log, "no centreline: the autopilot is not available", true);
        return;
    }
    if (applyPilotAction(s.pilot, a)) return;
    switch (a) {
        case FlyAction::CycleLeapMode:
            s.view.render.leap = nextLeapMode(s.view.render.leap);
            break;
        case FlyAction::ToggleVerification:
            s.view.verify = !s.view.verify;
            break;
        case FlyAction::Screenshot:
            s.screenshotWanted = true;
            break;
        case FlyAction::ToggleMovie:
            s.movieToggleWanted = true;
            break;
        case FlyAction::ToggleHelp:
            s.showHelp = !s.showHelp;
            break;
        case FlyAction::Quit:
            if (panels.findings.armed()) {
                panels.findings.cancel();  // Esc while marking cancels the marking
                say(s, log, "marking finished");
            } else {
                s.quit = true;
            }
            break;
        case FlyAction::MarkFinding:
            s.pilot.autopilot = false;  // the reader stops to mark
            s.playing = false;
            panels.findings.startMarking();
            say(s, log, panels.findings.prompt());
            break;
        case FlyAction::MeasureFinding:
            if (panels.findings.startMeasuring(panels.findings.selected())) {
                s.pilot.autopilot = false;
                s.playing = false;
                say(s, log, panels.findings.prompt());
            } else {
                say(s, log, "no finding selected to measure: select one in the findings list",
                    true);
            }
            break;
        case FlyAction::ToggleSlices:
            slices.settings().show = !slices.settings().show;
            break;
        case FlyAction::FocusOnCamera:
            slices.followCamera();
            break;
        case FlyAction::NextMissedRegion:
            if (!coverage.available() || nav.centerline.empty()) {
                say(s, log, "no missed regions to visit: that needs the lumen and its centreline",
                    true);
            } else {
                coverage.wantNextRegion();
            }
            break;
        case FlyAction::ToggleTint:
            coverage.settings().tint = !coverage.settings().tint;
            break;
        case FlyAction::ToggleRecording:
            if (!s.recording) {
                s.recording = true;
                s.recorded = RecordedPath{};
                s.recordSeconds = 0.0;
                appendPose(s.recorded, poseFromCamera(0.0, camera));
                say(s, log, "recording a path (F5 stops and saves)");
            } else {
                s.recording = false;
                try {
                    const fs::path p = reserveNumberedFile(".", "leapscope-path", ".json");
                    try {
                        writeRecordedPath(s.recorded, p);
                    } catch (...) {
                        std::error_code ec;
                        fs::remove(p, ec);
                        throw;
                    }
                    s.playPath = s.recorded;
                    s.havePlayPath = true;
                    say(s, log,
                        "saved " + p.filename().string() + " (" +
                            std::to_string(s.recorded.poses.size()) + " poses)");
                } catch (const std::exception& e) {
                    say(s, log, std::string("path not saved: ") + e.what(), true);
                }
            }
            break;
        case FlyAction::PlayPath:
            if (s.playing) {
                s.playing = false;
            } else if (!s.havePlayPath || s.playPath.poses.empty()) {
                say(s, log, "no path to play: record one with F5 or pass --path", true);
            } else {
                s.playing = true;
                s.playSeconds = 0.0;
            }
            break;
        default:
            break;
    }
}

FrameRequest makeRequest(const FlyState& s, const Camera& camera, int w, int h, bool moving,
                         bool depth) {
    FrameRequest r;
    r.camera = camera;
    r.tf = s.view.tf;
    r.settings = s.view.render;
    r.width = w;
    r.height = h;
    r.verify = s.view.verify;
    r.showDiff = s.view.showDiff;
    r.moving = moving;
    r.adaptive = s.view.adaptive;
    r.targetMs = s.view.targetMs;
    r.baseScale = s.view.baseScale;
    r.depth = depth && !s.view.verify;
    return r;
}

// The state at the start: the scene's settings, the options, F6's path.
FlyState startState(const FlyOptions& opt, const Scene& scene, const FlyNavigation& nav) {
    FlyState s;
    s.view.render = scene.settings;
    s.view.tf = scene.tf;
    s.view.tfPoints = scene.tf.points();
    s.view.fovDeg = scene.camera.fovYDeg;
    s.view.verify = opt.verify;
    // Batch frames are compared: keep them full size.
    s.view.adaptive = opt.adaptive && opt.frames == 0;
    s.pilot.autopilot = nav.autopilotAvailable;
    if (!opt.pathFile.empty()) {
        s.playPath = readRecordedPath(opt.pathFile);
        s.havePlayPath = true;
    } else if (opt.builtInColon) {
        // F6 plays the shipped path until one is recorded.
        s.playPath = shippedColonPath(scene.truthCenterline());
        s.havePlayPath = true;
    }
    return s;
}

// ---- The loop: one frame in named steps -----------------------------------------------------

class FlyLoop {
  public:
    FlyLoop(const FlyOptions& opt, const Scene& scene, FlyNavigation& nav, FlyState& state,
            FindingsSession& findings, FlyWindow& window, Gui& gui, GlTexture& texture,
            std::ostream& out, std::ostream& err)
        : opt_(opt),
          batch_(opt.frames > 0),
          nav_(nav),
          s_(state),
          window_(window),
          gui_(gui),
          texture_(texture),
          out_(out),
          err_(err),
          volume_(scene.volume),
          worker_(scene.volume),
          slices_(scene.volume),
          coverage_(nav.wall),
          findings_(findings),
          findingsPanel_(findings, scene.truth ? &*scene.truth : nullptr),
          panels_{slices_, coverage_, findings_} {
        glfwGetCursorPos(window_.glfw(), &mouseX_, &mouseY_);
        slices_.settings().show = opt.slices;
        if (opt.soak) startSoak();
    }

    // Until Esc or the window closes, or the last frame of a batch; returns the exit code.
    int run() {
        for (int frame = 0; !s_.quit && !window_.shouldClose(); ++frame) {
            glfwPollEvents();
            const Clock::time_point now = Clock::now();
            if (soak_) steerSoak(frame);
            const double dt = timeStep(now);
            const Camera before = nav_.flight->camera();
            int fbw = 0, fbh = 0, ww = 0, wh = 0;
            glfwGetFramebufferSize(window_.glfw(), &fbw, &fbh);
            glfwGetWindowSize(window_.glfw(), &ww, &wh);
            const FlyLayout layout =
                flyLayout(ww, wh, slices_.settings().show, slices_.settings().share);
            coverage_.update(elapsed_);
            visitNextRegionWhenReady();  // before the input, so the autopilot is off at once
            const FlightInput input = readInput(before, dt, layout);
            Camera camera = moveCamera(input, dt);

            ImGui_ImplOpenGL3_NewFrame();
            ImGui_ImplGlfw_NewFrame();
            ImGui::NewFrame();
            const bool edited = drawSettings(s_.view, s_.pilot);
            slices_.drawSettings(layout);
            if (applyFindingsWindow(camera)) camera = cameraNow();
            const bool scriptedClick = batch_ && opt_.click && frame == opt_.frames / 2;
            const bool markClicked = applyFindingsMouse(layout, scriptedMark(frame));
            if (applySliceMouse(layout, scriptedClick, markClicked)) camera = cameraNow();
            slices_.setCamera(camera);
            // The 3-D view's size in framebuffer pixels (the window's may be scaled).
            const double scale = ww > 0 ? double(fbw) / ww : 1.0;
            const int viewW = int(layout.view3d.width * scale);
            const int viewH = int(layout.view3d.height * scale);
            toggleMovieWhenAsked(batch_ && opt_.movie && frame == 0, viewW, viewH);
            const uint64_t submitted = submitWhenChanged(camera, before, viewW, viewH, edited);
            takeFrame(submitted);
            recordMovieFrame();
            drawOverlay(layout, camera);
            ImGui::Render();
            glViewport(0, 0, fbw, fbh);
            glClearColor(0.0f, 0.0f, 0.0f, 1.0f);
            glClear(GL_COLOR_BUFFER_BIT);
            ImGui_ImplOpenGL3_RenderDrawData(ImGui::GetDrawData());

            const bool lastBatchFrame = batch_ && frame + 1 >= opt_.frames;
            screenshotWhenAsked(lastBatchFrame, fbw, fbh);
            glfwSwapBuffers(window_.glfw());
            if (soak_) {
                soak_->frame(std::chrono::duration<double, std::milli>(Clock::now() - now).count(),
                             !s_.view.verify);
                soak_->showProgress(err_);
            }
            if (lastBatchFrame) break;
            pace(now);
            ++fpsFrames_;
            gui_.saveLayoutWhenDue(elapsed_, err_);
            measureRates();
        }
        if (movie_.recording()) stopMovie();  // a movie still recording at the end is kept
        if (batch_) reportBatch();
        if (soak_) reportSoak();
        return exitCode_;
    }

  private:
    // --soak: the autopilot at the speed that flies the centreline there and back in a period
    // (batch frames are 1/30 s each), so the first and the last window show the same views.
    void startSoak() {
        soak_.emplace(opt_.frames);
        if (!nav_.autopilotAvailable) {
            say(s_, out_, "soak: no autopilot here (no centreline): the camera stays", true);
            return;
        }
        double lengthMm = 0.0;
        for (size_t i = 1; i < nav_.centerline.size(); ++i) {
            lengthMm += glm::length(nav_.centerline[i] - nav_.centerline[i - 1]);
        }
        const double periodS = double(kSoakPeriodFrames) / kMovieFps;
        s_.pilot.autopilot = true;
        s_.pilot.speedScale = float(std::clamp(
            2.0 * lengthMm / periodS / nav_.flight->settings().speedMmPerS, 0.05, 100.0));
        char text[160];
        std::snprintf(text, sizeof text,
                      "soak: the autopilot at %.0f mm/s, the %.0f mm centreline there and back "
                      "every %d frames",
                      nav_.flight->settings().speedMmPerS * s_.pilot.speedScale, lengthMm,
                      kSoakPeriodFrames);
        say(s_, out_, text);
    }

    // Every frame of a soak: verification every 100th, and the autopilot turned back at each
    // end of the centreline (it stops there otherwise, and a still camera renders nothing).
    void steerSoak(int frame) {
        s_.view.verify = (frame + 1) % kSoakVerifyEvery == 0;
        if (!s_.pilot.autopilot || nav_.centerline.size() < 2) return;
        // The autopilot clamps its arc length to the centreline: standing still is the end.
        const double arc = nav_.flight->arcMm();
        if (frame > 0 && arc == soakLastArcMm_) s_.pilot.reverse = !s_.pilot.reverse;
        soakLastArcMm_ = arc;
    }

    void reportSoak() {
        SoakReport& r = soak_->report();
        r.what = "window";
        r.machine = machineDescription();
        r.threads = threadsInUse();
        r.width = last_.width;
        r.height = last_.height;
        r.verifyEvery = kSoakVerifyEvery;
        if (const FlyCoverage* cov = coverage_.coverage()) r.coverageShare = cov->figures().total;
        printSoak(r, out_);
        try {
            OutputSet outputs;
            if (!opt_.soakJson.empty()) outputs.stage(opt_.soakJson).write(soakJson(r));
            if (!opt_.soakPlot.empty()) writeSoakPlot(r, stageImage(outputs, opt_.soakPlot));
            outputs.publish();
        } catch (const FileError& e) {
            err_ << "leapscope fly: " << e.what() << "\n";
            exitCode_ = kExitBadInput;
        }
        if (!r.exact()) exitCode_ = kExitVerifyFailed;
    }

    // Seconds since the last frame. Batch frames advance a fixed 1/30 s, so the flight does not
    // depend on the machine; so do the frames of a movie, one movie frame each.
    double timeStep(Clock::time_point now) {
        const double dt = batch_ || movie_.recording()
                              ? 1.0 / kMovieFps
                              : std::min(std::chrono::duration<double>(now - prev_).count(), 0.1);
        prev_ = now;
        elapsed_ += dt;
        return dt;
    }

    // Input: key presses, held keys and mouse drag, unless ImGui has them. A drag looks around
    // when it started in the 3-D view (in a slice it is the slice's).
    FlightInput readInput(const Camera& before, double dt, const FlyLayout& layout) {
        const std::vector<Key> keys = window_.takePresses();
        double mx = 0, my = 0;
        glfwGetCursorPos(window_.glfw(), &mx, &my);
        const double dragX = mx - mouseX_, dragY = my - mouseY_;
        mouseX_ = mx;
        mouseY_ = my;
        const bool down = glfwGetMouseButton(window_.glfw(), GLFW_MOUSE_BUTTON_LEFT) == GLFW_PRESS;
        if (down && !leftWasDown_) dragIn3d_ = layout.view3d.contains(mx, my);
        leftWasDown_ = down;
        const ImGuiIO& io = ImGui::GetIO();
        const bool dragging = !io.WantCaptureMouse && down && dragIn3d_;
        HeldKeys held;
        if (!io.WantCaptureKeyboard) {
            for (Key k : keys) handleAction(s_, actionForKey(k), nav_, before, panels_, err_);
            held = window_.heldKeys();
        }
        return flightInputFromKeys(held, dragging ? dragX : 0.0, dragging ? dragY : 0.0, dt,
                                   nav_.flight->settings().turnDegPerS, s_.pilot);
    }

    // The camera: playback, or the flight; the recording takes its pose.
    Camera moveCamera(const FlightInput& input, double dt) {
        Camera camera;
        if (s_.playing) {
            s_.playSeconds += dt;
            const PathPose pose =
                samplePath(s_.playPath, s_.playPath.poses.front().t + s_.playSeconds);
            camera = cameraFromPose(pose);
            if (s_.playSeconds >= s_.playPath.durationSeconds()) {
                s_.playing = false;
                nav_.flight->setPose(pose.position, pose.orientation);  // fly on from there
                s_.pilot.autopilot = false;
            }
        } else {
            if (dt > 0) nav_.flight->update(input, dt);
            camera = nav_.flight->camera();
        }
        camera.fovYDeg = s_.view.fovDeg;
        // Poses at up to 30 per second: playback interpolates, more would only bloat files.
        if (s_.recording && dt > 0) {
            s_.recordSeconds += dt;
            if (s_.recordSeconds - s_.recorded.poses.back().t >= 1.0 / 30.0) {
                appendPose(s_.recorded, poseFromCamera(s_.recordSeconds, camera));
            }
        }
        return camera;
    }

    // N, once the missed regions are found from what has been seen so far: the camera goes to
    // the next one's viewpoint on the centreline, looking at it, for the reader to inspect.
    void visitNextRegionWhenReady() {
        if (!coverage_.nextRegionReady()) return;
        FlyCoverage& c = *coverage_.coverage();
        const RegionStop stop = nextRegionStop(c.tour(), nav_.centerline, *nav_.lumen,
                                               c.map().settings().viewDistanceMm, s_.view.fovDeg);
        const size_t count = c.tour().regions().size();
        char text[200];
        if (!stop.index) {
            std::snprintf(text, sizeof text,
                          "no missed region of %.0f mm^2 or more left to visit (%zu found%s)",
                          double(coverage_.settings().minRegionMm2), count,
                          stop.skipped ? ", some with no viewpoint on the centreline" : "");
            say(s_, out_, text, stop.skipped > 0);
            return;
        }
        const Camera& view = stop.camera;
        nav_.flight->setPose(view.eye, orientationFromAxes(view.lookAt - view.eye, view.up));
        s_.pilot.autopilot = false;
        s_.playing = false;
        s_.reviewing = true;
        coverage_.visiting(*stop.index);
        const MissedRegion& r = c.tour().regions()[*stop.index];
        std::snprintf(text, sizeof text, "region %zu of %zu: %.0f mm^2 at (%.1f, %.1f, %.1f) mm",
                      *stop.index + 1, count, r.areaMm2, r.centerMm.x, r.centerMm.y, r.centerMm.z);
        std::string m = text;
        if (stop.skipped) m += " (" + std::to_string(stop.skipped) + " skipped: no viewpoint)";
        say(s_, out_, m);
    }

    // Hands the worker a new request when the view or a setting changed (`edited`: in the
    // settings panel), or the camera came to rest (then the full-size frame follows). Returns
    // the request's id, 0 when none was made.
    uint64_t submitWhenChanged(const Camera& camera, const Camera& before, int fbw, int fbh,
                               bool edited) {
        const bool moving = !sameView(camera, before);
        const bool depth = slices_.settings().show || coverage_.available();
        const bool changed =
            !submittedOnce_ || !sameView(camera, last_.camera) || moving != last_.moving ||
            fbw != last_.width || fbh != last_.height || edited ||
            // A key that changed a setting (L, V) counts as an edit too.
            s_.view.render.leap != last_.settings.leap || s_.view.verify != last_.verify ||
            (depth && !s_.view.verify) != last_.depth ||
            (movie_.recording() && (last_.adaptive || last_.baseScale != 1));
        if (fbw <= 0 || fbh <= 0 || !changed) return 0;
        last_ = makeRequest(s_, camera, fbw, fbh, moving, depth);
        if (movie_.recording()) {  // every movie frame at full resolution
            last_.adaptive = false;
            last_.baseScale = 1;
        }
        submittedOnce_ = true;
        return worker_.submit(last_);
    }

    // The newest finished frame, uploaded; in batch mode, the one just requested.
    void takeFrame(uint64_t submitted) {
        const bool got = (batch_ || movie_.recording()) && submitted
                             ? worker_.waitForFrame(submitted, incoming_, std::chrono::seconds(120))
                             : worker_.takeFrame(incoming_);
        if (!got) return;
        std::swap(shown_, incoming_);
        haveFrame_ = true;
        ++fpsRenders_;
        if (!shown_.rgba.empty()) texture_.upload(shown_.rgba, shown_.width, shown_.height);
        if (s_.pilot.autopilot) s_.reviewing = false;
        coverage_.mark(shown_, coveragePass(s_.pilot, s_.reviewing));
        if (batch_ && shown_.verified && shown_.differingPixels != 0) exitCode_ = kExitVerifyFailed;
        if (soak_ && shown_.verified) soak_->verified(shown_.differingPixels);
    }

    // The statistics come after the frame is taken, so they describe the image on screen.
    void drawOverlay(const FlyLayout& layout, const Camera& camera) {
        OverlayStatus st;
        st.guiFps = guiFps_;
        st.guiFrameMs = guiFps_ > 0 ? 1000.0 / guiFps_ : 0.0;
        st.frame = haveFrame_ ? &shown_ : nullptr;
        st.fullWidth = last_.width;  // the 3-D view's
        st.fullHeight = last_.height;
        st.renderFps = renderFps_;
        st.autopilotAvailable = nav_.autopilotAvailable;
        st.navigationNote = nav_.note;
        st.recording = s_.recording;
        st.recordedPoses = s_.recorded.poses.size();
        st.playing = s_.playing;
        st.playSeconds = s_.playSeconds;
        st.playDuration = s_.playPath.durationSeconds();
        st.speedMmPerS = nav_.flight->settings().speedMmPerS * s_.pilot.speedScale;
        st.message = s_.message;
        st.messageIsError = s_.messageIsError;
        st.recordingMovie = movie_.recording();
        st.movieFrames = movie_.frames();
        st.movieFps = kMovieFps;
        drawStats(s_.view, s_.pilot, st);
        drawHelp(s_.showHelp);
        const ViewRect& r = layout.view3d;
        if (haveFrame_ && !shown_.rgba.empty()) {
            ImGui::GetBackgroundDrawList()->AddImage(
                texture_.imguiId(), ImVec2(float(r.x), float(r.y)),
                ImVec2(float(r.x + r.width), float(r.y + r.height)));
        }
        coverage_.drawTint(layout, haveFrame_ ? &shown_ : nullptr);
        if (coverage_.drawWindow(coveragePass(s_.pilot, s_.reviewing))) {
            handleAction(s_, FlyAction::NextMissedRegion, nav_, camera, panels_, err_);
        }
        const ImVec2 mouse = ImGui::GetIO().MousePos;
        slices_.draw(layout, haveFrame_ ? &shown_ : nullptr, camera, {mouse.x, mouse.y});
        findingsPanel_.drawOver3d(layout, haveFrame_ ? &shown_ : nullptr, {mouse.x, mouse.y});
    }

    // The findings window: marking and measuring as F and M do; a finding selected in the list
    // takes the camera to look at it, the slices to it. Returns whether the camera moved.
    bool applyFindingsWindow(const Camera& camera) {
        const FindingsPanel::Asked asked = findingsPanel_.drawWindow();
        if (asked.mark) handleAction(s_, FlyAction::MarkFinding, nav_, camera, panels_, out_);
        if (asked.measure) handleAction(s_, FlyAction::MeasureFinding, nav_, camera, panels_, out_);
        if (asked.edited) {
            const std::string problem = saveIfUnsaved(findings_);
            if (!problem.empty()) say(s_, err_, "findings not saved: " + problem, true);
        }
        const Finding* f = findings_.finding(asked.goTo);
        if (!f) return false;
        slices_.focusOn(f->positionMm);
        const std::optional<Camera> view = viewOfFinding(*f, nav_.centerline, s_.view.fovDeg);
        if (!view) return false;
        nav_.flight->setPose(view->eye, orientationFromAxes(view->lookAt - view->eye, view->up));
        s_.pilot.autopilot = false;
        s_.playing = false;
        say(s_, out_, "finding " + std::to_string(f->number) + " in view");
        return true;
    }

    // Batch mode, --mark: F halfway through, then the points clicked one a frame.
    std::optional<glm::dvec2> scriptedMark(int frame) {
        if (!batch_ || opt_.mark.empty()) return std::nullopt;
        const int k = frame - opt_.frames / 2 - 1;
        if (k == -1) handleAction(s_, FlyAction::MarkFinding, nav_, cameraNow(), panels_, out_);
        if (k < 0 || k >= int(opt_.mark.size())) return std::nullopt;
        return glm::dvec2(opt_.mark[size_t(k)].first, opt_.mark[size_t(k)].second);
    }

    // With the marking tool armed, a click (not a drag) on the 3-D view's wall or in a slice is
    // the tool's point. Returns whether the tool took this frame's click (the slices then do not
    // see it).
    bool applyFindingsMouse(const FlyLayout& layout, std::optional<glm::dvec2> scripted) {
        if (!findings_.armed()) return false;
        glm::dvec2 pos;
        if (scripted) {
            pos = *scripted;
        } else {
            const SliceMouse m = sliceMouseFromImGui();
            if (!m.free) return false;
            // The press and the hold are the tool's too, so a slice never takes them as its own.
            if (!m.leftClickReleased) return ImGui::IsMouseDown(ImGuiMouseButton_Left);
            pos = m.pressPos;
        }
        std::optional<glm::dvec3> p = slices_.pointUnder(layout, pos);
        if (!p && layout.view3d.contains(pos.x, pos.y) && haveFrame_ && shown_.depth.width > 0) {
            const std::optional<glm::ivec2> px =
                pixelUnder(layout.view3d, shown_.depth.width, shown_.depth.height, pos);
            if (px) {
                p = refinedSurfacePointAt(volume_, shown_.tf, shown_.settings, shown_.camera,
                                          shown_.depth, *px);
            }
        }
        if (!p) {
            say(s_, out_, "no wall under the cursor: " + findings_.prompt(), true);
            return true;
        }
        // The view the point was picked in: the frame on screen (none yet: the camera).
        const int changed = findings_.click(*p, haveFrame_ ? shown_.camera : cameraNow());
        if (changed) keepFinding(changed);
        if (findings_.armed()) say(s_, out_, findings_.prompt());
        return true;
    }

    // A finding marked or measured: its key image from the frame on screen, then the file.
    void keepFinding(int number) {
        bool ok = false;
        const Image view = fromRgba8(shown_.rgba.data(), shown_.width, shown_.height);
        const std::string said =
            leapscope::keepFinding(findings_, number, view, shown_.camera, volume_, ok);
        say(s_, ok ? out_ : err_, said, !ok);
        if (!ok && batch_) exitCode_ = kExitBadInput;
    }

    // The camera as the flight has it, with the view's field of view.
    Camera cameraNow() const {
        Camera c = nav_.flight->camera();
        c.fovYDeg = s_.view.fovDeg;
        return c;
    }

    // The mouse for the slice views (or --click's scripted click, taken at once), without the
    // left click when the findings took it: returns whether the camera moved or turned.
    bool applySliceMouse(const FlyLayout& layout, bool scriptedClick, bool clickTaken) {
        SliceMouse m = sliceMouseFromImGui();
        if (clickTaken) m.leftPressed = m.leftDouble = m.leftClickReleased = false;
        double doubleClickTime = ImGui::GetIO().MouseDoubleClickTime;
        if (scriptedClick) {
            m = SliceMouse{};
            m.pos = m.pressPos = {opt_.clickX, opt_.clickY};
            m.free = m.leftPressed = m.leftClickReleased = true;
            doubleClickTime = 0.0;
        }
        std::string message;
        const CameraMove move = slices_.handleMouse(layout, haveFrame_ ? &shown_ : nullptr, m,
                                                    ImGui::GetTime(), doubleClickTime, message);
        if (!message.empty()) say(s_, out_, message);
        if (move.kind == CameraMove::Kind::None) return false;
        const glm::dvec3 p = move.pointMm;
        char where[96];
        std::snprintf(where, sizeof where, "(%.1f, %.1f, %.1f) mm", p.x, p.y, p.z);
        if (move.kind == CameraMove::Kind::LookAt) {
            nav_.flight->lookToward(p);
            say(s_, out_, std::string("camera turned toward ") + where);
        } else if (nav_.flight->moveToLumenPoint(p)) {
            slices_.followCamera();
            const glm::dvec3 at = nav_.flight->position();
            std::snprintf(where, sizeof where, "(%.1f, %.1f, %.1f) mm", at.x, at.y, at.z);
            say(s_, out_, std::string("camera moved to ") + where);
        } else {
            say(s_, out_, std::string("not in the open lumen, the camera stays: ") + where, true);
            return false;
        }
        s_.pilot.autopilot = false;  // the reader takes over where the camera now is
        s_.playing = false;
        return true;
    }

    // F12 / P, and --screenshot after the last batch frame: the back buffer, overlay included.
    void screenshotWhenAsked(bool lastBatchFrame, int fbw, int fbh) {
        const bool batchShot = lastBatchFrame && !opt_.screenshot.empty();
        if (!s_.screenshotWanted && !batchShot) return;
        s_.screenshotWanted = false;
        try {
            const fs::path p = batchShot ? fs::path(opt_.screenshot)
                                         : reserveNumberedFile(".", "leapscope-shot", ".png");
            try {
                writeImage(readBackBuffer(fbw, fbh), p);
            } catch (...) {
                // A reserved number's empty placeholder goes again; --screenshot's file was
                // never touched.
                std::error_code ec;
                if (!batchShot) fs::remove(p, ec);
                throw;
            }
            say(s_, out_, "saved " + p.string());
        } catch (const std::exception& e) {
            say(s_, err_, std::string("screenshot not saved: ") + e.what(), true);
            if (batch_) exitCode_ = kExitBadInput;
        }
    }

    // F7, and `fly --movie` at the first batch frame: starts the movie at the 3-D view's size,
    // or stops and saves it.
    void toggleMovieWhenAsked(bool batchStart, int viewW, int viewH) {
        if (!s_.movieToggleWanted && !batchStart) return;
        s_.movieToggleWanted = false;
        if (movie_.recording()) {
            stopMovie();
            return;
        }
        try {
            movie_.start(viewW, viewH, ".", opt_.movieOut);
            say(s_, out_, "recording a movie to " + movie_.file().string() + " (F7 stops)");
        } catch (const std::exception& e) {
            movieFailed(std::string("movie not started: ") + e.what());
        }
    }

    // The frame just taken (full size, waited for), or the one still on screen when the view
    // did not change: the movie's frame for this step.
    void recordMovieFrame() {
        if (!movie_.recording() || !haveFrame_ || shown_.rgba.empty() || shown_.scale != 1) return;
        try {
            if (!movie_.add(shown_.rgba.data(), shown_.width, shown_.height)) {
                say(s_, out_, "the 3-D view shrank: the movie stops here");
                stopMovie();
            }
        } catch (const std::exception& e) {
            movie_.abandon();
            movieFailed(std::string("movie not saved: ") + e.what());
        }
    }

    void stopMovie() {
        try {
            const int frames = movie_.frames();
            const fs::path p = movie_.stop();
            say(s_, out_, "saved " + p.string() + " (" + std::to_string(frames) + " frames)");
        } catch (const std::exception& e) {
            movieFailed(std::string("movie not saved: ") + e.what());
        }
    }

    void movieFailed(const std::string& why) {
        say(s_, err_, why, true);
        if (batch_) exitCode_ = kExitBadInput;
    }

    // Without vsync (some drivers, Xvfb) the loop would spin and take CPU from the render
    // worker; 120 frames per second are plenty for the overlay.
    void pace(Clock::time_point frameStart) const {
        const Clock::time_point frameEnd = frameStart + std::chrono::microseconds(8333);
        if (!batch_ && Clock::now() < frameEnd) std::this_thread::sleep_until(frameEnd);
    }

    // Frame rates over about half a second.
    void measureRates() {
        const double span = std::chrono::duration<double>(Clock::now() - fpsStart_).count();
        if (span >= 0.5) {
            guiFps_ = fpsFrames_ / span;
            renderFps_ = fpsRenders_ / span;
            fpsFrames_ = fpsRenders_ = 0;
            fpsStart_ = Clock::now();
        }
    }

    void reportBatch() const {
        const glm::dvec3 f = slices_.focus(), c = nav_.flight->position();
        char line[160];
        std::snprintf(line, sizeof line,
                      "camera (%.2f, %.2f, %.2f) mm, slice focus (%.2f, %.2f, %.2f) mm%s\n", c.x,
                      c.y, c.z, f.x, f.y, f.z, slices_.focusOnCamera() ? " (the camera)" : "");
        out_ << line;
        out_ << "flew " << opt_.frames << " frames";
        if (haveFrame_ && shown_.verified) {
            out_ << ", verification: " << shown_.totalDifferingPixels << " pixels differ over "
                 << shown_.verifiedFrames << " frames";
        }
        out_ << "\n";
        if (const FlyCoverage* cov = coverage_.coverage()) {
            const CoverageFigures& seen = cov->figures();
            std::snprintf(line, sizeof line,
                          "coverage %.1f%% of %.0f cm^2 (forward %.1f%%, backward %.1f%%, review "
                          "%.1f%%)\n",
                          100.0 * seen.total, cov->map().surface().totalAreaMm2() / 100.0,
                          100.0 * seen.forward, 100.0 * seen.backward, 100.0 * seen.review);
            out_ << line;
        }
        out_ << "findings: " << findings_.findings().findings.size() << " in "
             << findings_.file().string() << (findings_.unsaved() ? " (not saved)" : "") << "\n";
        const double peak = peakResidentMb();
        if (std::isfinite(peak)) {
            std::snprintf(line, sizeof line, "peak resident memory of the process: %.0f MB\n",
                          peak);
            out_ << line;
        }
    }

    const FlyOptions& opt_;
    const bool batch_;
    FlyNavigation& nav_;
    FlyState& s_;
    FlyWindow& window_;
    Gui& gui_;
    GlTexture& texture_;
    std::ostream &out_, &err_;
    int exitCode_ = kExitOk;
    const Volume& volume_;
    // The worker and the frames: the one on screen, the next one, the last request.
    RenderWorker worker_;
    FrameResult shown_, incoming_;
    bool haveFrame_ = false;
    FrameRequest last_;
    bool submittedOnce_ = false;
    // Clock, rates and the mouse.
    Clock::time_point prev_ = Clock::now(), fpsStart_ = prev_;
    double elapsed_ = 0.0, renderFps_ = 0.0, guiFps_ = 0.0;
    int fpsFrames_ = 0, fpsRenders_ = 0;
    double mouseX_ = 0, mouseY_ = 0;
    bool leftWasDown_ = false, dragIn3d_ = false;
    SlicePanel slices_;
    CoveragePanel coverage_;
    FindingsSession& findings_;
    FindingsPanel findingsPanel_;
    FlyPanels panels_;
    MovieRecorder movie_;  // F7
    // --soak: the meter, and the autopilot's arc length on the frame before.
    static constexpr int kSoakPeriodFrames = 1000, kSoakVerifyEvery = 100;
    std::optional<SoakMeter> soak_;
    double soakLastArcMm_ = -1.0;
};

}  // namespace

int runFly(const FlyOptions& opt, std::ostream& out, std::ostream& err) {
    const bool batch = opt.frames > 0;
    if (!hasDisplay()) return noDisplay(err, "neither DISPLAY nor WAYLAND_DISPLAY is set");
    const GlfwLibrary glfw;
    if (!glfw.ok) return noDisplay(err, "glfwInit failed: " + glfwErrorText());

    // Scene and navigation before the window, with progress on stderr.
    const Scene scene = opt.loadScene(err);
    FlyNavigation nav = setUpNavigation(scene, err);
    FlyState state = startState(opt, scene, nav);
    FindingsSession findings(opt.findingsFile, scene.volumeDescription, nav.centerline);
    if (const size_t n = findings.load()) {
        out << "leapscope fly: " << n << " findings read from " << opt.findingsFile << "\n";
    }

    const std::unique_ptr<FlyWindow> window = FlyWindow::open(opt.width, opt.height, !batch);
    if (!window) return noDisplay(err, "no OpenGL 3.3 core window: " + glfwErrorText());
    Gui gui(window->glfw(), batch ? fs::path() : iniPath());
    GlTexture texture;
    int exitCode = kExitOk;
    {
        FlyLoop loop(opt, scene, nav, state, findings, *window, gui, texture, out, err);
        exitCode = loop.run();
    }  // the worker stops here, before the GL context goes
    if (const std::string problem = saveIfUnsaved(findings); !problem.empty()) {
        err << "leapscope fly: the findings could not be saved: " << problem << "\n";
        exitCode = kExitBadInput;
    }
    gui.saveLayout(err);
    return exitCode;
}

}  // namespace leapscope
