#include "query/query_command.h"

#include <cstdio>
#include <filesystem>
#include <iostream>
#include <map>
#include <optional>
#include <set>
#include <sstream>

#include "cli/command.h"
#include "motiondb/import.h"
#include "motiondb/query.h"

namespace motiondb::cli {

namespace fs = std::filesystem;
namespace po = boost::program_options;

namespace {

void print_json(const QueryResult& result, double frame_time) {
  std::cout << query_result_json(result, frame_time) << "\n";
}

void print_jsonl(const BatchItem& item) { std::cout << batch_item_json(item) + "\n" << std::flush; }

void print_tsv(const QueryResult& result) {
  std::cout << "hand\tphase\tfirst_frame\tlast_frame\trank\tdistance\tsegment_id\ttake\tgesture\t"
               "match_phase\tmatch_first\tmatch_last\n";
  for (const QuerySegment& s : result.segments) {
    for (const QueryMatch& q : s.matches) {
      std::printf("%s\t%s\t%d\t%d\t%d\t%.6g\t%lld\t%s\t%s\t%s\t%d\t%d\n", side_name(s.segment.hand),
                  phase_name(s.segment.phase), s.segment.first_frame, s.segment.last_frame, q.rank,
                  q.distance, static_cast<long long>(q.segment_id), q.take.c_str(),
                  q.gesture.value_or("").c_str(), phase_name(q.phase), q.first_frame, q.last_frame);
    }
  }
}

void print_table(const QueryResult& result, double frame_time) {
  for (const QuerySegment& s : result.segments) {
    std::printf("%-5s %-2s frames %5d-%-5d (%.2f-%.2f s)%s%s\n", side_name(s.segment.hand),
                phase_name(s.segment.phase), s.segment.first_frame, s.segment.last_frame,
                s.segment.first_frame * frame_time, (s.segment.last_frame + 1) * frame_time,
                s.note.empty() ? "" : "  ", s.note.c_str());
    for (const QueryMatch& q : s.matches) {
      std::printf("   %2d  %9.4f  segment %-7lld %-32s %-18s %-5s %s %d-%d\n", q.rank, q.distance,
                  static_cast<long long>(q.segment_id), q.take.c_str(),
                  q.gesture.value_or("-").c_str(), side_name(q.hand), phase_name(q.phase),
                  q.first_frame, q.last_frame);
    }
  }
  std::printf("gesture vote: %s\n", result.gesture_vote.value_or("(no labels)").c_str());
  if (!result.note.empty()) std::printf("note: %s\n", result.note.c_str());
}

// What run_query prints, besides the request.
struct QueryOutput {
  std::string format = "table";
  bool batch = false;  // several inputs, a folder or --out-dir: per-input headers and a summary
};

void print_item(const BatchItem& item, const QueryOutput& output) {
  if (output.format == "jsonl") print_jsonl(item);
  if (item.error) {
    std::cerr << "motiondb: " << item.error->to_string() << "\n";
    return;
  }
  if (output.batch && output.format == "table") std::printf("== %s\n", item.path.c_str());
  if (output.format == "json") print_json(item.result, item.frame_time);
  if (output.format == "tsv") print_tsv(item.result);
  if (output.format == "table") print_table(item.result, item.frame_time);
  std::fflush(stdout);
  if (!output.batch && !item.output.empty()) {
    std::fprintf(stderr, "wrote %s: %d joints, %d frames, fingers from %zu matched takes\n",
                 item.output.c_str(), item.output_joints, item.output_frames, item.source_takes);
  }
}

std::string progress_text(const BatchProgress& p) {
  const double rate = p.seconds > 0 ? static_cast<double>(p.segments) / p.seconds : 0;
  const double eta =
      p.done > 0 ? p.seconds * static_cast<double>(p.total - p.done) / static_cast<double>(p.done)
                 : 0;
  char text[96];
  std::snprintf(text, sizeof text, "%.0f segments/s, ETA %d:%02d%s", rate,
                static_cast<int>(eta) / 60, static_cast<int>(eta) % 60,
                p.failed > 0 ? (", " + std::to_string(p.failed) + " failed").c_str() : "");
  return text;
}

// The text options of `motiondb query`, as given.
struct QueryArgs {
  std::string db, index_dir, skeleton, rig_overrides, synthesize, out_dir;
  std::string hand = "both", match = "model";
  std::vector<std::string> bodies;
};

void add_query_options(po::options_description* options, QueryArgs* a, BatchQueryRequest* request,
                       QueryOutput* output) {
  QueryOptions& query = request->query;
  // clang-format off
  options->add_options()
      ("help,h", "show this help")
      ("db", po::value(&a->db)->required(), "the store (with indices: `motiondb index`)")
      ("index", po::value(&a->index_dir),
       "folder holding the index files (default: the paths recorded in the store)")
      ("body", po::value(&a->bodies),
       "BODY...: .bvh files, .amc files with --skeleton, or folders of them")
      ("skeleton", po::value(&a->skeleton), "the ASF skeleton of .amc queries")
      ("rig-overrides", po::value(&a->rig_overrides)->value_name("FILE"),
       "joint roles for rigs whose arms are not found by name (lines 'joint_name role')")
      ("k,k", po::value(&query.k)->default_value(5), "matches per query segment")
      ("hand", po::value(&a->hand)->default_value("both"), "left | right | both")
      ("format", po::value(&output->format)->default_value("table"),
       "table | json | tsv | jsonl (one JSON object per input)")
      ("exact", po::bool_switch(&query.exact), "rank by brute force (exact scan)")
      ("match", po::value(&a->match)->default_value("model"),
       "model | same-hand | any-hand: which store segments may match a query segment (model: "
       "same hand only when the model learned same-hand comparisons, the default)")
      ("synthesize", po::value(&a->synthesize), "one input: write it with synthesized fingers here")
      ("out-dir", po::value(&a->out_dir),
       "write each input with synthesized fingers here, as <its name>.bvh")
      ("force", po::bool_switch(&request->force), "replace existing outputs")
      ("threads", po::value(&request->threads)->default_value(1),
       "inputs queried in parallel (one shared index set)");
  // clang-format on
}

// The inputs and, with --synthesize or --out-dir, the outputs. Returns -1 to go on, or the exit
// code.
int resolve_files(const QueryArgs& a, BatchQueryRequest* request, QueryOutput* output) {
  if (!a.synthesize.empty() && !a.out_dir.empty()) {
    return usage_error("--synthesize (one input) and --out-dir (a batch) exclude each other");
  }
  const Result<std::vector<fs::path>> inputs =
      collect_take_files(std::vector<fs::path>(a.bodies.begin(), a.bodies.end()));
  if (!inputs.ok()) return report(inputs.error());
  request->inputs = inputs.value();
  output->batch =
      !a.out_dir.empty() || request->inputs.size() != a.bodies.size() || a.bodies.size() > 1;
  if (output->batch && !a.synthesize.empty())
    return usage_error("--synthesize takes one input; use --out-dir");
  if (output->batch && (output->format == "json" || output->format == "tsv")) {
    return usage_error("several inputs print --format table or jsonl");
  }
  if (!a.synthesize.empty()) {
    std::error_code ec;
    if (fs::equivalent(a.synthesize, request->inputs.front(), ec)) {
      return usage_error("--synthesize would overwrite the input " +
                         request->inputs.front().string());
    }
    request->outputs = {a.synthesize};
    request->force = true;  // --synthesize names its one file: it replaces it, as it always did
  }
  if (!a.out_dir.empty()) {
    std::error_code ec;
    fs::create_directories(a.out_dir, ec);
    if (!fs::is_directory(a.out_dir, ec)) {  // before any work, not once per input after it
      return report(
          Error(ErrorCode::kInvalidInput, a.out_dir,
                ec ? "--out-dir cannot be created: " + ec.message() : "--out-dir is not a folder"));
    }
    const Result<std::vector<fs::path>> outputs = batch_output_paths(request->inputs, a.out_dir);
    if (!outputs.ok()) return report(outputs.error());
    request->outputs = outputs.value();
  }
  return -1;
}

// Options -> request. Returns -1 to go on, or the exit code (help, usage error).
int parse_query_request(const std::vector<std::string>& args, BatchQueryRequest* request,
                        QueryOutput* output) {
  QueryArgs a;
  QueryOptions& query = request->query;
  po::options_description options("options");
  add_query_options(&options, &a, request, output);
  po::positional_options_description positional;
  positional.add("body", -1);
  int exit_code = kExitOk;
  po::variables_map vm;
  if (!parse_command_line(args, "usage: motiondb query --db FILE [options] BODY...", options,
                          &positional, &vm, &exit_code)) {
    return exit_code;
  }
  const std::map<std::string, std::optional<Side>> hands = {
      {"left", Side::kLeft}, {"right", Side::kRight}, {"both", std::nullopt}};
  const std::map<std::string, QueryOptions::HandMatch> matches = {
      {"model", QueryOptions::HandMatch::kModel},
      {"same-hand", QueryOptions::HandMatch::kSame},
      {"any-hand", QueryOptions::HandMatch::kAny}};
  const std::set<std::string> formats = {"table", "json", "tsv", "jsonl"};
  if (hands.count(a.hand) == 0)
    return usage_error("--hand must be left, right or both, not '" + a.hand + "'");
  if (matches.count(a.match) == 0) {
    return usage_error("--match must be model, same-hand or any-hand, not '" + a.match + "'");
  }
  if (formats.count(output->format) == 0) {
    return usage_error("--format must be table, json, tsv or jsonl, not '" + output->format + "'");
  }
  if (query.k < 1) return usage_error("-k must be at least 1");
  if (request->threads < 1) return usage_error("--threads must be at least 1");
  if (a.bodies.empty()) {
    return usage_error("no body motion to query: name BODY... (.bvh or .amc files, or folders)");
  }
  query.hand = hands.at(a.hand);
  query.hand_match = matches.at(a.match);
  request->db = a.db;
  request->index_dir = a.index_dir;
  request->skeleton = a.skeleton;
  if (!a.rig_overrides.empty()) {
    Result<RigOverrides> overrides = read_rig_overrides(a.rig_overrides);
    if (!overrides.ok()) return report(overrides.error());
    request->rig_overrides = std::move(overrides).value();
  }
  return resolve_files(a, request, output);
}

}  // namespace

int run_query(const std::vector<std::string>& args) {
  BatchQueryRequest request;
  QueryOutput output;
  if (const int code = parse_query_request(args, &request, &output); code >= 0) return code;
  Progress progress("query", request.inputs.size());
  const Result<BatchSummary> summary = query_batch(
      request,
      [&](const BatchItem& item) {
        progress.clear();
        print_item(item, output);
      },
      [&](const BatchProgress& p) { progress.update(p.done, progress_text(p)); });
  progress.finish();
  if (!summary.ok()) {
    // Nothing ran (the store or its indices did not open): under jsonl every input still gets
    // its line, and a batch its summary.
    for (std::size_t i = 0; output.format == "jsonl" && i < request.inputs.size(); ++i) {
      BatchItem item;
      item.input = i;
      item.path = request.inputs[i];
      item.error = summary.error();
      print_jsonl(item);
    }
    const int code = report(summary.error());
    if (output.batch) {
      std::fprintf(stderr, "query: 0 of %zu inputs answered, %zu failed (nothing ran)\n",
                   request.inputs.size(), request.inputs.size());
    }
    return code;
  }
  const BatchSummary& s = summary.value();
  // One input's table and JSON carry the note themselves (QueryResult::note).
  if (!s.note.empty() && (output.batch || output.format == "tsv")) {
    std::cerr << "motiondb: note: " << s.note << "\n";
  }
  if (output.batch) {
    std::fprintf(stderr, "query: %zu of %zu inputs answered, %zu failed (%lld segments, %.2f s)\n",
                 s.done - s.failed, s.done, s.failed, static_cast<long long>(s.segments),
                 s.load_seconds + s.query_seconds);
  }
  return s.failed > 0 ? kExitFailure : kExitOk;
}

}  // namespace motiondb::cli
