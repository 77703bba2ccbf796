// The window and its loop, after the Dear ImGui GLFW + OpenGL3 example: init, backends, loop
// (poll, NewFrame, panels, Render, RenderDrawData, swap), shutdown in reverse.
#include "app/fly/fly_app.h"

#include "app/commands.h"
#include "app/fly/keys.h"
#include "app/fly/navigation_setup.h"
#include "app/fly/numbered_file.h"
#include "app/fly/overlay.h"
#include "app/fly/render_worker.h"
#include "navigation/default_path.h"
#include "navigation/recorded_path.h"
#include "renderer/util/atomic_file.h"

#define GLFW_INCLUDE_NONE
#include <GL/gl.h>
#include <GLFW/glfw3.h>
#include <imgui.h>
#include <imgui_impl_glfw.h>
#include <imgui_impl_opengl3.h>

#include <chrono>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <iostream>
#include <sstream>
#include <thread>

namespace leapscope {

namespace fs = std::filesystem;

namespace {

std::string glfwLastError;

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

// Key events arrive in GLFW's callback, during glfwPollEvents; the loop handles them after.
std::vector<Key> pressedKeys;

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
        case GLFW_KEY_ESCAPE:
            out = Key::Escape;
            return true;
        default:
            return false;
    }
}

void onKey(GLFWwindow*, int key, int, int action, int) {
    Key k;
    if (!keyFromGlfw(key, k)) return;
    // Repeats only for the speed keys: holding + keeps speeding up, holding F12 must not.
    if (action == GLFW_PRESS || (action == GLFW_REPEAT && (k == Key::Plus || k == Key::Minus))) {
        pressedKeys.push_back(k);
    }
}

HeldKeys heldKeys(GLFWwindow* w) {
    HeldKeys h;
    const std::pair<int, Key> map[] = {{GLFW_KEY_W, Key::W},       {GLFW_KEY_S, Key::S},
                                       {GLFW_KEY_A, Key::A},       {GLFW_KEY_D, Key::D},
                                       {GLFW_KEY_Q, Key::Q},       {GLFW_KEY_E, Key::E},
                                       {GLFW_KEY_UP, Key::Up},     {GLFW_KEY_DOWN, Key::Down},
                                       {GLFW_KEY_LEFT, Key::Left}, {GLFW_KEY_RIGHT, Key::Right}};
    for (const auto& [g, k] : map) h.set(k, glfwGetKey(w, g) == GLFW_PRESS);
    return h;
}

// ImGui's layout, kept in the user's config folder; written atomically or not at all.
fs::path iniPath() {
    if (const char* x = std::getenv("XDG_CONFIG_HOME"); x && *x)
        return fs::path(x) / "leapscope" / "imgui.ini";
    if (const char* h = std::getenv("HOME"); h && *h)
        return fs::path(h) / ".config" / "leapscope" / "imgui.ini";
    return {};
}

void saveIni(const fs::path& p, std::ostream& err) {
    if (p.empty()) return;
    try {
        std::error_code ec;
        fs::create_directories(p.parent_path(), ec);
        writeFileAtomic(p.string(), ImGui::SaveIniSettingsToMemory());
    } catch (const std::exception& e) {
        err << "leapscope fly: not saving the window layout: " << e.what() << "\n";
    }
}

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
    std::string message;
    bool messageIsError = false;
};

void say(FlyState& s, std::ostream& log, const std::string& m, bool error = false) {
    s.message = m;
    s.messageIsError = error;
    log << "leapscope fly: " << m << "\n";
}

void handleAction(FlyState& s, FlyAction a, const FlyNavigation& nav, const Camera& camera,
                  std::ostream& log) {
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
        case FlyAction::ToggleHelp:
            s.showHelp = !s.showHelp;
            break;
        case FlyAction::Quit:
            s.quit = true;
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

FrameRequest makeRequest(const FlyState& s, const Camera& camera, int w, int h, bool moving) {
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
    return r;
}

}  // namespace

