// SynthesisOptions (synthesis.h): their ranges, their text (`motiondb evaluate-fingers
// --synthesis key=value`) and the options without re-centring.
#include <cmath>
#include <functional>
#include <string>
#include <vector>

#include "motiondb/synthesis.h"
#include "synthesis_internal.h"
#include "util/settings_text.h"

namespace motiondb {

using synthesis_internal::invalid;
using synthesis_internal::kWhere;

namespace {

constexpr const char* kTextWhere = "synthesis options";

// Every option as text <-> value, in one table so that to_string and set cannot disagree.
struct OptionField {
  const char* key;
  double SynthesisOptions::*real = nullptr;  // or:
  int SynthesisOptions::*whole = nullptr;
  bool SynthesisOptions::*flag = nullptr;
};

const std::vector<OptionField>& option_fields() {
  static const std::vector<OptionField> fields = {
      {"transition_weight", &SynthesisOptions::transition_weight},
      {"consensus_weight", &SynthesisOptions::consensus_weight},
      {"blend_seconds", &SynthesisOptions::blend_seconds},
      {"time_warp", &SynthesisOptions::time_warp},
      {"anchor_weight", &SynthesisOptions::anchor_weight},
      {"anchor_confidence", &SynthesisOptions::anchor_confidence},
      {"pose_average", nullptr, &SynthesisOptions::pose_average},
      {"motion_gain", &SynthesisOptions::motion_gain},
      {"match_speed", &SynthesisOptions::match_speed},
      {"rest_correction", nullptr, nullptr, &SynthesisOptions::rest_correction},
  };
  return fields;
}

Status set_field(const OptionField& field, const std::string& text, SynthesisOptions* options) {
  MOTIONDB_TRY(const double value, settings_text::number(kTextWhere, field.key, text));
  if (field.real != nullptr) {
    options->*field.real = value;
  } else if (value != std::floor(value) || std::abs(value) > 1e9 ||
             (field.flag != nullptr && value != 0 && value != 1)) {
    return Error(ErrorCode::kInvalidInput, kTextWhere,
                 std::string("setting '") + field.key + "' needs " +
                     (field.flag != nullptr ? "0 or 1" : "a whole number") + ", got '" + text +
                     "'");
  } else if (field.whole != nullptr) {
    options->*field.whole = static_cast<int>(value);
  } else {
    options->*field.flag = value != 0;
  }
  return {};
}

}  // namespace

Status SynthesisOptions::validate() const {
  const SynthesisOptions& options = *this;
  if (!std::isfinite(options.consensus_weight) || options.consensus_weight < 0) {
    return invalid(kWhere, "consensus_weight must be finite and >= 0, got " +
                               std::to_string(options.consensus_weight));
  }
  if (!std::isfinite(options.transition_weight) || options.transition_weight < 0) {
    return invalid(kWhere, "transition_weight must be finite and >= 0, got " +
                               std::to_string(options.transition_weight));
  }
  if (!(options.time_warp >= 0 && options.time_warp <= 1)) {
    return invalid(kWhere, "time_warp must be in [0, 1], got " + std::to_string(options.time_warp));
  }
  if (!std::isfinite(options.blend_seconds) || options.blend_seconds < 0) {
    return invalid(kWhere, "blend_seconds must be finite and >= 0, got " +
                               std::to_string(options.blend_seconds));
  }
  if (!(options.anchor_weight >= 0 && options.anchor_weight <= 1)) {
    return invalid(kWhere,
                   "anchor_weight must be in [0, 1], got " + std::to_string(options.anchor_weight));
  }
  if (!std::isfinite(options.anchor_confidence) || options.anchor_confidence < 0) {
    return invalid(kWhere, "anchor_confidence must be finite and >= 0, got " +
                               std::to_string(options.anchor_confidence));
  }
  if (options.pose_average < 1) {
    return invalid(kWhere,
                   "pose_average must be at least 1, got " + std::to_string(options.pose_average));
  }
  if (!std::isfinite(options.match_speed) || options.match_speed < 0) {
    return invalid(
        kWhere, "match_speed must be finite and >= 0, got " + std::to_string(options.match_speed));
  }
  if (!(options.motion_gain >= 0 && options.motion_gain <= 4)) {
    return invalid(kWhere,
                   "motion_gain must be in [0, 4], got " + std::to_string(options.motion_gain));
  }
  return {};
}

SynthesisOptions without_recentring(SynthesisOptions options) {
  options.anchor_weight = 0;
  options.anchor_confidence = 0;
  options.pose_average = 1;
  options.motion_gain = 1;
  options.match_speed = 0;
  return options;
}

std::string SynthesisOptions::to_string() const {
  std::string out;
  for (const OptionField& field : option_fields()) {
    if (!out.empty()) out += ';';
    out += std::string(field.key) + "=";
    if (field.real != nullptr) out += settings_text::shortest(this->*field.real);
    if (field.whole != nullptr) out += std::to_string(this->*field.whole);
    if (field.flag != nullptr) out += this->*field.flag ? "1" : "0";
  }
  return out;
}

Status SynthesisOptions::set(std::string_view settings) {
  SynthesisOptions changed = *this;
  MOTIONDB_TRY_STATUS(settings_text::for_each(
      settings, kTextWhere, [&changed](const std::string& key, const std::string& value) -> Status {
        for (const OptionField& field : option_fields()) {
          if (key == field.key) return set_field(field, value, &changed);
        }
        return Error(ErrorCode::kInvalidInput, kTextWhere,
                     "unknown setting '" + key + "=" + value + "'");
      }));
  MOTIONDB_TRY_STATUS(changed.validate());
  *this = changed;
  return {};
}

}  // namespace motiondb
