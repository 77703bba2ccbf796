#include "tests/fly/screenshot_check.h"

#include <algorithm>
#include <cstdio>
#include <unordered_map>

namespace leapscope {

ShotSummary summarizeShot(const std::vector<uint8_t>& rgb, int width, int height) {
    ShotSummary s;
    s.pixels = int64_t(width) * height;
    if (s.pixels <= 0 || rgb.size() < size_t(s.pixels) * 3) return s;
    std::unordered_map<uint32_t, int64_t> counts;
    int64_t flesh = 0, grey = 0;
    for (int64_t i = 0; i < s.pixels; ++i) {
        const int r = rgb[3 * i], g = rgb[3 * i + 1], b = rgb[3 * i + 2];
        ++counts[uint32_t((r >> 3) << 10 | (g >> 3) << 5 | (b >> 3))];
        if (r > g && g > b && r >= 60 && r - b >= 25) ++flesh;
        if (b > r + 30 && b >= 90) ++s.overlayBluePixels;
        if (r >= 220 && g >= 220 && b >= 220) ++s.textPixels;
        if (std::max({r, g, b}) - std::min({r, g, b}) <= 2 && r >= 40 && r <= 215) ++grey;
    }
    s.distinctColours = int64_t(counts.size());
    int64_t most = 0;
    for (const auto& [colour, n] : counts) most = std::max(most, n);
    s.commonestShare = double(most) / double(s.pixels);
    s.fleshShare = double(flesh) / double(s.pixels);
    s.greyShare = double(grey) / double(s.pixels);
    return s;
}

std::string shotProblems(const ShotSummary& s, bool slices) {
    std::string p;
    char line[160];
    auto add = [&](const char* text) {
        if (!p.empty()) p += "; ";
        p += text;
    };
    if (s.pixels <= 0) return "empty image";
    if (s.distinctColours < 64) {
        std::snprintf(line, sizeof line, "only %lld distinct colours",
                      (long long)s.distinctColours);
        add(line);
    }
    if (s.commonestShare >= 0.9) {
        std::snprintf(line, sizeof line, "one colour covers %.1f%%", 100.0 * s.commonestShare);
        add(line);
    }
    if (s.fleshShare < 0.02) {
        std::snprintf(line, sizeof line, "too few flesh-coloured pixels (%.1f%%): no colon",
                      100.0 * s.fleshShare);
        add(line);
    }
    if (s.overlayBluePixels < 100 || s.textPixels < 30) {
        std::snprintf(line, sizeof line, "no overlay (%lld blue, %lld text pixels)",
                      (long long)s.overlayBluePixels, (long long)s.textPixels);
        add(line);
    }
    if (slices && s.greyShare < 0.05) {
        std::snprintf(line, sizeof line, "too few grey pixels (%.1f%%): no slice views",
                      100.0 * s.greyShare);
        add(line);
    }
    return p;
}

}  // namespace leapscope
