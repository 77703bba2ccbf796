// Small helpers shared by the renderer tests: a seeded PRNG and tiny random scenes.
#pragma once

#include "renderer/camera.h"
#include "renderer/raycaster.h"
#include "renderer/transfer_function.h"
#include "renderer/volume.h"

#include <gtest/gtest.h>
#include <tbb/task_arena.h>

#include <sys/resource.h>

#include <algorithm>
#include <cctype>
#include <cmath>
#include <csignal>
#include <cstdint>
#include <cstdio>
#include <filesystem>
#include <set>
#include <sstream>
#include <string>

namespace leapscope::test {

// splitmix64: tiny, fast, and the same on every platform (std distributions are not).
class Rng {
  public:
    explicit Rng(uint64_t seed) : s_(seed) {}
    uint64_t next() {
        uint64_t z = (s_ += 0x9E3779B97F4A7C15ull);
        z = (z ^ (z >> 30)) * 0xBF58476D1CE4E5B9ull;
        z = (z ^ (z >> 27)) * 0x94D049BB133111EBull;
        return z ^ (z >> 31);
    }
    double uniform() { return (next() >> 11) * (1.0 / 9007199254740992.0); }  // [0, 1)
    double uniform(double lo, double hi) { return lo + (hi - lo) * uniform(); }
    int integer(int lo, int hi) { return lo + static_cast<int>(next() % uint64_t(hi - lo + 1)); }
    bool chance(double p) { return uniform() < p; }

  private:
    uint64_t s_;
};

// The thread counts results must not depend on: one, this machine's two cores, and more
// threads than cores (TBB runs them all; a 16-core workstation's tiles interleave as these do).
constexpr int kThreadCounts[] = {1, 2, 7};

// Runs `work` in a TBB arena of exactly `threads` threads and returns what it returns.
template <class Work>
auto withThreads(int threads, Work&& work) {
    tbb::task_arena arena(threads);
    return arena.execute(std::forward<Work>(work));
}

// A new, empty folder for the running test: <gtest TempDir>/leapscope_tests/<suite>_<test>.
inline std::filesystem::path testDir() {
    const auto* info = ::testing::UnitTest::GetInstance()->current_test_info();
    std::string name = std::string(info->test_suite_name()) + "_" + info->name();
    for (char& c : name) c = std::isalnum(static_cast<unsigned char>(c)) ? c : '_';
    const std::filesystem::path dir =
        std::filesystem::path(::testing::TempDir()) / "leapscope_tests" / name;
    std::filesystem::remove_all(dir);
    std::filesystem::create_directories(dir);
    return dir;
}

// Writes bytes to a file, as a test fixture (asserts on failure).
inline void writeFile(const std::filesystem::path& path, const std::string& bytes) {
    std::FILE* f = std::fopen(path.c_str(), "wb");
    ASSERT_NE(f, nullptr) << path;
    ASSERT_EQ(std::fwrite(bytes.data(), 1, bytes.size(), f), bytes.size());
    std::fclose(f);
}

// Limits the size of any file this process writes to `bytes` while it lives (RLIMIT_FSIZE, which
// binds root too), so that tests can make a write fail the way a full disk does: write() returns
// EFBIG instead of raising SIGXFSZ, which is ignored meanwhile.
class FileSizeLimit {
  public:
    explicit FileSizeLimit(rlim_t bytes) {
        oldHandler_ = std::signal(SIGXFSZ, SIG_IGN);
        getrlimit(RLIMIT_FSIZE, &old_);
        const rlimit limit{std::min(bytes, old_.rlim_max), old_.rlim_max};
        setrlimit(RLIMIT_FSIZE, &limit);
    }
    ~FileSizeLimit() {
        setrlimit(RLIMIT_FSIZE, &old_);
        std::signal(SIGXFSZ, oldHandler_);
    }
    FileSizeLimit(const FileSizeLimit&) = delete;
    FileSizeLimit& operator=(const FileSizeLimit&) = delete;

  private:
    rlimit old_{};
    void (*oldHandler_)(int) = nullptr;
};

// The names in a folder, hidden temporaries included.
inline std::set<std::string> listing(const std::filesystem::path& dir) {
    std::set<std::string> names;
    for (const auto& e : std::filesystem::directory_iterator(dir)) {
        names.insert(e.path().filename().string());
    }
    return names;
}

// The whole content of a file ("" when it cannot be read).
inline std::string readFile(const std::filesystem::path& path) {
    std::FILE* f = std::fopen(path.c_str(), "rb");
    if (!f) return "";
    std::string s;
    char buf[4096];
    for (size_t n; (n = std::fread(buf, 1, sizeof buf, f)) > 0;) s.append(buf, n);
    std::fclose(f);
    return s;
}

inline std::string describe(const Camera& c, int w, int h, const RenderSettings& s) {
    std::ostringstream o;
    o << projectionName(c.projection) << " eye (" << c.eye.x << ", " << c.eye.y << ", " << c.eye.z
      << ") look_at (" << c.lookAt.x << ", " << c.lookAt.y << ", " << c.lookAt.z << ") up ("
      << c.up.x << ", " << c.up.y << ", " << c.up.z << ") fov " << c.fovYDeg << " ortho "
      << c.orthoHeightMm << " image " << w << "x" << h << " step " << s.stepMm
      << (s.shading ? std::string(" shaded (") + gradientFilterName(s.gradient) + ")"
                    : std::string(" unshaded"));
    return o.str();
}

}  // namespace leapscope::test
