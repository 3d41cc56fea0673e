#include "services/common/atomic_file.h"

#include <fcntl.h>
#include <unistd.h>

#include <cerrno>
#include <cstring>

namespace msact {

void WriteFileAtomically(const std::filesystem::path& path, const std::string& text) {
  const std::string partial = path.string() + ".partial";
  const auto fail = [&](const char* what, int error) {
    std::error_code ignored;
    std::filesystem::remove(partial, ignored);
    throw FileWriteError("cannot write " + path.string() + ": " + what + ": " +
                         std::strerror(error));
  };
  const int fd = open(partial.c_str(), O_WRONLY | O_CREAT | O_TRUNC | O_CLOEXEC, 0644);
  if (fd < 0) fail("open", errno);
  for (size_t written = 0; written < text.size();) {
    const ssize_t n = write(fd, text.data() + written, text.size() - written);
    if (n < 0 && errno == EINTR) continue;
    if (n <= 0) {
      const int error = n < 0 ? errno : ENOSPC;
      close(fd);
      fail("write", error);
    }
    written += static_cast<size_t>(n);
  }
  // Durable before it is renamed into place: a power cut must not leave an empty file there.
  if (fsync(fd) != 0 && errno != EINVAL) {
    const int error = errno;
    close(fd);
    fail("fsync", error);
  }
  if (close(fd) != 0) fail("close", errno);
  if (rename(partial.c_str(), path.c_str()) != 0) fail("rename", errno);
}

}  // namespace msact
