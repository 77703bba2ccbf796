// Hostile environments for the colon cache: cached files changed, truncated or swapped behind
// leapscope's back, and LEAPSCOPE_CACHE_DIR naming a file, a symbolic-link loop, a path through a
// file, a read-only folder or one without search permission. The cache must notice a changed
// pair and regenerate it, and a cache it cannot use must still give the right colon, saying why.
// Colons here are 64 x 64 x 56 at 2 mm (126 x 126 x 110 mm, a full colon in a small box).
#include "datasets/colon_cache.h"
#include "datasets/synthetic.h"
#include "datasets/volume_io.h"
#include "renderer/util/file_error.h"
#include "tests/test_util.h"

#include <gtest/gtest.h>
#include <nlohmann/json.hpp>

#include <sys/stat.h>
#include <unistd.h>

#include <cerrno>
#include <cstdlib>
#include <cstring>
#include <fstream>
#include <optional>
#include <string>
#include <vector>

namespace leapscope {
namespace {

namespace fs = std::filesystem;

ColonParams tinyColon(uint64_t seed = 11) { return {seed, {64, 64, 56}, glm::dvec3(2.0)}; }

// Sets an environment variable for one scope (nullptr unsets it), restoring it afterwards.
class ScopedEnv {
  public:
    ScopedEnv(const char* name, const char* value) : name_(name) {
        if (const char* old = std::getenv(name)) old_ = old;
        if (value)
            setenv(name, value, 1);
        else
            unsetenv(name);
    }
    ~ScopedEnv() {
        if (old_)
            setenv(name_, old_->c_str(), 1);
        else
            unsetenv(name_);
    }
    ScopedEnv(const ScopedEnv&) = delete;
    ScopedEnv& operator=(const ScopedEnv&) = delete;

  private:
    const char* name_;
    std::optional<std::string> old_;
};

// The test's own folder (test::testDir()), removed again at the end of the test, its
// permissions restored first so that a folder made unreadable can be removed.
class ScopedDir {
  public:
    ScopedDir() : dir_(test::testDir()) {}
    ~ScopedDir() {
        std::error_code ec;
        fs::permissions(dir_, fs::perms::owner_all, fs::perm_options::add, ec);
        for (auto it = fs::recursive_directory_iterator(dir_, ec);
             !ec && it != fs::recursive_directory_iterator(); it.increment(ec)) {
            if (it->is_directory(ec) && !it->is_symlink(ec)) {
                fs::permissions(it->path(), fs::perms::owner_all, fs::perm_options::add, ec);
            }
        }
        fs::remove_all(dir_, ec);
    }
    ScopedDir(const ScopedDir&) = delete;
    ScopedDir& operator=(const ScopedDir&) = delete;
    const fs::path& path() const { return dir_; }

