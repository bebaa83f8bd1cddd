#include "query/query_command.h"

#include <cstdio>
#include <iostream>
#include <map>
#include <sstream>

#include "cli/command.h"
#include "motiondb/bvh.h"
#include "motiondb/json.h"
#include "motiondb/query.h"
#include "motiondb/synthesis.h"

namespace motiondb::cli {

namespace po = boost::program_options;

namespace {

std::string json_string(std::string_view text) { return json_quote(text); }

std::string optional_json(const std::optional<std::string>& text) {
  return text.has_value() ? json_string(*text) : "null";
}

void print_json(const QueryResult& result, double frame_time) {
  std::ostringstream out;
  out.precision(9);
  out << "{\"frame_time\": " << frame_time << ", \"segments\": [";
  for (size_t i = 0; i < result.segments.size(); ++i) {
    const QuerySegment& s = result.segments[i];
    out << (i ? ", " : "") << "{\"hand\": \"" << side_name(s.segment.hand) << "\", \"phase\": \""
        << phase_name(s.segment.phase) << "\", \"first_frame\": " << s.segment.first_frame
        << ", \"last_frame\": " << s.segment.last_frame << ", \"matches\": [";
    for (size_t m = 0; m < s.matches.size(); ++m) {
      const QueryMatch& q = s.matches[m];
      out << (m ? ", " : "") << "{\"rank\": " << q.rank << ", \"distance\": " << q.distance
          << ", \"segment_id\": " << q.segment_id << ", \"take\": " << json_string(q.take)
          << ", \"take_id\": " << q.take_id << ", \"gesture\": " << optional_json(q.gesture)
          << ", \"phase\": \"" << phase_name(q.phase) << "\", \"hand\": \"" << side_name(q.hand)
          << "\", \"first_frame\": " << q.first_frame << ", \"last_frame\": " << q.last_frame
          << "}";
    }
    out << "]";
    if (!s.note.empty()) out << ", \"note\": " << json_string(s.note);
    out << "}";
  }
  out << "], \"gesture_vote\": " << optional_json(result.gesture_vote) << "}\n";
  std::cout << out.str();
}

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
}

}  // namespace

int run_query(const std::vector<std::string>& args) {
  std::string db;
  std::string body;
  std::string skeleton;
  std::string hand = "both";
  std::string format = "table";
  std::string synthesize;
  std::string match = "model";
  QueryOptions query_options;
  po::options_description options("options");
  // clang-format off
  options.add_options()
      ("help,h", "show this help")
      ("db", po::value(&db)->required(), "the store (with indices: `motiondb index`)")
      ("motion", po::value(&body)->required(), "body motion: a .bvh, or an .amc with --skeleton")
      ("skeleton", po::value(&skeleton), "the ASF skeleton of an .amc query")
      ("k,k", po::value(&query_options.k)->default_value(5), "matches per query segment")
      ("hand", po::value(&hand)->default_value("both"), "left | right | both")
      ("format", po::value(&format)->default_value("table"), "table | json | tsv")
      ("exact", po::bool_switch(&query_options.exact), "rank by brute force (exact scan)")
      ("match", po::value(&match)->default_value("model"),
       "model | same-hand | any-hand: which store segments may match a query segment (model: "
       "same hand only when the model learned same-hand comparisons, the default)")
      ("synthesize", po::value(&synthesize), "write the body motion with synthesized fingers here");
  // clang-format on
  po::positional_options_description positional;
  positional.add("motion", 1);
  int exit_code = kExitOk;
  po::variables_map vm;
  if (!parse_command_line(args, "usage: motiondb query --db FILE [options] BODY.bvh", options,
                          &positional, &vm, &exit_code)) {
    return exit_code;
  }
  if (hand == "left") {
    query_options.hand = Side::kLeft;
  } else if (hand == "right") {
    query_options.hand = Side::kRight;
  } else if (hand != "both") {
    std::cerr << "motiondb: --hand must be left, right or both, not '" << hand << "'\n";
    return kExitUsage;
  }
  if (match == "model") {
    query_options.hand_match = QueryOptions::HandMatch::kModel;
  } else if (match == "same-hand") {
    query_options.hand_match = QueryOptions::HandMatch::kSame;
  } else if (match == "any-hand") {
    query_options.hand_match = QueryOptions::HandMatch::kAny;
  } else {
    std::cerr << "motiondb: --match must be model, same-hand or any-hand, not '" << match << "'\n";
    return kExitUsage;
  }
  if (format != "table" && format != "json" && format != "tsv") {
    std::cerr << "motiondb: --format must be table, json or tsv, not '" << format << "'\n";
    return kExitUsage;
  }
  if (query_options.k < 1) {
    std::cerr << "motiondb: -k must be at least 1\n";
    return kExitUsage;
  }

  Result<Store> store = Store::open(db, StoreOptions{false, true, 5000});
  if (!store.ok()) return report(store.error());
  const Result<LoadedIndices> indices = load_store_indices(store.value());
  if (!indices.ok()) return report(indices.error());
  if (!indices.value().note.empty()) std::cerr << "motiondb: note: " << indices.value().note << "\n";
  const Result<Motion> motion = read_motion_file(body, skeleton);
  if (!motion.ok()) return report(motion.error());
  const Result<HandRig> rig = find_hand_rig(motion.value().skeleton);
  if (!rig.ok()) return report(rig.error());
  if (!rig.value().arm(Side::kLeft).has_arm() && !rig.value().arm(Side::kRight).has_arm()) {
    return report(
        Error(ErrorCode::kInvalidInput, body,
              "no arm (shoulder, elbow, wrist) found in the skeleton; see --rig-overrides "
              "of motiondb import for the joint roles"));
  }
  const Result<QueryResult> result =
      query_motion(store.value(), indices.value(), motion.value(), rig.value(), query_options);
  if (!result.ok()) return report(result.error());
  if (format == "json") {
    print_json(result.value(), motion.value().frame_time);
  } else if (format == "tsv") {
    print_tsv(result.value());
  } else {
    print_table(result.value(), motion.value().frame_time);
  }

  if (!synthesize.empty()) {
    const std::array<std::vector<QuerySegmentMatches>, 2> matches =
        finger_candidates(result.value());
    std::map<std::int64_t, StoredTake> takes;
    auto sources = [&](std::int64_t take_id) -> Result<FingerSource> {
      auto it = takes.find(take_id);
      if (it == takes.end()) {
        MOTIONDB_TRY(StoredTake take, store.value().load_take(take_id));
        it = takes.emplace(take_id, std::move(take)).first;
      }
      return FingerSource{&it->second.motion, &it->second.rig};
    };
    const Result<SynthesisResult> synthesized =
        synthesize_fingers(motion.value(), rig.value(), matches, sources,
                           recommended_synthesis_options());
    if (!synthesized.ok()) return report(synthesized.error());
    const Status saved = save_bvh(synthesized.value().motion, synthesize);
    if (!saved.ok()) return report(saved.error());
    std::fprintf(stderr, "wrote %s: %d joints, %d frames, fingers from %zu matched takes\n",
                 synthesize.c_str(), synthesized.value().motion.skeleton.num_joints(),
                 synthesized.value().motion.num_frames(), takes.size());
  }
  return kExitOk;
}

}  // namespace motiondb::cli
