#include "indexer/evaluate_command.h"

#include <algorithm>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <iostream>
#include <map>
#include <optional>
#include <sstream>
#include <system_error>
#include <thread>

#include "cli/command.h"
#include "indexer/finger_evaluate_command.h"
#include "motiondb/evaluation.h"
#include "motiondb/file_io.h"
#include "motiondb/store.h"

namespace motiondb::cli {
namespace {

namespace po = boost::program_options;

constexpr const char* kUsage =
    "usage: motiondb evaluate --db FILE [--protocol loto|loo|kfold|groups] [--folds K]\n"
    "                         [--group-pattern RE] [--any-hand]\n"
    "       motiondb evaluate --protocol fingers --db FILE --take TAKE.bvh ... (--help)\n"
    "                         [--configurations full,paper,no-rbm,...] [--threads N]\n"
    "                         [--features SET] [--triplets neighbours|uniform]\n"
    "                         [--prior euclidean|zero] [--inner-folds N] [--c-grid LIST]\n"
    "                         [--k-grid LIST] [--epochs N] [--hidden N] [--c C] ...\n"
    "                         [--format text|json] [--svg PATH] [--estimates PATH]\n"
    "                         [--grid [--grid-axis hidden] [--grid-values 50,100,...]\n"
    "                          [--grid-svg PATH]] [--no-record]\n\n"
    "Gesture estimation (Mousas & Anagnostopoulos 2017, Sect. 6): every held-out segment gets the\n"
    "gesture of its nearest training segment of the same phase under the metric trained without\n"
    "it. Protocols: loto (leave one take out; default), loo (leave one segment out, as the paper;\n"
    "one model per segment), kfold (--folds K folds of whole takes), groups (one group of takes\n"
    "held out per fold: the first capture group of --group-pattern in the take name).\n"
    "Configurations: full (the default model of motiondb index), paper (69 features, RBM,\n"
    "uniform triplets, the paper's regularizer), no-rbm, jorg2012 (wrist position/orientation,\n"
    "two-phase segments, equal weights), euclidean (69 standardized features, equal weights),\n"
    "euclidean-extended (full's features, equal weights). Segments are matched with the same hand\n"
    "only unless --any-hand. C and k are chosen by cross-validation inside each training part.\n"
    "Results go to stdout and, unless --no-record, one evaluation row per configuration.";

int usage_error(const std::string& message, const po::options_description& options) {
  std::cerr << "motiondb: " << message << "\n\n" << kUsage << "\n\n" << options << "\n";
  return kExitUsage;
}


// Writes to PATH.tmp, then renames over PATH.
Status write_file(const std::filesystem::path& path, const std::string& contents) {
  return write_file_atomically(path, contents);
}

struct TrainingFlags {
  int epochs, hidden, batch_size, max_iterations, min_phase_segments, inner_folds, targets;
  long long max_triplets;
  double c, lr1, lr2, momentum, cost, tolerance, feature_clip;
  std::string features, triplets, prior, c_grid, k_grid;
};

Result<ModelSpec> training_spec(const TrainingFlags& flags) {
  ModelSpec spec = default_model_spec();
  auto bad = [](const std::string& what) {
    return Error(ErrorCode::kInvalidInput, "evaluate", what);
  };
  if (flags.epochs < 1) return bad("--epochs must be at least 1");
  if (flags.hidden < 1 || flags.hidden > Rbm::kMaxUnits) return bad("--hidden out of range");
  if (flags.batch_size < 1) return bad("--batch-size must be at least 1");
  if (flags.max_triplets < 1) return bad("--max-triplets must be at least 1");
  if (!(flags.c > 0) || !std::isfinite(flags.c)) return bad("--c must be positive");
  if (!(flags.lr1 > 0) || !(flags.lr2 > 0)) return bad("--lr1 and --lr2 must be positive");
  if (flags.momentum < 0 || flags.momentum >= 1) return bad("--momentum must be in [0, 1)");
  if (flags.cost < 0) return bad("--cost must not be negative");
  if (!(flags.tolerance > 0)) return bad("--tolerance must be positive");
  if (flags.max_iterations < 1) return bad("--max-iterations must be at least 1");
  if (flags.min_phase_segments < 1) return bad("--min-phase-segments must be at least 1");
  if (!(flags.feature_clip >= 0) || !std::isfinite(flags.feature_clip)) {
    return bad("--feature-clip must be >= 0");
  }
  spec.feature_clip = flags.feature_clip;
  spec.rbm.epochs = flags.epochs;
  spec.rbm.hidden = flags.hidden;
  spec.rbm.batch_size = flags.batch_size;
  spec.rbm.weight_learning_rate = flags.lr1;
  spec.rbm.bias_learning_rate = flags.lr2;
  spec.rbm.momentum = flags.momentum;
  spec.rbm.weight_cost = flags.cost;
  spec.metric.c = flags.c;
  spec.metric.tolerance = flags.tolerance;
  spec.metric.max_iterations = flags.max_iterations;
  spec.triplets.max_triplets = flags.max_triplets;
  spec.min_phase_segments = flags.min_phase_segments;
  MOTIONDB_TRY(spec.feature_set, parse_feature_set(flags.features));
  if (spec.feature_set == FeatureSet::kJorgWrist) {
    return bad("--features: jorg_wrist is the jorg2012 configuration's, not a learned model's");
  }
  MOTIONDB_TRY(spec.triplet_rule, parse_triplet_rule(flags.triplets));
  MOTIONDB_TRY(spec.prior, parse_weight_prior(flags.prior));
  spec.inner_folds = flags.inner_folds;
  spec.targets = flags.targets;
  MOTIONDB_TRY(const std::vector<double> c_grid, parse_number_list(flags.c_grid, "--c-grid"));
  MOTIONDB_TRY(const std::vector<double> k_grid, parse_number_list(flags.k_grid, "--k-grid"));
  spec.c_grid = c_grid;
  spec.k_grid.clear();
  for (double k : k_grid) {
    if (k != std::floor(k) || k < 1 || k > 1000) return bad("--k-grid values are whole numbers >= 1");
    spec.k_grid.push_back(static_cast<int>(k));
  }
  MOTIONDB_TRY_STATUS(spec.validate());
  return spec;
}


// Loads each data set a configuration needs, once.
class DataSets {
 public:
  explicit DataSets(const Store& store) : store_(store) {}
  Result<const EvaluationData*> get(const ModelSpec& spec) {
    const auto key = std::make_pair(static_cast<int>(spec.feature_set), static_cast<int>(spec.scheme));
    auto it = sets_.find(key);
    if (it == sets_.end()) {
      MOTIONDB_TRY(EvaluationData data,
                   load_evaluation_data(store_, spec.feature_set, spec.scheme));
      it = sets_.emplace(key, std::move(data)).first;
    }
    return &it->second;
  }
  std::vector<DataSummary> summaries() const {
    std::vector<DataSummary> out;
    for (const auto& [key, data] : sets_) out.push_back(summarize(data));
    return out;
  }

