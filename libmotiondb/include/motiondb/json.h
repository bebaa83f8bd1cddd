// JSON text helpers shared by every command that prints --format json. The library writes its
// JSON documents with nlohmann::json (a private dependency); these helpers prepare its strings.
#ifndef MOTIONDB_JSON_H_
#define MOTIONDB_JSON_H_

#include <string>
#include <string_view>

namespace motiondb {

// `text` as a quoted JSON string: quotes, backslashes and control characters escaped, valid UTF-8
// sequences kept as they are, and every byte that is not part of a valid UTF-8 sequence written
// as \u00XX (so names with arbitrary bytes still give valid JSON).
std::string json_quote(std::string_view text);

// `text` as valid UTF-8 for a JSON library: valid UTF-8 sequences kept, and every byte that is not
// part of one replaced by the UTF-8 of U+00XX (the byte read as Latin-1). The JSON string of the
// result has the value json_quote gives `text` (json_quote spells those characters \u00XX).
std::string json_safe_utf8(std::string_view text);

}  // namespace motiondb

#endif  // MOTIONDB_JSON_H_