int runFly(const FlyOptions& opt, std::ostream& out, std::ostream& err) {
    const bool batch = opt.frames > 0;
    if (!hasDisplay()) return noDisplay(err, "neither DISPLAY nor WAYLAND_DISPLAY is set");
    glfwSetErrorCallback([](int, const char* d) { glfwLastError = d ? d : "unknown error"; });
    if (!glfwInit()) return noDisplay(err, "glfwInit failed: " + glfwLastError);
    struct GlfwSession {
        ~GlfwSession() { glfwTerminate(); }
    } glfwSession;

    // Scene and navigation before the window, with progress on stderr.
    const Scene scene = opt.loadScene(err);
    FlyNavigation nav = setUpNavigation(scene, err);
    FlyState s;
    s.view.render = scene.settings;
    s.view.tf = scene.tf;
    s.view.tfPoints = scene.tf.points();
    s.view.fovDeg = scene.camera.fovYDeg;
    s.view.verify = opt.verify;
    s.view.adaptive = opt.adaptive && !batch;  // batch frames are compared, keep them full size
    s.pilot.autopilot = nav.autopilotAvailable;
    if (!opt.pathFile.empty()) {
        s.playPath = readRecordedPath(opt.pathFile);
        s.havePlayPath = true;
    } else if (opt.builtInColon) {
        s.playPath = shippedColonPath(scene.truth->centerlineMm);  // F6 plays the shipped path until one is recorded
        s.havePlayPath = true;
    }

    glfwWindowHint(GLFW_CONTEXT_VERSION_MAJOR, 3);
    glfwWindowHint(GLFW_CONTEXT_VERSION_MINOR, 3);
    glfwWindowHint(GLFW_OPENGL_PROFILE, GLFW_OPENGL_CORE_PROFILE);
    glfwWindowHint(GLFW_OPENGL_FORWARD_COMPAT, GLFW_TRUE);
    glfwWindowHint(GLFW_SCALE_TO_MONITOR, GLFW_FALSE);
    GLFWwindow* window = glfwCreateWindow(opt.width, opt.height, "leapscope", nullptr, nullptr);
    if (!window) return noDisplay(err, "no OpenGL 3.3 core window: " + glfwLastError);
    glfwMakeContextCurrent(window);
    glfwSwapInterval(batch ? 0 : 1);
    pressedKeys.clear();
    glfwSetKeyCallback(window, onKey);  // before ImGui's backend, which chains to it

    IMGUI_CHECKVERSION();
    ImGui::CreateContext();
    ImGuiIO& io = ImGui::GetIO();
    io.IniFilename = nullptr;  // ImGui writes in place; we save atomically ourselves
    const fs::path ini = batch ? fs::path() : iniPath();
    if (!ini.empty()) {
        std::ifstream in(ini);
        std::stringstream text;
        text << in.rdbuf();
        if (in) ImGui::LoadIniSettingsFromMemory(text.str().c_str(), text.str().size());
    }
    ImGui::StyleColorsDark();
    ImGui_ImplGlfw_InitForOpenGL(window, true);
    ImGui_ImplOpenGL3_Init("#version 330 core");

    GLuint texture = 0;
    glGenTextures(1, &texture);
    glBindTexture(GL_TEXTURE_2D, texture);
    glTexParameteri(GL_TEXTURE_2D, GL_TEXTURE_MIN_FILTER, GL_LINEAR);
    glTexParameteri(GL_TEXTURE_2D, GL_TEXTURE_MAG_FILTER, GL_LINEAR);  // smooth upscaling
    glTexParameteri(GL_TEXTURE_2D, GL_TEXTURE_WRAP_S, GL_CLAMP_TO_EDGE);
    glTexParameteri(GL_TEXTURE_2D, GL_TEXTURE_WRAP_T, GL_CLAMP_TO_EDGE);

    int exitCode = kExitOk;
    {
        RenderWorker worker(scene.volume);
        FrameResult shown, incoming;
        bool haveFrame = false;
        FrameRequest last;
        bool submittedOnce = false;
        auto prev = std::chrono::steady_clock::now();
        auto fpsStart = prev;
        double renderFps = 0.0, guiFps = 0.0;
        int fpsFrames = 0, fpsRenders = 0;
        double lastIniSave = 0.0, elapsed = 0.0;
        double mouseX = 0, mouseY = 0;
        glfwGetCursorPos(window, &mouseX, &mouseY);

        for (int frame = 0; !s.quit && !glfwWindowShouldClose(window); ++frame) {
            glfwPollEvents();
            const auto now = std::chrono::steady_clock::now();
            // Batch frames advance a fixed 1/30 s, so the flight does not depend on the machine.
            const double dt =
                batch ? 1.0 / 30.0
                      : std::min(std::chrono::duration<double>(now - prev).count(), 0.1);
            prev = now;
            elapsed += dt;
            const Camera before = nav.flight->camera();

            // Input: key presses, held keys and mouse drag, unless ImGui has them.
            std::vector<Key> keys;
            keys.swap(pressedKeys);
            double mx = 0, my = 0;
            glfwGetCursorPos(window, &mx, &my);
            const double dragX = mx - mouseX, dragY = my - mouseY;
            mouseX = mx;
            mouseY = my;
            const bool dragging = !io.WantCaptureMouse &&
                                  glfwGetMouseButton(window, GLFW_MOUSE_BUTTON_LEFT) == GLFW_PRESS;
            HeldKeys held;
            if (!io.WantCaptureKeyboard) {
                for (Key k : keys) handleAction(s, actionForKey(k), nav, before, err);
                held = heldKeys(window);
            }
            FlightInput input =
                flightInputFromKeys(held, dragging ? dragX : 0.0, dragging ? dragY : 0.0, dt,
                                    nav.flight->settings().turnDegPerS, s.pilot);

            // The camera: playback, or the flight.
            Camera camera;
            if (s.playing) {
                s.playSeconds += dt;
                const PathPose pose =
                    samplePath(s.playPath, s.playPath.poses.front().t + s.playSeconds);
                camera = cameraFromPose(pose);
                if (s.playSeconds >= s.playPath.durationSeconds()) {
                    s.playing = false;
                    nav.flight->setPose(pose.position, pose.orientation);  // fly on from there
                    s.pilot.autopilot = false;
                }
            } else {
                if (dt > 0) nav.flight->update(input, dt);
                camera = nav.flight->camera();
            }
            camera.fovYDeg = s.view.fovDeg;
            // Poses at up to 30 per second: playback interpolates, more would only bloat files.
            if (s.recording && dt > 0) {
                s.recordSeconds += dt;
                if (s.recordSeconds - s.recorded.poses.back().t >= 1.0 / 30.0) {
                    appendPose(s.recorded, poseFromCamera(s.recordSeconds, camera));
                }
            }

            // Hand the worker a new request when the view or a setting changed, or the camera
            // came to rest (then the full-size frame follows).
            int fbw = 0, fbh = 0;
            glfwGetFramebufferSize(window, &fbw, &fbh);
            const bool moving = !sameView(camera, before);
            bool changed = !submittedOnce || !sameView(camera, last.camera) ||
                           moving != last.moving || fbw != last.width || fbh != last.height;
            uint64_t submitted = 0;

            ImGui_ImplOpenGL3_NewFrame();
            ImGui_ImplGlfw_NewFrame();
            ImGui::NewFrame();
            changed |= drawSettings(s.view, s.pilot);
            // A key that changed a setting (L, V) counts as an edit too.
            changed |= s.view.render.leap != last.settings.leap || s.view.verify != last.verify;
            if (fbw > 0 && fbh > 0 && changed) {
                last = makeRequest(s, camera, fbw, fbh, moving);
                submitted = worker.submit(last);
                submittedOnce = true;
            }

            // The newest finished frame, uploaded; in batch mode, the one just requested.
            const bool got = batch && submitted ? worker.waitForFrame(submitted, incoming,
                                                                      std::chrono::seconds(120))
                                                : worker.takeFrame(incoming);
            if (got) {
                std::swap(shown, incoming);
                haveFrame = true;
                ++fpsRenders;
                if (!shown.rgba.empty()) {
                    glBindTexture(GL_TEXTURE_2D, texture);
                    glPixelStorei(GL_UNPACK_ALIGNMENT, 1);
                    glTexImage2D(GL_TEXTURE_2D, 0, GL_RGBA8, shown.width, shown.height, 0, GL_RGBA,
                                 GL_UNSIGNED_BYTE, shown.rgba.data());
                }
                if (batch && shown.verified && shown.differingPixels != 0)
                    exitCode = kExitVerifyFailed;
            }
            // The statistics come after the frame is taken, so they describe the image on screen.
            OverlayStatus st;
            st.guiFps = guiFps;
            st.guiFrameMs = guiFps > 0 ? 1000.0 / guiFps : 0.0;
            st.frame = haveFrame ? &shown : nullptr;
            st.fullWidth = fbw;
            st.fullHeight = fbh;
            st.renderFps = renderFps;
            st.autopilotAvailable = nav.autopilotAvailable;
            st.navigationNote = nav.note;
            st.recording = s.recording;
            st.recordedPoses = s.recorded.poses.size();
            st.playing = s.playing;
            st.playSeconds = s.playSeconds;
            st.playDuration = s.playPath.durationSeconds();
            st.speedMmPerS = nav.flight->settings().speedMmPerS * s.pilot.speedScale;
            st.message = s.message;
            st.messageIsError = s.messageIsError;
            drawStats(s.view, s.pilot, st);
            drawHelp(s.showHelp);
            if (haveFrame && !shown.rgba.empty()) {
                ImGui::GetBackgroundDrawList()->AddImage(
                    reinterpret_cast<ImTextureID>(static_cast<intptr_t>(texture)), ImVec2(0, 0),
                    io.DisplaySize);
            }

            ImGui::Render();
            glViewport(0, 0, fbw, fbh);
            glClearColor(0.0f, 0.0f, 0.0f, 1.0f);
            glClear(GL_COLOR_BUFFER_BIT);
            ImGui_ImplOpenGL3_RenderDrawData(ImGui::GetDrawData());

            const bool lastBatchFrame = batch && frame + 1 >= opt.frames;
            if (s.screenshotWanted || (lastBatchFrame && !opt.screenshot.empty())) {
                s.screenshotWanted = false;
                fs::path p;
                try {
                    p = lastBatchFrame && !opt.screenshot.empty()
                            ? fs::path(opt.screenshot)
                            : reserveNumberedFile(".", "leapscope-shot", ".png");
                    writeImage(readBackBuffer(fbw, fbh), p);
                    say(s, out, "saved " + p.string());
                } catch (const std::exception& e) {
                    say(s, err, std::string("screenshot not saved: ") + e.what(), true);
                    if (batch) exitCode = kExitBadInput;
                }
            }
            glfwSwapBuffers(window);
            if (lastBatchFrame) break;
            // Without vsync (some drivers, Xvfb) the loop would spin and take CPU from the
            // render worker; 120 frames per second are plenty for the overlay.
            const auto frameEnd = now + std::chrono::microseconds(8333);
            if (!batch && std::chrono::steady_clock::now() < frameEnd)
                std::this_thread::sleep_until(frameEnd);

            // Frame rates over about half a second; the layout saved at most every 5 s.
            ++fpsFrames;
            if (elapsed - lastIniSave > 5.0 && io.WantSaveIniSettings && !ini.empty()) {
                saveIni(ini, err);
                io.WantSaveIniSettings = false;
                lastIniSave = elapsed;
            }
            const double span =
                std::chrono::duration<double>(std::chrono::steady_clock::now() - fpsStart).count();
            if (span >= 0.5) {
                guiFps = fpsFrames / span;
                renderFps = fpsRenders / span;
                fpsFrames = fpsRenders = 0;
                fpsStart = std::chrono::steady_clock::now();
            }
        }
        if (batch) {
            out << "flew " << opt.frames << " frames";
            if (haveFrame && shown.verified) {
                out << ", verification: " << shown.totalDifferingPixels << " pixels differ over "
                    << shown.verifiedFrames << " frames";
            }
            out << "\n";
        }
    }  // the worker stops here, before the GL context goes

    if (!ini.empty()) saveIni(ini, err);
    glDeleteTextures(1, &texture);
    ImGui_ImplOpenGL3_Shutdown();
    ImGui_ImplGlfw_Shutdown();
    ImGui::DestroyContext();
    glfwDestroyWindow(window);
    return exitCode;
}

}  // namespace leapscope
