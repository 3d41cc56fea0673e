#include "services/viewer/recording_control.h"

#include <gtest/gtest.h>

#include <cmath>

namespace msact::viewer {
namespace {

recorder_status_t Status(int8_t state, int32_t index = 0) {
  recorder_status_t s{};
  s.state = state;
  s.episode_index = index;
  return s;
}

TEST(RecordingControlTest, NothingIsSentBeforeARecorderIsHeard) {
  RecordingControl control;
  EXPECT_NE(control.Request("start", 0, 0, "", 0), "");
  EXPECT_TRUE(control.TakeDue(10).empty());
  EXPECT_FALSE(control.View(0).recorder_seen);
}

TEST(RecordingControlTest, StartWaitsForTheCountdownThenSendsOneStart) {
  RecordingControl control;
  control.OnStatus(Status(recorder_status_t::STATE_IDLE));
  EXPECT_EQ(control.Request("start", 3, 20, "transfer_cube", 1'000'000), "");
  EXPECT_NE(control.Request("start", 3, 20, "", 1'100'000), "");  // pressed twice
  EXPECT_NEAR(control.View(2'000'000).countdown_s, 2.0, 1e-9);
  EXPECT_TRUE(control.TakeDue(3'999'999).empty());
  const auto due = control.TakeDue(4'000'000);
  ASSERT_EQ(due.size(), 1u);
  EXPECT_EQ(due[0].command, +recorder_control_t::COMMAND_START);
  EXPECT_EQ(due[0].episode_index, -1);
  EXPECT_EQ(due[0].task, "transfer_cube");
  EXPECT_DOUBLE_EQ(due[0].duration_s, 20);
  EXPECT_TRUE(control.TakeDue(5'000'000).empty());
  EXPECT_EQ(control.View(5'000'000).countdown_s, 0);
}

TEST(RecordingControlTest, KeepRedoDiscardNeedARecordingAndCancelNeedsACountdown) {
  RecordingControl control;
  control.OnStatus(Status(recorder_status_t::STATE_IDLE));
  EXPECT_NE(control.Request("keep", 0, 0, "", 0), "");
  EXPECT_NE(control.Request("discard", 0, 0, "", 0), "");
  EXPECT_NE(control.Request("redo", 0, 0, "", 0), "");
  EXPECT_NE(control.Request("cancel", 0, 0, "", 0), "");
  EXPECT_NE(control.Request("explode", 0, 0, "", 0), "");
  EXPECT_NE(control.Request("start", -1, 0, "", 0), "");
  EXPECT_NE(control.Request("start", 0, std::nan(""), "", 0), "");
  EXPECT_EQ(control.Request("start", 5, 0, "", 0), "");
  EXPECT_EQ(control.Request("cancel", 0, 0, "", 1), "");
  EXPECT_TRUE(control.TakeDue(10'000'000).empty());

  control.OnStatus(Status(recorder_status_t::STATE_RECORDING, 4));
  EXPECT_NE(control.Request("start", 0, 0, "", 0), "");
  EXPECT_EQ(control.Request("keep", 0, 0, "", 0), "");
  auto due = control.TakeDue(0);
  ASSERT_EQ(due.size(), 1u);
  EXPECT_EQ(due[0].command, +recorder_control_t::COMMAND_STOP);
  // Redo: discard at once, start again after the countdown.
  EXPECT_EQ(control.Request("redo", 1, 0, "", 0), "");
  due = control.TakeDue(0);
  ASSERT_EQ(due.size(), 1u);
  EXPECT_EQ(due[0].command, +recorder_control_t::COMMAND_DISCARD);
  due = control.TakeDue(1'000'000);
  ASSERT_EQ(due.size(), 1u);
  EXPECT_EQ(due[0].command, +recorder_control_t::COMMAND_START);
}

TEST(RecordingControlTest, TheViewReportsTheRecorder) {
  RecordingControl control;
  recorder_status_t status = Status(recorder_status_t::STATE_ERROR, 7);
  status.error = "disk full";
  status.ticks = 120;
  control.OnStatus(status);
  const RecordingView view = control.View(0);
  EXPECT_TRUE(view.recorder_seen);
  EXPECT_EQ(view.state, "ERROR");
  EXPECT_EQ(view.episode_index, 7);
  EXPECT_EQ(view.ticks, 120);
  EXPECT_EQ(view.error, "disk full");
}

}  // namespace
}  // namespace msact::viewer
