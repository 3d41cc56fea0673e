#pragma once

#include <cstdint>
#include <string>
#include <utility>
#include <vector>

namespace msact::stack {

/// The last `lines` lines of the file at `path` (every line when lines < 0), each ending in
/// '\n'; empty when the file is missing or unreadable.
std::string ReadLastLines(const std::string& path, int lines);

/// Follows log files as `tail -F` does: each Poll() returns the complete lines appended since
/// the previous one, labelled with their file's label, and notices a file that is truncated or
/// replaced (the next `up` rotates logs) or that appears later. Not thread-safe.
class LogFollower {
 public:
  /// Follows `path` from its current end (`from_end`) or from its start.
  void Add(std::string label, std::string path, bool from_end);
  /// New complete lines (without '\n') as (label, line), file by file.
  std::vector<std::pair<std::string, std::string>> Poll();

 private:
  struct Followed {
    std::string label;
    std::string path;
    uint64_t inode = 0;
    int64_t offset = 0;   ///< [bytes] read so far
    std::string partial;  ///< an unfinished last line
  };
  std::vector<Followed> files_;
};

}  // namespace msact::stack