  private:
    fs::path dir_;
};

bool sameBytes(const Volume& a, const Volume& b) {
    return a.byteCount() == b.byteCount() &&
           std::memcmp(a.rawData(), b.rawData(), a.byteCount()) == 0;
}

bool sameTruth(const ColonTruth& a, const ColonTruth& b) {
    if (a.centerlineMm != b.centerlineMm || a.polyps.size() != b.polyps.size()) return false;
    for (size_t i = 0; i < a.polyps.size(); ++i) {
        if (a.polyps[i].centerMm != b.polyps[i].centerMm ||
            a.polyps[i].radiusMm != b.polyps[i].radiusMm) {
            return false;
        }
    }
    return !a.cacheCheck && !b.cacheCheck;
}

// Saves `volume` over the cached NRRD as the cache itself would (gzip), a valid NRRD that the
// truth file beside it does not describe.
void overwriteNrrd(const Volume& volume, const fs::path& nrrd) {
    VolumeSaveOptions options;
    options.compress = true;
    saveNrrd(volume, nrrd, options);
}

// The colon is served from the cache (a single 1.0 of progress) or regenerated (more).
struct Loaded {
    SyntheticColon colon;
    bool regenerated = false;
    std::string problem;
};
Loaded load(const ColonParams& params) {
    std::vector<double> progress;
    Loaded l;
    l.colon = loadCachedColon(
        params, [&](double f) { progress.push_back(f); }, &l.problem);
    l.regenerated = progress.size() > 1;
    return l;
}

// ---- Integrity of a cached pair --------------------------------------------------------------

TEST(HostileCache, TruthFileRecordsTheVolumesChecksum) {
    const ScopedDir dir;
    ScopedEnv env("LEAPSCOPE_CACHE_DIR", dir.path().c_str());
    const ColonParams params = tinyColon();
    const SyntheticColon fresh = generateColon(params);
    const fs::path nrrd = cachedColon(params);
    const ColonTruth written = readColonTruthJson(colonTruthPath(nrrd));
    ASSERT_TRUE(written.cacheCheck);
    const ColonTruth::CacheCheck expected = colonCacheCheck(fresh);
    EXPECT_EQ(written.cacheCheck->dims, params.dims);
    EXPECT_EQ(written.cacheCheck->spacing, params.spacing);
    EXPECT_EQ(written.cacheCheck->volumeCrc32, expected.volumeCrc32);
    EXPECT_EQ(written.cacheCheck->truthCrc32, expected.truthCrc32);
    EXPECT_EQ(expected.volumeCrc32, volumeCrc32(fresh.volume));

    // One voxel changes the volume's checksum; the truth's does not depend on the volume.
    SyntheticColon changed{fresh.volume, fresh.truth};
    changed.volume.data<int16_t>()[12345] ^= 1;
    EXPECT_NE(colonCacheCheck(changed).volumeCrc32, expected.volumeCrc32);
    EXPECT_EQ(colonCacheCheck(changed).truthCrc32, expected.truthCrc32);
    changed.truth.polyps[0].radiusMm += 0.5;
    EXPECT_NE(colonCacheCheck(changed).truthCrc32, expected.truthCrc32);

    // A verified hit: the generator's colon, without the check (as generateColon gives it).
    const Loaded hit = load(params);
    EXPECT_FALSE(hit.regenerated);
    EXPECT_TRUE(sameBytes(hit.colon.volume, fresh.volume));
    EXPECT_TRUE(sameTruth(hit.colon.truth, fresh.truth));
    EXPECT_EQ(hit.problem, "");
    const std::optional<ColonTruth> truthOnly = cachedColonTruth(params);
    ASSERT_TRUE(truthOnly);
    EXPECT_TRUE(sameTruth(*truthOnly, fresh.truth));
}

// Voxels changed in a NRRD that is still valid (same dims, spacing and encoding): only the
// checksum can tell, and the colon must be the generator's, not the tampered one.
TEST(HostileCache, NoticesVoxelsChangedInAValidNrrd) {
    const ScopedDir dir;
    ScopedEnv env("LEAPSCOPE_CACHE_DIR", dir.path().c_str());
    const ColonParams params = tinyColon();
    const SyntheticColon fresh = generateColon(params);
    const fs::path nrrd = cachedColon(params);
    const std::string truthBefore = test::readFile(colonTruthPath(nrrd));

    Volume tampered = loadNrrd(nrrd);
    int16_t* v = tampered.data<int16_t>();
    for (int64_t i = 0; i < tampered.voxelCount(); i += 997) v[i] = int16_t(v[i] + 300);
    overwriteNrrd(tampered, nrrd);
    ASSERT_TRUE(sameBytes(loadNrrd(nrrd), tampered));  // a valid NRRD of the right size
    ASSERT_FALSE(sameBytes(tampered, fresh.volume));
    EXPECT_EQ(test::readFile(colonTruthPath(nrrd)), truthBefore);

    const Loaded l = load(params);
    EXPECT_TRUE(l.regenerated);
    EXPECT_TRUE(sameBytes(l.colon.volume, fresh.volume));
    EXPECT_TRUE(sameTruth(l.colon.truth, fresh.truth));
    EXPECT_EQ(l.problem, "");
    EXPECT_TRUE(sameBytes(loadNrrd(nrrd), fresh.volume));  // the cache is repaired
    EXPECT_FALSE(load(params).regenerated);

    // cachedColon, which only gives the path, verifies as well.
    overwriteNrrd(tampered, nrrd);
    std::vector<double> progress;
    EXPECT_EQ(cachedColon(params, [&](double f) { progress.push_back(f); }), nrrd);
    EXPECT_GT(progress.size(), 1u);
    EXPECT_TRUE(sameBytes(loadNrrd(nrrd), fresh.volume));
}

// Another colon's valid NRRD of the same size put in place of this one's.
TEST(HostileCache, NoticesANrrdSwappedForAnotherColons) {
    const ScopedDir dir;
    ScopedEnv env("LEAPSCOPE_CACHE_DIR", dir.path().c_str());
    const ColonParams params = tinyColon(11), other = tinyColon(12);
    const fs::path nrrd = cachedColon(params);
    fs::copy_file(cachedColon(other), nrrd, fs::copy_options::overwrite_existing);
    const SyntheticColon fresh = generateColon(params);
    ASSERT_FALSE(sameBytes(loadNrrd(nrrd), fresh.volume));
    const Loaded l = load(params);
    EXPECT_TRUE(l.regenerated);
    EXPECT_TRUE(sameBytes(l.colon.volume, fresh.volume));
}

TEST(HostileCache, NoticesATruncatedOrEmptyNrrd) {
    const ScopedDir dir;
    ScopedEnv env("LEAPSCOPE_CACHE_DIR", dir.path().c_str());
    const ColonParams params = tinyColon();
    const SyntheticColon fresh = generateColon(params);
    const fs::path nrrd = cachedColon(params);
    const uintmax_t size = fs::file_size(nrrd);
    // Into the gzip data, just short of its end (the gzip trailer), to nothing at all.
    for (const uintmax_t keep : {size / 2, size - 4, uintmax_t(0)}) {
        fs::resize_file(nrrd, keep);
        const Loaded l = load(params);
        EXPECT_TRUE(l.regenerated) << keep;
        EXPECT_TRUE(sameBytes(l.colon.volume, fresh.volume)) << keep;
        EXPECT_EQ(l.problem, "") << keep;
        EXPECT_EQ(fs::file_size(nrrd), size) << keep;  // rewritten whole
    }
}

TEST(HostileCache, NoticesATruncatedOrEditedTruthFile) {
    const ScopedDir dir;
    ScopedEnv env("LEAPSCOPE_CACHE_DIR", dir.path().c_str());
    const ColonParams params = tinyColon();
    const SyntheticColon fresh = generateColon(params);
    const fs::path truth = colonTruthPath(cachedColon(params));
    const std::string good = test::readFile(truth);

    nlohmann::json edited = nlohmann::json::parse(good);
    edited["polyps"][0]["radius_mm"] = edited["polyps"][0]["radius_mm"].get<double>() + 1.0;
    nlohmann::json uncheckedJson = nlohmann::json::parse(good);
    uncheckedJson.erase("cache_check");
    nlohmann::json foreignCheck = nlohmann::json::parse(good);
    foreignCheck["cache_check"]["dims"] = {64, 64, 57};
    nlohmann::json unknownKey = nlohmann::json::parse(good);
    unknownKey["cache_check"]["md5"] = 1;
    const std::vector<std::pair<std::string, std::string>> damages = {
        {"truncated", good.substr(0, good.size() / 2)},
        {"empty", ""},
        {"a polyp edited", edited.dump()},
        {"without the check (an older truth file)", uncheckedJson.dump()},
        {"the check of other dims", foreignCheck.dump()},
        {"the check with a key unknown", unknownKey.dump()},
    };
    for (const auto& [what, text] : damages) {
        test::writeFile(truth, text);
        // The truth alone (findings --check) is refused, not trusted and not a crash.
        EXPECT_FALSE(cachedColonTruth(params)) << what;
        const Loaded l = load(params);
        EXPECT_TRUE(l.regenerated) << what;
        EXPECT_TRUE(sameTruth(l.colon.truth, fresh.truth)) << what;
        EXPECT_TRUE(sameBytes(l.colon.volume, fresh.volume)) << what;
        EXPECT_EQ(test::readFile(truth), good) << what;  // rewritten
        EXPECT_TRUE(cachedColonTruth(params)) << what;
    }
}

// Things that are not regular files under the cache's names: never read (a FIFO would block),
// replaced.
TEST(HostileCache, ReplacesAFifoOrALoopUnderTheCachesNames) {
    const ScopedDir dir;
    ScopedEnv env("LEAPSCOPE_CACHE_DIR", dir.path().c_str());
    const ColonParams params = tinyColon();
    const SyntheticColon fresh = generateColon(params);
    const fs::path nrrd = cachedColon(params), truth = colonTruthPath(nrrd);
    fs::remove(nrrd);
    ASSERT_EQ(::mkfifo(nrrd.c_str(), 0600), 0) << std::strerror(errno);
    fs::remove(truth);
    fs::create_symlink(truth.filename(), truth);  // a loop
    const Loaded l = load(params);
    EXPECT_TRUE(l.regenerated);
    EXPECT_TRUE(sameBytes(l.colon.volume, fresh.volume));
    EXPECT_EQ(l.problem, "");
    EXPECT_TRUE(fs::is_regular_file(fs::symlink_status(nrrd)));
    EXPECT_TRUE(fs::is_regular_file(fs::symlink_status(truth)));
}

// A folder where the NRRD should be: the pair cannot be saved; the colon comes from memory and
// the problem names the file.
TEST(HostileCache, AFolderInPlaceOfTheNrrdIsSaid) {
    const ScopedDir dir;
    ScopedEnv env("LEAPSCOPE_CACHE_DIR", dir.path().c_str());
    const ColonParams params = tinyColon();
    const fs::path nrrd = dir.path() / (colonCacheName(params) + ".nrrd");
    fs::create_directories(nrrd / "inside");
    const Loaded l = load(params);
    EXPECT_TRUE(sameBytes(l.colon.volume, generateColon(params).volume));
    EXPECT_NE(l.problem.find(nrrd.string()), std::string::npos) << l.problem;
    EXPECT_THROW(cachedColon(params), FileError);
    EXPECT_TRUE(fs::is_directory(nrrd / "inside"));
}

// A full disk while saving (RLIMIT_FSIZE binds root too): the colon from memory, the problem
// said, and nothing left that a later run would take for a cached colon.
TEST(HostileCache, AFullDiskWhileSavingIsSaid) {
    const ScopedDir dir;
    ScopedEnv env("LEAPSCOPE_CACHE_DIR", dir.path().c_str());
    const ColonParams params = tinyColon();
    const SyntheticColon fresh = generateColon(params);
    Loaded l;
    {
        const test::FileSizeLimit limit(64 * 1024);  // the volume, at least, does not fit
        l = load(params);
    }
    EXPECT_TRUE(sameBytes(l.colon.volume, fresh.volume));
    EXPECT_NE(l.problem.find(dir.path().string()), std::string::npos) << l.problem;
    const fs::path nrrd = dir.path() / (colonCacheName(params) + ".nrrd");
    EXPECT_FALSE(fs::exists(nrrd));
    for (const std::string& name : test::listing(dir.path())) {
        EXPECT_EQ(name.find(".tmp"), std::string::npos) << name;
    }
    EXPECT_TRUE(load(params).regenerated);  // and the next run caches it
    EXPECT_FALSE(load(params).regenerated);
}

// ---- Cache folders that cannot be used -------------------------------------------------------

// The colon from memory with a problem naming the folder; cachedColon, which promises a file,
// throws FileError naming it; nothing else escapes.
void expectUnusableCacheFolder(const fs::path& dir, const std::string& why) {
    const ColonParams params = tinyColon();
    ScopedEnv env("LEAPSCOPE_CACHE_DIR", dir.c_str());
    Loaded l;
    ASSERT_NO_THROW(l = load(params)) << dir;
    EXPECT_TRUE(sameBytes(l.colon.volume, generateColon(params).volume)) << dir;
    EXPECT_NE(l.problem.find(dir.string()), std::string::npos) << l.problem;
    EXPECT_NE(l.problem.find(why), std::string::npos) << l.problem;
    try {
        cachedColon(params);
        ADD_FAILURE() << "cachedColon did not throw for " << dir;
    } catch (const FileError& e) {
        EXPECT_NE(std::string(e.what()).find(dir.string()), std::string::npos) << e.what();
        EXPECT_NE(std::string(e.what()).find(why), std::string::npos) << e.what();
    } catch (const std::exception& e) {
        ADD_FAILURE() << "not a FileError: " << e.what();
    }
    EXPECT_FALSE(cachedColonTruth(params)) << dir;
}

// These fail for root as well.
TEST(HostileCache, CacheFolderThatIsAFileALoopOrUnderAFile) {
    const ScopedDir dir;
    const fs::path file = dir.path() / "a-file";
    test::writeFile(file, "not a folder");
    const fs::path loop = dir.path() / "loop";
    fs::create_symlink("loop", loop);
    const fs::path dangling = dir.path() / "dangling";
    fs::create_symlink("nowhere", dangling);
    expectUnusableCacheFolder(file, "it is a file, not a folder");
    expectUnusableCacheFolder(file / "cache" / "leapscope",
                              "'" + file.string() + "' is a file, not a folder");
    expectUnusableCacheFolder(loop, "Too many levels of symbolic links");
    expectUnusableCacheFolder(loop / "cache", "Too many levels of symbolic links");
    expectUnusableCacheFolder(dangling, "symbolic link to 'nowhere', which does not exist");
    EXPECT_EQ(test::readFile(file), "not a folder");  // left alone
}

// A folder nobody may create files in: /proc refuses root too.
TEST(HostileCache, CacheFolderThatIsReadOnlyForRootToo) {
    ASSERT_TRUE(fs::is_directory("/proc"));
    expectUnusableCacheFolder("/proc", "cannot write in the cache folder");
}

TEST(HostileCache, CacheFolderThatIsReadOnly) {
    if (::geteuid() == 0) GTEST_SKIP() << "permission bits do not stop root";
    const ScopedDir dir;
    const fs::path ro = dir.path() / "read-only";
    fs::create_directory(ro);
    fs::permissions(ro, fs::perms::owner_read | fs::perms::owner_exec);
    expectUnusableCacheFolder(ro, "cannot write in the cache folder: Permission denied");
    // Nor can a folder be made in it.
    expectUnusableCacheFolder(ro / "cache", "Permission denied");
}

TEST(HostileCache, CacheFolderWithoutSearchPermission) {
    if (::geteuid() == 0) GTEST_SKIP() << "permission bits do not stop root";
    const ScopedDir dir;
    const fs::path noSearch = dir.path() / "no-search";
    fs::create_directory(noSearch);
    fs::permissions(noSearch, fs::perms::owner_read | fs::perms::owner_write);
    expectUnusableCacheFolder(noSearch, "Permission denied");
    expectUnusableCacheFolder(noSearch / "cache", "Permission denied");
}

// A read-only folder holding a valid pair (a cache shared read-only) is used, not regenerated;
// one holding a damaged pair gives the colon from memory.
TEST(HostileCache, ReadOnlyFolderWithACachedColon) {
    if (::geteuid() == 0) GTEST_SKIP() << "permission bits do not stop root";
    const ScopedDir dir;
    ScopedEnv env("LEAPSCOPE_CACHE_DIR", dir.path().c_str());
    const ColonParams params = tinyColon();
    const SyntheticColon fresh = generateColon(params);
    const fs::path nrrd = cachedColon(params);
    fs::permissions(dir.path(), fs::perms::owner_read | fs::perms::owner_exec);
    const Loaded hit = load(params);
    EXPECT_FALSE(hit.regenerated);
    EXPECT_EQ(hit.problem, "");
    EXPECT_TRUE(sameBytes(hit.colon.volume, fresh.volume));
    EXPECT_EQ(cachedColon(params), nrrd);

    fs::permissions(dir.path(), fs::perms::owner_all);
    fs::resize_file(nrrd, fs::file_size(nrrd) / 2);
    fs::permissions(dir.path(), fs::perms::owner_read | fs::perms::owner_exec);
    const Loaded miss = load(params);
    EXPECT_TRUE(miss.regenerated);
    EXPECT_TRUE(sameBytes(miss.colon.volume, fresh.volume));
    EXPECT_NE(miss.problem.find("cannot write in the cache folder"), std::string::npos)
        << miss.problem;
    EXPECT_THROW(cachedColon(params), FileError);
}

}  // namespace
}  // namespace leapscope
