// Private to libmotiondb: a whole file mapped read-only (mmap), for the index loader. Mapping
// instead of reading makes a load cost the pages a query touches, not the file's size: the kernel
// reads a page on first access and may drop it again under memory pressure (it is backed by the
// file, not by swap). The bytes are the file's own: motiondb never changes a file in place (every
// writer goes through write_file_atomically, a new inode renamed over the old), so the pages of a
// mapped file stay what was checked. A file truncated by another program while mapped would raise
// SIGBUS on access; that is outside what the loader can check.
#ifndef MOTIONDB_SRC_MAPPED_FILE_H_
#define MOTIONDB_SRC_MAPPED_FILE_H_

#include <sys/stat.h>

#include <cstddef>
#include <filesystem>
#include <string_view>

#include "motiondb/error.h"

namespace motiondb {

class MappedFile {
 public:
  MappedFile() = default;
  MappedFile(MappedFile&& other) noexcept;
  MappedFile& operator=(MappedFile&& other) noexcept;
  MappedFile(const MappedFile&) = delete;
  MappedFile& operator=(const MappedFile&) = delete;
  ~MappedFile();

  // Maps the regular file at `path`; `what` names it in errors ("index header does not exist").
  // kNotFound if it does not exist, kIoError if it cannot be opened, is not a regular file or
  // cannot be mapped. An empty file maps to an empty view. The fstat taken on the open
  // descriptor, before any byte is read, is kept: stat() is what the file was when mapped.
  static Result<MappedFile> open(const std::filesystem::path& path, std::string_view what);

  std::string_view bytes() const { return {static_cast<const char*>(data_), size_}; }
  const struct stat& stat() const { return stat_; }
  // Tells the kernel the whole mapping is about to be read in order (madvise SEQUENTIAL), or
  // only here and there (RANDOM). Advice only: errors are ignored.
  void advise_sequential() const;
  void advise_random() const;

 private:
  void* data_ = nullptr;
  std::size_t size_ = 0;
  struct stat stat_ {};
};

}  // namespace motiondb

#endif  // MOTIONDB_SRC_MAPPED_FILE_H_
