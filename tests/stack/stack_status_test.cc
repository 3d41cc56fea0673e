#include "services/stack/stack_status.h"

#include <gtest/gtest.h>

namespace msact::stack {
namespace {

constexpr int64_t kSecondNs = 1'000'000'000;

service_heartbeat_t Heartbeat(const std::string& service, const std::string& host, int pid,
                              int8_t state = service_heartbeat_t::STATE_RUNNING) {
  service_heartbeat_t hb{};
  hb.service = service;
  hb.host = host;
  hb.pid = pid;
  hb.state = state;
  hb.received = 100;
  hb.dropped = 2;
  hb.invalid = 1;
  hb.errors = 0;
  return hb;
}

ServiceSpec Service(const std::string& name, HostRole role) {
  ServiceSpec s;
  s.name = name;
  s.role = role;
  s.heartbeat = "msact-" + name;
  return s;
}

TEST(StackHeartbeatTableTest, FindsTheNewestByNameHostAndPid) {
  HeartbeatTable dut;
  dut.Observe(Heartbeat("msact-sim", "a", 10), 1 * kSecondNs);
  dut.Observe(Heartbeat("msact-sim", "b", 20), 2 * kSecondNs);
  ASSERT_NE(dut.Find("msact-sim"), nullptr);
  EXPECT_EQ(dut.Find("msact-sim")->heartbeat.host, "b");
  EXPECT_EQ(dut.Find("msact-sim", "a")->heartbeat.pid, 10);
  EXPECT_EQ(dut.Find("msact-sim", "a", 11), nullptr);
  EXPECT_EQ(dut.Find("msact-policy"), nullptr);
  dut.Observe(Heartbeat("msact-sim", "a", 12), 3 * kSecondNs);  // restarted: replaces pid 10
  EXPECT_EQ(dut.Find("msact-sim", "a")->heartbeat.pid, 12);
}

TEST(StackStatusTest, RowsShowHeartbeatsCountersRestartsAndStaleness) {
  HeartbeatTable heartbeats;
  heartbeats.Observe(Heartbeat("msact-sim", "pc", 100), 9 * kSecondNs);
  service_heartbeat_t supervisor = Heartbeat(SupervisorHeartbeatName("demo"), "pc", 50);
  supervisor.num_metrics = 1;
  supervisor.metric_names = {RestartsMetric("sim")};
  supervisor.metric_values = {2};
  heartbeats.Observe(supervisor, 9 * kSecondNs);
  heartbeats.Observe(Heartbeat("msact-policy", "gpu", 7), 1 * kSecondNs);

  const std::vector<StatusRow> rows =
      BuildStatusRows({Service("sim", HostRole::kControlPc), Service("policy", HostRole::kGpuHost),
                       Service("cameras", HostRole::kControlPc)},
                      "demo", heartbeats, {{"sim", 100}}, "pc", 10 * kSecondNs, 3.5);
  ASSERT_EQ(rows.size(), 3u);
  EXPECT_EQ(rows[0].state, "RUNNING");
  EXPECT_EQ(rows[0].pid, 100);
  EXPECT_DOUBLE_EQ(rows[0].age_s, 1.0);
  EXPECT_EQ(rows[0].received, 100);
  EXPECT_EQ(rows[0].restarts, 2);
  EXPECT_TRUE(rows[0].healthy);
  EXPECT_EQ(rows[1].state, "STALE");
  EXPECT_EQ(rows[1].host, "gpu");
  EXPECT_FALSE(rows[1].healthy);
  EXPECT_EQ(rows[2].state, "-");
  EXPECT_FALSE(rows[2].healthy);

  const std::string table = FormatStatusTable(rows);
  EXPECT_EQ(table.substr(0, table.find('\n')),
            "SERVICE  ROLE        HOST  PID  STATE    AGE   RECEIVED  DROPPED  INVALID  ERRORS  "
            "RESTARTS  DETAIL");
  EXPECT_NE(table.find("sim      control-pc  pc    100  RUNNING  1.0s  100       2        1        "
                       "0       2\n"),
            std::string::npos)
      << table;
  EXPECT_NE(table.find("cameras  control-pc  -     -    -        -     -         -        -        "
                       "-       -\n"),
            std::string::npos)
      << table;
}

// #15.13: the sim-record stack's scripted teleoperator is a job: once it exits 0 its heartbeat
// goes stale, and `status --once` called the stack unhealthy and exited 1.
TEST(StackStatusTest, AJobThatFinishedIsHealthyWhateverItsLastHeartbeat) {
  HeartbeatTable heartbeats;
  heartbeats.Observe(Heartbeat("msact-teleop", "pc", 30), 1 * kSecondNs);
  service_heartbeat_t supervisor = Heartbeat(SupervisorHeartbeatName("demo"), "pc", 50);
  supervisor.num_metrics = 2;
  supervisor.metric_names = {RestartsMetric("teleop"), FinishedMetric("teleop")};
  supervisor.metric_values = {0, 1};
  heartbeats.Observe(supervisor, 9 * kSecondNs);
  std::vector<StatusRow> rows = BuildStatusRows({Service("teleop", HostRole::kControlPc)}, "demo",
                                                heartbeats, {}, "pc", 10 * kSecondNs, 3.5);
  ASSERT_EQ(rows.size(), 1u);
  EXPECT_EQ(rows[0].state, "FINISHED");
  EXPECT_TRUE(rows[0].healthy);

  supervisor.metric_values = {0, 0};  // still running, and silent: unhealthy as before
  heartbeats.Observe(supervisor, 9 * kSecondNs);
  rows = BuildStatusRows({Service("teleop", HostRole::kControlPc)}, "demo", heartbeats, {}, "pc",
                         10 * kSecondNs, 3.5);
  EXPECT_EQ(rows[0].state, "STALE");
  EXPECT_FALSE(rows[0].healthy);
}

TEST(StackStatusTest, TheLocalProcessWinsOverAnotherOfTheSameName) {
  HeartbeatTable heartbeats;
  heartbeats.Observe(Heartbeat("msact-sim", "pc", 100), 1 * kSecondNs);
  heartbeats.Observe(Heartbeat("msact-sim", "other", 5, service_heartbeat_t::STATE_ERROR),
                     2 * kSecondNs);
  const auto rows = BuildStatusRows({Service("sim", HostRole::kAny)}, "demo", heartbeats,
                                    {{"sim", 100}}, "pc", 2 * kSecondNs, 3.5);
  EXPECT_EQ(rows[0].state, "RUNNING");
  EXPECT_EQ(rows[0].host, "pc");
}

TEST(StackStatusTest, StateNames) {
  EXPECT_STREQ(HeartbeatStateName(service_heartbeat_t::STATE_DEGRADED), "DEGRADED");
  EXPECT_STREQ(HeartbeatStateName(42), "UNKNOWN");
}

}  // namespace
}  // namespace msact::stack
