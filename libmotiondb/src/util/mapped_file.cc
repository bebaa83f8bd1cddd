#include "mapped_file.h"

#include <fcntl.h>
#include <sys/mman.h>

#include <cerrno>
#include <cstring>
#include <string>
#include <utility>

#include "posix_fd.h"

namespace motiondb {

MappedFile::MappedFile(MappedFile&& other) noexcept
    : data_(std::exchange(other.data_, nullptr)),
      size_(std::exchange(other.size_, 0)),
      stat_(other.stat_) {}

MappedFile& MappedFile::operator=(MappedFile&& other) noexcept {
  if (this != &other) {
    if (data_ != nullptr) ::munmap(data_, size_);
    data_ = std::exchange(other.data_, nullptr);
    size_ = std::exchange(other.size_, 0);
    stat_ = other.stat_;
  }
  return *this;
}

MappedFile::~MappedFile() {
  if (data_ != nullptr) ::munmap(data_, size_);
}

Result<MappedFile> MappedFile::open(const std::filesystem::path& path, std::string_view what) {
  const std::string where = path.string();
  Fd fd(::open(path.c_str(), O_RDONLY | O_CLOEXEC));
  if (fd.get() < 0) {
    if (errno == ENOENT) {
      return Error(ErrorCode::kNotFound, where, std::string(what) + " does not exist");
    }
    return Error(ErrorCode::kIoError, where, std::string("cannot open: ") + std::strerror(errno));
  }
  MappedFile file;
  if (::fstat(fd.get(), &file.stat_) != 0 || !S_ISREG(file.stat_.st_mode)) {
    return Error(ErrorCode::kIoError, where, "not a readable regular file");
  }
  file.size_ = static_cast<std::size_t>(file.stat_.st_size);
  if (file.size_ == 0) return file;
  void* data = ::mmap(nullptr, file.size_, PROT_READ, MAP_SHARED, fd.get(), 0);
  if (data == MAP_FAILED) {
    file.size_ = 0;
    return Error(ErrorCode::kIoError, where, std::string("cannot map: ") + std::strerror(errno));
  }
  file.data_ = data;  // the mapping keeps the file open; the descriptor closes here
  return file;
}

void MappedFile::advise_sequential() const {
  if (data_ != nullptr) ::madvise(data_, size_, MADV_SEQUENTIAL);
}

void MappedFile::advise_random() const {
  if (data_ != nullptr) ::madvise(data_, size_, MADV_RANDOM);
}

}  // namespace motiondb
