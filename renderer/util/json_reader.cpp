#include "renderer/util/json_reader.h"

#include "renderer/util/file_error.h"

#include <nlohmann/json.hpp>

#include <algorithm>
#include <cerrno>
#include <cstring>
#include <fstream>
#include <sstream>
#include <vector>

namespace leapscope {

namespace fs = std::filesystem;
using nlohmann::json;

namespace {

std::string child(const std::string& where, std::string_view key) {
    return where.empty() ? std::string(key) : where + "." + std::string(key);
}

std::string indexed(const std::string& where, size_t i) {
    return where + "[" + std::to_string(i) + "]";
}

template <typename N>
std::string rangeText(N lo, N hi) {
    std::ostringstream m;
    m << "[" << lo << ", " << hi << "]";
    return m.str();
}

}  // namespace

void JsonValue::failAt(const std::string& where, std::string_view problem) const {
    throw FileError(*file_,
                    where.empty() ? std::string(problem) : where + ": " + std::string(problem));
}

void JsonValue::fail(std::string_view problem) const { failAt(where_, problem); }

bool JsonValue::isArray() const { return j_->is_array(); }
bool JsonValue::isNumber() const { return j_->is_number(); }
bool JsonValue::isString() const { return j_->is_string(); }

void JsonValue::expectKeys(std::initializer_list<const char*> allowed) const {
    if (!j_->is_object()) fail("must be an object");
    for (auto it = j_->begin(); it != j_->end(); ++it) {
        const bool known = std::any_of(allowed.begin(), allowed.end(),
                                       [&](const char* a) { return it.key() == a; });
        if (!known) {
            std::string list;
            for (const char* a : allowed) list += std::string(list.empty() ? "" : ", ") + a;
            fail("unknown key \"" + it.key() + "\" (expected one of: " + list + ")");
        }
    }
}

bool JsonValue::has(const char* key) const {
    if (!j_->is_object()) fail("must be an object");
    return j_->contains(key);
}

JsonValue JsonValue::operator[](const char* key) const {
    if (!has(key)) fail(std::string("missing key \"") + key + "\"");
    return JsonValue(j_->at(key), *file_, child(where_, key));
}

size_t JsonValue::size() const {
    if (!j_->is_array()) fail("must be an array");
    return j_->size();
}

JsonValue JsonValue::operator[](size_t i) const {
    if (i >= size()) fail("has no element " + std::to_string(i));
    return JsonValue((*j_)[i], *file_, indexed(where_, i));
}

double JsonValue::number(double lo, double hi) const {
    if (!j_->is_number()) fail("must be a number");
    const double x = j_->get<double>();
    if (!(x >= lo && x <= hi)) {
        std::ostringstream m;
        m << "must be in " << rangeText(lo, hi) << ", got " << x;
        fail(m.str());
    }
    return x;
}

int64_t JsonValue::integer(int64_t lo, int64_t hi) const {
    if (!j_->is_number_integer()) fail("must be an integer");
    if (j_->is_number_unsigned() && j_->get<uint64_t>() > uint64_t(INT64_MAX)) {
        fail("must be in " + rangeText(lo, hi) + ", got " + std::to_string(j_->get<uint64_t>()));
    }
    const int64_t x = j_->get<int64_t>();
    if (x < lo || x > hi) fail("must be in " + rangeText(lo, hi) + ", got " + std::to_string(x));
    return x;
}

bool JsonValue::boolean() const {
    if (!j_->is_boolean()) fail("must be true or false");
    return j_->get<bool>();
}

std::string JsonValue::string() const {
    if (!j_->is_string()) fail("must be a string");
    return j_->get<std::string>();
}

void JsonValue::numbers(double* out, size_t n, double lo, double hi) const {
    if (!j_->is_array() || j_->size() != n) {
        fail("must be an array of " + std::to_string(n) + " numbers");
    }
    for (size_t i = 0; i < n; ++i) out[i] = (*this)[i].number(lo, hi);
}

glm::dvec3 JsonValue::vec3(double lo, double hi) const {
    double v[3];
    numbers(v, 3, lo, hi);
    return {v[0], v[1], v[2]};
}

JsonFile::JsonFile(fs::path file, uintmax_t maxBytes) : file_(std::move(file)) {
    std::error_code ec;
    const fs::file_status status = fs::status(file_, ec);
    if (ec || !fs::exists(status)) throw FileError(file_, "cannot read: the file does not exist");
    // A regular file only: a named pipe would block until something writes to it.
    if (!fs::is_regular_file(status)) throw FileError(file_, "cannot read: not a regular file");
    const uintmax_t size = fs::file_size(file_, ec);
    if (ec) throw FileError(file_, "cannot read: " + ec.message());
    if (size > maxBytes) {
        throw FileError(file_, "file of " + std::to_string(size) + " bytes is larger than the " +
                                   std::to_string(maxBytes) + " accepted");
    }
    std::ifstream in(file_, std::ios::binary);
    if (!in) throw FileError(file_, std::string("cannot open: ") + std::strerror(errno));
    std::ostringstream text;
    text << in.rdbuf();
    if (in.bad()) throw FileError(file_, "read error");

    // JSON lets a key repeat (the last one wins); in a file of ours that is a mistake to report,
    // with where it happened. The parser's events are followed with the key path of each open
    // object or array.
    struct Open {
        bool array = false;
        size_t elements = 0;            // arrays: elements seen so far
        std::string where, lastKey;     // its key path; objects: the key being read
        std::vector<std::string> keys;  // objects: the keys seen so far
    };
    std::vector<Open> open;
    const auto childPath = [&]() -> std::string {
        if (open.empty()) return "";
        Open& parent = open.back();
        return parent.array ? indexed(parent.where, parent.elements++)
                            : child(parent.where, parent.lastKey);
    };
    const json::parser_callback_t noRepeats = [&](int, json::parse_event_t event, json& parsed) {
        switch (event) {
            case json::parse_event_t::object_start:
            case json::parse_event_t::array_start: {
                Open o;
                o.where = childPath();
                o.array = event == json::parse_event_t::array_start;
                open.push_back(std::move(o));
                break;
            }
            case json::parse_event_t::object_end:
            case json::parse_event_t::array_end:
                open.pop_back();
                break;
            case json::parse_event_t::value:
                if (!open.empty() && open.back().array) ++open.back().elements;
                break;
            case json::parse_event_t::key: {
                Open& o = open.back();
                const std::string& key = parsed.get_ref<const std::string&>();
                if (std::find(o.keys.begin(), o.keys.end(), key) != o.keys.end()) {
                    throw FileError(file_, (o.where.empty() ? "" : o.where + ": ") + "key \"" +
                                               key + "\" appears twice in one object");
                }
                o.keys.push_back(key);
                o.lastKey = key;
                break;
            }
        }
        return true;
    };
    try {
        doc_ = std::make_unique<json>(json::parse(text.str(), noRepeats));
    } catch (const json::exception& e) {
        // parse_error names the line and column; out_of_range is a number beyond double.
        throw FileError(file_, std::string("not valid JSON: ") + e.what());
    }
}

JsonFile::~JsonFile() = default;

void expectFormat(const JsonValue& root, std::string_view format, int64_t version) {
    const JsonValue f = root["format"];
    if (!f.isString() || f.string() != format) f.fail("must be \"" + std::string(format) + "\"");
    const JsonValue v = root["version"];
    const int64_t given = v.integer(INT64_MIN, INT64_MAX);
    if (given != version) {
        v.fail("version " + std::to_string(given) + " is not supported (this build reads version " +
               std::to_string(version) + ")");
    }
}

std::string jsonNumber(double v) { return json(v).dump(); }

JsonValue JsonFile::root() const { return JsonValue(*doc_, file_, ""); }

}  // namespace leapscope
