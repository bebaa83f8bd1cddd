#include "json_writer.h"

namespace motiondb::json_writer {

std::string dump(const Json& json) {
  return json.dump(-1, ' ', false, Json::error_handler_t::replace);
}

namespace {

void append_spaced(const Json& json, std::string* out) {
  if (json.is_object()) {
    *out += '{';
    bool first = true;
    for (const auto& [key, value] : json.items()) {
      if (!first) *out += ", ";
      first = false;
      *out += dump(Json(key));
      *out += ": ";
      append_spaced(value, out);
    }
    *out += '}';
  } else if (json.is_array()) {
    *out += '[';
    for (std::size_t i = 0; i < json.size(); ++i) {
      if (i > 0) *out += ", ";
      append_spaced(json[i], out);
    }
    *out += ']';
  } else {
    *out += dump(json);
  }
}

}  // namespace

std::string dump_spaced(const Json& json) {
  std::string out;
  append_spaced(json, &out);
  return out;
}

}  // namespace motiondb::json_writer
