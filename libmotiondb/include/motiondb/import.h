// The import pipeline: capture files -> store. For each file: read its bytes, hash them (SHA-256),
// skip it if the store already holds a take with that hash (or, with `replace`, delete that take
// and import again), parse it by extension (.bvh; .amc with the ASF skeleton given in the options),
// find its hand rig, look up its gesture label, and insert skeleton (shared when identical), take
// and channels — plus whatever ImportOptions::after_insert adds — in ONE transaction. A file that
// fails for any reason leaves the store exactly as it was.
//
// `motiondb import` (importers/import_command.cc) is a thin shell around import_files().
#ifndef MOTIONDB_IMPORT_H_
#define MOTIONDB_IMPORT_H_

#include <cstddef>
#include <cstdint>
#include <filesystem>
#include <functional>
#include <optional>
#include <string>
#include <vector>

#include "motiondb/asf_amc.h"
#include "motiondb/error.h"
#include "motiondb/hand_rig.h"
#include "motiondb/labels.h"
#include "motiondb/motion.h"
#include "motiondb/store.h"

namespace motiondb {

// Called inside the import transaction after the take and its channels are inserted and before
// the commit; an Error rolls the whole file back. Later stages (segmentation, features) hook here.
using AfterInsert =
    std::function<Status(Store& store, TakeId take, const Motion& motion, const HandRig& rig)>;

// A finger joint "moves" in a take when one of its rotation channels spans more than this
// (radians; 1 degree, the criterion of ../shared/data/README.md).
constexpr double kFingerMotionThreshold = 0.017453292519943295;

struct ImportOptions {
  // At most one label source; with neither, takes are imported unlabelled without warnings.
  std::optional<LabelTable> labels;           // --labels CSV
  std::optional<LabelPattern> label_pattern;  // --label-pattern RE
  bool replace = false;  // re-import files already in the store (the old take is deleted)
  // The skeleton for .amc files (--skeleton), and its path for take.skeleton_source.
  std::optional<AsfSkeleton> asf;
  std::filesystem::path asf_path;
  double amc_frame_time = 1.0 / 120.0;  // seconds; AMC files carry no frame time
  RigOverrides rig_overrides;           // --rig-overrides, applied to every skeleton
  AfterInsert after_insert;             // optional
};

// The take files named by `paths`: a file as given (a missing one too: reading it reports why), a
// folder's .bvh and .amc files (not its subfolders; extensions in any case; symbolic links that
// cannot be followed are listed too, so that they fail visibly) in name order, the same file
// named twice once. kInvalidInput for a folder without any, kIoError for one that cannot be
// listed. Used by `motiondb import` and `motiondb query`.
Result<std::vector<std::filesystem::path>> collect_take_files(
    const std::vector<std::filesystem::path>& paths);

// One `motiondb import` run. The import_session row is created inside the transaction of the
// first take actually inserted, so a run that imports nothing leaves no trace.
struct ImportSession {
  std::string command_line;
  SessionId id = 0;  // 0 until the first take is inserted
};

enum class ImportStatus {
  kImported,  // a new take
  kReplaced,  // --replace: the old take was deleted, this is its re-import
  kSkipped,   // the file's bytes are already in the store (take_id names that take)
};

struct ImportedTake {
  ImportStatus status = ImportStatus::kImported;
  TakeId take_id = 0;        // the new take, or the existing one when skipped
  TakeId replaced_take = 0;  // kReplaced: the id of the deleted take
  SkeletonId skeleton_id = 0;
  std::string name;    // file stem
  std::string format;  // "bvh" or "amc"
  std::int64_t frames = 0;
  double seconds = 0.0;
  std::optional<std::string> gesture;
  bool has_fingers = false;           // take.has_fingers
  std::vector<std::string> warnings;  // e.g. no label found for the file
};

// Imports one file (see the top of this header). `session` is updated when its row is created.
// Errors name the file (and file:line for parse errors).
Result<ImportedTake> import_file(Store& store, const std::filesystem::path& path,
                                 const ImportOptions& options, ImportSession* session);

struct FileOutcome {
  std::filesystem::path path;
  std::optional<ImportedTake> take;  // set on success (imported, replaced or skipped)
  std::optional<Error> error;        // set on failure
};

struct ImportReport {
  std::vector<FileOutcome> files;     // in input order
  std::vector<std::string> warnings;  // run-level: label rows naming no input file
  int imported = 0;
  int replaced = 0;
  int skipped = 0;
  int failed = 0;
  std::int64_t frames = 0;  // of imported and replaced takes
  double seconds = 0.0;
};

// Imports every file in order, going on after a failed one. on_file (optional) is called after
// each file with its index and outcome. Warns about label rows that name none of the files.
// With glibc, the first call raises the process's malloc trim and mmap thresholds to 64 MiB
// (mallopt), so that memory freed by one take is reused by the next instead of being returned to
// the system and faulted in again (doc/performance.md, section 1).
ImportReport import_files(Store& store, const std::vector<std::filesystem::path>& paths,
                          const ImportOptions& options, ImportSession* session,
                          const std::function<void(std::size_t, const FileOutcome&)>& on_file = {});

// import_files into the store file `db` (`motiondb import --db`), which it creates only for a file
// that imports: while `db` does not exist, files go into a new store under a private temporary
// name beside it ("<db>.<pid>-<n>.tmp"), renamed to `db` once a take is in it — never over a store
// that appeared meanwhile (the file is then imported into that one). A run whose files all fail
// leaves no file behind; the temporaries of killed runs (their process gone) are removed. Fails,
// importing nothing, when `db` cannot be opened or created (Store::open's errors).
Result<ImportReport> import_files_into(
    const std::filesystem::path& db, const std::vector<std::filesystem::path>& paths,
    const ImportOptions& options, ImportSession* session,
    const std::function<void(std::size_t, const FileOutcome&)>& on_file = {});

// The gesture label of a file under the options' label source; none when there is no source or
// no match.
Result<std::optional<std::string>> find_label(const ImportOptions& options,
                                              const std::filesystem::path& path);

// Label rows naming none of `paths`, as "source:line: 'file' is not among the files to import".
std::vector<std::string> unused_label_rows(const LabelTable& labels,
                                           const std::vector<std::filesystem::path>& paths);

// Whether the rig has finger joints and one of their rotation channels moves by more than
// kFingerMotionThreshold over the take (the value of take.has_fingers).
bool take_has_finger_motion(const Motion& motion, const HandRig& rig);

// Reads a --rig-overrides file and parses it (parse_rig_overrides).
Result<RigOverrides> read_rig_overrides(const std::filesystem::path& path);

}  // namespace motiondb

#endif  // MOTIONDB_IMPORT_H_
