#include "services/recorder/quality_report.h"

#include <gtest/gtest.h>

namespace msact::recorder {
namespace {

TEST(QualityReportTest, RateGapsDropsAndLatencies) {
  QualityMeter dut({"top", "front"});
  // 40 Hz (25 ms) with one 100 ms gap; camera "front" dropped twice, once together with "top".
  int64_t utime = 0;
  for (int t = 0; t < 41; ++t) {
    utime += t == 20 ? 100'000 : 25'000;
    dut.AddTick(utime, {t == 3, t == 3 || t == 9}, 500, 1500 + t, t == 1, false);
  }
  dut.AddStateSeqGap(2);
  const QualityReport report = dut.report();
  EXPECT_EQ(report.num_ticks, 41);
  EXPECT_NEAR(report.duration_s, (39 * 25 + 100) / 1000.0, 1e-9);
  EXPECT_FALSE(report.rate_ok());
  EXPECT_EQ(report.worst_gaps_ms, (std::vector<double>{100, 25, 25}));
  EXPECT_EQ(report.dropped_ticks, 2);
  EXPECT_EQ(report.dropped_frames.at("front"), 2);
  EXPECT_EQ(report.dropped_frames.at("top"), 1);
  EXPECT_EQ(report.stale_action_ticks, 1);
  EXPECT_EQ(report.state_seq_gaps, 2);
  EXPECT_DOUBLE_EQ(*report.state_latency_mean_ms, 0.5);
  EXPECT_DOUBLE_EQ(*report.command_latency_max_ms, 1.54);
  EXPECT_NE(report.Format().find("BELOW 42"), std::string::npos) << report.Format();
  EpisodeMetadata metadata;
  report.ToMetadata(&metadata);
  EXPECT_EQ(metadata.numbers.at("quality_rate_ok"), 0);
  EXPECT_EQ(metadata.numbers.at("quality_dropped_frames_front"), 2);
  EXPECT_EQ(metadata.numbers.at("quality_worst_gap_1_ms"), 100);
}

TEST(QualityReportTest, FiftyHertzIsOk) {
  QualityMeter dut({"top"});
  for (int t = 0; t < 100; ++t) dut.AddTick(t * 20'000, {false});
  EXPECT_NEAR(dut.report().mean_rate_hz, 50, 1e-9);
  EXPECT_TRUE(dut.report().rate_ok());
  EXPECT_FALSE(dut.report().state_latency_mean_ms);
}

}  // namespace
}  // namespace msact::recorder
