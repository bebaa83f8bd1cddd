#include "settings_text.h"

#include <algorithm>
#include <charconv>
#include <cmath>
#include <system_error>

namespace motiondb::settings_text {

Status for_each(
    std::string_view text, const std::string& where,
    const std::function<Status(const std::string& key, const std::string& value)>& set) {
  while (!text.empty()) {
    const size_t end = std::min(text.find(';'), text.size());
    const std::string item(text.substr(0, end));
    text.remove_prefix(std::min(end + 1, text.size()));
    if (item.empty()) continue;
    const size_t eq = item.find('=');
    if (eq == std::string::npos) {
      return Error(ErrorCode::kInvalidInput, where, "unknown setting '" + item + "'");
    }
    MOTIONDB_TRY_STATUS(set(item.substr(0, eq), item.substr(eq + 1)));
  }
  return {};
}

Result<double> number(const std::string& where, const std::string& key, const std::string& text) {
  double value = 0;
  const auto [ptr, ec] = std::from_chars(text.data(), text.data() + text.size(), value);
  if (ec != std::errc() || ptr != text.data() + text.size() || !std::isfinite(value)) {
    return Error(ErrorCode::kInvalidInput, where,
                 "setting '" + key + "' needs a number, got '" + text + "'");
  }
  return value;
}

std::string shortest(double value) {
  char text[32];
  const auto [end, ec] = std::to_chars(text, text + sizeof text, value);
  return ec == std::errc() ? std::string(text, end) : std::string("?");
}

}  // namespace motiondb::settings_text
