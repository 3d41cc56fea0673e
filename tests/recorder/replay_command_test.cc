#include <gtest/gtest.h>

#include <sstream>

#include "services/recorder/app.h"
#include "tests/recorder/recorder_fixture.h"

namespace msact::recorder {
namespace {

using ReplayCommandTest = RecorderFixture;

TEST_F(ReplayCommandTest, SaysHowManyTicksItPublishedOfHowMany) {
  {
    Recorder recorder(Config());
    std::string error;
    ASSERT_TRUE(recorder.Start(Ticks(6), &error)) << error;
    Feed(&recorder, 0, 8);
  }
  FakeClock clock;
  LcmNode node("memq://", "replay-command-test", &clock);
  ReplayConfig config;
  config.episode_path = EpisodePath(dir_.string(), 0);
  config.speed = 0;
  std::ostringstream out;
  EXPECT_EQ(RunReplay(config, &node, &clock, out, {}), 0);
  EXPECT_EQ(out.str(), "published 6 of 6 ticks\n");
  EXPECT_EQ(+node.MakeHeartbeat().state, +service_heartbeat_t::STATE_RUNNING);

  int asked = 0;
  out.str("");
  RunReplay(config, &node, &clock, out, [&] { return ++asked > 2; });
  EXPECT_EQ(out.str(), "published 2 of 6 ticks\n");
}

}  // namespace
}  // namespace msact::recorder
