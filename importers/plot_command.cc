#include "importers/plot_command.h"

#include <cstdio>

#include "cli/command.h"
#include "motiondb/analysis.h"
#include "motiondb/file_io.h"
#include "motiondb/plot.h"

namespace motiondb::cli {

namespace po = boost::program_options;

int run_plot(const std::vector<std::string>& args) {
  std::string what;
  std::string db;
  std::int64_t take = 0;
  std::string hand = "right";
  std::string output;
  po::options_description options("options");
  // clang-format off
  options.add_options()
      ("help,h", "show this help")
      ("what", po::value(&what)->required(), "what to plot: segments")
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
  if (what != "segments") return usage_error("can only plot 'segments', not '" + what + "'");
  if (hand != "left" && hand != "right") return usage_error("--hand must be left or right");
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

}  // namespace motiondb::cli
