// Private to libmotiondb: an owned POSIX file descriptor, for the few files that read or write
// through POSIX calls so that every result (EINTR, short reads, fsync, close) is checked.
#ifndef MOTIONDB_SRC_POSIX_FD_H_
#define MOTIONDB_SRC_POSIX_FD_H_

#include <unistd.h>

namespace motiondb {

class Fd {
 public:
  explicit Fd(int fd) : fd_(fd) {}
  Fd(const Fd&) = delete;
  Fd& operator=(const Fd&) = delete;
  ~Fd() {
    if (fd_ >= 0) ::close(fd_);
  }
  int get() const { return fd_; }
  // Gives up ownership: the descriptor stays open.
  int release() {
    const int fd = fd_;
    fd_ = -1;
    return fd;
  }
  // Closes now, reporting the result (close can report a deferred write error).
  bool close() {
    const int fd = fd_;
    fd_ = -1;
    return fd < 0 || ::close(fd) == 0;
  }

 private:
  int fd_;
};

}  // namespace motiondb

#endif  // MOTIONDB_SRC_POSIX_FD_H_
