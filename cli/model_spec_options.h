// The model-spec options `motiondb index`, `motiondb evaluate` and `motiondb evaluate-fingers`
// share: `--set key=value` (repeatable), the keys of ModelSpec::to_string, read by ModelSpec::set
// onto the command's starting spec (which checks every range: ModelSpec::validate), and the
// help's list of every key with its default.
#ifndef MOTIONDB_CLI_MODEL_SPEC_OPTIONS_H_
#define MOTIONDB_CLI_MODEL_SPEC_OPTIONS_H_

#include <boost/program_options.hpp>
#include <string>
#include <vector>

#include "motiondb/model_spec.h"

namespace motiondb::cli {

// Adds `--set key=value` to `options`; the items given land in *settings, which must outlive the
// parse.
void add_model_spec_options(boost::program_options::options_description* options,
                            std::vector<std::string>* settings);

// *spec with every item of `settings`, in order; kInvalidInput "--set ITEM: why" for the first
// item that does not apply, *spec then unchanged.
Status apply_model_spec_settings(const std::vector<std::string>& settings, ModelSpec* spec);

// "model spec keys (--set key=value; defaults of the default model):" and then the keys with
// their defaults, numbers in their shortest form, wrapped to the terminal's 80 columns.
std::string model_spec_keys_help();

// `title` and every preset (model_presets) with its summary, wrapped to 80 columns.
std::string model_presets_help(const std::string& title);

}  // namespace motiondb::cli

#endif  // MOTIONDB_CLI_MODEL_SPEC_OPTIONS_H_
