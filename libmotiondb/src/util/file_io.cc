// POSIX file descriptors rather than iostreams: every call's result is checked (an ofstream
// cannot report a failed fsync or close), EINTR is retried, and errno names the reason.
#include "motiondb/file_io.h"

#include <fcntl.h>
#include <signal.h>
#include <sys/file.h>
#include <sys/stat.h>
#include <unistd.h>

#include <algorithm>
#include <atomic>
#include <cerrno>
#include <cstdio>
#include <cstring>
#include <limits>
#include <new>
#include <string>
#include <utility>

#include "motiondb/sha256.h"
#include "posix_fd.h"

namespace motiondb {
namespace {

namespace fs = std::filesystem;

std::string errno_text() { return std::strerror(errno); }

// Reads up to `size` bytes; 0 at the end of the file, -1 on an error (errno set).
ssize_t read_some(int fd, char* buffer, std::size_t size) {
  for (;;) {
    const ssize_t got = ::read(fd, buffer, size);
    if (got >= 0 || errno != EINTR) return got;
  }
}

bool write_all(int fd, const char* p, std::size_t size) {
  while (size > 0) {
    const ssize_t put = ::write(fd, p, size);
    if (put < 0 && errno == EINTR) continue;
    if (put <= 0) return false;
    p += put;
    size -= static_cast<std::size_t>(put);
  }
  return true;
}

// Counts lines across the chunks of one read; fails once a line exceeds the limit.
class LineMeter {
 public:
  explicit LineMeter(std::size_t limit) : limit_(limit) {}

  // False once the line being read is longer than the limit.
  bool feed(const char* p, const char* end) {
    for (;;) {
      const void* found = std::memchr(p, '\n', static_cast<std::size_t>(end - p));
      const char* line_end = found ? static_cast<const char*>(found) : end;
      line_bytes_ += static_cast<std::size_t>(line_end - p);
      if (line_bytes_ > limit_) return false;
      if (!found) return true;
      line_bytes_ = 0;
      ++line_;
      p = line_end + 1;
    }
  }
  long line() const { return line_; }

