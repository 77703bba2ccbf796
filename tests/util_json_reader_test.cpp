// The one strict JSON reader: every file refuses the same mistakes the same way, naming the file
// and the key.
#include "renderer/util/file_error.h"
#include "renderer/util/json_reader.h"
#include "tests/test_util.h"

#include <gtest/gtest.h>

#include <sys/stat.h>

namespace leapscope {
namespace {

namespace fs = std::filesystem;

// Reads `text` as a file and runs `use` on its root; returns the error message ("" if none).
template <typename F>
std::string problemWith(const std::string& text, F&& use) {
    const fs::path p = test::testDir() / "f.json";
    test::writeFile(p, text);
    try {
        const JsonFile f(p);
        use(f.root());
    } catch (const FileError& e) {
        EXPECT_EQ(e.file(), p);
        const std::string what = e.what();
        EXPECT_EQ(what.rfind(p.string() + ": ", 0), 0u) << what;  // starts with the file
        return what.substr(p.string().size() + 2);
    }
    return "";
}

void nothing(const JsonValue&) {}

TEST(JsonReader, ReadsValuesWithinTheirBounds) {
    const std::string text = R"({"a": 1.5, "n": 7, "b": true, "s": "x", "v": [1, 2, 3],
                                 "o": {"k": [10, 20]}})";
    EXPECT_EQ(problemWith(text,
                          [](const JsonValue& r) {
                              r.expectKeys({"a", "n", "b", "s", "v", "o"});
                              EXPECT_EQ(r["a"].number(0, 2), 1.5);
                              EXPECT_EQ(r["n"].integer(0, 10), 7);
                              EXPECT_TRUE(r["b"].boolean());
                              EXPECT_EQ(r["s"].string(), "x");
                              EXPECT_EQ(r["v"].vec3(), glm::dvec3(1, 2, 3));
                              EXPECT_EQ(r["o"]["k"].size(), 2u);
                              EXPECT_EQ(r["o"]["k"][1].number(), 20.0);
                              EXPECT_EQ(r["o"]["k"][1].where(), "o.k[1]");
                              EXPECT_FALSE(r.has("z"));
                          }),
              "");
}

TEST(JsonReader, RefusesBadFilesBeforeReadingThem) {
    const fs::path dir = test::testDir();
    EXPECT_THROW(JsonFile{dir / "missing.json"}, FileError);
    EXPECT_THROW(JsonFile{dir}, FileError);  // a folder
    ASSERT_EQ(::mkfifo((dir / "pipe.json").c_str(), 0600), 0);
    try {
        JsonFile f(dir / "pipe.json");  // would block if it were opened
        FAIL() << "a pipe was read";
    } catch (const FileError& e) {
        EXPECT_NE(std::string(e.what()).find("not a regular file"), std::string::npos) << e.what();
    }
    test::writeFile(dir / "big.json", "[" + std::string(100, ' ') + "]");
    EXPECT_THROW((JsonFile{dir / "big.json", 50}), FileError);
    EXPECT_NO_THROW((JsonFile{dir / "big.json", 200}));
}

TEST(JsonReader, EveryMistakeNamesItsKey) {
    struct Case {
        std::string text, expected;
    };
    const auto read = [](const JsonValue& r) {
        r.expectKeys({"t", "n", "o", "v", "s"});
        if (r.has("t")) r["t"].number(0, 10);
        if (r.has("n")) r["n"].integer(0, 10);
        if (r.has("o")) r["o"].expectKeys({"k"}), r["o"]["k"].boolean();
        if (r.has("v")) r["v"].vec3();
        if (r.has("s")) r["s"].string();
        r["t"];
    };
    const Case cases[] = {
        {"{", "not valid JSON"},
        {R"({"t": 1e400})", "not valid JSON"},  // beyond a double
        {"[1]", "must be an object"},
        {R"({"t": 1, "t": 2})", "key \"t\" appears twice in one object"},
        {R"({"o": {"k": true, "k": false}, "t": 1})", "o: key \"k\" appears twice in one object"},
        {R"({"s": [0, [1, {"a": 1}, {"a": 1, "a": 2}]]})",
         "s[1][2]: key \"a\" appears twice in one object"},
        {R"({"t": 1, "x": 2})", "unknown key \"x\" (expected one of: t, n, o, v, s)"},
        {R"({"o": {"k": true, "q": 1}, "t": 1})", "o: unknown key \"q\" (expected one of: k)"},
        {R"({"n": 1})", "missing key \"t\""},
        {R"({"t": "1"})", "t: must be a number"},
        {R"({"t": 11})", "t: must be in [0, 10], got 11"},
        {R"({"t": 1, "n": 2.5})", "n: must be an integer"},
        {R"({"t": 1, "n": 18446744073709551615})",
         "n: must be in [0, 10], got 18446744073709551615"},
        {R"({"t": 1, "n": -3})", "n: must be in [0, 10], got -3"},
        {R"({"t": 1, "o": {"k": 1}})", "o.k: must be true or false"},
        {R"({"t": 1, "v": [1, 2]})", "v: must be an array of 3 numbers"},
        {R"({"t": 1, "v": [1, null, 2]})", "v[1]: must be a number"},
        {R"({"t": 1, "s": 5})", "s: must be a string"},
    };
    // The message starts with the expected text (the parser's own explanation may follow).
    for (const Case& c : cases) {
        EXPECT_EQ(problemWith(c.text, read).rfind(c.expected, 0), 0u)
            << c.text << " -> " << problemWith(c.text, read);
    }
    EXPECT_EQ(problemWith("[1, 2]", [](const JsonValue& r) { r[2]; }), "has no element 2");
    EXPECT_EQ(problemWith("{}", [](const JsonValue& r) { r.size(); }), "must be an array");
    EXPECT_EQ(problemWith("{}", nothing), "");
}

}  // namespace
}  // namespace leapscope
