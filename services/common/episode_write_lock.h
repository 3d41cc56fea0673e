#pragma once

#include <string>

namespace msact {

/// Marks an episode file as being written, for every process on this machine: a write lock of
/// its own open file description (fcntl F_OFD_SETLK) over the whole file, held while the object
/// lives and released by the kernel when the writer dies. `msact-recorder repair` and `verify`
/// ask IsHeld so that they never take a recording in progress for one a crash left behind.
/// Best effort: where the file system refuses the lock (some network file systems), held() is
/// false and the episode is written all the same.
class EpisodeWriteLock {
 public:
  explicit EpisodeWriteLock(const std::string& path);
  ~EpisodeWriteLock();
  EpisodeWriteLock(const EpisodeWriteLock&) = delete;
  EpisodeWriteLock& operator=(const EpisodeWriteLock&) = delete;

  bool held() const { return fd_ >= 0; }

  /// Whether an EpisodeWriteLock, in this process or another, holds `path` now.
  static bool IsHeld(const std::string& path);

 private:
  int fd_ = -1;
};

}  // namespace msact
