// Whole-file reading and writing: the one place that opens a file for writing, and the one
// atomic-file writer (LevelDB keeps this job in env_posix.cc). Every file motiondb writes — index
// headers and payloads, BVH, SVG plots, generated gesture sets, evaluation reports — goes through
// write_file_atomically, so a reader sees either the old file or the complete new one, never a
// torn one, and a crash leaves at most a "<name>.tmp" beside it.
#ifndef MOTIONDB_FILE_IO_H_
#define MOTIONDB_FILE_IO_H_

#include <cstddef>
#include <cstdint>
#include <filesystem>
#include <initializer_list>
#include <optional>
#include <string>
#include <string_view>

#include "motiondb/error.h"

namespace motiondb {

struct ReadFileOptions {
  // Names the file in errors: "no such <what>", "cannot open <what>: <reason>".
  std::string_view what = "file";
  // 0: any size. Otherwise a larger file is kLimitExceeded before any of it is read.
  std::uint64_t max_bytes = 0;
  // 0: lines are not measured. Otherwise lines are measured while reading, so that a line of
  // gigabytes (or a sparse file of zeros) is refused after this many bytes instead of after it is
  // all in memory: kLimitExceeded at "<path>:<line>", "line is more than N bytes long" followed
  // by line_limit_note.
  std::size_t max_line_bytes = 0;
  std::string_view line_limit_note;
};

// The whole content of the file at `path`. kNotFound if it does not exist, kLimitExceeded for the
// limits above or when memory runs out, kIoError if it cannot be opened or read (a directory:
// "cannot read <what>: Is a directory"). Errors name `path` as where.
Result<std::string> read_file(const std::filesystem::path& path,
                              const ReadFileOptions& options = {});

// Writes the concatenation of `chunks` to "<path>.tmp", fsyncs and closes it (checking both),
// re-reads it to check its size and SHA-256 against what was written, renames it over `path`
// and fsyncs the folder. On any failure the temporary file is removed, `path` is as it was and
// the error (kIoError, where = the temporary file) says which step failed and why. The folder
// must exist. The views must stay valid for the call.
Status write_file_atomically(const std::filesystem::path& path,
                             std::initializer_list<std::string_view> chunks);
Status write_file_atomically(const std::filesystem::path& path, std::string_view contents);

struct AtomicWriteOptions {
  // The temporary file is "<path>.<pid>-<n>.tmp" (n counts this process's writes), created
  // exclusively: writers in several processes or threads may then race for the same `path`,
  // and the last rename wins with a whole file. Default: "<path>.tmp", for one writer at a time.
  bool private_temp = false;
  // Refuse to replace an existing `path`: the rename is renameat2(RENAME_NOREPLACE), so a file
  // that appears after any earlier check is still never overwritten. That failure is kIoError
  // whose what() says "<path> already exists"; `path` is untouched, the temporary file removed.
  bool no_replace = false;
};
Status write_file_atomically(const std::filesystem::path& path,
                             std::initializer_list<std::string_view> chunks,
                             const AtomicWriteOptions& options);

// Renames `from` to `to` unless `to` exists (renameat2 RENAME_NOREPLACE: also when it appears
// meanwhile), then syncs the folder of `to`. False, changing nothing, when `to` exists; kIoError
// naming `from` for any other failure.
Result<bool> rename_if_absent(const std::filesystem::path& from, const std::filesystem::path& to);

// What the name of a private temporary of write_file_atomically, "<name>.<pid>-<n>.tmp", says:
// the file it was to become and the process that writes it.
struct PrivateTempName {
  std::string target;  // "<name>"
  std::int64_t pid = 0;
  // Whether that process exists. One gone means the temporary is a killed run's leftover. A
  // process of that id in another PID namespace is not seen, and a new process that reuses the id
  // keeps the temporary (never one removed too many).
  bool writer_running() const;
};
// None for a name of any other form.
std::optional<PrivateTempName> parse_private_temp_name(std::string_view file_name);

// An exclusive flock(2) on a lock file, held until destroyed or until the process ends, however it
// ends (a killed holder leaves no stale lock). Move-only.
class FileLock {
 public:
  FileLock(FileLock&& other) noexcept;
  FileLock& operator=(FileLock&& other) noexcept;
  FileLock(const FileLock&) = delete;
  FileLock& operator=(const FileLock&) = delete;
  ~FileLock();

  // Waits until this process holds the lock on `path`, creating the file (mode 0644) if missing.
  // kIoError names the file when it cannot be created or locked.
  static Result<FileLock> acquire(const std::filesystem::path& path);
  // Whether another open of `path` holds the lock now; false for a missing file (or one this
  // process cannot open).
  static bool held_elsewhere(const std::filesystem::path& path);

 private:
  explicit FileLock(int fd) : fd_(fd) {}
  int fd_ = -1;
};

}  // namespace motiondb

#endif  // MOTIONDB_FILE_IO_H_
