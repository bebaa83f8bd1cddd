// The model-spec options `motiondb index` and `motiondb evaluate` share: feature set, prior,
// inner cross-validation grids, the RBM's and the SVM's numbers. Both commands start from a
// ModelSpec (default_model_spec(), or the paper's with `index --paper`), overwrite the settings
// given on the command line, and check the result (each problem named by its flag, then
// ModelSpec::validate()). --lr1 and --lr2, the older spelling of --weight-lr and --bias-lr,
// are still read but not listed.
#ifndef MOTIONDB_INDEXER_MODEL_SPEC_OPTIONS_H_
#define MOTIONDB_INDEXER_MODEL_SPEC_OPTIONS_H_

#include <boost/program_options.hpp>
#include <string>

#include "motiondb/model.h"

namespace motiondb::cli {

struct ModelSpecFlags {
  ModelSpec values = default_model_spec();  // the numeric options are read into these fields
  std::string features, prior, c_grid, k_grid;
  double lr1 = 0, lr2 = 0;  // the hidden aliases
};

// Adds the shared options to `options` (defaults: default_model_spec()) and the hidden aliases
// to `hidden`; the parsed values land in *flags, which must outlive the parse.
void add_model_spec_options(boost::program_options::options_description* options,
                            boost::program_options::options_description* hidden,
                            ModelSpecFlags* flags);

// Sets every setting of *spec whose option was given on the command line. kInvalidInput naming
// the flag for a value that does not parse (feature set, prior, a grid list) or for --lr1 given
// with --weight-lr (or --lr2 with --bias-lr).
Status apply_model_spec_flags(const ModelSpecFlags& flags,
                              const boost::program_options::variables_map& vm, ModelSpec* spec);

// kInvalidInput naming the flag of the first setting out of range, then ModelSpec::validate().
Status check_model_spec(const ModelSpec& spec);

}  // namespace motiondb::cli

#endif  // MOTIONDB_INDEXER_MODEL_SPEC_OPTIONS_H_
