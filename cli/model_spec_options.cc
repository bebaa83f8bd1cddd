#include "cli/model_spec_options.h"

#include "cli/command.h"

namespace motiondb::cli {

namespace po = boost::program_options;

void add_model_spec_options(po::options_description* options, std::vector<std::string>* settings) {
  options->add_options()("set", po::value(settings)->composing()->value_name("KEY=VALUE"),
                         "a model spec setting (repeatable; the keys are listed below)");
}

Status apply_model_spec_settings(const std::vector<std::string>& settings, ModelSpec* spec) {
  ModelSpec changed = *spec;
  for (const std::string& item : settings) {
    const Status applied = changed.set(item);
    if (!applied.ok()) {
      return Error(ErrorCode::kInvalidInput, "", "--set " + item + ": " + applied.error().what());
    }
  }
  *spec = changed;
  return {};
}

std::string model_spec_keys_help() {
  return settings_help("model spec keys (--set KEY=VALUE; defaults of the default model):",
                       ModelSpec{}.to_string());
}

std::string model_presets_help(const std::string& title) {
  std::string out = title + "\n";
  for (const ModelPreset& preset : model_presets()) {
    std::string name = "  " + std::string(preset.name);
    name.resize(std::max<std::size_t>(name.size() + 1, 23), ' ');
    out += wrap_text(name, preset.summary);
  }
  return out;
}

}  // namespace motiondb::cli
