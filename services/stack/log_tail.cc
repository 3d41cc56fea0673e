#include "services/stack/log_tail.h"

#include <sys/stat.h>

#include <deque>
#include <fstream>

namespace msact::stack {

std::string ReadLastLines(const std::string& path, int lines) {
  std::ifstream in(path);
  std::deque<std::string> kept;
  std::string line;
  while (std::getline(in, line)) {
    kept.push_back(line);
    if (lines >= 0 && static_cast<int>(kept.size()) > lines) kept.pop_front();
  }
  std::string out;
  for (const std::string& l : kept) out += l + "\n";
  return out;
}

void LogFollower::Add(std::string label, std::string path, bool from_end) {
  Followed file;
  file.label = std::move(label);
  file.path = std::move(path);
  struct stat info {};
  if (stat(file.path.c_str(), &info) == 0) {
    file.inode = info.st_ino;
    file.offset = from_end ? info.st_size : 0;
  }
  files_.push_back(std::move(file));
}

std::vector<std::pair<std::string, std::string>> LogFollower::Poll() {
  std::vector<std::pair<std::string, std::string>> out;
  for (Followed& file : files_) {
    struct stat info {};
    if (stat(file.path.c_str(), &info) != 0) continue;
    if (info.st_ino != file.inode || info.st_size < file.offset) {
      file.inode = info.st_ino;  // replaced or truncated: the new content from its start
      file.offset = 0;
      file.partial.clear();
    }
    if (info.st_size == file.offset) continue;
    std::ifstream in(file.path, std::ios::binary);
    in.seekg(file.offset);
    std::string chunk(static_cast<size_t>(info.st_size - file.offset), '\0');
    in.read(chunk.data(), static_cast<std::streamsize>(chunk.size()));
    chunk.resize(static_cast<size_t>(in.gcount()));
    file.offset += static_cast<int64_t>(chunk.size());
    file.partial += chunk;
    size_t start = 0;
    for (size_t end; (end = file.partial.find('\n', start)) != std::string::npos; start = end + 1) {
      out.emplace_back(file.label, file.partial.substr(start, end - start));
    }
    file.partial.erase(0, start);
  }
  return out;
}

}  // namespace msact::stack
