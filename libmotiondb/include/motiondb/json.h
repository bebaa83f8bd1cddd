// JSON text helpers shared by every command that prints --format json.
#ifndef MOTIONDB_JSON_H_
#define MOTIONDB_JSON_H_

#include <string>
#include <string_view>

namespace motiondb {

// `text` as a quoted JSON string: quotes, backslashes and control characters escaped, valid UTF-8
// sequences kept as they are, and every byte that is not part of a valid UTF-8 sequence written
// as \u00XX (so names with arbitrary bytes still give valid JSON).
std::string json_quote(std::string_view text);

}  // namespace motiondb

#endif  // MOTIONDB_JSON_H_
