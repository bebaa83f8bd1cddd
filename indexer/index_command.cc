#include "indexer/index_command.h"

#include <cstdio>
#include <iostream>
#include <optional>
#include <sstream>

#include "cli/command.h"
#include "cli/model_spec_options.h"
#include "motiondb/indexing.h"
#include "motiondb/query.h"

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

struct IndexFlags {
  std::string db, index_dir, model_from, preset = "full", triplets = "auto";
  bool train_only = false, exact = false;
  std::uint64_t seed = 1;
  std::vector<std::string> settings;
};

void add_index_options(po::options_description* options, IndexFlags* f) {
  // clang-format off
  options->add_options()
      ("help,h", "show this help")
      ("db", po::value(&f->db)->required(), "the store (SQLite file)")
      ("index", po::value(&f->index_dir), "folder for the index files (default: <db>.indices)")
      ("model-from", po::value(&f->model_from),
       "use the newest model of this (labelled) store instead of training one here")
      ("preset", po::value(&f->preset)->default_value("full")->value_name("NAME"),
       "the configuration to train (listed below); --set changes it further")
      ("triplets", po::value(&f->triplets)->default_value("auto"),
       "auto | neighbours | uniform | labels | finger-motion: what the metric learns from "
       "(auto: label triplets where two gestures are labelled, else finger motion; labels: the "
       "spec's triplet_rule; neighbours and uniform: label triplets of that rule)")
      ("seed", po::value(&f->seed)->default_value(1),
       "seed of the RBM, the triplet sampling and the solver")
      ("exact", po::bool_switch(&f->exact), "exact (linear) search in every index")
      ("train-only", po::bool_switch(&f->train_only), "store the model, build no indices");
  // clang-format on
  add_model_spec_options(options, &f->settings);
}

// What to train: the preset (the default model unless --preset) with the --set settings and the
// triplet source.
Result<TrainOptions> make_train_options(const IndexFlags& f) {
  TrainOptions train;
  MOTIONDB_TRY(train.spec, apply_model_preset(ModelSpec{}, f.preset));
  MOTIONDB_TRY(train.triplets, parse_triplets(f.triplets, &train.spec));
  MOTIONDB_TRY_STATUS(apply_model_spec_settings(f.settings, &train.spec));
  train.spec.rbm.seed = f.seed;
  train.spec.triplets.seed = f.seed;
  train.spec.metric.seed = f.seed;
  train.finger.seed = f.seed;
  return train;
}

// The newest model of `from`, copied into the store.
Result<std::int64_t> copy_model(Store& store, const std::string& from) {
  MOTIONDB_TRY(const Store source, Store::open(from, StoreOptions::existing_read_only()));
  MOTIONDB_TRY(const std::optional<std::int64_t> latest, source.latest_model());
  if (!latest.has_value()) {
    return Error(ErrorCode::kNotFound, from,
                 "has no model; run `motiondb index --db " + from + "` first");
  }
  MOTIONDB_TRY(const std::int64_t model_id, transfer_model(store, source, *latest));
  std::cout << "model " << model_id << ": copied from " << from << " (model " << *latest << ")\n";
  return model_id;
}

// The RBM's training and each phase's metric: triplets, solver, chosen C and k.
void print_model(const Model& model, const ModelRecord& record) {
  if (model.rbm().has_value() && !model.rbm()->reconstruction_errors().empty()) {
    const auto& errors = model.rbm()->reconstruction_errors();
    const auto segments = static_cast<Eigen::Index>(record.provenance.training_segments);
    std::printf(
        "  RBM %d hidden units on %lld of %lld segments, reconstruction error %.4f -> %.4f over "
        "%zu epochs\n",
        model.rbm()->hidden(),
        static_cast<long long>(Model::rbm_training_rows(segments, model.spec()).size()),
        static_cast<long long>(segments), errors.front(), errors.back(), errors.size());
  }
  for (const auto& [phase, metric] : model.metrics()) {
    const MetricReport& r = metric.report;
    std::printf(
        "  %-6s triplets %8lld  violated %7lld  nonzero weights %4lld/%-4lld  gap %.2e  "
        "weight error <= %.1f%%  %s after %d passes\n",
        phase_name(phase), static_cast<long long>(r.triplets), static_cast<long long>(r.violated),
        static_cast<long long>((metric.weights.array() > 0).count()),
        static_cast<long long>(metric.weights.size()), r.duality_gap, 100.0 * r.weight_error_bound,
        r.converged ? "converged" : "iteration limit", r.iterations);
    if (!metric.selection.empty()) {
      std::printf("  %-6s %s\n", phase_name(phase), metric.selection.c_str());
    } else {
      std::printf("  %-6s C=%g%s\n", phase_name(phase), metric.options.c,
                  metric.targets > 0 ? (" k=" + std::to_string(metric.targets)).c_str() : "");
    }
  }
}

