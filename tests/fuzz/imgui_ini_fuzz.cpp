// The window's layout file, imgui.ini, which Dear ImGui's own parser reads at start-up
// (app/fly/fly_app.cpp: ImGui::LoadIniSettingsFromMemory). A file the user's config folder holds
// must not crash the window.
#include <imgui.h>

#include <cstddef>
#include <cstdint>
#include <string>

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
    // A fresh context per input (this ImGui has no ClearIniSettings), sharing one font atlas.
    static ImFontAtlas* fonts = [] {
        ImFontAtlas* f = new ImFontAtlas();
        unsigned char* pixels;
        int w, h;
        f->GetTexDataAsRGBA32(&pixels, &w, &h);
        return f;
    }();
    ImGuiContext* context = ImGui::CreateContext(fonts);
    ImGui::GetIO().IniFilename = nullptr;
    const std::string text(reinterpret_cast<const char*>(data), size);
    ImGui::LoadIniSettingsFromMemory(text.c_str(), text.size());
    // What the window does next with the settings: a frame places the windows it names (the
    // app's own windows, app/fly/).
    ImGuiIO& io = ImGui::GetIO();
    io.DisplaySize = ImVec2(1280, 800);
    io.DeltaTime = 1.0f / 60.0f;
    ImGui::NewFrame();
    for (const char* name : {"leapscope", "settings", "keys", "slices", "coverage", "findings"}) {
        ImGui::Begin(name, nullptr, ImGuiWindowFlags_AlwaysAutoResize);
        ImGui::TextUnformatted(name);
        ImGui::End();
    }
    ImGui::Render();
    ImGui::SaveIniSettingsToMemory();
    ImGui::DestroyContext(context);
    return 0;
}
