#pragma once

#include <fcntl.h>
#include <unistd.h>

#include <cerrno>
#include <cstring>
#include <filesystem>
#include <stdexcept>
#include <string>

namespace msact {

/// Thrown when a file cannot be written (full disk, no permission); names the file and why.
class FileWriteError : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

/// Asks the kernel to put what was written to the file or directory `path` on disk (fsync), so
/// that it survives a power cut: a file's bytes, or a directory's entries (a rename into it).
/// Best effort: a path that cannot be opened or synced is passed over.
inline void SyncToDisk(const std::filesystem::path& path) {
  std::error_code ec;
  const int flags =
      O_RDONLY | O_CLOEXEC | (std::filesystem::is_directory(path, ec) ? O_DIRECTORY : 0);
  const int fd = ::open(path.c_str(), flags);
  if (fd < 0) return;
  ::fsync(fd);
  ::close(fd);
}

/// SyncToDisk of the directory that holds `path` (the working directory for a bare name): after
/// a rename to `path`, so that the new name survives a power cut.
inline void SyncParentDirectory(const std::filesystem::path& path) {
  SyncToDisk(path.has_parent_path() ? path.parent_path() : std::filesystem::path("."));
}

/// Replaces `path` with `text` so that a reader, or the next run after a kill, a full disk or a
/// power cut, finds the old file or the new one and never part of either: the text goes to
/// `path`.partial, which is synced to disk and then renamed over `path`. A write that fails
/// leaves `path` as it was, removes the partial and throws FileWriteError.
inline void WriteFileAtomically(const std::filesystem::path& path, const std::string& text) {
  const std::string partial = path.string() + ".partial";
  const auto fail = [&](const char* what, int error) {
    std::error_code ignored;
    std::filesystem::remove(partial, ignored);
    throw FileWriteError("cannot write " + path.string() + ": " + what + ": " +
                         std::strerror(error));
  };
  const int fd = ::open(partial.c_str(), O_WRONLY | O_CREAT | O_TRUNC | O_CLOEXEC, 0644);
  if (fd < 0) fail("open", errno);
  for (size_t written = 0; written < text.size();) {
    const ssize_t n = ::write(fd, text.data() + written, text.size() - written);
    if (n < 0 && errno == EINTR) continue;
    if (n <= 0) {
      const int error = n < 0 ? errno : ENOSPC;
      ::close(fd);
      fail("write", error);
    }
    written += static_cast<size_t>(n);
  }
  // Durable before it is renamed into place: a power cut must not leave an empty file there.
  if (::fsync(fd) != 0 && errno != EINVAL) {
    const int error = errno;
    ::close(fd);
    fail("fsync", error);
  }
  if (::close(fd) != 0) fail("close", errno);
  if (::rename(partial.c_str(), path.c_str()) != 0) fail("rename", errno);
  SyncParentDirectory(path);
}

}  // namespace msact