Result<std::int64_t> train_model(Store& store, const TrainOptions& train) {
  Progress progress("training", static_cast<std::size_t>(train.spec.rbm.epochs));
  const Result<std::int64_t> trained =
      train_store_model(store, train, [&](const TrainingProgress& p) {
        if (p.stage == "rbm") progress.update(static_cast<std::size_t>(p.step), "RBM epoch");
      });
  progress.finish();
  MOTIONDB_TRY(const std::int64_t model_id, trained);
  MOTIONDB_TRY(const ModelRecord record, store.get_model(model_id));
  std::cout << "model " << model_id << ": trained on " << record.provenance.training_segments
            << " segments (" << record.provenance.source << " triplets)\n";
  MOTIONDB_TRY(const Model model, store.load_model(model_id));
  print_model(model, record);
  return model_id;
}

void print_indices(const std::vector<BuiltIndex>& built) {
  for (const BuiltIndex& b : built) {
    std::printf("  index %-3s %7lld points x %4d dims  %-7s %8.2f s  %10llu bytes  %s\n",
                phase_name(b.record.phase), static_cast<long long>(b.record.points),
                b.record.dimension, b.record.algorithm.c_str(), b.build_seconds,
                static_cast<unsigned long long>(b.bytes_on_disk), b.record.header_path.c_str());
  }
}

// The model's instance calibration (finger_plan.h), which FingerFiller would otherwise compute at
// every open.
int record_calibration(Store& store, std::int64_t model_id) {
  IndexLoadRequest request;
  request.model_id = model_id;
  const Result<LoadedIndices> indices = load_store_indices(store, request);
  if (!indices.ok()) return report(indices.error());
  const Result<InstanceCalibration> calibration =
      record_instance_calibration(store, indices.value());
  if (!calibration.ok()) return report(calibration.error());
  const InstanceCalibration& c = calibration.value();
  if (c.median_cost) {
    std::printf(
        "  instance calibration: median alignment cost %.4g over %d gesture instances of %d "
        "takes\n",
        *c.median_cost, c.instances, c.takes_queried);
  } else {
    std::printf(
        "  instance calibration: no whole-gesture matches among %d takes (fingers from "
        "segments alone)\n",
        c.takes_queried);
  }
  return kExitOk;
}

}  // namespace

int run_index(const std::vector<std::string>& args) {
  IndexFlags flags;
  po::options_description options("options");
  add_index_options(&options, &flags);
  int exit_code = kExitOk;
  po::variables_map vm;
  if (!parse_command_line(
          args, "usage: motiondb index --db FILE [options]", options, nullptr, &vm, &exit_code,
          model_presets_help("presets (--preset NAME):") + "\n" + model_spec_keys_help())) {
    return exit_code;
  }
  const Result<TrainOptions> train = make_train_options(flags);
  if (!train.ok()) return usage_error(train.error().to_string());
  IndexBuildOptions build;
  build.seed = flags.seed;
  if (flags.exact) build.algorithm = IndexAlgorithm::kLinear;

  Result<Store> opened = Store::open(flags.db, StoreOptions::existing());
  if (!opened.ok()) return report(opened.error());
  Store store = std::move(opened).value();
  const Result<std::int64_t> model_id = flags.model_from.empty()
                                            ? train_model(store, train.value())
                                            : copy_model(store, flags.model_from);
  if (!model_id.ok()) return report(model_id.error());
  if (flags.train_only) return kExitOk;

  const std::filesystem::path dir = flags.index_dir.empty()
                                        ? default_index_dir(flags.db)
                                        : std::filesystem::path(flags.index_dir);
  const Result<std::vector<BuiltIndex>> built =
      build_store_indices(store, model_id.value(), dir, build);
  if (!built.ok()) return report(built.error());
  print_indices(built.value());
  return record_calibration(store, model_id.value());
}

}  // namespace motiondb::cli
