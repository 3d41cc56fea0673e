#include "services/arm_bridge/benchmark.h"

#include <gtest/gtest.h>

#include <cstdio>
#include <string>

namespace msact::arm_bridge {
namespace {

// The first run of `format` in `text`, scanned into the two numbers it ends in; false if absent.
bool Scan2(const std::string& text, const std::string& anchor, const char* format, long long* a,
           long long* b) {
  const size_t at = text.find(anchor);
  return at != std::string::npos && std::sscanf(text.c_str() + at, format, a, b) == 2;
}

TEST(ArmBridgeBenchmarkTest, PrintsTheBusCycleAndTheLoopWithEveryCommandAccounted) {
  BenchConfig config;
  config.bus_cycles = 20;
  config.loop_seconds = 1.0;
  config.wire_timing = false;  // the figures' size does not matter here, only that they come
  ::testing::internal::CaptureStdout();
  const int code = RunBenchmark(config);
  const std::string out = ::testing::internal::GetCapturedStdout();
  ASSERT_EQ(code, 0) << out;
  EXPECT_NE(out.find("bus cycle, one arm (sync read of 9 servos + sync write of 7), 20 cycles"),
            std::string::npos)
      << out;
  EXPECT_NE(out.find("bus cycle, two arms on two buses in parallel"), std::string::npos) << out;
  EXPECT_NE(out.find("0 failed reads"), std::string::npos) << out;
  long long sent = -1, accepted = -1, rejected = -1, writes = -1;
  ASSERT_TRUE(Scan2(out, "commands sent", "commands sent %lld, accepted %lld", &sent, &accepted))
      << out;
  ASSERT_TRUE(Scan2(out, "rejected", "rejected %lld, goal writes %lld", &rejected, &writes)) << out;
  EXPECT_GT(accepted, 10) << out;  // about 50 in one second
  EXPECT_LE(accepted + rejected, sent);
  EXPECT_GT(writes, 0);
  EXPECT_EQ(out.find("skipped"), std::string::npos) << out;
}

}  // namespace
}  // namespace msact::arm_bridge
