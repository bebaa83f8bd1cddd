// `motiondb plot segments|fingers|hands`: SVG plots for checking by eye (libmotiondb plot.h).
//   plot segments --db FILE --take ID [--hand right] -o seg.svg     wrist speed/distance, phases
//   plot fingers --captured X.bvh --synthesized Y.bvh [--joint NAME ...] -o f.svg
//   plot hands X.bvh [--frames 10,50,90] [--compare Y.bvh] -o h.svg
#include "eval/plot_command.h"

#include <cmath>
#include <cstdio>
#include <iostream>

#include "cli/command.h"
#include "motiondb/analysis.h"
#include "motiondb/eval/plot.h"
#include "motiondb/file_io.h"

namespace motiondb::cli {

namespace po = boost::program_options;

namespace {

int run_plot_segments(const std::vector<std::string>& args) {
  std::string what;
  std::string db;
  std::int64_t take = 0;
  std::string hand = "right";
  std::string output;
  po::options_description options("options");
  // clang-format off
  options.add_options()
      ("help,h", "show this help")
      ("what", po::value(&what)->required(), "what to plot: segments (fingers, hands: see motiondb plot fingers --help)")
      ("db", po::value(&db)->required(), "the store (SQLite file)")
      ("take", po::value(&take)->required(), "take id (see the take_overview view)")
      ("hand", po::value(&hand)->default_value("right"), "left | right")
      ("output,o", po::value(&output)->required(), "the SVG file to write");
  // clang-format on
  po::positional_options_description positional;
  positional.add("what", 1);
  int exit_code = kExitOk;
  po::variables_map vm;
  if (!parse_command_line(
          args, "usage: motiondb plot segments --db FILE --take ID [--hand right] -o F.svg",
          options, &positional, &vm, &exit_code)) {
    return exit_code;
  }
  if (what != "segments") {
    std::cerr << "motiondb: can plot segments, fingers or hands, not '" << what
              << "' (fingers and hands come first: motiondb plot fingers ...)\n";
    return kExitUsage;
  }
  if (hand != "left" && hand != "right") {
    std::cerr << "motiondb: --hand must be left or right\n";
    return kExitUsage;
  }
  const Side side = hand == "left" ? Side::kLeft : Side::kRight;
  Result<Store> store = Store::open(db, StoreOptions::existing_read_only());
  if (!store.ok()) return report(store.error());
  const Result<StoredTake> stored = store.value().load_take(take);
  if (!stored.ok()) return report(stored.error());
  const Result<std::optional<std::string>> settings = store.value().segmentation_settings();
  if (!settings.ok()) return report(settings.error());
  const Result<SegmentationOptions> segmentation =
      SegmentationOptions::parse(settings.value().value_or(""));
  if (!segmentation.ok()) return report(segmentation.error());
  const Motion& motion = stored.value().motion;
  const PoseTrack poses = root_relative(forward_kinematics(motion));
  const Result<HandTrack> track = extract_hand_track(motion, poses, stored.value().rig, side);
  if (!track.ok()) return report(track.error());
  const Result<std::vector<SegmentRecord>> all = store.value().list_segments(Scheme::kFivePhase);
  if (!all.ok()) return report(all.error());
  std::vector<Segment> segments;
  for (const SegmentRecord& r : all.value()) {
    if (r.take_id == take && r.segment.hand == side) segments.push_back(r.segment);
  }
  const std::string title = stored.value().record.name + " (take " + std::to_string(take) + "), " +
                            hand + " hand: " + std::to_string(segments.size()) + " segments";
  const std::string svg = segmentation_svg(wrist_signals(track.value(), segmentation.value()),
                                           segments, motion.frame_time, title);
  const Status written = write_file_atomically(output, svg);
  if (!written.ok()) return report(written.error());
  std::printf("wrote %s: %zu segments\n", output.c_str(), segments.size());
  return kExitOk;
}

// A take read for plotting: motion and rig (rig errors name the file).
struct ReadTake {
  Motion motion;
  HandRig rig;
};

Result<ReadTake> read_take(const std::string& path, const std::string& skeleton) {
  MOTIONDB_TRY(Motion motion, read_motion_file(path, skeleton));
  Result<HandRig> rig = find_hand_rig(motion.skeleton);
  if (!rig.ok()) return Error(rig.error().code(), path, rig.error().what());
  return ReadTake{std::move(motion), std::move(rig).value()};
}

int run_plot_fingers(const std::vector<std::string>& args) {
  std::string captured_path, synthesized_path, skeleton, output;
  std::vector<std::string> joints;
  po::options_description options("options");
  // clang-format off
  options.add_options()
      ("help,h", "show this help")
      ("captured", po::value(&captured_path)->required(),
       "the captured take (BVH, or AMC with --skeleton): its fingers and its segments")
      ("synthesized", po::value(&synthesized_path)->required(),
       "the synthesized take (motiondb query --synthesize), same frames")
      ("joint", po::value(&joints)->multitoken()->composing(),
       "finger joint names to plot (repeatable); default: index and thumb proximal per hand")
      ("skeleton", po::value(&skeleton), "the ASF skeleton of an .amc captured take")
      ("output,o", po::value(&output)->required(), "the SVG file to write");
  // clang-format on
  int exit_code = kExitOk;
  po::variables_map vm;
  if (!parse_command_line(args,
                          "usage: motiondb plot fingers --captured X.bvh --synthesized Y.bvh "
                          "[--joint NAME ...] -o f.svg",
                          options, nullptr, &vm, &exit_code)) {
    return exit_code;
  }
  const Result<ReadTake> captured = read_take(captured_path, skeleton);
  if (!captured.ok()) return report(captured.error());
  const Result<ReadTake> synthesized = read_take(synthesized_path, "");
  if (!synthesized.ok()) return report(synthesized.error());
  FingerPlotOptions plot;
  plot.joints = joints;
  const Result<std::string> svg = finger_flexion_svg(
      PlotTake{&captured.value().motion, &captured.value().rig, captured_path},
      PlotTake{&synthesized.value().motion, &synthesized.value().rig, synthesized_path}, plot);
  if (!svg.ok()) return report(svg.error());
  const Status written = write_file_atomically(output, svg.value());
  if (!written.ok()) return report(written.error());
  std::printf("wrote %s\n", output.c_str());
  return kExitOk;
}

// Whole non-negative frame numbers from "10,50,90".
Result<std::vector<int>> parse_frames(const std::string& text) {
  MOTIONDB_TRY(const std::vector<double> values, parse_number_list(text, "--frames"));
  std::vector<int> frames;
  for (double v : values) {
    if (v < 0 || v != std::floor(v) || v > 1e9) {
      return Error(ErrorCode::kInvalidInput, "--frames",
                   "not a frame number: " + number_list_text({v}));
    }
    frames.push_back(static_cast<int>(v));
  }
  return frames;
}

int run_plot_hands(const std::vector<std::string>& args) {
  std::string path, compare, skeleton, frames_text, output;
  po::options_description options("options");
  // clang-format off
  options.add_options()
      ("help,h", "show this help")
      ("motion", po::value(&path)->required(), "the take (BVH, or AMC with --skeleton)")
      ("frames", po::value(&frames_text),
       "frame numbers, comma-separated (default: at 1/4, 1/2 and 3/4 of the take)")
      ("compare", po::value(&compare), "a second take drawn beside the first (BVH)")
      ("skeleton", po::value(&skeleton), "the ASF skeleton of an .amc take")
      ("output,o", po::value(&output)->required(), "the SVG file to write");
  // clang-format on
  po::positional_options_description positional;
  positional.add("motion", 1);
  int exit_code = kExitOk;
  po::variables_map vm;
  if (!parse_command_line(args,
                          "usage: motiondb plot hands X.bvh [--frames 10,50,90] [--compare Y.bvh] "
                          "-o h.svg",
                          options, &positional, &vm, &exit_code)) {
    return exit_code;
  }
  std::vector<ReadTake> takes;
  std::vector<std::string> names = {path};
  if (!compare.empty()) names.push_back(compare);
  for (size_t i = 0; i < names.size(); ++i) {
    Result<ReadTake> take = read_take(names[i], i == 0 ? skeleton : "");
    if (!take.ok()) return report(take.error());
    takes.push_back(std::move(take).value());
  }
  std::vector<int> frames;
  if (frames_text.empty()) {
    const int n = takes[0].motion.num_frames();
    frames = {n / 4, n / 2, 3 * n / 4};
  } else {
    const Result<std::vector<int>> parsed = parse_frames(frames_text);
    if (!parsed.ok()) {
      std::cerr << "motiondb: " << parsed.error().to_string() << "\n";
      return kExitUsage;
    }
    frames = parsed.value();
  }
  std::vector<PlotTake> plotted;
  for (size_t i = 0; i < takes.size(); ++i) {
    plotted.push_back(PlotTake{&takes[i].motion, &takes[i].rig, names[i]});
  }
  const Result<std::string> svg = hands_svg(plotted, frames);
  if (!svg.ok()) return report(svg.error());
  const Status written = write_file_atomically(output, svg.value());
  if (!written.ok()) return report(written.error());
  std::printf("wrote %s: %zu frames of %zu take(s)\n", output.c_str(), frames.size(), takes.size());
  return kExitOk;
}

}  // namespace

int run_plot(const std::vector<std::string>& args) {
  if (!args.empty() && args[0] == "fingers") {
    return run_plot_fingers(std::vector<std::string>(args.begin() + 1, args.end()));
  }
  if (!args.empty() && args[0] == "hands") {
    return run_plot_hands(std::vector<std::string>(args.begin() + 1, args.end()));
  }
  if (!args.empty() && !args[0].empty() && args[0][0] != '-' && args[0] != "segments") {
    std::cerr << "motiondb: can plot segments, fingers or hands, not '" << args[0] << "'\n";
    return kExitUsage;
  }
  return run_plot_segments(args);
}

}  // namespace motiondb::cli
