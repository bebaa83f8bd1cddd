// `motiondb verify`: checks that a store and its per-phase indices are whole and agree with each
// other, without changing anything. Store: SQLite's integrity and foreign-key checks, every take's
// channel blob against frames x channels, segments tiling each take per hand and scheme, every
// segment having its features, every model loading with its metrics, and every phase_index row
// fitting its model and the store. Indices: each recorded .mdbidx header and payload through every
// check PhaseIndex::load makes before FLANN (magic, versions, CRC, sizes, hashes, identity against
// the store — a stale index names the command that rebuilds it), and the recorded header hash.
// Warnings: takes the indices do not hold yet, and leftovers of killed runs in the index folders.
#ifndef MOTIONDB_VERIFY_H_
#define MOTIONDB_VERIFY_H_

#include <filesystem>
#include <optional>
#include <string>
#include <vector>

#include "motiondb/error.h"

namespace motiondb {

// One line of the verdict. `subject` names what was checked ("store", "takes", "index P2", ...);
// `detail` says what was found: on failure the object at fault (table and id, or file) and why.
// A warning passed, but says what needs doing sooner or later: takes imported after the indices
// were built (queries answer without them), files left behind by killed runs.
struct VerifyCheck {
  std::string subject;
  std::string check;
  bool passed = false;
  std::string detail;
  bool warning = false;
};

struct VerifyOptions {
  // Where the index files are; none: the paths recorded in the phase_index table. Given, each
  // recorded header is looked for in this folder under its file name.
  std::optional<std::filesystem::path> index_dir;
  int max_named = 5;  // offenders named per failed check (the count is always given)
};

// Runs every check (a failed check does not stop the others, except that nothing after opening
// can run on a store that does not open). kNotFound only if `db` does not exist; every other
// problem is a failed VerifyCheck.
Result<std::vector<VerifyCheck>> verify_store(const std::filesystem::path& db,
                                              const VerifyOptions& options = {});

// True when every check passed (warnings included).
bool all_passed(const std::vector<VerifyCheck>& checks);
// The number of warnings among the checks.
int count_warnings(const std::vector<VerifyCheck>& checks);

}  // namespace motiondb

#endif  // MOTIONDB_VERIFY_H_
