#include "services/common/checkpoint_dir.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <vector>

namespace msact {
namespace {

// The trainer writes these names and the experiment runner and a resumed run look them up:
// sorting the names must sort the steps.
TEST(CheckpointDirTest, NamesArePaddedSoThatTheySortByStep) {
  EXPECT_EQ(CheckpointDirName(500), "step_00000500");
  EXPECT_EQ(CheckpointDirName(0), "step_00000000");
  std::vector<std::string> names = {CheckpointDirName(10'000), CheckpointDirName(500),
                                    CheckpointDirName(2'500)};
  std::sort(names.begin(), names.end());
  EXPECT_EQ(names, (std::vector<std::string>{"step_00000500", "step_00002500", "step_00010000"}));
}

}  // namespace
}  // namespace msact
