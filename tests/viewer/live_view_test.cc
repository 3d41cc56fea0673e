#include "services/viewer/live_view.h"

#include <gtest/gtest.h>

#include <nlohmann/json.hpp>

#include "tests/common/test_messages.h"

namespace msact::viewer {
namespace {

image_t Frame(int64_t seq, int64_t utime) { return testing::RgbFrame("top", 2, 1, utime, seq); }

TEST(LiveViewTest, TheSnapshotCarriesTheOverlayOfItsFrameAndTheBanners) {
  LiveView::Config config;
  config.allow_control = true;
  LiveView live(config);
  live.cameras().OnFrame("top", Frame(0, 100), 1'000'000);
  live.cameras().OnFrame("top", Frame(1, 120), 1'020'000);
  attention_points_t a = testing::AttentionPoints("top", 2, 1, 100, {{0, 0}, {1, 0}});
  a.seq = 3;
  live.cameras().OnAttention(a);
  arm_state_t holding{};
  holding.num_joints = 0;
  holding.status = arm_state_t::STATUS_HOLDING;
  holding.status_detail = "watchdog";
  live.joints().OnState(holding, 1'020'000);

  const nlohmann::json s = live.Snapshot(1'030'000);
  EXPECT_TRUE(s["allow_control"].get<bool>());
  ASSERT_EQ(s["cameras"].size(), 1u);
  EXPECT_EQ(s["cameras"][0]["latest_seq"], 1);
  EXPECT_EQ(s["cameras"][0]["overlay"]["frame_seq"], 0);
  EXPECT_EQ(s["cameras"][0]["overlay"]["points_px"][1][0], 1.0);
  EXPECT_TRUE(s["task"].is_null());
  EXPECT_TRUE(s["policy"].is_null());
  EXPECT_FALSE(s["recorder"]["seen"].get<bool>());
  ASSERT_EQ(s["banners"].size(), 1u);
  EXPECT_EQ(s["banners"][0]["text"], "arms are holding: watchdog");

  // Half a second later the camera is stale too.
  const nlohmann::json later = live.Snapshot(1'600'000);
  ASSERT_EQ(later["banners"].size(), 2u);
  EXPECT_EQ(later["banners"][0]["text"], "camera top is stale: no frame for 580 ms");
  EXPECT_TRUE(later["cameras"][0]["stale"].get<bool>());
}

TEST(LiveViewTest, RejectionsInHeartbeatsReachTheJointPlot) {
  LiveView live({});
  service_heartbeat_t h{};
  h.service = "msact-sim";
  h.host = "h";
  h.pid = 1;
  h.uptime_us = 1;
  h.num_metrics = 2;
  h.metric_names = {"holding", "rejected_commands"};
  h.metric_values = {0, 0};
  live.OnHeartbeat(h, 1'000'000);
  h.uptime_us = 2;
  h.metric_values = {0, 5};
  live.OnHeartbeat(h, 2'000'000);
  const nlohmann::json s = live.Snapshot(2'000'000);
  ASSERT_EQ(s["joints"]["rejected_counts"].size(), 1u);
  EXPECT_EQ(s["joints"]["rejected_counts"][0], 5);
  EXPECT_EQ(s["services"][0]["service"], "msact-sim");
}

TEST(LiveViewTest, TheSimsTaskStageIsShown) {
  LiveView live({});
  sim_task_status_t t{};
  t.task = "transfer_cube";
  t.reward_stage = 2;
  t.max_reward_stage = 3;
  t.stage_name = "lift";
  live.OnTaskStatus(t, 5);
  const nlohmann::json s = live.Snapshot(10);
  EXPECT_EQ(s["task"]["stage_name"], "lift");
  EXPECT_EQ(s["task"]["max_reward_stage"], 3);
}

}  // namespace
}  // namespace msact::viewer
