#include "services/stack/net_check.h"

#include <gtest/gtest.h>

#include "services/common/message_validation.h"

namespace msact::stack {
namespace {

constexpr int64_t kMsNs = 1'000'000;
constexpr int64_t kUtime = 1'700'000'000'000'000;

TEST(StackNetCheckTest, ProbesAreValidFramesOfTheirSize) {
  NetCheckProber dut("pc/1", DefaultProbeSizes());
  const image_t small = dut.MakeProbe(0, kUtime, 0);
  const image_t frame = dut.MakeProbe(1, kUtime, 0);
  EXPECT_EQ(Validate(small), "");
  EXPECT_EQ(Validate(frame), "");
  EXPECT_EQ(small.size, 16 * 16 * 3);
  EXPECT_EQ(frame.size, 480 * 640 * 3);
  EXPECT_NE(small.frame_index, frame.frame_index);
}

TEST(StackNetCheckTest, EchoesAreMatchedToOurProbesAndTimed) {
  NetCheckProber dut("pc/1", DefaultProbeSizes());
  const image_t a = dut.MakeProbe(0, kUtime, 0);
  const image_t b = dut.MakeProbe(1, kUtime, 0);
  dut.MakeProbe(1, kUtime, 0);  // never answered
  EXPECT_FALSE(dut.answered_any());
  ASSERT_TRUE(MakeEcho(a, "gpu").has_value());
  EXPECT_TRUE(dut.OnEcho(*MakeEcho(a, "gpu"), 2 * kMsNs));
  EXPECT_FALSE(dut.OnEcho(*MakeEcho(a, "gpu"), 3 * kMsNs)) << "a duplicate counts once";
  EXPECT_TRUE(dut.OnEcho(*MakeEcho(b, "gpu"), 8 * kMsNs));
  EXPECT_TRUE(dut.answered_any());

  NetCheckProber other("pc/2", DefaultProbeSizes());
  EXPECT_FALSE(other.OnEcho(*MakeEcho(a, "gpu"), 1)) << "someone else's probe";
  EXPECT_FALSE(MakeEcho(*MakeEcho(a, "gpu"), "x").has_value()) << "echoes are not echoed";
  image_t camera = a;
  camera.camera_name = "top";
  EXPECT_FALSE(MakeEcho(camera, "gpu").has_value());

  const NetCheckResult result = dut.Result();
  ASSERT_EQ(result.sizes.size(), 2u);
  EXPECT_EQ(result.sizes[0].sent, 1);
  EXPECT_EQ(result.sizes[0].answered, 1);
  EXPECT_DOUBLE_EQ(result.sizes[0].rtt_p50_ms, 2.0);
  EXPECT_EQ(result.sizes[1].sent, 2);
  EXPECT_EQ(result.sizes[1].answered, 1);
  EXPECT_DOUBLE_EQ(result.sizes[1].rtt_max_ms, 8.0);
  EXPECT_EQ(result.responders, (std::set<std::string>{"gpu"}));
  EXPECT_FALSE(result.passed()) << "half the frames were lost";
}

TEST(StackNetCheckTest, PassesWhenEnoughOfEverySizeCameBack) {
  NetCheckProber dut("pc/1", DefaultProbeSizes());
  for (int i = 0; i < 10; ++i) {
    for (size_t size = 0; size < 2; ++size) {
      const image_t probe = dut.MakeProbe(size, kUtime, 0);
      if (i < 8) dut.OnEcho(*MakeEcho(probe, "gpu"), kMsNs);
    }
  }
  EXPECT_TRUE(dut.Result().passed());
  EXPECT_FALSE(NetCheckResult{}.passed());
}

TEST(StackNetCheckTest, ReportGivesTheVerdictAndLikelyCauses) {
  NetCheckProber silent("pc/1", {DefaultProbeSizes().front()});
  silent.MakeProbe(0, kUtime, 0);
  const std::string nobody =
      FormatNetCheckReport(silent.Result(), "udpm://239.255.76.67:7667?ttl=0", "pc", 212992);
  EXPECT_NE(nobody.find("FAIL"), std::string::npos);
  EXPECT_NE(nobody.find("answered by: nobody"), std::string::npos);
  EXPECT_NE(nobody.find("ttl is 0"), std::string::npos);
  EXPECT_NE(nobody.find("--listen"), std::string::npos);

  NetCheckProber frames_lost("pc/1", DefaultProbeSizes());
  frames_lost.OnEcho(*MakeEcho(frames_lost.MakeProbe(0, kUtime, 0), "gpu"), kMsNs);
  frames_lost.MakeProbe(1, kUtime, 0);
  const std::string lost =
      FormatNetCheckReport(frames_lost.Result(), "udpm://239.255.76.67:7667?ttl=1", "pc", 212992);
  EXPECT_NE(lost.find("raise net.core.rmem_max"), std::string::npos) << lost;
  EXPECT_EQ(lost.find("ttl is 0"), std::string::npos);
}

TEST(StackNetCheckTest, ReadsTheTtlOfAUrl) {
  EXPECT_EQ(UdpmTtl("udpm://239.255.76.67:7667?ttl=1&recv_buf_size=1"), 1);
  EXPECT_EQ(UdpmTtl("udpm://239.255.76.67:7667?recv_buf_size=1&ttl=0"), 0);
  EXPECT_EQ(UdpmTtl("udpm://239.255.76.67:7667"), std::nullopt);
}

}  // namespace
}  // namespace msact::stack
