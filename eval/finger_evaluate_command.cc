#include "eval/finger_evaluate_command.h"

#include <unistd.h>

#include <algorithm>
#include <filesystem>
#include <fstream>
#include <iostream>
#include <iterator>
#include <optional>
#include <sstream>
#include <system_error>
#include <vector>

#include "cli/command.h"
#include "cli/model_spec_options.h"
#include "motiondb/bvh.h"
#include "motiondb/eval/finger_evaluation.h"
#include "motiondb/file_io.h"
#include "motiondb/sha256.h"
#include "motiondb/store.h"

namespace motiondb::cli {

namespace po = boost::program_options;

namespace {

constexpr const char* kUsage =
    "usage: motiondb evaluate-fingers --db FILE --take TAKE.bvh [options]\n"
    "       motiondb evaluate-fingers --db FILE --query-takes A.bvh B.bvh ... [options]\n"
    "       motiondb evaluate-fingers --db FILE --loto [options]\n\n"
    "Finger accuracy on real data: the first --store-fraction of a real finger take goes into the\n"
    "store (--db, created if missing), the rest is held out and queried with its body motion "
    "only;\n"
    "the synthesized fingers are compared with the captured ones: geodesic joint-angle error of "
    "the\n"
    "moving finger joints (mean, p50, p90, p99) and fingertip error, liveliness (output / "
    "captured\n"
    "mean finger angular speed) and the largest step at the seams against the captured largest.\n"
    "Methods: default (what motiondb query does: the finger-motion model's retrieval, whole\n"
    "gestures along their alignments where the store's calibration trusts them, rests at their\n"
    "own speed, re-centred synthesis), segment-path (each segment's top k time-warped onto it),\n"
    "finger-neighbours, finger-rerank (the top k re-ranked by predicted finger error),\n"
    "finger-motion (candidates as they are), transfer (--model-from),\n"
    "euclidean; bounds: oracle-all, oracle-top-k; baselines: mean-pose, random-segment, jorg2012,\n"
    "frame-knn. --sweep adds 42 re-centring settings; --tradeoff-svg draws error against\n"
    "liveliness. Whole takes: --query-takes queries each take whole (body only) against the\n"
    "store's other takes, of any rig; --loto holds out each finger take of the store in turn; one\n"
    "report per take and the total. The models train with the finger-motion and finger-neighbours\n"
    "presets applied to the default model with the --set settings. doc/finger_evaluation.md.";

// What the command line asks for.
struct FingerEvaluateArgs {
  std::string db, take_path, model_from, methods_text, format, tradeoff_svg;
  std::vector<std::string> query_takes, synthesis, settings;
  bool loto = false;
  bool sweep = false;
  bool no_record = false;
  unsigned long long seed = 1;
  FingerEvaluationOptions evaluation;
};

void add_options(po::options_description* options, FingerEvaluateArgs* a) {
  // clang-format off
  options->add_options()
      ("help,h", "print this help")
      ("db", po::value(&a->db)->required()->value_name("FILE"),
       "the store: the take's first part is imported into it (created if missing); results are "
       "recorded in its evaluation table")
      ("take", po::value(&a->take_path)->value_name("BVH"),
       "a real finger take to split, e.g. ../shared/data/zeggs/067_Speech_2_x_1_0.bvh")
      ("query-takes", po::value(&a->query_takes)->multitoken()->value_name("BVH..."),
       "real finger takes queried whole against the store (which must not hold them)")
      ("loto", po::bool_switch(&a->loto),
       "hold out each finger take of the store in turn, queried against the others")
      ("store-fraction", number_value(&a->evaluation.store_fraction)->value_name("F"),
       "the first F of the take is the store, the rest is held out")
      ("k,k", po::value(&a->evaluation.k)->default_value(a->evaluation.k)->value_name("N"),
       "candidates per query segment")
      ("model-from", po::value(&a->model_from)->value_name("FILE"),
       "a labelled store whose newest model the transfer variant uses")
      ("methods", po::value(&a->methods_text)->value_name("LIST"),
       "comma-separated subset of the methods (default: all that apply)")
      ("synthesis", po::value(&a->synthesis)->composing()->value_name("KEY=VALUE"),
       "a synthesis setting of every method (repeatable; the keys are listed below; "
       "rest_correction=0 also carries the mean-pose and frame-knn baselines without it)")
      ("set", po::value(&a->settings)->composing()->value_name("KEY=VALUE"),
       "a model spec setting of every trained variant (repeatable; keys as `motiondb index "
       "--help` lists them)")
      ("same-hand", po::bool_switch(&a->evaluation.same_hand),
       "method variants: only candidates of the query segment's own hand")
      ("knn", po::value(&a->evaluation.knn_k)->default_value(a->evaluation.knn_k)->value_name("K"),
       "neighbours of the per-frame k-NN baseline")
      ("seed", po::value(&a->seed)->default_value(1)->value_name("S"),
       "seed of training and of the random-segment baseline")
      ("format", po::value(&a->format)->default_value("table")->value_name("F"), "table or json")
      ("no-record", po::bool_switch(&a->no_record), "do not write evaluation rows to the store")
      ("sweep", po::bool_switch(&a->sweep),
       "also synthesize the default model's candidates with a grid of re-centring settings "
       "(42: anchor weight x motion gain or match speed), one row each")
      ("tradeoff-svg", po::value(&a->tradeoff_svg)->value_name("SVG"),
       "write error against liveliness of every row (and setting) as an SVG with the Pareto front")
      ("allow-other-takes", po::bool_switch(&a->evaluation.allow_other_takes),
       "the store's other takes imported from the take's path are other data (else refused: "
       "they may hold the held-out frames); a take with the same bytes is refused always");
  // clang-format on
}

// The synthesis and model settings of the command line into a->evaluation; kInvalidInput naming
// the flag.
Status apply_settings(FingerEvaluateArgs* a) {
  for (const std::string& item : a->synthesis) {
    const Status applied = a->evaluation.synthesis.set(item);
    if (!applied.ok()) {
      return Error(ErrorCode::kInvalidInput, "",
                   "--synthesis " + item + ": " + applied.error().what());
    }
  }
  return apply_model_spec_settings(a->settings, &a->evaluation.spec);
}

// The usage errors of parsed arguments (exit code), or nothing; fills the methods, the settings,
// the seed and the sweep into a->evaluation.
std::optional<int> check_args(FingerEvaluateArgs* a, const po::options_description& options) {
  auto usage = [&](const std::string& message) { return usage_error(message, kUsage, options); };
  const int inputs =
      (a->take_path.empty() ? 0 : 1) + (a->query_takes.empty() ? 0 : 1) + (a->loto ? 1 : 0);
  if (inputs != 1) return usage("give one of --take, --query-takes and --loto");
  if (a->take_path.empty() && !a->tradeoff_svg.empty()) {
    return usage("--tradeoff-svg draws one take (--take)");
  }
  if (a->format != "table" && a->format != "json") return usage("--format is table or json");
  if (const Status applied = apply_settings(a); !applied.ok()) {
    return usage(applied.error().to_string());
  }
  if (const Status valid = a->evaluation.validate(); !valid.ok()) {
    return usage(valid.error().what());
  }
  a->evaluation.methods = split_list(a->methods_text);
  for (const std::string& name : a->evaluation.methods) {
    const auto& known = finger_evaluation_methods();
    if (std::find(known.begin(), known.end(), name) == known.end()) {
      return usage("unknown method '" + name + "'");
    }
  }
  a->evaluation.seed = a->seed;
  if (a->sweep) a->evaluation.sweep = synthesis_sweep(a->evaluation.synthesis);
  return std::nullopt;
}

// The path as `motiondb import` records it, so that a take imported from it is recognised.
std::string recorded_source(const std::string& take_path) {
  std::error_code ec;
  std::filesystem::path source = std::filesystem::weakly_canonical(take_path, ec);
  if (ec) source = std::filesystem::absolute(take_path, ec);
  if (ec) source = take_path;
  return source.string();
}

// The evaluation rows of the reports, in one transaction (none with --no-record).
int record(Store& store, const std::vector<FingerEvaluationReport>& reports,
           const FingerEvaluateArgs& a) {
  if (a.no_record) return kExitOk;
  auto transaction = store.begin();
  if (!transaction.ok()) return report(transaction.error());
  for (const FingerEvaluationReport& result : reports) {
    for (const EvaluationRecord& row : finger_evaluation_records(result)) {
      auto id = store.insert_evaluation(row);
      if (!id.ok()) return report(id.error());
    }
  }
  const Status committed = transaction.value().commit();
  if (!committed.ok()) return report(committed.error());
  return kExitOk;
}

// The SVG (if asked for), the report on stdout and the evaluation rows (unless --no-record).
int write_outputs(Store& store, const FingerEvaluationReport& result, const FingerEvaluateArgs& a) {
  if (!a.tradeoff_svg.empty()) {
    const Status written = write_file_atomically(a.tradeoff_svg, finger_tradeoff_svg(result));
    if (!written.ok()) return report(written.error());
  }
  std::cout << (a.format == "json" ? finger_report_json(result) : finger_report_text(result))
            << std::flush;
  return record(store, {result}, a);
}

// A finger take as read from its file.
struct TakeFile {
  Motion motion;
  std::string name, source, sha256;
};

Result<TakeFile> read_take(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  if (!in) return Error(ErrorCode::kNotFound, path, "cannot open the take");
  const std::string bytes((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
  MOTIONDB_TRY(Motion motion, parse_bvh(bytes, path));
  return TakeFile{std::move(motion), std::filesystem::path(path).stem().string(),
                  recorded_source(path), to_hex(sha256(bytes))};
}

// --query-takes and fingers-loto: one report per take and the total, then the rows.
int run_whole_takes(Store& store, const Store* labelled, const FingerEvaluateArgs& a) {
  FingerTakesReport takes;
  if (a.loto) {
    const bool terminal = ::isatty(STDERR_FILENO) != 0;
    auto progress = [&](const std::string& line) {
      if (terminal) std::cerr << "motiondb: fingers-loto " << line << "\n";
    };
    Result<FingerTakesReport> loto = evaluate_fingers_loto(
        store, a.evaluation, std::filesystem::temp_directory_path(), labelled, progress);
    if (!loto.ok()) return report(loto.error());
    takes = std::move(loto).value();
  } else {
    takes.protocol = "fingers-query-takes";
    for (const std::string& path : a.query_takes) {
      const Result<TakeFile> take = read_take(path);
      if (!take.ok()) return report(take.error());
      const TakeFile& t = take.value();
      Result<FingerEvaluationReport> one =
          evaluate_finger_take(store, t.motion, t.name, t.source, t.sha256, a.evaluation, labelled);
      if (!one.ok()) return report(one.error());
      takes.takes.push_back(std::move(one).value());
    }
    takes.total = finger_totals(takes.takes);
  }
  std::cout << (a.format == "json" ? finger_takes_json(takes) : finger_takes_text(takes))
            << std::flush;
  return record(store, takes.takes, a);
}

}  // namespace

int run_finger_evaluate(const std::vector<std::string>& args) {
  FingerEvaluateArgs a;
  po::options_description options("evaluate-fingers options");
  add_options(&options, &a);
  po::variables_map vm;
  int exit_code = kExitOk;
  const std::string epilogue = settings_help(
      "synthesis keys (--synthesis KEY=VALUE; defaults of the recommended synthesis):",
      SynthesisOptions{}.to_string());
  if (!parse_command_line(args, kUsage, options, nullptr, &vm, &exit_code, epilogue)) {
    return exit_code;
  }
  if (const std::optional<int> error = check_args(&a, options)) return *error;

  std::optional<Store> labelled;
  if (!a.model_from.empty()) {
    Result<Store> opened = Store::open(a.model_from, StoreOptions::existing_read_only());
    if (!opened.ok()) return report(opened.error());
    labelled = std::move(opened).value();
  }
  if (a.take_path.empty()) {
    // Whole takes are queried against a store that holds other takes already.
    Result<Store> store = Store::open(a.db, StoreOptions::existing());
    if (!store.ok()) return report(store.error());
    return run_whole_takes(store.value(), labelled ? &*labelled : nullptr, a);
  }
  const Result<TakeFile> take = read_take(a.take_path);
  if (!take.ok()) return report(take.error());
  Result<Store> store = Store::open(a.db, StoreOptions{});
  if (!store.ok()) return report(store.error());
  const TakeFile& t = take.value();
  const Result<FingerEvaluationReport> result =
      evaluate_fingers(store.value(), t.motion, t.name, t.source, t.sha256, a.evaluation,
                       labelled ? &*labelled : nullptr);
  if (!result.ok()) return report(result.error());
  return write_outputs(store.value(), result.value(), a);
}

}  // namespace motiondb::cli
