#include "services/viewer/joint_history.h"

#include <gtest/gtest.h>

namespace msact::viewer {
namespace {

arm_state_t State(double value, int8_t status = arm_state_t::STATUS_OK) {
  arm_state_t s{};
  s.num_joints = 2;
  s.joint_names = {"a", "b"};
  s.position = {value, -value};
  s.velocity = {0, 0};
  s.effort = {0, 0};
  s.status = status;
  s.status_detail = status == arm_state_t::STATUS_OK ? "" : "no command for 60 ms";
  return s;
}

TEST(JointHistoryTest, KeepsTheWindowAndThinsEvenlyIncludingTheNewest) {
  JointHistory::Config config;
  config.window_us = 1'000'000;
  config.max_samples = 11;
  JointHistory history(config);
  for (int i = 0; i <= 100; ++i) history.OnState(State(i), 20'000 * i);  // 2 s at 50 Hz
  const JointPlot plot = history.Plot(2'000'000);
  ASSERT_EQ(plot.state.t_s.size(), 11u);
  EXPECT_DOUBLE_EQ(plot.state.t_s.back(), 0.0);
  EXPECT_DOUBLE_EQ(plot.state.values.back()[0], 100.0);
  EXPECT_DOUBLE_EQ(plot.state.values.front()[0], 50.0);  // 1 s ago
  EXPECT_NEAR(plot.state.t_s.front(), -1.0, 1e-9);
  EXPECT_EQ(plot.joint_names, (std::vector<std::string>{"a", "b"}));
  EXPECT_TRUE(plot.command.t_s.empty());
}

TEST(JointHistoryTest, HoldingAndRejectionsAreMarkedWhereTheyHappened) {
  JointHistory history({});
  history.OnState(State(0), 1'000'000);
  history.OnState(State(0, arm_state_t::STATUS_HOLDING), 1'500'000);
  history.OnRejected(3, 1'600'000);
  JointPlot plot = history.Plot(2'000'000);
  ASSERT_EQ(plot.holding_t_s.size(), 1u);
  EXPECT_NEAR(plot.holding_t_s[0], -0.5, 1e-9);
  EXPECT_TRUE(plot.holding_now);
  EXPECT_EQ(plot.status_detail, "no command for 60 ms");
  ASSERT_EQ(plot.rejected_t_s.size(), 1u);
  EXPECT_NEAR(plot.rejected_t_s[0], -0.4, 1e-9);
  EXPECT_EQ(plot.rejected_counts[0], 3);
  history.OnState(State(0), 1'520'000);
  EXPECT_FALSE(history.Plot(2'000'000).holding_now);
  // Out of the window, the marks go too.
  history.OnState(State(0), 20'000'000);
  plot = history.Plot(20'000'000);
  EXPECT_TRUE(plot.holding_t_s.empty());
  EXPECT_TRUE(plot.rejected_t_s.empty());
}

TEST(JointHistoryTest, CommandAndLeaderAreSeparateSeries) {
  JointHistory history({});
  arm_command_t command{};
  command.num_joints = 2;
  command.position = {0.5, 0.25};
  history.OnCommand(command, 100);
  history.OnLeader(State(0.75), 200);
  const JointPlot plot = history.Plot(300);
  ASSERT_EQ(plot.command.values.size(), 1u);
  EXPECT_DOUBLE_EQ(plot.command.values[0][1], 0.25);
  ASSERT_EQ(plot.leader.values.size(), 1u);
  EXPECT_DOUBLE_EQ(plot.leader.values[0][0], 0.75);
  EXPECT_TRUE(plot.state.values.empty());
}

}  // namespace
}  // namespace msact::viewer
