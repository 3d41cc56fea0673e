#pragma once

#include <filesystem>
#include <stdexcept>
#include <string>

namespace msact {

/// Thrown when a file cannot be written (full disk, no permission); names the file and why.
class FileWriteError : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

/// Replaces `path` with `text` so that a reader, or the next run after a kill, a full disk or a
/// power cut, finds the old file or the new one and never part of either: the text goes to
/// `path`.partial, which is synced to disk and then renamed over `path`. A write that fails
/// leaves `path` as it was, removes the partial and throws FileWriteError.
void WriteFileAtomically(const std::filesystem::path& path, const std::string& text);

}  // namespace msact
