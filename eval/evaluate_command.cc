#include "eval/evaluate_command.h"

#include <algorithm>
#include <iostream>
#include <memory>
#include <optional>
#include <thread>

#include "cli/command.h"
#include "cli/model_spec_options.h"
#include "motiondb/eval/evaluation.h"
#include "motiondb/eval/evaluation_run.h"
#include "motiondb/eval/evaluation_shots.h"
#include "motiondb/file_io.h"
#include "motiondb/store.h"

namespace motiondb::cli {
namespace {

namespace po = boost::program_options;

constexpr const char* kUsage =
    "usage: motiondb evaluate --db FILE [--protocol loto|loo|kfold|groups|shots] [--folds K]\n"
    "                         [--group-pattern RE] [--shots N] [--any-hand]\n"
    "                         [--configurations full,paper,no-rbm,...] [--threads N]\n"
    "                         [--set KEY=VALUE ...]\n"
    "                         [--format text|json] [--svg PATH] [--estimates PATH]\n"
    "                         [--grid [--grid-axis hidden] [--grid-values 50,100,...]\n"
    "                          [--grid-svg PATH]] [--no-record]\n\n"
    "Gesture estimation (Mousas & Anagnostopoulos 2017, Sect. 6): every held-out segment gets the\n"
    "gesture of its nearest training segment of the same phase under the metric trained without\n"
    "it. Protocols: loto (leave one take out; default), loo (leave one segment out, as the paper;\n"
    "one model per segment), kfold (--folds K folds of whole takes), groups (one group of takes\n"
    "held out per fold: the first capture group of --group-pattern in the take name), shots (a\n"
    "store of --shots N takes per gesture of one group, queried with every take of the others;\n"
    "configurations full, segment-knn, jorg2012, euclidean, instances-unweighted).\n"
    "Each configuration is a preset (listed below) applied to the default model with the --set\n"
    "settings; the preset's own settings win. Segments are matched with the same hand only unless\n"
    "--any-hand. C and k are chosen by cross-validation inside each training part. Results go to\n"
    "stdout and, unless --no-record, one evaluation row per configuration. Finger accuracy is\n"
    "`motiondb evaluate-fingers`.";

struct EvaluateFlags {
  std::string db, protocol, configurations, format, svg, grid_svg, estimates, grid_axis,
      grid_values, group_pattern;
  int folds = 0, threads = 1, shots = 1;
  unsigned long long seed = 1;
  bool grid = false, no_record = false, any_hand = false;
  std::vector<std::string> settings;
};

// The compared presets, comma-separated: the default of --configurations.
std::string compared_configurations() {
  std::string out;
  for (const ModelPreset& preset : model_presets()) {
    if (preset.compared) out += (out.empty() ? "" : ",") + std::string(preset.name);
  }
  return out;
}

void add_evaluate_options(po::options_description* options, EvaluateFlags* f) {
  const int default_threads = std::max(1, static_cast<int>(std::thread::hardware_concurrency()));
  // clang-format off
  options->add_options()
      ("help,h", "print this help")
      ("db", po::value(&f->db)->required()->value_name("FILE"), "the store")
      ("protocol", po::value(&f->protocol)->value_name("P"),
       "loto (default), loo, kfold, groups or shots")
      ("shots", po::value(&f->shots)->value_name("N"),
       "--protocol shots: takes per gesture in each fold's store (default 1)")
      ("group-pattern", po::value(&f->group_pattern)->value_name("RE"),
       "the first capture group of RE in a take's name is its group (needed by --protocol "
       "groups; with another protocol, target neighbours and inner folds use the groups)")
      ("folds", po::value(&f->folds)->value_name("K"),
       "K folds of whole takes, stratified by gesture (implies --protocol kfold)")
      ("configurations", po::value(&f->configurations)
           ->default_value(compared_configurations())->value_name("LIST"),
       "comma-separated presets; the first is the confusion matrix's, the second goes in "
       "parentheses")
      ("threads", po::value(&f->threads)->default_value(default_threads)->value_name("N"),
       "folds trained at once (results do not depend on it)")
      ("any-hand", po::bool_switch(&f->any_hand),
       "match segments of either hand, with triplets of mixed hands (the paper's search; by "
       "default a segment matches, and the metric learns from, the same hand only)")
      ("seed", po::value(&f->seed)->default_value(1)->value_name("S"),
       "fold f trains with seeds derived from (S, f)")
      ("format", po::value(&f->format)->default_value("text")->value_name("F"), "text or json")
      ("svg", po::value(&f->svg)->value_name("PATH"), "write the confusion matrix (Fig. 4) as SVG")
      ("estimates", po::value(&f->estimates)->value_name("PATH"),
       "write every segment's estimate as TSV")
      ("grid", po::bool_switch(&f->grid), "also sweep one RBM setting for the first configuration")
      ("grid-axis", po::value(&f->grid_axis)->default_value("hidden")->value_name("A"),
       "hidden, lr1, lr2, momentum or cost")
      ("grid-values", po::value(&f->grid_values)->value_name("LIST"),
       "comma-separated (default: the paper's Table 2 values of the axis)")
      ("grid-svg", po::value(&f->grid_svg)->value_name("PATH"),
       "write accuracy against the grid axis (Fig. 3) as SVG")
      ("no-record", po::bool_switch(&f->no_record), "do not write evaluation rows to the store");
  // clang-format on
  add_model_spec_options(options, &f->settings);
}

Result<Protocol> chosen_protocol(const EvaluateFlags& f, const po::variables_map& vm) {
  Protocol protocol = Protocol::kLeaveOneTakeOut;
  if (f.protocol == "fingers" || f.protocol == "fingers-loto") {
    return Error(
        ErrorCode::kInvalidInput, "",
        "finger accuracy is `motiondb evaluate-fingers` (--take, --query-takes or --loto)");
  }
  if (vm.count("protocol")) {
    MOTIONDB_TRY(protocol, parse_protocol(f.protocol));
  } else if (vm.count("folds")) {
    protocol = Protocol::kTakeFolds;
  }
  auto bad = [](const std::string& what) { return Error(ErrorCode::kInvalidInput, "", what); };
  if ((protocol == Protocol::kGroups || protocol == Protocol::kShots) && f.group_pattern.empty()) {
    return bad(std::string("--protocol ") + protocol_name(protocol) + " needs --group-pattern RE");
  }
  if (protocol != Protocol::kShots && vm.count("shots")) {
    return bad("--shots applies to --protocol shots only");
  }
  if (f.shots < 1) return bad("--shots must be at least 1");
  if (protocol == Protocol::kTakeFolds && !vm.count("folds")) {
    return bad("--protocol kfold needs --folds K");
  }
  if (protocol != Protocol::kTakeFolds && vm.count("folds")) {
    return bad(std::string("--folds does not apply to --protocol ") + protocol_name(protocol));
  }
  return protocol;
}

Status add_grid(const EvaluateFlags& f, const po::variables_map& vm, EvaluationRequest* request) {
  if (!f.grid) {
    if (!f.grid_svg.empty()) return Error(ErrorCode::kInvalidInput, "", "--grid-svg needs --grid");
    return Status();
  }
  MOTIONDB_TRY(const GridAxis axis, parse_grid_axis(f.grid_axis));
  request->grid_axis = axis;
  if (vm.count("grid-values")) {
    const Result<std::vector<double>> values = parse_number_list(f.grid_values, "--grid-values");
    // Printed with its flag.
    if (!values.ok()) return Error(ErrorCode::kInvalidInput, "", values.error().to_string());
    request->grid_values = values.value();
  } else {
    request->grid_values = paper_grid_values(axis);
  }
  return Status();
}

// The request the options ask for; kInvalidInput with the usage error's message.
Result<EvaluationRequest> make_request(const EvaluateFlags& f, const po::variables_map& vm) {
  EvaluationRequest request;
  MOTIONDB_TRY(request.options.protocol, chosen_protocol(f, vm));
  if (f.format != "text" && f.format != "json") {
    return Error(ErrorCode::kInvalidInput, "", "--format is text or json");
  }
  if (f.threads < 1) return Error(ErrorCode::kInvalidInput, "", "--threads must be at least 1");
  MOTIONDB_TRY_STATUS(apply_model_spec_settings(f.settings, &request.base));
  // The shots protocol names its own configurations (run_shots).
  const std::string names =
      request.options.protocol == Protocol::kShots ? std::string("full") : f.configurations;
  for (const std::string& name : split_list(names)) {
    MOTIONDB_TRY(Configuration configuration, standard_configuration(name, request.base));
    request.configurations.push_back(std::move(configuration));
  }
  MOTIONDB_TRY_STATUS(add_grid(f, vm, &request));
  MOTIONDB_TRY_STATUS(check_evaluation_request(request));
  EvaluationOptions& options = request.options;
  options.folds = options.protocol == Protocol::kTakeFolds ? f.folds : 0;
  options.threads = f.threads;
  options.seed = f.seed;
  options.match_hand = !f.any_hand;
  options.group_pattern = f.group_pattern;
  return request;
}

// A progress bar per configuration and grid point, and one line on stderr when it is done.
EvaluationCallbacks progress_callbacks(std::optional<GridAxis> axis,
                                       std::unique_ptr<Progress>* progress) {
  EvaluationCallbacks callbacks;
  callbacks.on_start = [axis, progress](const EvaluationStep& step) {
    const std::string label =
        step.grid_value.has_value() && axis.has_value()
            ? "grid " + std::string(grid_axis_name(*axis)) + " " + std::to_string(*step.grid_value)
            : "evaluating " + step.configuration;
    *progress = std::make_unique<Progress>(label, static_cast<std::size_t>(step.folds));
  };
  callbacks.on_fold = [progress](int done, int) {
    (*progress)->update(static_cast<std::size_t>(done));
  };
  callbacks.on_result = [progress](const EvaluationStep& step, const ConfigurationResult& r) {
    (*progress)->finish();
    if (step.grid_value.has_value()) {
      std::cerr << r.name << ": accuracy " << r.segments.accuracy() << " (" << r.wall_seconds
                << " s)\n";
    } else {
      std::cerr << r.name << ": accuracy " << r.segments.accuracy() << ", take vote "
                << r.takes.accuracy() << " (" << r.wall_seconds << " s)\n";
    }
  };
  return callbacks;
}

// --svg, --grid-svg and --estimates.
Status write_files(const EvaluateFlags& f, const EvaluationRun& run) {
  const EvaluationReport& result = run.report;
  const ConfigurationResult& primary = result.configurations.front();
  const ConfigurationResult* secondary =
      result.configurations.size() > 1 ? &result.configurations[1] : nullptr;
  const std::string protocol = protocol_name(result.protocol);
  if (!f.svg.empty()) {
    std::string title = "Gesture estimation, " + primary.name;
    if (secondary != nullptr) title += " (" + secondary->name + ")";
    title += ", " + protocol;
    MOTIONDB_TRY_STATUS(write_file_atomically(f.svg, confusion_svg(primary, secondary, title)));
  }
  if (!f.grid_svg.empty() && result.grid.has_value()) {
    std::vector<std::pair<std::string, double>> references;
    for (const ConfigurationResult& r : result.configurations) {
      references.emplace_back(r.name, r.segments.accuracy());
    }
    const std::string title = "Estimation rate against " +
                              std::string(grid_axis_name(result.grid->axis)) + ", " + protocol;
    MOTIONDB_TRY_STATUS(
        write_file_atomically(f.grid_svg, grid_svg(*result.grid, references, title)));
  }
  if (!f.estimates.empty()) {
    MOTIONDB_TRY_STATUS(write_file_atomically(f.estimates, run_estimates_tsv(run)));
  }
  return Status();
}

// --protocol shots: evaluate_shots with the configurations asked for (all five by default).
int run_shots(const EvaluateFlags& f, const po::variables_map& vm, const EvaluationRequest& request,
              Store* store) {
  ShotsOptions options;
  options.shots = f.shots;
  options.group_pattern = f.group_pattern;
  options.match_hand = !f.any_hand;
  options.seed = f.seed;
  if (const char* w = std::getenv("MOTIONDB_VOTE_WEIGHT"))
    options.instances.vote_weight = std::atof(w);
  std::vector<ShotsConfiguration> configurations = shots_configurations(request.base);
  if (vm.count("configurations") && !vm["configurations"].defaulted()) {
    std::vector<ShotsConfiguration> chosen;
    for (const std::string& name : split_list(f.configurations)) {
      const auto found = std::find_if(configurations.begin(), configurations.end(),
                                      [&](const ShotsConfiguration& c) { return c.name == name; });
      if (found == configurations.end()) {
        return usage_error("unknown shots configuration '" + name +
                           "' (full, segment-knn, jorg2012, euclidean, instances-unweighted)");
      }
      chosen.push_back(*found);
    }
    configurations = std::move(chosen);
  }
  std::unique_ptr<Progress> progress;
  options.on_fold = [&progress](int done, int total) {
    if (!progress) progress = std::make_unique<Progress>("evaluating", total);
    progress->update(static_cast<std::size_t>(done));
  };
  const Result<EvaluationReport> result = evaluate_shots(*store, configurations, options);
  if (progress) progress->finish();
  if (!result.ok()) return report(result.error());
  std::cout << (f.format == "json" ? report_json(result.value()) : report_text(result.value()))
            << std::flush;
  if (!f.no_record) {
    if (const Status recorded = record_evaluation(*store, result.value()); !recorded.ok()) {
      return report(recorded.error());
    }
  }
  return kExitOk;
}

}  // namespace

int run_evaluate(const std::vector<std::string>& args) {
  EvaluateFlags flags;
  po::options_description options("evaluate options");
  add_evaluate_options(&options, &flags);
  po::variables_map vm;
  int exit_code = kExitOk;
  const std::string epilogue =
      model_presets_help("configurations (--configurations LIST; the default: the first six):") +
      "\n" + model_spec_keys_help();
  if (!parse_command_line(args, kUsage, options, nullptr, &vm, &exit_code, epilogue)) {
    return exit_code;
  }
  const Result<EvaluationRequest> request = make_request(flags, vm);
  if (!request.ok()) return usage_error(request.error().what(), kUsage, options);

  Result<Store> store = Store::open(
      flags.db, flags.no_record ? StoreOptions::existing_read_only() : StoreOptions::existing());
  if (!store.ok()) return report(store.error());
  if (request.value().options.protocol == Protocol::kShots) {
    return run_shots(flags, vm, request.value(), &store.value());
  }
  std::unique_ptr<Progress> progress;
  const Result<EvaluationRun> run = evaluate_store(
      store.value(), request.value(), progress_callbacks(request.value().grid_axis, &progress));
  if (progress) progress->finish();
  if (!run.ok()) return report(run.error());

  const EvaluationReport& result = run.value().report;
  std::cout << (flags.format == "json" ? report_json(result) : report_text(result)) << std::flush;
  if (const Status written = write_files(flags, run.value()); !written.ok()) {
    return report(written.error());
  }
  if (!flags.no_record) {
    if (const Status recorded = record_evaluation(store.value(), result); !recorded.ok()) {
      return report(recorded.error());
    }
  }
  return kExitOk;
}

}  // namespace motiondb::cli
