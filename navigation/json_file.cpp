#include "navigation/json_file.h"

#include <cerrno>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <fstream>
#include <sstream>

namespace leapscope::navigation_detail {

void fail(const fs::path& file, std::string_view where, std::string_view problem) {
    std::string message;
    if (!where.empty()) message.append(where).append(": ");
    message.append(problem);
    throw FileError(file, message);
}

Json readJsonFile(const fs::path& file) {
    std::error_code ec;
    const uintmax_t size = fs::file_size(file, ec);
    if (ec) fail(file, "", "cannot read: " + ec.message());
    if (size > kMaxJsonBytes) {
        fail(file, "",
             "file of " + std::to_string(size) + " bytes is larger than the " +
                 std::to_string(kMaxJsonBytes) + " accepted");
    }
    std::ifstream in(file, std::ios::binary);
    if (!in) fail(file, "", std::string("cannot open: ") + std::strerror(errno));
    std::ostringstream text;
    text << in.rdbuf();
    if (in.bad()) fail(file, "", "read error");
    try {
        return Json::parse(text.str());
    } catch (const Json::exception& e) {
        // parse_error names the line and column; out_of_range is a number beyond double.
        fail(file, "", std::string("not valid JSON: ") + e.what());
    }
}

const Json& member(const fs::path& file, const Json& object, std::string_view where,
                   const char* key) {
    const auto it = object.find(key);
    if (it == object.end()) fail(file, where, std::string("missing key \"") + key + "\"");
    return *it;
}

void checkObject(const fs::path& file, const Json& value, std::string_view where,
                 std::initializer_list<const char*> allowed) {
    if (!value.is_object()) fail(file, where, "must be an object");
    for (const auto& item : value.items()) {
        bool known = false;
        for (const char* key : allowed) known = known || item.key() == key;
        if (!known) {
            std::string valid;
            for (const char* key : allowed) valid += std::string(valid.empty() ? "" : ", ") + key;
            fail(file, where, "unknown key \"" + item.key() + "\" (valid: " + valid + ")");
        }
    }
}

const Json& array(const fs::path& file, const Json& value, std::string_view where) {
    if (!value.is_array()) fail(file, where, "must be an array");
    return value;
}

double finiteNumber(const fs::path& file, const Json& value, std::string_view where) {
    if (!value.is_number()) fail(file, where, "must be a number");
    const double v = value.get<double>();
    if (!std::isfinite(v)) fail(file, where, "must be finite");
    return v;
}

void numbers(const fs::path& file, const Json& value, std::string_view where, double* out,
             size_t n) {
    if (!value.is_array() || value.size() != n) {
        fail(file, where, "must be an array of " + std::to_string(n) + " numbers");
    }
    for (size_t i = 0; i < n; ++i) out[i] = finiteNumber(file, value[i], indexed(where, i));
}

glm::dvec3 vec3(const fs::path& file, const Json& value, std::string_view where) {
    double v[3];
    numbers(file, value, where, v, 3);
    return {v[0], v[1], v[2]};
}

std::string indexed(std::string_view where, size_t i) {
    return std::string(where) + "[" + std::to_string(i) + "]";
}

std::string dotted(std::string_view where, std::string_view key) {
    return std::string(where) + "." + std::string(key);
}

}  // namespace leapscope::navigation_detail
