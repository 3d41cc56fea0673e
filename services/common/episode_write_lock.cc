#include "services/common/episode_write_lock.h"

#include <fcntl.h>
#include <unistd.h>

namespace msact {
namespace {

struct flock WholeFile(short type) {
  struct flock lock {};
  lock.l_type = type;
  lock.l_whence = SEEK_SET;
  lock.l_start = 0;
  lock.l_len = 0;  // to the end, however long the file grows
  return lock;
}

}  // namespace

EpisodeWriteLock::EpisodeWriteLock(const std::string& path) {
  fd_ = open(path.c_str(), O_RDWR | O_CLOEXEC);
  if (fd_ < 0) return;
  // An open file description's lock, not a process's: no other close() in this process (HDF5
  // opening the same file, say) releases it, and HDF5's own flock() does not meet it.
  struct flock lock = WholeFile(F_WRLCK);
  if (fcntl(fd_, F_OFD_SETLK, &lock) != 0) {
    close(fd_);
    fd_ = -1;
  }
}

EpisodeWriteLock::~EpisodeWriteLock() {
  if (fd_ >= 0) close(fd_);
}

bool EpisodeWriteLock::IsHeld(const std::string& path) {
  const int fd = open(path.c_str(), O_RDONLY | O_CLOEXEC);
  if (fd < 0) return false;
  struct flock lock = WholeFile(F_RDLCK);
  const bool held = fcntl(fd, F_OFD_GETLK, &lock) == 0 && lock.l_type != F_UNLCK;
  close(fd);
  return held;
}

}  // namespace msact
