#include "inspect/info_command.h"

#include <cstdio>
#include <iostream>
#include <sstream>

#include "cli/command.h"
#include "motiondb/hand_rig.h"
#include "motiondb/store.h"

namespace motiondb::cli {
namespace {

namespace po = boost::program_options;

constexpr const char* kUsage =
    "usage: motiondb info --db FILE\n\n"
    "Summarizes a store: takes per format, skeletons and their hand rigs, gesture labels.";

std::string format_seconds(double seconds) {
  char text[32];
  std::snprintf(text, sizeof(text), "%.1f s", seconds);
  return text;
}

std::string joint_name(const StoreSummary::SkeletonInfo& skeleton, int joint) {
  if (joint < 0 || joint >= static_cast<int>(skeleton.joint_names.size())) return "?";
  return skeleton.joint_names[static_cast<std::size_t>(joint)];
}

// "shoulder RightArm, elbow RightForeArm, wrist RightHand; fingers: thumb 4, index 4, ..."
std::string describe_arm(const StoreSummary::SkeletonInfo& skeleton, const ArmRig& arm) {
  std::ostringstream out;
  const std::pair<const char*, int> parts[] = {
      {"shoulder", arm.shoulder}, {"elbow", arm.elbow}, {"wrist", arm.wrist}};
  bool any = false;
  for (const auto& [name, joint] : parts) {
    if (joint < 0) continue;
    out << (any ? ", " : "") << name << " " << joint_name(skeleton, joint);
    any = true;
  }
  if (!arm.has_arm()) out << (any ? " " : "") << "(arm incomplete)";
  out << "; fingers: ";
  bool fingers = false;
  for (int f = 0; f < kNumFingers; ++f) {
    const std::vector<int>& chain = arm.fingers[static_cast<std::size_t>(f)];
    if (chain.empty()) continue;
    out << (fingers ? ", " : "") << finger_name(static_cast<Finger>(f)) << " " << chain.size();
    fingers = true;
  }
  if (!fingers) out << "none";
  return out.str();
}

void print_summary(const Store& store, const StoreSummary& summary) {
  std::cout << "store " << store.path().string() << ": schema version " << summary.schema_version
            << ", " << summary.sessions << " import sessions\n";
  std::cout << "takes: " << summary.takes << " (" << summary.takes_with_fingers
            << " with moving fingers)\n";
  for (const StoreSummary::FormatCount& format : summary.formats) {
    std::cout << "  " << format.format << ": " << format.takes << " takes, " << format.frames
              << " frames, " << format_seconds(format.seconds) << "\n";
  }
  std::cout << "skeletons: " << summary.skeletons.size() << "\n";
  for (const StoreSummary::SkeletonInfo& skeleton : summary.skeletons) {
    const std::string name = skeleton.name.empty() ? joint_name(skeleton, 0) : skeleton.name;
    std::cout << "  skeleton " << skeleton.id << " '" << name << "': " << skeleton.joint_count
              << " joints, " << skeleton.channel_count << " channels, " << skeleton.metres_per_unit
              << " m per unit, " << skeleton.takes << " takes, has_fingers "
              << (skeleton.has_fingers ? "yes" : "no") << "\n";
    for (Side side : {Side::kRight, Side::kLeft}) {
      std::cout << "    " << side_name(side)
                << " arm: " << describe_arm(skeleton, skeleton.rig.arm(side)) << "\n";
    }
  }
  std::cout << "gestures: " << summary.gestures.size() << " labels\n";
  for (const StoreSummary::GestureCount& gesture : summary.gestures) {
    std::cout << "  " << gesture.gesture << ": " << gesture.takes << " takes, " << gesture.frames
              << " frames, " << format_seconds(gesture.seconds) << "\n";
  }
  std::cout << "unlabelled takes: " << summary.unlabelled_takes << "\n";
}

}  // namespace

int run_info(const std::vector<std::string>& args) {
  po::options_description options("info options");
  std::string db;
  options.add_options()("help,h", "print this help")(
      "db", po::value<std::string>(&db)->required()->value_name("FILE"), "the store");
  po::variables_map vm;
  int exit_code = kExitOk;
  if (!parse_command_line(args, kUsage, options, nullptr, &vm, &exit_code)) return exit_code;

  Result<Store> store = Store::open(db, StoreOptions::existing_read_only());
  if (!store.ok()) return report(store.error());
  Result<StoreSummary> summary = store.value().summary();
  if (!summary.ok()) return report(summary.error());
  print_summary(store.value(), summary.value());
  return kExitOk;
}

}  // namespace motiondb::cli
