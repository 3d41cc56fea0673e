#include "services/stack/log_tail.h"

#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>

#include "tests/common/test_support.h"

namespace msact::stack {
namespace {

using Lines = std::vector<std::pair<std::string, std::string>>;

void Append(const std::string& path, const std::string& text) {
  std::ofstream(path, std::ios::app) << text;
}

TEST(StackLogTailTest, ReadsTheLastLines) {
  const testing::ScopedTempDir dir("msact_log_tail");
  const std::string path = dir / "a.log";
  Append(path, "1\n2\n3\n4");
  EXPECT_EQ(ReadLastLines(path, 2), "3\n4\n");
  EXPECT_EQ(ReadLastLines(path, -1), "1\n2\n3\n4\n");
  EXPECT_EQ(ReadLastLines(path, 0), "");
  EXPECT_EQ(ReadLastLines(dir / "missing.log", 5), "");
}

TEST(StackLogTailTest, FollowsAppendsTruncationReplacementAndLateFiles) {
  const testing::ScopedTempDir dir("msact_log_tail");
  const std::string a = dir / "a.log", b = dir / "b.log";
  Append(a, "old\n");
  LogFollower dut;
  dut.Add("a", a, /*from_end=*/true);
  dut.Add("b", b, /*from_end=*/true);  // does not exist yet
  EXPECT_TRUE(dut.Poll().empty());
  Append(a, "new 1\nnew ");
  EXPECT_EQ(dut.Poll(), (Lines{{"a", "new 1"}}));
  Append(a, "2\n");
  Append(b, "b first\n");
  EXPECT_EQ(dut.Poll(), (Lines{{"a", "new 2"}, {"b", "b first"}}));
  // The next `up` rotates logs: a new file under the same name is read from its start.
  std::filesystem::rename(a, a + ".1");
  Append(a, "rotated\n");
  EXPECT_EQ(dut.Poll(), (Lines{{"a", "rotated"}}));
  std::ofstream(b, std::ios::trunc) << "x\n";
  EXPECT_EQ(dut.Poll(), (Lines{{"b", "x"}}));
}

}  // namespace
}  // namespace msact::stack