 private:
  std::size_t limit_;
  std::size_t line_bytes_ = 0;
  long line_ = 1;
};

Result<std::string> read_open_file(int fd, const fs::path& path, std::uint64_t file_size,
                                   const ReadFileOptions& options) {
  const std::string where = path.string();
  std::string bytes;
  if (file_size > 0 && file_size < bytes.max_size()) {
    bytes.reserve(static_cast<std::size_t>(file_size));
  }
  LineMeter meter(options.max_line_bytes);
  std::string buffer(1 << 16, '\0');
  for (;;) {
    const ssize_t got = read_some(fd, buffer.data(), buffer.size());
    if (got < 0) {
      return Error(ErrorCode::kIoError, where,
                   "cannot read " + std::string(options.what) + ": " + errno_text());
    }
    if (got == 0) return bytes;
    const char* const begin = buffer.data();
    if (options.max_line_bytes > 0 && !meter.feed(begin, begin + got)) {
      return Error(ErrorCode::kLimitExceeded, at_line(where, meter.line()),
                   "line is more than " + std::to_string(options.max_line_bytes) + " bytes long" +
                       std::string(options.line_limit_note));
    }
    if (options.max_bytes > 0 && bytes.size() + static_cast<std::size_t>(got) > options.max_bytes) {
      return Error(ErrorCode::kLimitExceeded, where,
                   "file is more than " + std::to_string(options.max_bytes) + " bytes long");
    }
    bytes.append(begin, static_cast<std::size_t>(got));
  }
}

// Re-reads `size` bytes of the file at `fd` and compares their SHA-256 with `expected`.
bool content_matches(int fd, std::uint64_t size, const Sha256Digest& expected) {
  struct stat st;
  if (::fstat(fd, &st) != 0 || static_cast<std::uint64_t>(st.st_size) != size) return false;
  Sha256 hasher;
  std::string buffer(1 << 20, '\0');
  std::uint64_t total = 0;
  for (;;) {
    const ssize_t got = read_some(fd, buffer.data(), buffer.size());
    if (got < 0) return false;
    if (got == 0) break;
    hasher.update(buffer.data(), static_cast<std::size_t>(got));
    total += static_cast<std::uint64_t>(got);
  }
  return total == size && hasher.finish() == expected;
}

// fsync of the folder, so that the rename itself survives a crash. EINVAL: the file system
// cannot sync folders (nothing more can be done there).
bool sync_folder(const fs::path& folder) {
  Fd fd(::open(folder.empty() ? "." : folder.c_str(), O_RDONLY | O_DIRECTORY | O_CLOEXEC));
  if (fd.get() < 0) return false;
  return ::fsync(fd.get()) == 0 || errno == EINVAL;
}

}  // namespace

Result<std::string> read_file(const fs::path& path, const ReadFileOptions& options) {
  const std::string where = path.string();
  Fd fd(::open(path.c_str(), O_RDONLY | O_CLOEXEC));
  if (fd.get() < 0) {
    if (errno == ENOENT) {
      return Error(ErrorCode::kNotFound, where, "no such " + std::string(options.what));
    }
    return Error(ErrorCode::kIoError, where,
                 "cannot open " + std::string(options.what) + ": " + errno_text());
  }
  struct stat st;
  if (::fstat(fd.get(), &st) != 0) {
    return Error(ErrorCode::kIoError, where,
                 "cannot open " + std::string(options.what) + ": " + errno_text());
  }
  const auto size = static_cast<std::uint64_t>(std::max<off_t>(st.st_size, 0));
  if (options.max_bytes > 0 && size > options.max_bytes) {
    return Error(ErrorCode::kLimitExceeded, where,
                 "file is " + std::to_string(size) + " bytes, more than the limit of " +
                     std::to_string(options.max_bytes));
  }
  try {
    return read_open_file(fd.get(), path, size, options);
  } catch (const std::bad_alloc&) {
    return Error(ErrorCode::kLimitExceeded, where, "file too large to read into memory");
  }
}

Status write_file_atomically(const fs::path& path, std::initializer_list<std::string_view> chunks) {
  return write_file_atomically(path, chunks, AtomicWriteOptions{});
}

Status write_file_atomically(const fs::path& path, std::initializer_list<std::string_view> chunks,
                             const AtomicWriteOptions& options) {
  static std::atomic<std::uint64_t> private_count{0};
  const fs::path tmp = options.private_temp
                           ? fs::path(path.string() + "." + std::to_string(::getpid()) + "-" +
                                      std::to_string(private_count.fetch_add(1)) + ".tmp")
                           : fs::path(path.string() + ".tmp");
  const auto fail = [&tmp](const std::string& what) {
    const std::string reason = errno_text();
    ::unlink(tmp.c_str());
    return Error(ErrorCode::kIoError, tmp.string(), what + ": " + reason);
  };
  Sha256 hasher;
  std::uint64_t total = 0;
  {
    const int exclusive = options.private_temp ? O_EXCL : O_TRUNC;
    Fd fd(::open(tmp.c_str(), O_WRONLY | O_CREAT | exclusive | O_CLOEXEC, 0644));
    if (fd.get() < 0) return fail("cannot create");
    for (std::string_view chunk : chunks) {
      if (!write_all(fd.get(), chunk.data(), chunk.size())) return fail("write failed");
      hasher.update(chunk.data(), chunk.size());
      total += chunk.size();
    }
    if (::fsync(fd.get()) != 0) return fail("fsync failed");
    if (!fd.close()) return fail("close failed");
  }
  {
    Fd fd(::open(tmp.c_str(), O_RDONLY | O_CLOEXEC));
    if (fd.get() < 0) return fail("cannot reopen to verify");
    if (!content_matches(fd.get(), total, hasher.finish())) {
      errno = EIO;
      return fail("re-read size or content differs from what was written");
    }
  }
  if (options.no_replace) {
    if (::renameat2(AT_FDCWD, tmp.c_str(), AT_FDCWD, path.c_str(), RENAME_NOREPLACE) != 0) {
      const bool exists = errno == EEXIST;
      if (exists) errno = EEXIST;
      return fail(exists ? "not renamed: " + path.string() + " already exists"
                         : "cannot rename to " + path.string());
    }
  } else if (std::rename(tmp.c_str(), path.c_str()) != 0) {
    return fail("cannot rename to " + path.string());
  }
  if (!sync_folder(path.parent_path())) {
    return Error(
        ErrorCode::kIoError, path.parent_path().string(),
        "cannot sync the folder after renaming " + path.filename().string() + ": " + errno_text());
  }
  return {};
}

Status write_file_atomically(const fs::path& path, std::string_view contents) {
  return write_file_atomically(path, {contents});
}

Result<bool> rename_if_absent(const fs::path& from, const fs::path& to) {
  if (::renameat2(AT_FDCWD, from.c_str(), AT_FDCWD, to.c_str(), RENAME_NOREPLACE) != 0) {
    if (errno == EEXIST) return false;
    return Error(ErrorCode::kIoError, from.string(),
                 "cannot rename to " + to.string() + ": " + errno_text());
  }
  if (!sync_folder(to.parent_path())) {
    return Error(
        ErrorCode::kIoError, to.parent_path().string(),
        "cannot sync the folder after renaming " + to.filename().string() + ": " + errno_text());
  }
  return true;
}

std::optional<PrivateTempName> parse_private_temp_name(std::string_view file_name) {
  constexpr std::string_view kSuffix = ".tmp";
  if (file_name.size() <= kSuffix.size() ||
      file_name.substr(file_name.size() - kSuffix.size()) != kSuffix) {
    return std::nullopt;
  }
  const std::string_view stem = file_name.substr(0, file_name.size() - kSuffix.size());
  const std::size_t dash = stem.rfind('-');
  const std::size_t dot = dash == std::string_view::npos ? dash : stem.rfind('.', dash);
  if (dot == std::string_view::npos || dot == 0) return std::nullopt;
  const std::string_view pid = stem.substr(dot + 1, dash - dot - 1);
  const std::string_view count = stem.substr(dash + 1);
  const auto digits = [](std::string_view text) {
    return !text.empty() && text.size() <= 18 &&
           std::all_of(text.begin(), text.end(), [](char c) { return c >= '0' && c <= '9'; });
  };
  if (!digits(pid) || !digits(count)) return std::nullopt;
  PrivateTempName out;
  out.target = std::string(stem.substr(0, dot));
  out.pid = std::stoll(std::string(pid));
  return out;
}

bool PrivateTempName::writer_running() const {
  if (pid <= 0 || pid > std::numeric_limits<pid_t>::max()) return false;
  // ESRCH: no such process. EPERM (another user's) and success: it runs.
  return ::kill(static_cast<pid_t>(pid), 0) == 0 || errno != ESRCH;
}

FileLock::FileLock(FileLock&& other) noexcept : fd_(std::exchange(other.fd_, -1)) {}

FileLock& FileLock::operator=(FileLock&& other) noexcept {
  if (this != &other) {
    if (fd_ >= 0) ::close(fd_);
    fd_ = std::exchange(other.fd_, -1);
  }
  return *this;
}

FileLock::~FileLock() {
  if (fd_ >= 0) ::close(fd_);  // closing the descriptor releases the lock
}

Result<FileLock> FileLock::acquire(const fs::path& path) {
  Fd fd(::open(path.c_str(), O_RDWR | O_CREAT | O_CLOEXEC, 0644));
  if (fd.get() < 0) {
    return Error(ErrorCode::kIoError, path.string(),
                 "cannot create the lock file: " + errno_text());
  }
  while (::flock(fd.get(), LOCK_EX) != 0) {
    if (errno != EINTR) {
      return Error(ErrorCode::kIoError, path.string(), "cannot lock: " + errno_text());
    }
  }
  FileLock lock(fd.get());
  (void)fd.release();
  return lock;
}

bool FileLock::held_elsewhere(const fs::path& path) {
  Fd fd(::open(path.c_str(), O_RDONLY | O_CLOEXEC));
  if (fd.get() < 0) return false;
  if (::flock(fd.get(), LOCK_SH | LOCK_NB) == 0) return false;  // released with the descriptor
  return errno == EWOULDBLOCK;
}

}  // namespace motiondb
