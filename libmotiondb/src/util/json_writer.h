// Private to libmotiondb: how its JSON documents are written. Every document is built as an
// nlohmann::ordered_json (keys in insertion order) and dumped here: strings are valid UTF-8
// (json_safe_utf8), NaN and infinity come out as null, and numbers are spelled as nlohmann spells
// them (doc/evaluation.md, "JSON": integers as integers, other numbers in the shortest form that
// reads back as the same double).
#ifndef MOTIONDB_SRC_JSON_WRITER_H_
#define MOTIONDB_SRC_JSON_WRITER_H_

#include <nlohmann/json.hpp>
#include <optional>
#include <string>
#include <string_view>

#include "motiondb/json.h"

namespace motiondb::json_writer {

using Json = nlohmann::ordered_json;

// A string value: valid UTF-8, so that a dump never meets an invalid byte.
inline Json text(std::string_view value) { return json_safe_utf8(value); }

// A string value or null.
inline Json optional_text(const std::optional<std::string>& value) {
  return value ? text(*value) : Json(nullptr);
}

// Compact: no spaces (the evaluation documents, doc/evaluation.md).
std::string dump(const Json& json);

// One line with ", " between members and elements and ": " after each key (the finger report and
// `motiondb query --format json/jsonl`).
std::string dump_spaced(const Json& json);

}  // namespace motiondb::json_writer

#endif  // MOTIONDB_SRC_JSON_WRITER_H_
