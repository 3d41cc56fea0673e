#include "services/recorder/terminal_session.h"

#include <gtest/gtest.h>
#include <unistd.h>

#include <filesystem>
#include <sstream>

#include "services/common/episode_files.h"
#include "tests/recorder/recorder_fixture.h"

namespace msact::recorder {
namespace {

namespace fs = std::filesystem;
using namespace test_traffic;

class TerminalSessionTest : public RecorderFixture {
 protected:
  void SetUp() override {
    RecorderConfig config = Config();
    config.alignment.camera_names = {"top"};
    recorder_ = std::make_unique<Recorder>(config);
    TerminalSession::Config session;
    session.num_episodes = 2;
    session.episode_ticks = 5;
    session.countdown_s = 1;
    dut_ = std::make_unique<TerminalSession>(session, recorder_.get(), &clock_, &out_);
  }

  // n ticks of traffic, one Step per tick.
  bool Feed(int n, std::optional<char> key_at_end = std::nullopt) {
    bool running = true;
    for (int i = 0; i < n; ++i, ++k_) {
      const int64_t utime = 1'000'000 + k_ * kPeriodUs;
      recorder_->OnFrame(0, Frame(&codec_, k_, 0, "top", kWidth, kHeight, false, utime), utime);
      recorder_->OnState(State(k_, utime), utime);
      clock_.AdvanceNs(kPeriodUs * 1000);
      running = dut_->Step(std::nullopt);
    }
    if (key_at_end) running = dut_->Step(key_at_end);
    return running;
  }
  void FinishCountdown() {
    clock_.AdvanceNs(1'100'000'000);
    ASSERT_TRUE(dut_->Step(std::nullopt));
    ASSERT_EQ(recorder_->state(), Recorder::State::kStartPending);
  }

  FakeClock clock_;
  std::ostringstream out_;
  std::unique_ptr<Recorder> recorder_;
  std::unique_ptr<TerminalSession> dut_;
  int64_t k_ = 0;
};

TEST_F(TerminalSessionTest, CountdownThenEpisodesUntilTheRequestedNumberIsKept) {
  EXPECT_TRUE(dut_->Step(std::nullopt));
  EXPECT_EQ(recorder_->state(), Recorder::State::kIdle) << "still counting down";
  FinishCountdown();
  EXPECT_TRUE(Feed(7));
  EXPECT_EQ(dut_->episodes_kept(), 1);
  FinishCountdown();
  EXPECT_FALSE(Feed(7));
  EXPECT_EQ(dut_->episodes_kept(), 2);
  EXPECT_FALSE(dut_->failed());
  EXPECT_TRUE(fs::exists(EpisodePath(dir_.string(), 0)));
  EXPECT_TRUE(fs::exists(EpisodePath(dir_.string(), 1)));
  EXPECT_NE(out_.str().find("saved to"), std::string::npos) << out_.str();
}

TEST_F(TerminalSessionTest, KeysStopEarlyRedoDeleteAndQuit) {
  FinishCountdown();
  EXPECT_TRUE(Feed(3, 's'));  // stop early: 3 ticks kept
  EXPECT_TRUE(dut_->Step(std::nullopt));
  EXPECT_EQ(dut_->episodes_kept(), 1);
  EXPECT_EQ(EpisodeReader(EpisodePath(dir_.string(), 0)).num_ticks(), 3);

  EXPECT_TRUE(dut_->Step('d'));  // delete the previous episode, record it again
  EXPECT_EQ(dut_->episodes_kept(), 0);
  EXPECT_FALSE(fs::exists(EpisodePath(dir_.string(), 0)));
  EXPECT_TRUE(dut_->Step('\n'));  // start at once
  EXPECT_TRUE(Feed(2, 'r'));      // redo: discarded
  EXPECT_TRUE(dut_->Step(std::nullopt));
  EXPECT_EQ(dut_->episodes_kept(), 0);
  EXPECT_NE(out_.str().find("discarded"), std::string::npos);
  FinishCountdown();
  EXPECT_TRUE(Feed(7));
  EXPECT_EQ(EpisodeReader(EpisodePath(dir_.string(), 0)).num_ticks(), 5);
  FinishCountdown();
  EXPECT_TRUE(Feed(2, 'q'));  // discard and quit
  EXPECT_FALSE(dut_->Step(std::nullopt));
  EXPECT_EQ(dut_->episodes_kept(), 1);
  EXPECT_FALSE(fs::exists(EpisodePath(dir_.string(), 1)));
}

}  // namespace
}  // namespace msact::recorder
