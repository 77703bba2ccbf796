// The one strict JSON reader, for every JSON file leapscope reads (scene files and the
// generators' parameters in them, recorded paths, centrelines, the colon's ground truth).
//
//   const JsonFile f(path);                 // regular file, size limit, syntax, no repeated key
//   const JsonValue root = f.root();
//   root.expectKeys({"format", "poses"});   // an object with no other keys
//   const JsonValue poses = root["poses"];  // "FILE: missing key "poses"" when absent
//   for (size_t i = 0; i < poses.size(); ++i) {
//       double t = poses[i]["t"].number(-1e9, 1e9);  // "FILE: poses[2].t: must be in ..."
//   }
//
// Every problem throws FileError naming the file and the key path ("poses[2].t"), so all files
// refuse the same mistakes the same way: invalid JSON, numbers beyond a double (1e400), a key
// given twice in one object (JSON's last-wins would hide the first), unknown keys, wrong types,
// values out of range.
#pragma once

#include <glm/vec3.hpp>
#include <nlohmann/json_fwd.hpp>

#include <cstddef>
#include <cstdint>
#include <filesystem>
#include <initializer_list>
#include <limits>
#include <memory>
#include <string>
#include <string_view>

namespace leapscope {

// One value of a JsonFile, with the key path that leads to it. Cheap to copy; valid while its
// JsonFile lives.
class JsonValue {
  public:
    // "poses[2].t"; empty for the root.
    const std::string& where() const { return where_; }
    // Throws FileError "FILE: WHERE: problem" ("FILE: problem" at the root).
    [[noreturn]] void fail(std::string_view problem) const;

    bool isArray() const;
    bool isNumber() const;
    bool isString() const;

    // Objects. expectKeys() fails unless this is an object whose keys are all in `allowed`.
    void expectKeys(std::initializer_list<const char*> allowed) const;
    bool has(const char* key) const;              // fails unless this is an object
    JsonValue operator[](const char* key) const;  // fails when the key is missing

    // Arrays: size() fails unless this is an array.
    size_t size() const;
    JsonValue operator[](size_t i) const;

    // Scalars, checked: a finite number in [lo, hi], a whole number in [lo, hi], ...
    double number(double lo = std::numeric_limits<double>::lowest(),
                  double hi = std::numeric_limits<double>::max()) const;
    int64_t integer(int64_t lo, int64_t hi) const;
    bool boolean() const;
    std::string string() const;
    // An array of exactly n numbers, each in [lo, hi].
    void numbers(double* out, size_t n, double lo = std::numeric_limits<double>::lowest(),
                 double hi = std::numeric_limits<double>::max()) const;
    glm::dvec3 vec3(double lo = std::numeric_limits<double>::lowest(),
                    double hi = std::numeric_limits<double>::max()) const;

  private:
    friend class JsonFile;
    JsonValue(const nlohmann::json& j, const std::filesystem::path& file, std::string where)
        : j_(&j), file_(&file), where_(std::move(where)) {}
    [[noreturn]] void failAt(const std::string& where, std::string_view problem) const;

    const nlohmann::json* j_;
    const std::filesystem::path* file_;
    std::string where_;
};

// A versioned file's "format" and "version" keys: fails (at the key) unless the format is
// `format` and the version is `version`, the one this build reads.
void expectFormat(const JsonValue& root, std::string_view format, int64_t version);

// How the JSON files leapscope writes spell a number: the shortest text that reads back as the
// same double ("0.35", "1.0", "1e-07").
std::string jsonNumber(double v);

class JsonFile {
  public:
    // No file leapscope reads comes close; a larger one is refused before it is read.
    static constexpr uintmax_t kDefaultMaxBytes = uintmax_t(256) << 20;

    // Reads and parses the whole file. Fails (FileError) for a file that is missing, not a
    // regular file (a pipe would block), larger than maxBytes, or not valid JSON, and for a key
    // that appears twice in one object.
    explicit JsonFile(std::filesystem::path file, uintmax_t maxBytes = kDefaultMaxBytes);
    ~JsonFile();
    JsonFile(const JsonFile&) = delete;
    JsonFile& operator=(const JsonFile&) = delete;

    const std::filesystem::path& path() const { return file_; }
    JsonValue root() const;

  private:
    std::filesystem::path file_;
    std::unique_ptr<nlohmann::json> doc_;
};

}  // namespace leapscope
