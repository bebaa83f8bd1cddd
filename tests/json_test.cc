#include "motiondb/json.h"

#include <catch2/catch.hpp>

namespace motiondb {
namespace {

TEST_CASE("json_quote escapes what JSON requires and keeps valid UTF-8", "[json]") {
  CHECK(json_quote("") == "\"\"");
  CHECK(json_quote("plain take_01") == "\"plain take_01\"");
  CHECK(json_quote("a\"b\\c\nd\te\rf") == "\"a\\\"b\\\\c\\nd\\te\\rf\"");
  CHECK(json_quote(std::string("x\x01y\x1f", 4)) == "\"x\\u0001y\\u001f\"");
  CHECK(json_quote("gr\xc3\xbc\xc3\x9f \xe2\x9c\x8b \xf0\x9f\x91\x8b") ==
        "\"gr\xc3\xbc\xc3\x9f \xe2\x9c\x8b \xf0\x9f\x91\x8b\"");  // ü ß ✋ 👋 kept
}

TEST_CASE("json_quote writes bytes outside valid UTF-8 as u-escapes of their code", "[json]") {
  CHECK(json_quote("a\xff"
                   "b") == "\"a\\u00ffb\"");
  CHECK(json_quote("\xc3") == "\"\\u00c3\"");                        // truncated sequence
  CHECK(json_quote("\xc0\xaf") == "\"\\u00c0\\u00af\"");             // overlong '/'
  CHECK(json_quote("\xed\xa0\x80") == "\"\\u00ed\\u00a0\\u0080\"");  // a surrogate
  CHECK(json_quote("\xf4\x90\x80\x80") == "\"\\u00f4\\u0090\\u0080\\u0080\"");  // > U+10FFFF
}

TEST_CASE("json_safe_utf8 keeps valid UTF-8 and reads other bytes as Latin-1", "[json]") {
  CHECK(json_safe_utf8("") == "");
  CHECK(json_safe_utf8("plain \"take\"\n") == "plain \"take\"\n");  // escaping is the writer's
  CHECK(json_safe_utf8("gr\xc3\xbc\xc3\x9f \xf0\x9f\x91\x8b") ==
        "gr\xc3\xbc\xc3\x9f \xf0\x9f\x91\x8b");
  CHECK(json_safe_utf8("a\xff"
                       "b") ==
        "a\xc3\xbf"
        "b");                                   // U+00FF
  CHECK(json_safe_utf8("\xc3") == "\xc3\x83");  // truncated sequence: U+00C3
  CHECK(json_safe_utf8("\xed\xa0\x80") == "\xc3\xad\xc2\xa0\xc2\x80");  // a surrogate, byte by byte
}

}  // namespace
}  // namespace motiondb
