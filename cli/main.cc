// motiondb: one binary, one subcommand per pipeline step. Each stage folder implements its
// commands; this file only dispatches and prints the command list.
#include <iostream>
#include <string>
#include <vector>

#include "cli/command.h"
#include "eval/evaluate_command.h"
#include "eval/finger_evaluate_command.h"
#include "eval/generate_command.h"
#include "eval/plot_command.h"
#include "importers/import_command.h"
#include "importers/segment_command.h"
#include "indexer/index_command.h"
#include "inspect/info_command.h"
#include "inspect/verify_command.h"
#include "query/query_command.h"

namespace {

using motiondb::cli::Command;

const std::vector<Command>& commands() {
  static const std::vector<Command> table = {
      {"generate", "write the default labelled finger-gesture capture set (BVH + labels.csv)",
       motiondb::cli::run_generate},
      {"import", "import BVH or ASF/AMC captures into a store", motiondb::cli::run_import},
      {"info", "summarize what a store holds", motiondb::cli::run_info},
      {"segment", "recompute every take's segments and features with new settings",
       motiondb::cli::run_segment},
      {"plot", "SVG plots: segments (wrist speed, phases), fingers (flexion), hands (poses)",
       motiondb::cli::run_plot},
      {"index", "train the model and build the per-phase indices", motiondb::cli::run_index},
      {"evaluate", "leave-one-take/segment-out gesture estimation: full, no-rbm, jorg2012, ...",
       motiondb::cli::run_evaluate},
      {"evaluate-fingers", "finger accuracy on real takes: methods, bounds, baselines",
       motiondb::cli::run_finger_evaluate},
      {"query", "top-k finger segments for new body motion; --synthesize writes a BVH",
       motiondb::cli::run_query},
      {"verify", "check the store's consistency and every index", motiondb::cli::run_verify},
  };
  return table;
}

void print_usage(std::ostream& out) {
  out << "usage: motiondb <command> [options]   (motiondb <command> --help for its options)\n\n"
         "commands:\n";
  for (const Command& command : commands()) {
    out << "  " << command.name << std::string(18 - command.name.size(), ' ') << command.summary
        << "\n";
  }
}

}  // namespace

int main(int argc, char** argv) {
  if (argc < 2) {
    print_usage(std::cerr);
    return motiondb::cli::kExitUsage;
  }
  const std::string name = argv[1];
  if (name == "--help" || name == "-h" || name == "help") {
    print_usage(std::cout);
    return motiondb::cli::kExitOk;
  }
  if (name == "--version") {
    std::cout << "motiondb " << MOTIONDB_VERSION_STRING << "\n";
    return motiondb::cli::kExitOk;
  }
  const std::vector<std::string> args(argv + 2, argv + argc);
  for (const Command& command : commands()) {
    if (command.name == name) return command.run(args);
  }
  std::cerr << "motiondb: unknown command '" << name << "'\n\n";
  print_usage(std::cerr);
  return motiondb::cli::kExitUsage;
}
