#include "indexer/index_command.h"

#include <cmath>
#include <cstdio>
#include <iostream>
#include <optional>
#include <sstream>

#include "cli/command.h"
#include "motiondb/indexing.h"

namespace motiondb::cli {

namespace po = boost::program_options;

namespace {

// auto | neighbours | uniform | labels | finger-motion; neighbours and uniform also set the rule
// of the label triplets (labels keeps the spec's).
Result<TripletSource> parse_triplets(const std::string& text, ModelSpec* spec) {
  if (text == "auto") return TripletSource::kAuto;
  if (text == "labels") return TripletSource::kLabels;
  if (text == "finger-motion") return TripletSource::kFingerMotion;
  if (text == "neighbours" || text == "uniform") {
    MOTIONDB_TRY(spec->triplet_rule, parse_triplet_rule(text));
    return TripletSource::kLabels;
  }
  return Error(ErrorCode::kInvalidInput, "--triplets",
               "'" + text + "' is not one of auto, neighbours, uniform, labels, finger-motion");
}



// The model-spec flags beyond the RBM and SVM numbers, applied after parsing.
struct SpecFlags {
  bool paper = false;
  bool any_hand = false;
  std::string features, prior, c_grid, k_grid;
};

Status apply_spec_flags(const SpecFlags& flags, const po::variables_map& vm, ModelSpec* spec) {
  if (flags.paper) {
    // The paper's pipeline; explicit flags below still override it.
    const ModelSpec paper = paper_model_spec();
    spec->feature_set = paper.feature_set;
    spec->triplet_rule = paper.triplet_rule;
    spec->prior = paper.prior;
    spec->rbm_inputs = paper.rbm_inputs;
    spec->same_hand = paper.same_hand;
    spec->c_grid = paper.c_grid;
  }
  if (vm.count("features") && !vm["features"].defaulted()) {
    MOTIONDB_TRY(spec->feature_set, parse_feature_set(flags.features));
  }
  if (vm.count("prior") && !vm["prior"].defaulted()) {
    MOTIONDB_TRY(spec->prior, parse_weight_prior(flags.prior));
  }
  if (flags.any_hand) spec->same_hand = false;
  if (vm.count("c-grid") && !vm["c-grid"].defaulted()) {
    MOTIONDB_TRY(spec->c_grid, parse_number_list(flags.c_grid, "--c-grid"));
  }
  if (vm.count("k-grid") && !vm["k-grid"].defaulted()) {
    MOTIONDB_TRY(const std::vector<double> ks, parse_number_list(flags.k_grid, "--k-grid"));
    spec->k_grid.clear();
    for (double k : ks) {
      if (k != std::floor(k) || k < 1 || k > 1000) {
        return Error(ErrorCode::kInvalidInput, "--k-grid", "values are whole numbers >= 1");
      }
      spec->k_grid.push_back(static_cast<int>(k));
    }
  }
  return spec->validate();
}

}  // namespace

int run_index(const std::vector<std::string>& args) {
  std::string db;
  std::string index_dir;
  std::string model_from;
  std::string triplets = "auto";
  TrainOptions train;
  train.spec = default_model_spec();
  SpecFlags spec_flags;
  std::vector<double> default_ks(train.spec.k_grid.begin(), train.spec.k_grid.end());
  IndexBuildOptions build;
  bool no_rbm = false;
  bool train_only = false;
  std::uint64_t seed = 1;
  po::options_description options("options");
  // clang-format off
  options.add_options()
      ("help,h", "show this help")
      ("db", po::value(&db)->required(), "the store (SQLite file)")
      ("index", po::value(&index_dir), "folder for the index files (default: <db>.indices)")
      ("model-from", po::value(&model_from),
       "use the newest model of this (labelled) store instead of training one here")
      ("triplets", po::value(&triplets)->default_value("auto"),
       "auto | neighbours | uniform | labels | finger-motion: what the metric learns from "
       "(auto: target-neighbour label triplets where two gestures are labelled, else finger "
       "motion; uniform: the paper's)")
      ("paper", po::bool_switch(&spec_flags.paper),
       "the paper's pipeline: 69 features, RBM hidden units only, uniform triplets, the "
       "regularizer 1/2 |a|^2, matches of either hand (C still by inner cross-validation)")
      ("features", po::value(&spec_flags.features)
           ->default_value(feature_set_name(train.spec.feature_set)),
       "paper69 | paper69+context | paper69+context+wrist_pose")
      ("prior", po::value(&spec_flags.prior)->default_value(weight_prior_name(train.spec.prior)),
       "euclidean (1/2 |a - 1|^2: C -> 0 is plain Euclidean) | zero (the paper's 1/2 |a|^2)")
      ("any-hand", po::bool_switch(&spec_flags.any_hand),
       "learn from triplets of mixed hands and let queries match either hand")
      ("inner-folds", po::value(&train.spec.inner_folds)->default_value(train.spec.inner_folds),
       "choose C and k per phase by this many take-grouped folds of the store (0: --c, --targets)")
      ("c-grid", po::value(&spec_flags.c_grid)->default_value(number_list_text(train.spec.c_grid)),
       "C values the inner cross-validation tries")
      ("k-grid", po::value(&spec_flags.k_grid)->default_value(number_list_text(default_ks)),
       "target-neighbour counts the inner cross-validation tries")
      ("targets", po::value(&train.spec.targets)->default_value(train.spec.targets),
       "target neighbours per reference with --inner-folds 0")
      ("hidden", po::value(&train.spec.rbm.hidden)->default_value(train.spec.rbm.hidden),
       "RBM hidden units")
      ("epochs", po::value(&train.spec.rbm.epochs)->default_value(train.spec.rbm.epochs),
       "RBM training epochs")
      ("weight-lr", po::value(&train.spec.rbm.weight_learning_rate)
           ->default_value(train.spec.rbm.weight_learning_rate),
       "RBM learning rate of the weights (the paper's lr1)")
      ("bias-lr", po::value(&train.spec.rbm.bias_learning_rate)
           ->default_value(train.spec.rbm.bias_learning_rate),
       "RBM learning rate of the biases (the paper's lr2)")
      ("rbm-max-rows", po::value(&train.spec.rbm_max_rows)
           ->default_value(train.spec.rbm_max_rows),
       "the RBM trains on a seeded sample of at most this many segments (0: all)")
      ("no-rbm", po::bool_switch(&no_rbm),
       "skip the RBM: the metric weighs the standardized features")
      ("c", po::value(&train.spec.metric.c)->default_value(train.spec.metric.c),
       "SVM C: weight of the triplet hinge losses")
      ("max-triplets", po::value(&train.spec.triplets.max_triplets)
           ->default_value(train.spec.triplets.max_triplets),
       "triplets per phase (seeded subsample beyond this)")
      ("seed", po::value(&seed)->default_value(1),
       "seed of the RBM, the triplet sampling and the solver")
      ("exact", po::bool_switch(&build.exact), "exact (linear) search in every index")
      ("train-only", po::bool_switch(&train_only), "store the model, build no indices");
  // clang-format on
  int exit_code = kExitOk;
  po::variables_map vm;
  if (!parse_command_line(args, "usage: motiondb index --db FILE [options]", options, nullptr, &vm,
                          &exit_code)) {
    return exit_code;
  }
  const Result<TripletSource> source = parse_triplets(triplets, &train.spec);
  if (!source.ok()) {
    std::cerr << "motiondb: " << source.error().to_string() << "\n";
    return kExitUsage;
  }
  if (const Status applied = apply_spec_flags(spec_flags, vm, &train.spec); !applied.ok()) {
    std::cerr << "motiondb: " << applied.error().to_string() << "\n";
    return kExitUsage;
  }
  train.triplets = source.value();
  train.spec.use_rbm = !no_rbm;
  train.spec.rbm.seed = seed;
  train.spec.triplets.seed = seed;
  train.spec.metric.seed = seed;
  train.finger.seed = seed;
  build.seed = seed;

  Result<Store> opened = Store::open(db, StoreOptions{false, false, 5000});
  if (!opened.ok()) return report(opened.error());
  Store store = std::move(opened).value();

  std::int64_t model_id = 0;
  if (!model_from.empty()) {
    Result<Store> source_store = Store::open(model_from, StoreOptions{false, true, 5000});
    if (!source_store.ok()) return report(source_store.error());
    const Result<std::optional<std::int64_t>> latest = source_store.value().latest_model();
    if (!latest.ok()) return report(latest.error());
    if (!latest.value().has_value()) {
      return report(Error(ErrorCode::kNotFound, model_from,
                          "has no model; run `motiondb index --db " + model_from + "` first"));
    }
    const Result<std::int64_t> copied =
        transfer_model(store, source_store.value(), *latest.value());
    if (!copied.ok()) return report(copied.error());
    model_id = copied.value();
    std::cout << "model " << model_id << ": copied from " << model_from << " (model "
              << *latest.value() << ")\n";
  } else {
    Progress progress("training", static_cast<std::size_t>(train.spec.rbm.epochs));
    const Result<std::int64_t> trained =
        train_store_model(store, train, [&](const TrainingProgress& p) {
          if (p.stage == "rbm") progress.update(static_cast<std::size_t>(p.step), "RBM epoch");
        });
    progress.finish();
    if (!trained.ok()) return report(trained.error());
    model_id = trained.value();
    const Result<ModelRecord> record = store.get_model(model_id);
    if (!record.ok()) return report(record.error());
    std::cout << "model " << model_id << ": trained on "
              << record.value().provenance.training_segments << " segments ("
              << record.value().provenance.source << " triplets)\n";
    const Result<Model> model = store.load_model(model_id);
    if (!model.ok()) return report(model.error());
    if (model.value().rbm().has_value() && !model.value().rbm()->reconstruction_errors().empty()) {
      const auto& errors = model.value().rbm()->reconstruction_errors();
      const auto segments = static_cast<Eigen::Index>(record.value().provenance.training_segments);
      std::printf(
          "  RBM %d hidden units on %lld of %lld segments, reconstruction error %.4f -> %.4f over "
          "%zu epochs\n",
          model.value().rbm()->hidden(),
          static_cast<long long>(Model::rbm_training_rows(segments, model.value().spec()).size()),
          static_cast<long long>(segments), errors.front(), errors.back(), errors.size());
    }
    for (const auto& [phase, metric] : model.value().metrics()) {
      const MetricReport& r = metric.report;
      std::printf(
          "  %-6s triplets %8lld  violated %7lld  nonzero weights %4lld/%-4lld  gap %.2e  "
          "weight error <= %.1f%%  %s after %d passes\n",
          phase_name(phase), static_cast<long long>(r.triplets), static_cast<long long>(r.violated),
          static_cast<long long>((metric.weights.array() > 0).count()),
          static_cast<long long>(metric.weights.size()), r.duality_gap,
          100.0 * r.weight_error_bound, r.converged ? "converged" : "iteration limit",
          r.iterations);
      if (!metric.selection.empty()) {
        std::printf("  %-6s %s\n", phase_name(phase), metric.selection.c_str());
      } else {
        std::printf("  %-6s C=%g%s\n", phase_name(phase), metric.options.c,
                    metric.targets > 0 ? (" k=" + std::to_string(metric.targets)).c_str() : "");
      }
    }
  }
  if (train_only) return kExitOk;

  const std::filesystem::path dir =
      index_dir.empty() ? default_index_dir(db) : std::filesystem::path(index_dir);
  const Result<std::vector<BuiltIndex>> built = build_store_indices(store, model_id, dir, build);
  if (!built.ok()) return report(built.error());
  for (const BuiltIndex& b : built.value()) {
    std::printf("  index %-3s %7lld points x %4d dims  %-7s %8.2f s  %10llu bytes  %s\n",
                phase_name(b.record.phase), static_cast<long long>(b.record.points),
                b.record.dimension, b.record.algorithm.c_str(), b.build_seconds,
                static_cast<unsigned long long>(b.bytes_on_disk), b.record.header_path.c_str());
  }
  return kExitOk;
}

}  // namespace motiondb::cli
