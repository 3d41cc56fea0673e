#include "services/common/progress.h"

#include <gtest/gtest.h>

#include <cstdio>
#include <string>
#include <vector>

namespace msact {
namespace {

// What a CI log (not a terminal) shows of a long job.
class ProgressTest : public ::testing::Test {
 protected:
  std::vector<std::string> Printed() {
    std::fflush(out_);
    std::rewind(out_);
    std::vector<std::string> lines;
    char line[512];
    while (std::fgets(line, sizeof line, out_)) lines.emplace_back(line);
    return lines;
  }
  void TearDown() override { std::fclose(out_); }

  std::FILE* out_ = std::tmpfile();
  FakeClock clock_;
};

TEST_F(ProgressTest, ALogGetsALineAtMostEveryIntervalWithTheRateAndEta) {
  ProgressBar dut("train", 10, out_, &clock_, /*min_interval_s=*/5.0);
  dut.Update(1);  // at monotonic time 0: still the first line
  clock_.AdvanceNs(1'000'000'000);
  dut.Update(2);  // 1 s later: too soon
  clock_.AdvanceNs(5'000'000'000);
  dut.Update(3, "loss 0.5");
  dut.Finish("done");
  const std::vector<std::string> lines = Printed();
  ASSERT_EQ(lines.size(), 3u);
  EXPECT_NE(lines[0].find("1/10"), std::string::npos) << lines[0];
  // 3 units in 6 s: 7 left at 0.5 per second.
  EXPECT_NE(lines[1].find("3/10  30% 6s elapsed, ETA 14s  loss 0.5"), std::string::npos)
      << lines[1];
  EXPECT_NE(lines[2].find("done"), std::string::npos) << "Finish always prints";
}

TEST_F(ProgressTest, DurationsReadAsHoursMinutesOrSeconds) {
  EXPECT_EQ(ProgressBar::FormatDuration(12.4), "12s");
  EXPECT_EQ(ProgressBar::FormatDuration(185), "3m05s");
  EXPECT_EQ(ProgressBar::FormatDuration(3720), "1h02m");
}

}  // namespace
}  // namespace msact
