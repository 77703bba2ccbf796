// Internal helpers of navigation's JSON files: strict reading with messages that name the file
// and the key, and atomic writing. Not part of the public API (nlohmann_json is a private
// dependency of leapscope_navigation).
#pragma once

#include <filesystem>
#include <glm/vec3.hpp>
#include <initializer_list>
#include <nlohmann/json.hpp>
#include <string>
#include <string_view>

#include "renderer/util/file_error.h"

namespace leapscope::navigation_detail {

namespace fs = std::filesystem;
using Json = nlohmann::json;

// Files larger than this are refused before they are read: no path or centreline comes close.
constexpr uintmax_t kMaxJsonBytes = uintmax_t(256) << 20;

// Throws FileError "FILE: WHERE: PROBLEM" ("FILE: PROBLEM" when `where` is empty).
[[noreturn]] void fail(const fs::path& file, std::string_view where, std::string_view problem);

// Parses the whole file; unreadable files, oversized files and syntax errors fail.
Json readJsonFile(const fs::path& file);

// Typed access that fails with the key's path in the message.
const Json& member(const fs::path& file, const Json& object, std::string_view where,
                   const char* key);
// Fails unless `value` is an object whose keys are all in `allowed`.
void checkObject(const fs::path& file, const Json& value, std::string_view where,
                 std::initializer_list<const char*> allowed);
const Json& array(const fs::path& file, const Json& value, std::string_view where);
double finiteNumber(const fs::path& file, const Json& value, std::string_view where);
// An array of exactly n finite numbers.
void numbers(const fs::path& file, const Json& value, std::string_view where, double* out,
             size_t n);
glm::dvec3 vec3(const fs::path& file, const Json& value, std::string_view where);

// "key[i]" and "parent.key" for messages.
std::string indexed(std::string_view where, size_t i);
std::string dotted(std::string_view where, std::string_view key);

}  // namespace leapscope::navigation_detail
