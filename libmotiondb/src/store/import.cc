#include "motiondb/import.h"

#if defined(__GLIBC__)
#include <malloc.h>
#endif

#include <unistd.h>

#include <algorithm>
#include <atomic>
#include <cctype>
#include <cstring>
#include <limits>
#include <mutex>
#include <set>
#include <sstream>
#include <system_error>
#include <vector>

#include "motiondb/bvh.h"
#include "motiondb/file_io.h"
#include "motiondb/sha256.h"

namespace motiondb {
namespace {

namespace fs = std::filesystem;

Result<std::string> read_bytes(const fs::path& path, std::string_view what,
                               std::size_t max_line_bytes = 0) {
  std::error_code ec;
  if (fs::is_directory(fs::status(path, ec))) {
    return Error(ErrorCode::kInvalidInput, path.string(), "is a directory");
  }
  ReadFileOptions options;
  options.what = what;
  options.max_line_bytes = max_line_bytes;
  options.line_limit_note = "; stopped reading (not a motion capture file?)";
  return read_file(path, options);
}

std::string lower(std::string text) {
  for (char& c : text) c = static_cast<char>(std::tolower(static_cast<unsigned char>(c)));
  return text;
}

std::string absolute_path(const fs::path& path) {
  std::error_code ec;
  fs::path full = fs::weakly_canonical(path, ec);
  if (ec) full = fs::absolute(path, ec);
  if (ec) full = path;
  return full.string();
}

// Errors from the store or a hook do not name the input file; prefix it.
Error about(const fs::path& path, const Error& error) {
  return Error(error.code(), path.string(), error.to_string());
}

bool is_take_file(const fs::path& path) {
  const std::string extension = lower(path.extension().string());
  return extension == ".bvh" || extension == ".amc";
}

fs::path canonical_or_self(const fs::path& path) {
  std::error_code ec;
  const fs::path canonical = fs::weakly_canonical(path, ec);
  return ec ? path : canonical;
}

// Parses the file's bytes by extension.
Result<Motion> parse_take(const fs::path& path, const std::string& format, const std::string& bytes,
                          const ImportOptions& options) {
  if (format == "bvh") return parse_bvh(bytes, path.string());
  return parse_amc(bytes, path.string(), *options.asf, options.amc_frame_time);
}

Result<std::string> take_format(const fs::path& path, const ImportOptions& options) {
  const std::string extension = lower(path.extension().string());
  if (extension == ".bvh") return std::string("bvh");
  if (extension == ".amc") {
    if (!options.asf.has_value()) {
      return Error(ErrorCode::kInvalidInput, path.string(),
                   "an AMC file needs its skeleton: pass the ASF file with --skeleton");
    }
    return std::string("amc");
  }
  if (extension == ".asf") {
    return Error(ErrorCode::kInvalidInput, path.string(),
                 "an ASF file is a skeleton, not a take: pass it with --skeleton and import its "
                 ".amc files");
  }
  return Error(ErrorCode::kInvalidInput, path.string(),
               "unsupported file type '" + path.extension().string() + "' (expected .bvh or .amc)");
}

// Every take allocates and frees a few buffers of its own size (the file's bytes, the channel
// matrix, SQLite's record of the channel blob, the poses): with glibc's defaults a freed block at
// the top of the heap is given back to the system and the next take faults it in again, page by
// page (perf on the import of bandai2: a third of the process's CPU in the kernel, mostly page
// faults and brk). Raising the trim and mmap thresholds to 64 MiB keeps that memory for the next
// take; it changes what the process keeps mapped, never what it peaks at. Once per process.
void keep_freed_memory() {
#if defined(__GLIBC__)
  static std::once_flag once;
  std::call_once(once, [] {
    constexpr int kBytes = 64 << 20;
    mallopt(M_MMAP_THRESHOLD, kBytes);
    mallopt(M_TRIM_THRESHOLD, kBytes);
  });
#endif
}

}  // namespace

bool take_has_finger_motion(const Motion& motion, const HandRig& rig) {
  if (motion.num_frames() < 2) return false;
  for (const ArmRig& arm : rig.arms) {
    for (int joint_index : arm.finger_joints()) {
      if (joint_index < 0 || joint_index >= motion.skeleton.num_joints()) continue;
      const Joint& joint = motion.skeleton.joints[static_cast<std::size_t>(joint_index)];
      for (std::size_t k = 0; k < joint.channels.size(); ++k) {
        if (!is_rotation(joint.channels[k])) continue;
        const auto column = motion.channels.col(joint.first_channel + static_cast<int>(k));
        if (column.maxCoeff() - column.minCoeff() > kFingerMotionThreshold) return true;
      }
    }
  }
  return false;
}

Result<RigOverrides> read_rig_overrides(const std::filesystem::path& path) {
  MOTIONDB_TRY(const std::string text, read_bytes(path, "rig override file"));
  return parse_rig_overrides(text, path.string());
}

Result<std::optional<std::string>> find_label(const ImportOptions& options,
                                              const std::filesystem::path& path) {
  if (options.labels.has_value()) {
    const std::optional<std::size_t> row = options.labels->find(path);
    if (!row.has_value()) return std::optional<std::string>();
    return std::optional<std::string>(options.labels->rows[*row].gesture);
  }
  if (options.label_pattern.has_value()) {
    return options.label_pattern->match(path.filename().string());
  }
  return std::optional<std::string>();
}

std::vector<std::string> unused_label_rows(const LabelTable& labels,
                                           const std::vector<std::filesystem::path>& paths) {
  std::vector<bool> used(labels.rows.size(), false);
  for (const fs::path& path : paths) {
    const std::optional<std::size_t> row = labels.find(path);
    if (row.has_value()) used[*row] = true;
  }
  std::vector<std::string> warnings;
  for (std::size_t i = 0; i < labels.rows.size(); ++i) {
    if (used[i]) continue;
    warnings.push_back(at_line(labels.source, labels.rows[i].line) + ": '" + labels.rows[i].file +
                       "' is not among the files to import");
  }
  return warnings;
}

Result<ImportedTake> import_file(Store& store, const std::filesystem::path& path,
                                 const ImportOptions& options, ImportSession* session) {
  MOTIONDB_TRY(const std::string format, take_format(path, options));
  // BVH's line limit bounds every capture format we read (AMC lines are far shorter).
  MOTIONDB_TRY(const std::string bytes,
               read_bytes(path, "file", static_cast<std::size_t>(BvhLimits().max_line_bytes)));
  const std::string digest = to_hex(sha256(bytes));

  ImportedTake result;
  result.name = path.stem().string();
  result.format = format;
  auto skipped = [&](TakeId existing) -> Result<ImportedTake> {
    MOTIONDB_TRY(const TakeRecord record, store.get_take(existing));
    result.status = ImportStatus::kSkipped;
    result.take_id = existing;
    result.skeleton_id = record.skeleton_id;
    result.frames = record.frame_count;
    result.seconds = static_cast<double>(record.frame_count) * record.frame_time;
    result.gesture = record.gesture;
    result.has_fingers = record.has_fingers;
    return result;
  };
  {
    Result<std::optional<TakeId>> existing = store.find_take_by_sha256(digest);
    if (!existing.ok()) return about(path, existing.error());
    if (existing.value().has_value() && !options.replace) return skipped(*existing.value());
  }

  // Parse and check everything before taking the store's write lock.
  MOTIONDB_TRY(const Motion motion, parse_take(path, format, bytes, options));
  if (motion.num_frames() == 0) {
    return Error(ErrorCode::kInvalidInput, path.string(), "the take has no frames: not imported");
  }
  MOTIONDB_TRY(const HandRig rig, find_hand_rig(motion.skeleton, options.rig_overrides));
  MOTIONDB_TRY(result.gesture, find_label(options, path));
  if (!result.gesture.has_value() && (options.labels.has_value() || options.label_pattern)) {
    result.warnings.push_back(path.string() + ": no gesture label for this file (" +
                              (options.labels.has_value()
                                   ? "not listed in " + options.labels->source
                                   : "its name does not match --label-pattern") +
                              "); imported unlabelled");
  }
  NewTake take;
  take.source_path = absolute_path(path);
  take.name = result.name;
  take.sha256 = digest;
  take.format = format;
  if (format == "amc") take.skeleton_source = absolute_path(options.asf_path);
  take.gesture = result.gesture;
  take.has_fingers = take_has_finger_motion(motion, rig);

  const SessionId session_before = session->id;
  auto write = [&]() -> Status {
    MOTIONDB_TRY(Transaction transaction, store.begin());
    // Check again under the lock: another process may have imported the file meanwhile.
    MOTIONDB_TRY(const std::optional<TakeId> existing, store.find_take_by_sha256(digest));
    if (existing.has_value()) {
      if (!options.replace) {
        result.status = ImportStatus::kSkipped;
        result.take_id = *existing;
        return Status();
      }
      MOTIONDB_TRY_STATUS(store.delete_take(*existing));
      result.status = ImportStatus::kReplaced;
      result.replaced_take = *existing;
    }
    if (session->id == 0) {
      MOTIONDB_TRY(session->id, store.insert_import_session(session->command_line));
    }
    MOTIONDB_TRY(result.skeleton_id, store.insert_skeleton(motion.skeleton, rig));
    MOTIONDB_TRY(result.take_id, store.insert_take(session->id, take, result.skeleton_id, motion));
    if (options.after_insert) {
      MOTIONDB_TRY_STATUS(options.after_insert(store, result.take_id, motion, rig));
    }
    return transaction.commit();
  };
  Status written = write();
  if (!written.ok()) {
    session->id = session_before;  // the session row was rolled back with the take
    return about(path, written.error());
  }
  if (result.status == ImportStatus::kSkipped) return skipped(result.take_id);
  result.frames = motion.num_frames();
  result.seconds = motion.duration();
  result.has_fingers = take.has_fingers;
  return result;
}

Result<std::vector<fs::path>> collect_take_files(const std::vector<fs::path>& paths) {
  std::vector<fs::path> out;
  std::set<fs::path> seen;
  const auto add = [&](const fs::path& path) {
    if (seen.insert(canonical_or_self(path)).second) out.push_back(path);
  };
  for (const fs::path& path : paths) {
    std::error_code ec;
    const fs::file_status status = fs::status(path, ec);
    if (!fs::is_directory(status)) {  // missing files fail as inputs, where the reader says why
      add(path);
      continue;
    }
    std::vector<fs::path> found;
    for (fs::directory_iterator it(path, ec), end; !ec && it != end; it.increment(ec)) {
      // Anything named like a take but a folder is an input: a dangling or looping symbolic
      // link fails as an input, saying why, rather than vanishing without a word.
      std::error_code file_ec;
      if (is_take_file(it->path()) && !it->is_directory(file_ec)) found.push_back(it->path());
    }
    if (ec) return Error(ErrorCode::kIoError, path.string(), "cannot list: " + ec.message());
    if (found.empty()) {
      return Error(ErrorCode::kInvalidInput, path.string(), "folder holds no .bvh or .amc file");
    }
    std::sort(found.begin(), found.end());
    for (const fs::path& f : found) add(f);
  }
  return out;
}

namespace {

// Counts one file's result into the report and returns its outcome.
FileOutcome count_outcome(const fs::path& path, Result<ImportedTake> imported,
                          ImportReport* report) {
  FileOutcome outcome;
  outcome.path = path;
  if (!imported.ok()) {
    ++report->failed;
    outcome.error = imported.error();
    return outcome;
  }
  const ImportedTake& take = imported.value();
  switch (take.status) {
    case ImportStatus::kImported:
      ++report->imported;
      break;
    case ImportStatus::kReplaced:
      ++report->replaced;
      break;
    case ImportStatus::kSkipped:
      ++report->skipped;
      break;
  }
  if (take.status != ImportStatus::kSkipped) {
    report->frames += take.frames;
    report->seconds += take.seconds;
  }
  outcome.take = std::move(imported).value();
  return outcome;
}

void report_file(std::size_t i, FileOutcome outcome, ImportReport* report,
                 const std::function<void(std::size_t, const FileOutcome&)>& on_file) {
  if (on_file) on_file(i, outcome);
  report->files.push_back(std::move(outcome));
}

// A store file, its write-ahead log and shared-memory file, removed (best effort).
void remove_store_files(const fs::path& db) {
  std::error_code ec;
  for (const char* suffix : {"", "-wal", "-shm"}) fs::remove(db.string() + suffix, ec);
}

// The new stores of `db` that killed runs of import_files_into left ("<db>.<pid>-<n>.tmp").
void remove_abandoned_new_stores(const fs::path& db) {
  const fs::path folder = db.parent_path().empty() ? fs::path(".") : db.parent_path();
  std::vector<fs::path> doomed;
  std::error_code ec;
  for (fs::directory_iterator it(folder, ec), end; !ec && it != end; it.increment(ec)) {
    const std::optional<PrivateTempName> temp =
        parse_private_temp_name(it->path().filename().string());
    if (temp && temp->target == db.filename().string() && !temp->writer_running()) {
      doomed.push_back(it->path());
    }
  }
  for (const fs::path& path : doomed) remove_store_files(path);
}

}  // namespace

ImportReport import_files(Store& store, const std::vector<std::filesystem::path>& paths,
                          const ImportOptions& options, ImportSession* session,
                          const std::function<void(std::size_t, const FileOutcome&)>& on_file) {
  keep_freed_memory();
  ImportReport report;
  if (options.labels.has_value()) report.warnings = unused_label_rows(*options.labels, paths);
  for (std::size_t i = 0; i < paths.size(); ++i) {
    Result<ImportedTake> imported = import_file(store, paths[i], options, session);
    report_file(i, count_outcome(paths[i], std::move(imported), &report), &report, on_file);
  }
  return report;
}

Result<ImportReport> import_files_into(
    const std::filesystem::path& db, const std::vector<std::filesystem::path>& paths,
    const ImportOptions& options, ImportSession* session,
    const std::function<void(std::size_t, const FileOutcome&)>& on_file) {
  std::error_code ec;
  if (fs::exists(fs::symlink_status(db, ec)) || db == ":memory:") {
    MOTIONDB_TRY(Store store, Store::open(db));
    return import_files(store, paths, options, session, on_file);
  }
  keep_freed_memory();
  remove_abandoned_new_stores(db);
  ImportReport report;
  if (options.labels.has_value()) report.warnings = unused_label_rows(*options.labels, paths);
  static std::atomic<std::uint64_t> count{0};
  const fs::path fresh = db.string() + "." + std::to_string(::getpid()) + "-" +
                         std::to_string(count.fetch_add(1)) + ".tmp";
  std::optional<Store> store;
  std::optional<Store> new_store;  // at `fresh` until a take is in it
  std::size_t i = 0;
  for (; i < paths.size() && !store.has_value(); ++i) {
    if (!new_store.has_value()) {
      Result<Store> opened = Store::open(fresh);
      if (!opened.ok()) {
        remove_store_files(fresh);
        return Error(opened.error().code(), db.string(), opened.error().what());
      }
      new_store.emplace(std::move(opened).value());
    }
    Result<ImportedTake> imported = import_file(*new_store, paths[i], options, session);
    if (imported.ok()) {
      // The first take is in: the store becomes `db` (closed first, so that its log is
      // checkpointed into the file and removed), unless another run created `db` meanwhile.
      new_store.reset();
      Result<bool> renamed = rename_if_absent(fresh, db);
      if (!renamed.ok()) {
        remove_store_files(fresh);
        return renamed.error();
      }
      if (!renamed.value()) {
        remove_store_files(fresh);
        session->id = 0;  // its row went with the new store
      }
      MOTIONDB_TRY(Store opened, Store::open(db));
      store.emplace(std::move(opened));
      if (!renamed.value()) imported = import_file(*store, paths[i], options, session);
    }
    report_file(i, count_outcome(paths[i], std::move(imported), &report), &report, on_file);
  }
  if (!store.has_value()) {
    new_store.reset();
    remove_store_files(fresh);
    return report;
  }
  for (; i < paths.size(); ++i) {
    Result<ImportedTake> imported = import_file(*store, paths[i], options, session);
    report_file(i, count_outcome(paths[i], std::move(imported), &report), &report, on_file);
  }
  return report;
}

}  // namespace motiondb
