// Private to libmotiondb: the "key=value;key=value" text that option structs read and write
// (ModelSpec, SynthesisOptions): splitting it into items, reading a number, and writing one in the
// shortest form that reads back as the same double.
#ifndef MOTIONDB_SRC_SETTINGS_TEXT_H_
#define MOTIONDB_SRC_SETTINGS_TEXT_H_

#include <functional>
#include <string>
#include <string_view>

#include "motiondb/error.h"

namespace motiondb::settings_text {

// Calls set(key, value) for every non-empty item of `text` (items separated by ';', key and value
// by the first '='), stopping at its first error. An item without '=' is kInvalidInput
// "unknown setting '<item>'" at `where`, as set should answer for an unknown key.
Status for_each(std::string_view text, const std::string& where,
                const std::function<Status(const std::string& key, const std::string& value)>& set);

// `text` as a finite number; kInvalidInput at `where` naming the key otherwise.
Result<double> number(const std::string& where, const std::string& key, const std::string& text);

// The shortest decimal text that reads back as `value` (std::to_chars): 0.005, 2e-05, 750.
std::string shortest(double value);

}  // namespace motiondb::settings_text

#endif  // MOTIONDB_SRC_SETTINGS_TEXT_H_
