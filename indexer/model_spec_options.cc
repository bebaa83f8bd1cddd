#include "indexer/model_spec_options.h"

#include <cmath>
#include <vector>

#include "cli/command.h"

namespace motiondb::cli {

namespace po = boost::program_options;

void add_model_spec_options(po::options_description* options, po::options_description* hidden,
                            ModelSpecFlags* flags) {
  ModelSpec& v = flags->values;
  const std::vector<double> ks(v.k_grid.begin(), v.k_grid.end());
  // clang-format off
  options->add_options()
      ("features", po::value(&flags->features)->default_value(feature_set_name(v.feature_set))
           ->value_name("SET"),
       "paper69 | paper69+context | paper69+context+wrist_pose (evaluate: of full and no-rbm)")
      ("prior", po::value(&flags->prior)->default_value(weight_prior_name(v.prior))
           ->value_name("P"),
       "euclidean (1/2 |a - 1|^2: C -> 0 is plain Euclidean) | zero (the paper's 1/2 |a|^2)")
      ("inner-folds", po::value(&v.inner_folds)->default_value(v.inner_folds)->value_name("N"),
       "choose C (and k) per phase by N-fold take-grouped cross-validation inside the training "
       "data (0: --c and --targets as given)")
      ("c-grid", po::value(&flags->c_grid)->default_value(number_list_text(v.c_grid))
           ->value_name("LIST"),
       "C values the inner cross-validation tries")
      ("k-grid", po::value(&flags->k_grid)->default_value(number_list_text(ks))
           ->value_name("LIST"),
       "target-neighbour counts the inner cross-validation tries")
      ("targets", po::value(&v.targets)->default_value(v.targets)->value_name("K"),
       "target neighbours per reference with --inner-folds 0")
      ("hidden", po::value(&v.rbm.hidden)->default_value(v.rbm.hidden)->value_name("N"),
       "RBM hidden units (hidNum)")
      ("epochs", po::value(&v.rbm.epochs)->default_value(v.rbm.epochs)->value_name("N"),
       "RBM training epochs")
      ("batch-size", po::value(&v.rbm.batch_size)->default_value(v.rbm.batch_size)
           ->value_name("N"),
       "RBM mini-batch rows")
      ("weight-lr", po::value(&v.rbm.weight_learning_rate)
           ->default_value(v.rbm.weight_learning_rate)->value_name("X"),
       "RBM learning rate of the weights (the paper's lr1)")
      ("bias-lr", po::value(&v.rbm.bias_learning_rate)
           ->default_value(v.rbm.bias_learning_rate)->value_name("X"),
       "RBM learning rate of the biases (the paper's lr2)")
      ("momentum", po::value(&v.rbm.momentum)->default_value(v.rbm.momentum)->value_name("X"),
       "RBM momentum")
      ("cost", po::value(&v.rbm.weight_cost)->default_value(v.rbm.weight_cost)->value_name("X"),
       "RBM weight decay")
      ("rbm-max-rows", po::value(&v.rbm_max_rows)->default_value(v.rbm_max_rows)
           ->value_name("N"),
       "the RBM trains on a seeded sample of at most this many segments (0: all)")
      ("c", po::value(&v.metric.c)->default_value(v.metric.c)->value_name("C"),
       "SVM C (Eq. 14): weight of the triplet hinge losses")
      ("tolerance", po::value(&v.metric.tolerance)->default_value(v.metric.tolerance)
           ->value_name("X"),
       "SVM stopping rule: certified relative weight error sqrt(2 gap) / |a|")
      ("max-iterations", po::value(&v.metric.max_iterations)
           ->default_value(v.metric.max_iterations)->value_name("N"),
       "SVM passes")
      ("max-triplets", po::value(&v.triplets.max_triplets)
           ->default_value(v.triplets.max_triplets)->value_name("N"),
       "triplets per phase for the SVM (seeded subsample beyond this)")
      ("min-phase-segments", po::value(&v.min_phase_segments)
           ->default_value(v.min_phase_segments)->value_name("N"),
       "fewer training segments of a phase: no learned weights for it")
      ("feature-clip", po::value(&v.feature_clip)->default_value(v.feature_clip)
           ->value_name("K"),
       "clip standardized features to [-K, K] (0: no clipping)");
  hidden->add_options()
      ("lr1", po::value(&flags->lr1), "the older name of --weight-lr")
      ("lr2", po::value(&flags->lr2), "the older name of --bias-lr");
  // clang-format on
}

namespace {

Result<std::vector<int>> parse_k_grid(const std::string& text) {
  MOTIONDB_TRY(const std::vector<double> ks, parse_number_list(text, "--k-grid"));
  std::vector<int> out;
  for (double k : ks) {
    if (k != std::floor(k) || k < 1 || k > 1000) {
      return Error(ErrorCode::kInvalidInput, "", "--k-grid values are whole numbers >= 1");
    }
    out.push_back(static_cast<int>(k));
  }
  return out;
}

// The alias's value if given, else the option's (if given).
Status apply_learning_rate(const po::variables_map& vm, const char* name, const char* alias,
                           double value, double alias_value, double* rate) {
  if (given(vm, name) && given(vm, alias)) {
    return Error(ErrorCode::kInvalidInput, "",
                 std::string("--") + alias + " is --" + name + ": give one of them");
  }
  if (given(vm, name)) *rate = value;
  if (given(vm, alias)) *rate = alias_value;
  return Status();
}

}  // namespace

Status apply_model_spec_flags(const ModelSpecFlags& flags, const po::variables_map& vm,
                              ModelSpec* spec) {
  const ModelSpec& v = flags.values;
  if (given(vm, "features")) {
    MOTIONDB_TRY(spec->feature_set, parse_feature_set(flags.features));
  }
  if (given(vm, "prior")) {
    MOTIONDB_TRY(spec->prior, parse_weight_prior(flags.prior));
  }
  if (given(vm, "c-grid")) {
    MOTIONDB_TRY(spec->c_grid, parse_number_list(flags.c_grid, "--c-grid"));
  }
  if (given(vm, "k-grid")) {
    MOTIONDB_TRY(spec->k_grid, parse_k_grid(flags.k_grid));
  }
  if (given(vm, "inner-folds")) spec->inner_folds = v.inner_folds;
  if (given(vm, "targets")) spec->targets = v.targets;
  if (given(vm, "hidden")) spec->rbm.hidden = v.rbm.hidden;
  if (given(vm, "epochs")) spec->rbm.epochs = v.rbm.epochs;
  if (given(vm, "batch-size")) spec->rbm.batch_size = v.rbm.batch_size;
  MOTIONDB_TRY_STATUS(apply_learning_rate(vm, "weight-lr", "lr1", v.rbm.weight_learning_rate,
                                          flags.lr1, &spec->rbm.weight_learning_rate));
  MOTIONDB_TRY_STATUS(apply_learning_rate(vm, "bias-lr", "lr2", v.rbm.bias_learning_rate, flags.lr2,
                                          &spec->rbm.bias_learning_rate));
  if (given(vm, "momentum")) spec->rbm.momentum = v.rbm.momentum;
  if (given(vm, "cost")) spec->rbm.weight_cost = v.rbm.weight_cost;
  if (given(vm, "rbm-max-rows")) spec->rbm_max_rows = v.rbm_max_rows;
  if (given(vm, "c")) spec->metric.c = v.metric.c;
  if (given(vm, "tolerance")) spec->metric.tolerance = v.metric.tolerance;
  if (given(vm, "max-iterations")) spec->metric.max_iterations = v.metric.max_iterations;
  if (given(vm, "max-triplets")) spec->triplets.max_triplets = v.triplets.max_triplets;
  if (given(vm, "min-phase-segments")) spec->min_phase_segments = v.min_phase_segments;
  if (given(vm, "feature-clip")) spec->feature_clip = v.feature_clip;
  return Status();
}

Status check_model_spec(const ModelSpec& spec) {
  auto bad = [](const std::string& what) { return Error(ErrorCode::kInvalidInput, "", what); };
  if (spec.rbm.epochs < 1) return bad("--epochs must be at least 1");
  if (spec.rbm.hidden < 1 || spec.rbm.hidden > Rbm::kMaxUnits) return bad("--hidden out of range");
  if (spec.rbm.batch_size < 1) return bad("--batch-size must be at least 1");
  if (spec.triplets.max_triplets < 1) return bad("--max-triplets must be at least 1");
  if (!(spec.metric.c > 0) || !std::isfinite(spec.metric.c)) return bad("--c must be positive");
  if (!(spec.rbm.weight_learning_rate > 0) || !(spec.rbm.bias_learning_rate > 0)) {
    return bad("--weight-lr and --bias-lr must be positive");
  }
  if (spec.rbm.momentum < 0 || spec.rbm.momentum >= 1) return bad("--momentum must be in [0, 1)");
  if (spec.rbm.weight_cost < 0) return bad("--cost must not be negative");
  if (!(spec.metric.tolerance > 0)) return bad("--tolerance must be positive");
  if (spec.metric.max_iterations < 1) return bad("--max-iterations must be at least 1");
  if (spec.min_phase_segments < 1) return bad("--min-phase-segments must be at least 1");
  if (!(spec.feature_clip >= 0) || !std::isfinite(spec.feature_clip)) {
    return bad("--feature-clip must be >= 0");
  }
  if (spec.feature_set == FeatureSet::kJorgWrist) {
    return bad("--features: jorg_wrist is the jorg2012 configuration's, not a learned model's");
  }
  return spec.validate();
}

}  // namespace motiondb::cli
