#include "importers/import_command.h"

#include <unistd.h>

#include <cmath>
#include <cstdio>
#include <filesystem>
#include <iostream>
#include <optional>
#include <sstream>

#include "cli/command.h"
#include "motiondb/analysis.h"
#include "motiondb/asf_amc.h"
#include "motiondb/import.h"
#include "motiondb/labels.h"
#include "motiondb/segmentation.h"
#include "motiondb/store.h"

namespace motiondb::cli {
namespace {

namespace fs = std::filesystem;
namespace po = boost::program_options;

constexpr const char* kUsage =
    "usage: motiondb import --db FILE [--labels CSV | --label-pattern RE] [--skeleton ASF]\n"
    "                       [--replace] [--rig-overrides FILE] FILES...\n\n"
    "Imports BVH (.bvh) and Acclaim AMC (.amc, with --skeleton) captures into the store, one\n"
    "transaction per file; a folder stands for its .bvh and .amc files. A file already in the "
    "store (same bytes) is skipped unless --replace.\n"
    "Labels: --labels reads `file,gesture` rows; --label-pattern takes the one capture group of a\n"
    "regular expression matched against each file name, e.g.\n"
    "  --label-pattern '^dataset-\\d+_(.+?)_[^_]+_\\d+\\.bvh$'";

// The command line as a shell would need it, for import_session.command_line.
std::string quoted_command_line(const std::vector<std::string>& args) {
  std::string line = "motiondb import";
  for (const std::string& arg : args) {
    line += ' ';
    const bool plain = !arg.empty() && arg.find_first_not_of(
                                           "abcdefghijklmnopqrstuvwxyzABCDEFGHIJKLMNOPQRSTUVWXYZ"
                                           "0123456789-_./=:+,@%") == std::string::npos;
    if (plain) {
      line += arg;
      continue;
    }
    line += '\'';
    for (char c : arg) {
      if (c == '\'') {
        line += "'\\''";
      } else {
        line += c;
      }
    }
    line += '\'';
  }
  return line;
}

std::string format_seconds(double seconds) {
  char text[32];
  std::snprintf(text, sizeof(text), "%.1f", seconds);
  return text;
}

// Prints one line while a progress bar may be on the terminal: the bar is cleared first and
// redrawn by its next update.
void print_line(std::ostream& out, bool terminal, const std::string& line) {
  if (terminal) std::cerr << "\r\x1b[K" << std::flush;
  out << line << "\n" << std::flush;
}

struct ImportFlags {
  std::string db, labels_path, label_pattern, skeleton_path, overrides_path;
  double amc_fps = 120.0;
  bool replace = false, verbose = false, no_segment = false;
  std::vector<std::string> files;
};

void add_import_options(po::options_description* options, ImportFlags* f) {
  // clang-format off
  options->add_options()
      ("help,h", "print this help")
      ("db", po::value<std::string>(&f->db)->required()->value_name("FILE"),
       "the store (created if missing)")
      ("labels", po::value<std::string>(&f->labels_path)->value_name("CSV"),
       "gesture labels: rows of file,gesture")
      ("label-pattern", po::value<std::string>(&f->label_pattern)->value_name("RE"),
       "gesture label = the one capture group of RE matched against the file name")
      ("skeleton", po::value<std::string>(&f->skeleton_path)->value_name("ASF"),
       "the ASF skeleton of the .amc files")
      ("amc-fps", number_value(&f->amc_fps)->value_name("FPS"),
       "frame rate of the .amc files")
      ("replace", po::bool_switch(&f->replace), "re-import files already in the store")
      ("rig-overrides", po::value<std::string>(&f->overrides_path)->value_name("FILE"),
       "joint-to-role assignments for skeletons the naming rules cannot map")
      ("no-segment", po::bool_switch(&f->no_segment),
       "do not segment the new takes (run `motiondb segment` later)")
      ("verbose,v", po::bool_switch(&f->verbose), "print a line per file")
      ("files", po::value<std::vector<std::string>>(&f->files)->value_name("FILES"),
       "capture files (.bvh, .amc) or folders of them; the option name may be left out");
  // clang-format on
}

// The import options the flags ask for, reading the label, skeleton and rig files they name.
// Returns kExitOk, or the exit code of the error it printed.
int make_import_options(const ImportFlags& f, const po::variables_map& vm,
                        const po::options_description& options, ImportOptions* out) {
  if (f.files.empty()) return usage_error("no files to import", kUsage, options);
  if (vm.count("labels") != 0 && vm.count("label-pattern") != 0) {
    return usage_error("--labels and --label-pattern exclude each other", kUsage, options);
  }
  if (!check_frame_time(1.0 / f.amc_fps, "").ok()) {
    return usage_error("--amc-fps must lie in [" + number_text(1.0 / kMaxFrameTimeSeconds) + ", " +
                           number_text(std::round(1.0 / kMinFrameTimeSeconds)) +
                           "] frames per second, not " + number_text(f.amc_fps),
                       kUsage, options);
  }
  out->replace = f.replace;
  // Segments and features of each new take are written in the take's own transaction.
  if (!f.no_segment) out->after_insert = segmenting_hook(SegmentationOptions());
  out->amc_frame_time = 1.0 / f.amc_fps;
  if (vm.count("label-pattern") != 0) {
    Result<LabelPattern> pattern = LabelPattern::compile(f.label_pattern);
    if (!pattern.ok()) return usage_error(pattern.error().to_string(), kUsage, options);
    out->label_pattern = std::move(pattern).value();
  }
  if (vm.count("labels") != 0) {
    Result<LabelTable> labels = read_label_csv(f.labels_path);
    if (!labels.ok()) return report(labels.error());
    out->labels = std::move(labels).value();
  }
  if (vm.count("skeleton") != 0) {
    Result<AsfSkeleton> asf = read_asf(f.skeleton_path);
    if (!asf.ok()) return report(asf.error());
    out->asf = std::move(asf).value();
    out->asf_path = f.skeleton_path;
  }
  if (vm.count("rig-overrides") != 0) {
    Result<RigOverrides> overrides = read_rig_overrides(f.overrides_path);
    if (!overrides.ok()) return report(overrides.error());
    out->rig_overrides = std::move(overrides).value();
  }
  return kExitOk;
}

// One file's outcome: its error or warnings on stderr; skipped, replaced and (with --verbose)
// imported takes on stdout.
void print_outcome(const FileOutcome& outcome, bool verbose, bool terminal) {
  if (outcome.error.has_value()) {
    print_line(std::cerr, terminal, "motiondb: " + outcome.error->to_string());
    return;
  }
  const ImportedTake& take = *outcome.take;
  for (const std::string& warning : take.warnings) {
    print_line(std::cerr, terminal, "motiondb: warning: " + warning);
  }
  const std::string path = outcome.path.string();
  if (take.status == ImportStatus::kSkipped) {
    print_line(std::cout, terminal,
               path + ": already imported as take " + std::to_string(take.take_id) +
                   " (--replace re-imports it)");
  } else if (take.status == ImportStatus::kReplaced) {
    print_line(std::cout, terminal,
               path + ": replaced take " + std::to_string(take.replaced_take) + " with take " +
                   std::to_string(take.take_id));
  } else if (verbose) {
    print_line(std::cout, terminal,
               path + ": take " + std::to_string(take.take_id) + ", " +
                   std::to_string(take.frames) + " frames, " + format_seconds(take.seconds) +
                   " s, gesture " + take.gesture.value_or("(none)"));
  }
}

}  // namespace

int run_import(const std::vector<std::string>& args) {
  ImportFlags flags;
  po::options_description options("import options");
  add_import_options(&options, &flags);
  po::positional_options_description positional;
  positional.add("files", -1);
  po::variables_map vm;
  int exit_code = kExitOk;
  if (!parse_command_line(args, kUsage, options, &positional, &vm, &exit_code)) return exit_code;
  ImportOptions import_options;
  exit_code = make_import_options(flags, vm, options, &import_options);
  if (exit_code != kExitOk) return exit_code;

  const Result<std::vector<fs::path>> collected =
      collect_take_files(std::vector<fs::path>(flags.files.begin(), flags.files.end()));
  if (!collected.ok()) return report(collected.error());
  const std::vector<fs::path>& paths = collected.value();
  ImportSession session;
  session.command_line = quoted_command_line(args);
  const bool terminal = isatty(STDERR_FILENO) == 1;
  Progress progress("importing", paths.size());
  const Result<ImportReport> imported =
      import_files_into(flags.db, paths, import_options, &session,
                        [&](std::size_t index, const FileOutcome& outcome) {
                          print_outcome(outcome, flags.verbose, terminal);
                          progress.update(index + 1, outcome.path.filename().string());
                        });
  progress.finish();
  if (!imported.ok()) return report(imported.error());
  const ImportReport& result = imported.value();
  for (const std::string& warning : result.warnings) {
    std::cerr << "motiondb: warning: " << warning << "\n";
  }
  std::cout << "imported " << result.imported << " takes, replaced " << result.replaced << " ("
            << result.frames << " frames, " << format_seconds(result.seconds)
            << " s of motion); skipped " << result.skipped << ", failed " << result.failed << "\n";
  return result.failed > 0 ? kExitFailure : kExitOk;
}

}  // namespace motiondb::cli
