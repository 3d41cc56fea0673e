// `run` and `record` on memq and a fake clock: the stop predicate stands in for SIGINT and
// publishes one tick of traffic each time it is asked, as the live stack would between polls.
#include <gtest/gtest.h>

#include <sstream>

#include "msact/recorder_control_t.hpp"
#include "services/common/channels.h"
#include "services/recorder/app.h"
#include "tests/recorder/recorder_fixture.h"

namespace msact::recorder {
namespace {

using namespace test_traffic;

class LiveCommandsTest : public RecorderFixture {
 protected:
  // Publishes tick k (both frames, state, command) and moves the clock one period on.
  void PublishTick() {
    image_t top = FrameAt(k_, 0, false), front = FrameAt(k_, 1, false);
    top.utime = front.utime = clock_.NowUtime();
    arm_state_t state = State(k_, clock_.NowUtime());
    arm_command_t command = Command(k_, clock_.NowUtime());
    node_.Publish("CAMERA_TOP", &top);
    node_.Publish("CAMERA_FRONT", &front);
    node_.Publish(kStateChannel, &state);
    node_.Publish(kCommandChannel, &command);
    clock_.AdvanceNs(kPeriodUs * 1000);
    ++k_;
  }

  FakeClock clock_;
  LcmNode node_{"memq://", "live-commands-test", &clock_};
  int64_t k_ = 0;
};

TEST_F(LiveCommandsTest, RunRecordsWhatRecorderControlAsksAndFinishesTheEpisodeOnStop) {
  Recorder recorder(Config());
  int asked = 0;
  const int code = RunLive(&recorder, &node_, [&] {
    if (++asked == 3) {
      recorder_control_t start{};
      start.utime = clock_.NowUtime();
      start.command = recorder_control_t::COMMAND_START;
      start.episode_index = -1;
      node_.Publish(kRecorderControlChannel, &start);
    }
    PublishTick();
    return asked > 20;  // stopped mid-episode: what was recorded is kept
  });
  EXPECT_EQ(code, 0);
  ASSERT_TRUE(std::filesystem::exists(EpisodePath(dir_.string(), 0)));
  EXPECT_GE(EpisodeReader(EpisodePath(dir_.string(), 0)).num_ticks(), 10);
  EXPECT_EQ(recorder.state(), Recorder::State::kIdle);
}

TEST_F(LiveCommandsTest, RecordRunsTheTerminalSessionAndSaysWhereTheEpisodesAre) {
  RecorderConfig config = Config();
  Recorder recorder(config);
  TerminalSession::Config session;
  session.num_episodes = 2;
  session.episode_ticks = 4;
  session.countdown_s = 0.1;
  std::ostringstream out;
  int asked = 0;
  const int code = RunRecord(session, &recorder, &node_, &clock_, /*keys=*/nullptr, out, [&] {
    PublishTick();
    return ++asked > 500;  // a safety net: the session ends itself long before
  });
  EXPECT_EQ(code, 0) << out.str();
  EXPECT_LT(asked, 500) << out.str();
  EXPECT_NE(out.str().find("2 episode(s) kept in " + dir_.string()), std::string::npos)
      << out.str();
  EXPECT_EQ(EpisodeReader(EpisodePath(dir_.string(), 1)).num_ticks(), 4);
}

}  // namespace
}  // namespace msact::recorder
