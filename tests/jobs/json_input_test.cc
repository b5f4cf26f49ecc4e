// The checked JSON reader (issue 9): each limit refused with its fault, its pointer and a
// message that names the limit; accepted text parses as nlohmann's own parser does.
#include "jobs/json_input.h"

#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>

#include "jobs/temp_dir.h"

namespace magbrush {
namespace json_input_test {

using nlohmann::json;

struct Refusal {
  JsonFault fault;
  std::string pointer;
  std::string message;
};

Refusal refusal(std::string_view text, const JsonLimits& limits = {}) {
  try {
    parse_json_text(text, limits, "test");
  } catch (const JsonInputError& e) {
    EXPECT_EQ(e.code(), Code::kInvalidInput);
    EXPECT_EQ(first_invalid_utf8(e.message()), std::string_view::npos) << "message must be UTF-8";
    return {e.fault(), e.where().pointer, e.message()};
  }
  ADD_FAILURE() << "accepted: " << printable(text);
  return {};
}

TEST(JsonInput, AcceptedTextEqualsNlohmannsParse) {
  for (const char* text :
       {R"({"a": [1, 2.5, -3, 18446744073709551615, true, null, "x\u00e9"], "b": {}})", "[]", "0",
        "\"\"", " {\"k\": {\"k\": [[], {}]}} ", "1e-400"}) {
    EXPECT_EQ(parse_json_text(text, {}, "test"), json::parse(text)) << text;
  }
}

TEST(JsonInput, Issue9NumberOverflowNamesThePointer) {
  const Refusal r = refusal(R"({"run": {"dt_s": 1e400}})");
  EXPECT_EQ(r.fault, JsonFault::kLimit);
  EXPECT_EQ(r.pointer, "/run/dt_s");
  EXPECT_NE(r.message.find("1e400"), std::string::npos) << r.message;
  EXPECT_NE(r.message.find("range of a double"), std::string::npos) << r.message;
  EXPECT_EQ(refusal(R"({"axes": [{"values": [1, -2e999]}]})").pointer, "/axes/0/values/1");
}

TEST(JsonInput, Issue9InvalidUtf8IsMalformedAndNeverEchoedRaw) {
  const Refusal r = refusal("{\"name\": \"\xff\xfe\"}");
  EXPECT_EQ(r.fault, JsonFault::kMalformed);
  EXPECT_EQ(r.pointer, "/name");
  EXPECT_NE(r.message.find("0xFF"), std::string::npos) << r.message;
  EXPECT_EQ(refusal("{\"a\": {\"\xc3\x28\": 1}}").pointer, "/a");             // in a key
  EXPECT_EQ(refusal("[\"ok\", \"\xe0\x80\xaf\"]").pointer, "/1");             // overlong
  EXPECT_EQ(refusal("[\"\xf4\x90\x80\x80\"]").fault, JsonFault::kMalformed);  // > U+10FFFF
}

TEST(JsonInput, Issue9NestingDeeperThanTheLimitIsRefusedWithoutRecursion) {
  const std::string deep = std::string(100000, '[') + std::string(100000, ']');
  const Refusal r = refusal(deep);
  EXPECT_EQ(r.fault, JsonFault::kLimit);
  EXPECT_NE(r.message.find("nesting deeper than 64"), std::string::npos) << r.message;
  EXPECT_EQ(r.pointer.size(), 64u * 2);  // "/0" 64 times: the 65th level
  // Exactly the limit is accepted.
  EXPECT_NO_THROW(parse_json_text(std::string(64, '[') + std::string(64, ']'), {}, "test"));
}

TEST(JsonInput, DuplicateKeysAreRefusedAtTheSecondOccurrence) {
  const Refusal r = refusal(R"({"run": {"dt_s": 1e-6, "seed": 1, "dt_s": 2e-6}})");
  EXPECT_EQ(r.fault, JsonFault::kRefused);
  EXPECT_EQ(r.pointer, "/run/dt_s");
  EXPECT_NE(r.message.find("duplicate key \"dt_s\""), std::string::npos) << r.message;
  // Equal keys in different objects are fine.
  EXPECT_NO_THROW(parse_json_text(R"({"a": {"k": 1}, "b": {"k": 2}})", {}, "test"));
}

TEST(JsonInput, NulBytesAreRefused) {
  EXPECT_EQ(refusal(std::string("{\"a\": \"x\0y\"}", 12)).fault, JsonFault::kMalformed);  // raw
  const Refusal escaped = refusal(R"({"a": "x\u0000y"})");
  EXPECT_EQ(escaped.fault, JsonFault::kRefused);
  EXPECT_EQ(escaped.pointer, "/a");
  EXPECT_EQ(refusal(R"({"k\u0000": 1})").fault, JsonFault::kRefused);
}

TEST(JsonInput, EachSizeLimitIsCheckedWithItsPointer) {
  JsonLimits small;
  small.max_bytes = 100;
  small.max_string_bytes = 4;
  small.max_key_bytes = 3;
  small.max_object_keys = 2;
  small.max_array_elements = 3;
  EXPECT_EQ(refusal(std::string(101, ' '), small).fault, JsonFault::kLimit);
  Refusal r = refusal(R"({"a": ["abcde"]})", small);
  EXPECT_EQ(r.pointer, "/a/0");
  EXPECT_NE(r.message.find("string of 5 bytes is longer than the limit of 4"), std::string::npos)
      << r.message;
  EXPECT_EQ(refusal(R"({"abcd": 1})", small).pointer, "");
  r = refusal(R"({"o": {"a": 1, "b": 2, "c": 3}})", small);
  EXPECT_EQ(r.pointer, "/o");
  EXPECT_NE(r.message.find("more than 2 keys"), std::string::npos) << r.message;
  r = refusal(R"({"v": [1, [2], 3, 4]})", small);
  EXPECT_EQ(r.pointer, "/v");
  EXPECT_NE(r.message.find("more than 3 elements"), std::string::npos) << r.message;
  EXPECT_NO_THROW(parse_json_text(R"({"ab": ["abcd", 1, 2], "c": 1})", small, "test"));
}

TEST(JsonInput, SyntaxErrorsAndEmptyTextAreMalformed) {
  for (const char* text :
       {"", "  \n", "{\"run\": ", "hello", "{\"a\": 1,}", "[1] [2]", "{'a': 1}"}) {
    EXPECT_EQ(refusal(text).fault, JsonFault::kMalformed) << text;
  }
  EXPECT_NE(refusal("").message.find("empty"), std::string::npos);
  EXPECT_EQ(refusal(R"({"a": {"b": tru}})").pointer, "/a/b");
}

TEST(JsonInput, PointerTokensAreEscaped) {
  EXPECT_EQ(refusal(R"({"a/b": {"m~n": 1e400}})").pointer, "/a~1b/m~0n");
}

TEST(JsonInput, PrintableKeepsUtf8AndEscapesTheRest) {
  EXPECT_EQ(printable("caf\xc3\xa9"), "caf\xc3\xa9");
  EXPECT_EQ(printable("a\xff\n"), "a\\xFF\\x0A");
  EXPECT_EQ(printable("abcdef", 3), "abc...");
  EXPECT_EQ(printable("ab\xc3\xa9", 3), "ab...");          // never cuts inside a character
  EXPECT_EQ(dump_json(json("\xff")), "\"\xef\xbf\xbd\"");  // U+FFFD, no exception
}

TEST(JsonInput, ReadJsonFileNamesTheFileAndRefusesOversizeFilesBeforeReading) {
  testing::TempDir dir;
  const std::string path = dir.file("spec.json");
  std::ofstream(path) << R"({"run": {"dt_s": 1e400}})";
  try {
    read_json_file(path);
    FAIL() << "accepted";
  } catch (const JsonInputError& e) {
    EXPECT_NE(e.message().find("spec.json"), std::string::npos) << e.message();
    EXPECT_EQ(e.where().pointer, "/run/dt_s");
  }
  JsonLimits tiny;
  tiny.max_bytes = 10;
  EXPECT_THROW(read_json_file(path, tiny), JsonInputError);
  try {
    read_json_file(dir.file("missing.json"));
    FAIL() << "accepted";
  } catch (const Error& e) {
    EXPECT_EQ(e.code(), Code::kIo);
  }
}

}  // namespace json_input_test
}  // namespace magbrush
