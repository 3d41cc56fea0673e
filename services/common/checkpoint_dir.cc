#include "services/common/checkpoint_dir.h"

#include <cstdio>

namespace msact {

std::string CheckpointDirName(int64_t step) {
  char name[32];
  std::snprintf(name, sizeof(name), "step_%08lld", static_cast<long long>(step));
  return name;
}

}  // namespace msact
