#include "importers/segment_command.h"

#include <cstdio>

#include "cli/command.h"
#include "motiondb/analysis.h"

namespace motiondb::cli {

namespace po = boost::program_options;

int run_segment(const std::vector<std::string>& args) {
  std::string db;
  std::vector<std::string> settings;
  po::options_description options("options");
  // clang-format off
  options.add_options()
      ("help,h", "show this help")
      ("db", po::value(&db)->required(), "the store (SQLite file)")
      ("set", po::value(&settings)->composing(),
       "a segmentation setting key=value (repeatable); keys: see doc/segmentation.md");
  // clang-format on
  int exit_code = kExitOk;
  po::variables_map vm;
  if (!parse_command_line(args, "usage: motiondb segment --db FILE [--set key=value ...]", options,
                          nullptr, &vm, &exit_code)) {
    return exit_code;
  }
  std::string joined;
  for (const std::string& s : settings) joined += s + ";";
  const Result<SegmentationOptions> parsed = SegmentationOptions::parse(joined);
  if (!parsed.ok()) return usage_error(parsed.error().to_string());
  Result<Store> store = Store::open(db, StoreOptions::existing());
  if (!store.ok()) return report(store.error());
  const Result<std::vector<TakeRecord>> takes = store.value().list_takes();
  if (!takes.ok()) return report(takes.error());
  Progress progress("segmenting", takes.value().size());
  const Result<ResegmentReport> done = resegment_store(
      store.value(), parsed.value(), [&](std::size_t i, std::size_t) { progress.update(i); });
  progress.finish();
  if (!done.ok()) return report(done.error());
  std::printf("segmented %d takes: %lld five-phase and %lld two-phase segments\nsettings: %s\n",
              done.value().takes, static_cast<long long>(done.value().five_phase_segments),
              static_cast<long long>(done.value().two_phase_segments),
              parsed.value().to_string().c_str());
  return kExitOk;
}

}  // namespace motiondb::cli
