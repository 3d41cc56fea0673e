#include "services/viewer/health_board.h"

#include <gtest/gtest.h>

namespace msact::viewer {
namespace {

service_heartbeat_t Beat(const std::string& service, int32_t pid, int64_t uptime_us,
                         int64_t received, int8_t state = service_heartbeat_t::STATE_RUNNING) {
  service_heartbeat_t h{};
  h.service = service;
  h.host = "rig";
  h.pid = pid;
  h.state = state;
  h.uptime_us = uptime_us;
  h.received = received;
  return h;
}

void AddMetric(service_heartbeat_t* h, const std::string& name, double value) {
  h->metric_names.push_back(name);
  h->metric_values.push_back(value);
  h->num_metrics = static_cast<int32_t>(h->metric_names.size());
}

TEST(HealthBoardTest, RatesRestartsAndSilence) {
  HealthBoard board({});
  board.OnHeartbeat(Beat("msact-sim", 10, 1'000'000, 100), 1'000'000);
  board.OnHeartbeat(Beat("msact-sim", 10, 2'000'000, 250), 2'000'000);
  auto rows = board.Services(2'000'000);
  ASSERT_EQ(rows.size(), 1u);
  EXPECT_DOUBLE_EQ(rows[0].received_hz, 150);
  EXPECT_EQ(rows[0].restarts, 0);
  EXPECT_FALSE(rows[0].silent);
  // Same service and host, a new pid: the same row, one restart.
  board.OnHeartbeat(Beat("msact-sim", 11, 500'000, 10), 3'000'000);
  rows = board.Services(3'000'000);
  ASSERT_EQ(rows.size(), 1u);
  EXPECT_EQ(rows[0].restarts, 1);
  EXPECT_EQ(rows[0].pid, 11);
  rows = board.Services(6'000'001);
  EXPECT_TRUE(rows[0].silent);
  const auto banners = board.Banners(6'000'001);
  ASSERT_EQ(banners.size(), 1u);
  EXPECT_EQ(banners[0].level, "error");
  EXPECT_NE(banners[0].text.find("msact-sim on rig is silent"), std::string::npos);
}

TEST(HealthBoardTest, ErrorAndDegradedServicesRaiseBanners) {
  HealthBoard board({});
  service_heartbeat_t camera = Beat("msact-camera", 1, 1, 0, service_heartbeat_t::STATE_DEGRADED);
  camera.state_detail = "front: no frames";
  board.OnHeartbeat(camera, 1);
  const auto banners = board.Banners(2);
  ASSERT_EQ(banners.size(), 1u);
  EXPECT_EQ(banners[0].level, "warning");
  EXPECT_EQ(banners[0].text, "msact-camera on rig is DEGRADED: front: no frames");
}

TEST(HealthBoardTest, TheArmSideReportsNewlyRejectedCommands) {
  HealthBoard board({});
  service_heartbeat_t bridge = Beat("msact-arm-bridge", 1, 1'000'000, 0);
  AddMetric(&bridge, "holding", 0);
  AddMetric(&bridge, "rejected_stale_seq", 2);
  bridge.num_channels = 1;
  bridge.channel_names = {"ALOHA_COMMAND"};
  bridge.channel_received = {10};
  bridge.channel_dropped = {0};
  bridge.channel_invalid = {1};
  EXPECT_EQ(RejectedCommands(bridge), 3);
  EXPECT_EQ(board.OnHeartbeat(bridge, 1), 0);  // the first beat sets the baseline
  bridge.uptime_us = 2'000'000;
  bridge.metric_values[1] = 4;
  bridge.channel_invalid = {2};
  EXPECT_EQ(board.OnHeartbeat(bridge, 2), 3);
  // A service that is not the arm side reports nothing, whatever its metrics.
  service_heartbeat_t recorder = Beat("msact-recorder", 2, 1, 0);
  AddMetric(&recorder, "rejected_messages", 9);
  EXPECT_FALSE(RejectedCommands(recorder).has_value());
  EXPECT_EQ(board.OnHeartbeat(recorder, 3), 0);
}

}  // namespace
}  // namespace msact::viewer