 private:
  const Store& store_;
  std::map<std::pair<int, int>, EvaluationData> sets_;
};

EvaluationOptions with_progress(EvaluationOptions options, Progress* progress) {
  options.on_fold = [progress](int done, int) { progress->update(static_cast<std::size_t>(done)); };
  return options;
}

Result<int> fold_count(const EvaluationData& data, const EvaluationOptions& options) {
  std::vector<int> groups;
  if (!options.group_pattern.empty()) {
    MOTIONDB_TRY(groups, row_groups(data, options.group_pattern));
  }
  MOTIONDB_TRY(const auto folds, make_folds(data, options.protocol, options.folds, groups));
  return static_cast<int>(folds.size());
}

}  // namespace

int run_evaluate(const std::vector<std::string>& args) {
  if (wants_finger_protocol(args)) return run_finger_evaluate(args);
  std::string db, protocol_text, configurations_text, format, svg_path, grid_svg_path,
      estimates_path, grid_axis_text, grid_values_text, group_pattern;
  int folds = 0, threads = 1;
  unsigned long long seed = 1;
  bool grid = false, no_record = false, match_hand_flag = false, any_hand = false;
  TrainingFlags flags{};
  const ModelSpec defaults = default_model_spec();
  const int default_threads =
      std::max(1, static_cast<int>(std::thread::hardware_concurrency()));

  po::options_description options("evaluate options");
  options.add_options()("help,h", "print this help")(
      "db", po::value<std::string>(&db)->required()->value_name("FILE"), "the store")(
      "protocol", po::value<std::string>(&protocol_text)->value_name("P"),
      "loto (default), loo, kfold or groups")(
      "group-pattern", po::value<std::string>(&group_pattern)->value_name("RE"),
      "the first capture group of RE in a take's name is its group (needed by --protocol "
      "groups; with another protocol, target neighbours and inner folds use the groups)")(
      "folds", po::value<int>(&folds)->value_name("K"),
      "K folds of whole takes, stratified by gesture (implies --protocol kfold)")(
      "configurations",
      po::value<std::string>(&configurations_text)
          ->default_value("full,paper,no-rbm,jorg2012,euclidean,euclidean-extended")
          ->value_name("LIST"),
      "comma-separated; the first is the confusion matrix's, the second goes in parentheses")(
      "threads", po::value<int>(&threads)->default_value(default_threads)->value_name("N"),
      "folds trained at once (results do not depend on it)")(
      "match-hand", po::bool_switch(&match_hand_flag),
      "match a segment only with training segments of the same hand, and learn the metric "
      "from same-hand triplets (the default)")(
      "any-hand", po::bool_switch(&any_hand),
      "match segments of either hand, with triplets of mixed hands (the paper's search)")(
      "features",
      po::value<std::string>(&flags.features)
          ->default_value(feature_set_name(defaults.feature_set))
          ->value_name("SET"),
      "features of full and no-rbm: paper69, paper69+context, paper69+context+wrist_pose")(
      "triplets",
      po::value<std::string>(&flags.triplets)
          ->default_value(triplet_rule_name(defaults.triplet_rule))
          ->value_name("RULE"),
      "triplets of full and no-rbm: neighbours (target neighbours) or uniform (the paper's)")(
      "prior",
      po::value<std::string>(&flags.prior)
          ->default_value(weight_prior_name(defaults.prior))
          ->value_name("P"),
      "regularizer of full and no-rbm: euclidean (1/2 |a - 1|^2) or zero (the paper's 1/2 |a|^2)")(
      "inner-folds",
      po::value<int>(&flags.inner_folds)->default_value(defaults.inner_folds)->value_name("N"),
      "choose C (and k) per phase by N-fold grouped cross-validation inside each training "
      "part (0: --c and --targets as given)")(
      "c-grid",
      po::value<std::string>(&flags.c_grid)
          ->default_value(number_list_text(defaults.c_grid))
          ->value_name("LIST"),
      "C values the inner cross-validation tries")(
      "k-grid",
      po::value<std::string>(&flags.k_grid)
          ->default_value([&] {
            std::vector<double> ks(defaults.k_grid.begin(), defaults.k_grid.end());
            return number_list_text(ks);
          }())
          ->value_name("LIST"),
      "target-neighbour counts the inner cross-validation tries")(
      "targets", po::value<int>(&flags.targets)->default_value(defaults.targets)->value_name("K"),
      "target neighbours per reference when --inner-folds 0")(
      "seed", po::value<unsigned long long>(&seed)->default_value(1)->value_name("S"),
      "fold f trains with seeds derived from (S, f)")(
      "epochs", po::value<int>(&flags.epochs)->default_value(defaults.rbm.epochs)->value_name("N"),
      "RBM epochs")(
      "hidden", po::value<int>(&flags.hidden)->default_value(defaults.rbm.hidden)->value_name("N"),
      "RBM hidden units (hidNum)")(
      "batch-size",
      po::value<int>(&flags.batch_size)->default_value(defaults.rbm.batch_size)->value_name("N"),
      "RBM mini-batch rows")(
      "lr1",
      po::value<double>(&flags.lr1)->default_value(defaults.rbm.weight_learning_rate)->value_name("X"),
      "RBM weight learning rate")(
      "lr2",
      po::value<double>(&flags.lr2)->default_value(defaults.rbm.bias_learning_rate)->value_name("X"),
      "RBM bias learning rate")(
      "momentum",
      po::value<double>(&flags.momentum)->default_value(defaults.rbm.momentum)->value_name("X"),
      "RBM momentum")(
      "cost",
      po::value<double>(&flags.cost)->default_value(defaults.rbm.weight_cost)->value_name("X"),
      "RBM weight decay")(
      "max-triplets",
      po::value<long long>(&flags.max_triplets)
          ->default_value(defaults.triplets.max_triplets)
          ->value_name("N"),
      "triplets per phase for the SVM")(
      "c", po::value<double>(&flags.c)->default_value(defaults.metric.c)->value_name("C"),
      "SVM C (Eq. 14)")(
      "tolerance",
      po::value<double>(&flags.tolerance)->default_value(defaults.metric.tolerance)->value_name("X"),
      "SVM stopping rule: certified relative weight error sqrt(2 gap) / |a|")(
      "feature-clip",
      po::value<double>(&flags.feature_clip)->default_value(defaults.feature_clip)->value_name("K"),
      "clip standardized features to [-K, K] for full and no-rbm (0: no clipping)")(
      "max-iterations",
      po::value<int>(&flags.max_iterations)
          ->default_value(defaults.metric.max_iterations)
          ->value_name("N"),
      "SVM passes")(
      "min-phase-segments",
      po::value<int>(&flags.min_phase_segments)
          ->default_value(defaults.min_phase_segments)
          ->value_name("N"),
      "fewer training segments of a phase: no learned weights for it")(
      "format", po::value<std::string>(&format)->default_value("text")->value_name("F"),
      "text or json")(
      "svg", po::value<std::string>(&svg_path)->value_name("PATH"),
      "write the confusion matrix (Fig. 4) as SVG")(
      "estimates", po::value<std::string>(&estimates_path)->value_name("PATH"),
      "write every segment's estimate as TSV")(
      "grid", po::bool_switch(&grid), "also sweep one RBM setting for the first configuration")(
      "grid-axis", po::value<std::string>(&grid_axis_text)->default_value("hidden")->value_name("A"),
      "hidden, lr1, lr2, momentum or cost")(
      "grid-values", po::value<std::string>(&grid_values_text)->value_name("LIST"),
      "comma-separated (default: the paper's Table 2 values of the axis)")(
      "grid-svg", po::value<std::string>(&grid_svg_path)->value_name("PATH"),
      "write accuracy against the grid axis (Fig. 3) as SVG")(
      "no-record", po::bool_switch(&no_record), "do not write evaluation rows to the store");
  po::variables_map vm;
  int exit_code = kExitOk;
  if (!parse_command_line(args, kUsage, options, nullptr, &vm, &exit_code)) return exit_code;

  Protocol protocol = Protocol::kLeaveOneTakeOut;
  if (vm.count("protocol")) {
    auto parsed = parse_protocol(protocol_text);
    if (!parsed.ok()) return usage_error(parsed.error().what(), options);
    protocol = parsed.value();
  } else if (vm.count("folds")) {
    protocol = Protocol::kTakeFolds;
  }
  if (protocol == Protocol::kGroups && group_pattern.empty()) {
    return usage_error("--protocol groups needs --group-pattern RE", options);
  }
  if (match_hand_flag && any_hand) {
    return usage_error("--match-hand and --any-hand exclude each other", options);
  }
  const bool match_hand = !any_hand;
  if (protocol == Protocol::kTakeFolds && !vm.count("folds")) {
    return usage_error("--protocol kfold needs --folds K", options);
  }
  if (protocol != Protocol::kTakeFolds && vm.count("folds")) {
    return usage_error(std::string("--folds does not apply to --protocol ") +
                           protocol_name(protocol),
                       options);
  }
  if (format != "text" && format != "json") return usage_error("--format is text or json", options);
  if (threads < 1) return usage_error("--threads must be at least 1", options);
  auto base = training_spec(flags);
  if (!base.ok()) return usage_error(base.error().what(), options);

  std::vector<Configuration> configurations;
  for (const std::string& name : split_list(configurations_text)) {
    auto configuration = standard_configuration(name, base.value());
    if (!configuration.ok()) return usage_error(configuration.error().what(), options);
    configurations.push_back(configuration.value());
  }
  if (configurations.empty()) return usage_error("no configurations", options);
  std::optional<GridAxis> grid_axis;
  std::vector<double> grid_values;
  if (grid) {
    auto axis = parse_grid_axis(grid_axis_text);
    if (!axis.ok()) return usage_error(axis.error().what(), options);
    grid_axis = axis.value();
    if (vm.count("grid-values")) {
      auto values = parse_number_list(grid_values_text, "--grid-values");
      if (!values.ok()) return usage_error(values.error().to_string(), options);
      grid_values = values.value();
    } else {
      grid_values = paper_grid_values(*grid_axis);
    }
    if (!configurations.front().spec.use_rbm) {
      return usage_error("--grid sweeps the first configuration, which must use the RBM", options);
    }
  } else if (!grid_svg_path.empty()) {
    return usage_error("--grid-svg needs --grid", options);
  }

  StoreOptions store_options;
  store_options.create_if_missing = false;
  store_options.read_only = no_record;
  auto store = Store::open(db, store_options);
  if (!store.ok()) return report(store.error());

  EvaluationOptions evaluation;
  evaluation.protocol = protocol;
  evaluation.folds = protocol == Protocol::kTakeFolds ? folds : 0;
  evaluation.threads = threads;
  evaluation.seed = seed;
  evaluation.match_hand = match_hand;
  evaluation.group_pattern = group_pattern;

  EvaluationReport result;
  result.store = db;
  result.protocol = protocol;
  result.folds = evaluation.folds;
  result.threads = threads;
  result.seed = seed;
  result.match_hand = match_hand;
  result.base = base.value();
  DataSets data_sets(store.value());
  std::map<std::string, const EvaluationData*> data_of;
  for (const Configuration& configuration : configurations) {
    auto data = data_sets.get(configuration.spec);
    if (!data.ok()) return report(data.error());
    data_of[configuration.name] = data.value();
    auto total = fold_count(*data.value(), evaluation);
    if (!total.ok()) return report(total.error());
    Progress progress("evaluating " + configuration.name,
                      static_cast<std::size_t>(total.value()));
    auto outcome = evaluate_configuration(*data.value(), configuration.name, configuration.spec,
                                          with_progress(evaluation, &progress));
    progress.finish();
    if (!outcome.ok()) return report(outcome.error());
    std::cerr << configuration.name << ": accuracy " << outcome.value().segments.accuracy()
              << ", take vote " << outcome.value().takes.accuracy() << " ("
              << outcome.value().wall_seconds << " s)\n";
    result.configurations.push_back(std::move(outcome).value());
  }
  if (grid_axis.has_value()) {
    const Configuration& swept = configurations.front();
    const EvaluationData& data = *data_of[swept.name];
    GridResult sweep;
    sweep.axis = *grid_axis;
    sweep.configuration = swept.name;
    for (double value : grid_values) {
      auto spec = with_grid_value(swept.spec, *grid_axis, value);
      if (!spec.ok()) return usage_error(spec.error().what(), options);
      auto total = fold_count(data, evaluation);
      if (!total.ok()) return report(total.error());
      Progress progress("grid " + std::string(grid_axis_name(*grid_axis)) + " " +
                            std::to_string(value),
                        static_cast<std::size_t>(total.value()));
      auto one = run_grid(data, Configuration{swept.name, spec.value()}, *grid_axis, {value},
                          with_progress(evaluation, &progress));
      progress.finish();
      if (!one.ok()) return report(one.error());
      std::cerr << one.value().results.front().name << ": accuracy "
                << one.value().results.front().segments.accuracy() << " ("
                << one.value().results.front().wall_seconds << " s)\n";
      sweep.values.push_back(value);
      sweep.results.push_back(std::move(one.value().results.front()));
    }
    result.grid = std::move(sweep);
  }
  result.data = data_sets.summaries();

  std::cout << (format == "json" ? report_json(result) : report_text(result)) << std::flush;

  const ConfigurationResult& primary = result.configurations.front();
  const ConfigurationResult* secondary =
      result.configurations.size() > 1 ? &result.configurations[1] : nullptr;
  if (!svg_path.empty()) {
    std::string title = "Gesture estimation, " + primary.name;
    if (secondary != nullptr) title += " (" + secondary->name + ")";
    title += std::string(", ") + protocol_name(protocol);
    const Status written = write_file(svg_path, confusion_svg(primary, secondary, title));
    if (!written.ok()) return report(written.error());
  }
  if (!grid_svg_path.empty() && result.grid.has_value()) {
    std::vector<std::pair<std::string, double>> references;
    for (const ConfigurationResult& r : result.configurations) {
      references.emplace_back(r.name, r.segments.accuracy());
    }
    const Status written =
        write_file(grid_svg_path, grid_svg(*result.grid, references,
                                           "Estimation rate against " +
                                               std::string(grid_axis_name(*grid_axis)) + ", " +
                                               protocol_name(protocol)));
    if (!written.ok()) return report(written.error());
  }
  if (!estimates_path.empty()) {
    std::string tsv;
    for (const ConfigurationResult& r : result.configurations) {
      const std::string part = estimates_tsv(*data_of[r.name], r);
      tsv += tsv.empty() ? part : part.substr(part.find('\n') + 1);
    }
    const Status written = write_file(estimates_path, tsv);
    if (!written.ok()) return report(written.error());
  }
  if (!no_record) {
    auto transaction = store.value().begin();
    if (!transaction.ok()) return report(transaction.error());
    std::vector<const ConfigurationResult*> rows;
    for (const ConfigurationResult& r : result.configurations) rows.push_back(&r);
    if (result.grid.has_value()) {
      for (const ConfigurationResult& r : result.grid->results) rows.push_back(&r);
    }
    for (const ConfigurationResult* r : rows) {
      auto id = store.value().insert_evaluation(evaluation_record(*r));
      if (!id.ok()) return report(id.error());
    }
    const Status committed = transaction.value().commit();
    if (!committed.ok()) return report(committed.error());
  }
  return kExitOk;
}

}  // namespace motiondb::cli
