#include "eval/generate_command.h"

#include <chrono>
#include <cstdio>
#include <iostream>

#include "cli/command.h"
#include "motiondb/eval/generator.h"

namespace motiondb::cli {
namespace {

namespace po = boost::program_options;

constexpr const char* kUsage =
    "usage: motiondb generate --out DIR [--seed N] [--variations N] [--fps F] [--noise X]\n\n"
    "Writes the default labelled finger-gesture capture set: 8 gesture types (attention, big,\n"
    "doubt-shrug, ok, palm-presentation, small, turn, wipe) x N variations, one BVH per take,\n"
    "plus labels.csv (for `motiondb import --labels`) and phases.csv. The same options give the\n"
    "same bytes. Then: motiondb import --db gestures.db DIR/*.bvh --labels DIR/labels.csv";

}  // namespace

int run_generate(const std::vector<std::string>& args) {
  GeneratorOptions generator;
  std::string out;
  std::uint32_t seed = generator.seed;
  po::options_description options("generate options");
  options.add_options()("help,h", "show this help")(
      "out,o", po::value<std::string>(&out)->required(), "directory to write (created if missing)")(
      "seed", po::value<std::uint32_t>(&seed)->default_value(generator.seed), "random seed")(
      "variations", po::value<int>(&generator.variations)->default_value(generator.variations),
      "takes per gesture type (1..1000)")("fps", number_value(&generator.fps),
                                          "frames per second (10..1000)")(
      "noise", number_value(&generator.noise), "scale of sway and noise (0..5)");
  po::variables_map vm;
  int exit_code = kExitOk;
  if (!parse_command_line(args, kUsage, options, nullptr, &vm, &exit_code)) return exit_code;
  generator.seed = seed;
  if (const Status valid = validate_generator_options(generator); !valid.ok()) {
    return usage_error(valid.error().to_string(), kUsage, options);
  }

  const auto start = std::chrono::steady_clock::now();
  if (const Status written = write_gesture_set(generator, out); !written.ok()) {
    return report(written.error());
  }
  const double seconds =
      std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  const std::size_t takes = gesture_types().size() * static_cast<std::size_t>(generator.variations);
  char elapsed[32];
  std::snprintf(elapsed, sizeof(elapsed), "%.1f", seconds);
  std::cout << "wrote " << takes << " takes (" << gesture_types().size() << " gestures x "
            << generator.variations << " variations, seed " << generator.seed
            << ") and labels.csv to " << out << " in " << elapsed << " s\n";
  return kExitOk;
}

}  // namespace motiondb::cli
