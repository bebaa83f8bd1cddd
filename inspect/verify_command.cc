#include "inspect/verify_command.h"

#include <cstdio>
#include <iostream>
#include <string>

#include "cli/command.h"
#include "motiondb/verify.h"

namespace motiondb::cli {

namespace po = boost::program_options;

int run_verify(const std::vector<std::string>& args) {
  std::string db;
  std::string index_dir;
  po::options_description options("options");
  // clang-format off
  options.add_options()
      ("help,h", "show this help")
      ("db", po::value(&db)->required(), "the store (SQLite file); opened read-only")
      ("index", po::value(&index_dir),
       "folder holding the index files (default: the paths recorded in the store)");
  // clang-format on
  int exit_code = kExitOk;
  po::variables_map vm;
  if (!parse_command_line(args, "usage: motiondb verify --db FILE [--index DIR]", options, nullptr,
                          &vm, &exit_code)) {
    return exit_code;
  }
  VerifyOptions verify;
  if (!index_dir.empty()) verify.index_dir = std::filesystem::path(index_dir);
  const Result<std::vector<VerifyCheck>> checks = verify_store(db, verify);
  if (!checks.ok()) return report(checks.error());
  int failures = 0;
  for (const VerifyCheck& c : checks.value()) {
    if (!c.passed) ++failures;
    std::printf("%-4s %s: %s: %s\n",
                !c.passed   ? "FAIL"
                : c.warning ? "warn"
                            : "ok",
                c.subject.c_str(), c.check.c_str(), c.detail.c_str());
  }
  const int warnings = count_warnings(checks.value());
  std::printf(
      "%s: %zu checks, %d failed%s\n", failures == 0 ? "verified" : "NOT verified",
      checks.value().size(), failures,
      warnings == 0
          ? ""
          : (", " + std::to_string(warnings) + (warnings == 1 ? " warning" : " warnings")).c_str());
  return failures == 0 ? kExitOk : kExitFailure;
}

}  // namespace motiondb::cli
