// The process tests/util_save_kill_test.cpp kills: it saves one kind of output with leapscope's
// own writers, two versions in turn, as fast as it can, until it is killed.
//   leapscope_save_loop KIND REF_DIR prepare   writes REF_DIR/a.EXT and REF_DIR/b.EXT, prints
//                                              ".EXT MICROSECONDS" (the time of one save)
//   leapscope_save_loop KIND TARGET loop [b]   prints "saving", then saves b, a, b, ... over
//                                              TARGET, forever (a, b, a, ... with "b": the
//                                              version on disk, so that the first save changes it)
//   leapscope_save_loop KIND TARGET once       saves a over TARGET
// KIND: path, findings, centerline, screenshot, ini, movie, nrrd, metaimage, nifti, and the
// detached volumes nhdr (compressed) and mhd (raw), a header and a data file each.
#include "app/findings.h"
#include "app/movie_writer.h"
#include "datasets/nifti.h"
#include "datasets/volume_io.h"
#include "navigation/centerline.h"
#include "navigation/recorded_path.h"
#include "renderer/image.h"
#include "renderer/util/atomic_file.h"

#include <glm/gtc/quaternion.hpp>

#include <fcntl.h>
#include <unistd.h>

#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <filesystem>
#include <functional>
#include <map>
#include <string>

namespace fs = std::filesystem;
using namespace leapscope;

namespace {

// For the detached volumes every rename takes 50 ms more, so that a kill at a random moment
// lands between the data file's rename and the header's about half the time: the moment at
// which a save that renamed its data over the old header's would show the old header with the
// new data. The definition below replaces the C library's for this program (the atomic save
// calls std::rename); renameat is the same system call under another name.
bool slowRenames = false;

}  // namespace

extern "C" int rename(const char* from, const char* to) noexcept {
    const int r = ::renameat(AT_FDCWD, from, AT_FDCWD, to);
    if (slowRenames) ::usleep(50000);
    return r;
}

namespace {

struct Kind {
    const char* extension;
    std::function<void(int version, const fs::path& file)> save;  // version 0 (a) or 1 (b)
};

Volume volumeOf(int version) {
    Volume v(VoxelType::I16, {64, 64, 48}, {0.7, 0.7, 1.0 + version});
    for (int64_t k = 0; k < 48; ++k)
        for (int64_t j = 0; j < 64; ++j)
            for (int64_t i = 0; i < 64; ++i)
                v.setValue(i, j, k, double((i * 31 + j * 17 + k * (7 + version)) % 2000) - 1000.0);
    return v;
}

Image imageOf(int version, int w, int h, int frame = 0) {
    Image im;
    im.resize(w, h);
    for (int y = 0; y < h; ++y)
        for (int x = 0; x < w; ++x) {
            const float u = float((x * (3 + version) + y * 5 + frame * 7) % 256) / 255.0f;
            im.pixels[size_t(y) * w + x] = glm::vec4(u, 1.0f - u, 0.5f * u, 1.0f);
        }
    return im;
}

// A volume saved by its extension (saveVolume), compressed or raw.
Kind volumeKind(const char* extension, bool compress) {
    return {extension, [compress](int v, const fs::path& f) {
                VolumeSaveOptions o;
                o.compress = compress;
                saveVolume(volumeOf(v), f, o);
            }};
}

const std::map<std::string, Kind>& kinds() {
    static const std::map<std::string, Kind> k = {
        {"path",
         {".json",
          [](int v, const fs::path& f) {
              RecordedPath p;
              for (int i = 0; i < 400 + v; ++i) {
                  PathPose pose;
                  pose.t = 0.04 * i;
                  pose.position = {10.0 + 0.3 * i, 20.0 + v, 30.0};
                  pose.orientation = glm::angleAxis(0.001 * i, glm::dvec3(0, 0, 1));
                  appendPose(p, pose);
              }
              writeRecordedPath(p, f);
          }}},
        {"findings",
         {".json",
          [](int v, const fs::path& f) {
              Findings fs;
              fs.volume = v ? "b.nrrd" : "a.nrrd";
              for (int i = 1; i <= 60; ++i) {
                  Finding x;
                  x.number = i;
                  x.positionMm = {double(i), 2.0 * i, 3.0 + v};
                  x.note = std::string(40, char('a' + (i + v) % 26));
                  fs.findings.push_back(x);
              }
              writeFindings(fs, f);
          }}},
        {"centerline",
         {".json",
          [](int v, const fs::path& f) {
              std::vector<glm::dvec3> line;
              for (int i = 0; i < 3000; ++i) line.push_back({0.5 * i, std::sin(0.01 * i) + v, 1.0});
              writeCenterlineJson(line, f);
          }}},
        {"screenshot",
         {".png", [](int v, const fs::path& f) { writeImage(imageOf(v, 320, 240), f); }}},
        {"ini",
         {".ini",
          [](int v, const fs::path& f) {
              std::string text;
              for (int i = 0; i < 2000; ++i) {
                  text += "[Window][w" + std::to_string(i) + "]\nPos=" + std::to_string(i + v) +
                          ",10\n\n";
              }
              writeFileAtomic(f, text);
          }}},
        {"movie",
         {".mp4",
          [](int v, const fs::path& f) {
              MovieSettings s;
              s.width = 64;
              s.height = 48;
              MovieWriter w(f.string(), s);
              for (int frame = 0; frame < 6; ++frame) w.add(imageOf(v, 64, 48, frame));
              w.finish();
          }}},
        {"nrrd", volumeKind(".nrrd", true)},
        {"metaimage", volumeKind(".mha", true)},
        {"nifti", {".nii.gz", [](int v, const fs::path& f) { saveNifti(volumeOf(v), f); }}},
        {"nhdr", volumeKind(".nhdr", true)},
        {"mhd", volumeKind(".mhd", false)},
    };
    return k;
}

}  // namespace

int main(int argc, char** argv) {
    const auto mode = [&](const char* m) { return std::strcmp(argv[3], m) == 0; };
    const bool fromB = argc == 5 && std::strcmp(argv[4], "b") == 0;
    if ((argc != 4 && !fromB) || !kinds().count(argv[1]) ||
        !(mode("prepare") || mode("loop") || mode("once")) || (fromB && !mode("loop"))) {
        std::fprintf(stderr, "usage: %s KIND REF_DIR prepare | KIND TARGET loop [b] | once\n",
                     argv[0]);
        return 2;
    }
    const Kind& kind = kinds().at(argv[1]);
    slowRenames = std::strcmp(argv[1], "nhdr") == 0 || std::strcmp(argv[1], "mhd") == 0;
    try {
        if (mode("prepare")) {
            const fs::path dir = argv[2];
            kind.save(0, dir / (std::string("a") + kind.extension));
            const auto t0 = std::chrono::steady_clock::now();
            kind.save(1, dir / (std::string("b") + kind.extension));
            const auto us = std::chrono::duration_cast<std::chrono::microseconds>(
                std::chrono::steady_clock::now() - t0);
            std::printf("%s %lld\n", kind.extension, static_cast<long long>(us.count()));
            return 0;
        }
        if (mode("once")) {
            kind.save(0, argv[2]);
            return 0;
        }
        std::printf("saving\n");
        std::fflush(stdout);
        for (int version = fromB ? 0 : 1;; version ^= 1) kind.save(version, argv[2]);
    } catch (const std::exception& e) {
        std::fprintf(stderr, "leapscope_save_loop: %s\n", e.what());
        return 1;
    }
}
