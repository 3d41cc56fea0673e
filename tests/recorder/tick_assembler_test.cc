#include "services/recorder/tick_assembler.h"

#include <gtest/gtest.h>

#include "tests/recorder/test_traffic.h"

namespace msact::recorder {
namespace {

using namespace test_traffic;

constexpr int kWidth = 8;
constexpr int kHeight = 6;
constexpr int64_t kT0 = 1'700'000'000'000'000;

class TickAssemblerTest : public ::testing::Test {
 protected:
  static TickAlignmentConfig Config() {
    TickAlignmentConfig config;
    config.camera_names = {"top", "front"};
    config.image_width_px = kWidth;
    config.image_height_px = kHeight;
    return config;
  }
  static int64_t Utime(int64_t k) { return kT0 + k * kPeriodUs; }

  void Frame(int64_t k, int camera, int64_t capture_offset_us = 0, bool jpeg = false) {
    image_t image = test_traffic::Frame(&codec_, k, camera, camera ? "front" : "top", kWidth,
                                        kHeight, jpeg, Utime(k) + capture_offset_us);
    ASSERT_TRUE(dut_.AddFrame(camera, image, Utime(k) + 500));
  }
  std::optional<AssembledTick> State(int64_t k) {
    return dut_.AddState(test_traffic::State(k, Utime(k)), Utime(k) + 300);
  }
  void Command(int64_t k) {
    ASSERT_TRUE(dut_.AddCommand(test_traffic::Command(k, Utime(k)), Utime(k) + 2000));
  }

  // A finished tick with copies of its frames (the assembler's pointers are valid only until
  // its next call).
  struct Seen {
    AssembledTick tick;
    std::vector<StoredFrame> frames;
    std::vector<bool> dropped;
    int64_t seq() const { return tick.seq; }
  };
  static void Keep(const std::optional<AssembledTick>& tick, std::vector<Seen>* seen) {
    if (!tick) return;
    Seen copy{*tick, {}, {}};
    for (const auto& frame : tick->frames) {
      copy.frames.push_back(*frame.frame);
      copy.dropped.push_back(frame.dropped);
    }
    seen->push_back(std::move(copy));
  }

  // Publishes ticks [first, last) in the usual order: frames, state, command.
  std::vector<Seen> Run(int64_t first, int64_t last) {
    std::vector<Seen> ticks;
    for (int64_t k = first; k < last; ++k) {
      Frame(k, 0);
      Frame(k, 1);
      Keep(State(k), &ticks);
      Command(k);
    }
    return ticks;
  }

  ImageCodec codec_;
  TickAssembler dut_{Config()};
};

TEST_F(TickAssemblerTest, EachTickGetsItsOwnFramesAndTheCommandAnsweringIt) {
  const std::vector<Seen> ticks = Run(0, 10);
  ASSERT_EQ(ticks.size(), 9u);  // tick 9 waits for state 10
  EXPECT_TRUE(dut_.has_pending_tick());
  for (const Seen& seen : ticks) {
    const AssembledTick& tick = seen.tick;
    const int64_t k = tick.seq;
    SCOPED_TRACE(k);
    EXPECT_EQ(tick.utime, Utime(k));
    EXPECT_FLOAT_EQ(tick.qpos[3], static_cast<float>(StatePosition(k, 3)));
    EXPECT_FLOAT_EQ(tick.action[3], static_cast<float>(CommandPosition(k, 3)));
    EXPECT_FALSE(tick.action_stale);
    ASSERT_EQ(tick.frames.size(), 2u);
    for (int c = 0; c < 2; ++c) {
      EXPECT_FALSE(seen.dropped[c]);
      EXPECT_EQ(seen.frames[c].capture_utime, Utime(k));
      EXPECT_EQ(seen.frames[c].data, Pixels(k, c, kWidth, kHeight));
    }
    EXPECT_EQ(tick.state_latency_us, 300);
    EXPECT_EQ(tick.command_latency_us, 2000);
  }
  std::optional<AssembledTick> last = dut_.Finalize();
  ASSERT_TRUE(last);
  EXPECT_EQ(last->seq, 9);
  EXPECT_FALSE(dut_.Finalize());
}

TEST_F(TickAssemblerTest, FramesArrivingJustAfterTheirStateStillBelongToIt) {
  std::vector<Seen> ticks;
  for (int64_t k = 0; k < 5; ++k) {
    Keep(State(k), &ticks);
    Frame(k, 0, 2000);  // captured 2 ms after the state, published after it
    Frame(k, 1);
    Command(k);
  }
  ASSERT_EQ(ticks.size(), 4u);
  for (const Seen& tick : ticks) {
    EXPECT_FALSE(tick.dropped[0]) << tick.seq();
    EXPECT_EQ(tick.frames[0].capture_utime, Utime(tick.seq()) + 2000);
  }
}

TEST_F(TickAssemblerTest, WithheldFrameIsDroppedAndRepeatsThePreviousOne) {
  std::vector<Seen> ticks = Run(0, 5);
  Frame(5, 0);  // camera 1 sends nothing for tick 5
  Keep(State(5), &ticks);
  Command(5);
  for (auto& tick : Run(6, 9)) ticks.push_back(tick);
  ASSERT_EQ(ticks.size(), 8u);
  for (const Seen& tick : ticks) {
    EXPECT_FALSE(tick.dropped[0]);
    EXPECT_EQ(tick.dropped[1], tick.seq() == 5) << tick.seq();
  }
  EXPECT_EQ(ticks[5].frames[1].capture_utime, Utime(4)) << "repeats the previous frame";
}

TEST_F(TickAssemblerTest, StaleAndDelayedFramesAreDroppedAndLateOnesCounted) {
  std::vector<Seen> ticks = Run(0, 3);
  // Tick 3: camera 0's frame was captured 100 ms before the state (stale).
  Frame(3, 0, -100'000);
  Frame(3, 1);
  Keep(State(3), &ticks);
  Command(3);
  // Tick 4: camera 1's frame arrives only after state 5, i.e. after tick 4 was finished.
  Frame(4, 0);
  Keep(State(4), &ticks);
  Command(4);
  Frame(5, 0);
  Frame(5, 1);
  Keep(State(5), &ticks);
  Frame(4, 1);
  Command(5);
  for (auto& tick : Run(6, 8)) ticks.push_back(tick);
  ASSERT_EQ(ticks.size(), 7u);
  for (const Seen& tick : ticks) {
    SCOPED_TRACE(tick.seq());
    EXPECT_EQ(tick.dropped[0], tick.seq() == 3);
    EXPECT_EQ(tick.dropped[1], tick.seq() == 4);
  }
  EXPECT_EQ(ticks[5].frames[1].capture_utime, Utime(5)) << "the late frame is not reused";
  EXPECT_EQ(dut_.camera_counters(1).late, 1);
  EXPECT_EQ(dut_.camera_counters(0).late, 1) << "the stale frame also missed its tick";
}

TEST_F(TickAssemblerTest, WithoutCommandsTheLeaderOrThePreviousActionIsUsedAndFlagged) {
  for (int64_t k = 0; k < 3; ++k) {
    Frame(k, 0);
    Frame(k, 1);
    State(k);
  }
  std::optional<AssembledTick> tick = dut_.Finalize();
  ASSERT_TRUE(tick);
  EXPECT_TRUE(tick->action_stale);
  EXPECT_EQ(tick->action, tick->qpos) << "no command ever: hold the measured position";
  EXPECT_FALSE(tick->command_latency_us);

  arm_state_t leader = test_traffic::State(77, Utime(3));
  ASSERT_TRUE(dut_.AddLeaderState(leader));
  State(3);
  tick = dut_.Finalize();
  ASSERT_TRUE(tick);
  EXPECT_TRUE(tick->action_from_leader);
  EXPECT_FLOAT_EQ(tick->action[0], static_cast<float>(StatePosition(77, 0)));

  // A command that stopped 200 ms ago is still the target, but flagged stale.
  ASSERT_TRUE(dut_.AddCommand(test_traffic::Command(1, Utime(1)), Utime(1)));
  State(11);
  tick = dut_.Finalize();
  EXPECT_TRUE(tick->action_stale);
  EXPECT_FLOAT_EQ(tick->action[0], static_cast<float>(CommandPosition(1, 0)));
}

TEST_F(TickAssemblerTest, RejectsMalformedInputWithAReason) {
  std::string error;
  arm_state_t state = test_traffic::State(0, Utime(0));
  state.num_joints = 7;
  EXPECT_FALSE(dut_.AddState(state, 0, &error));
  EXPECT_NE(error.find("joints"), std::string::npos) << error;
  ASSERT_FALSE(State(1));
  EXPECT_FALSE(dut_.AddState(test_traffic::State(0, Utime(0)), 0, &error)) << "time went back";
  EXPECT_NE(error.find("not after"), std::string::npos) << error;

  Frame(0, 0);
  image_t wrong = test_traffic::Frame(&codec_, 1, 0, "top", kWidth * 2, kHeight, false, Utime(1));
  EXPECT_FALSE(dut_.AddFrame(0, wrong, 0, &error));
  EXPECT_EQ(dut_.camera_counters(0).invalid, 1);
  image_t corrupt = test_traffic::Frame(&codec_, 1, 0, "top", kWidth, kHeight, true, Utime(1));
  corrupt.data.resize(6);
  corrupt.size = 6;
  EXPECT_FALSE(dut_.AddFrame(0, corrupt, 0, &error));
  EXPECT_EQ(dut_.camera_counters(0).invalid, 2);
  EXPECT_EQ(dut_.MissingCameras(), std::vector<std::string>{"front"});

  // A JPEG whose header is fine but whose body is garbage: rejected on arrival when decoding.
  TickAlignmentConfig decoding = Config();
  decoding.decode_jpeg = true;
  TickAssembler decoder(decoding);
  image_t damaged = test_traffic::Frame(&codec_, 1, 0, "top", kWidth, kHeight, true, Utime(1));
  damaged.data.resize(damaged.data.size() / 2);
  damaged.size = static_cast<int32_t>(damaged.data.size());
  EXPECT_FALSE(decoder.AddFrame(0, damaged, 0, &error));
  EXPECT_EQ(decoder.camera_counters(0).invalid, 1);
  image_t good = test_traffic::Frame(&codec_, 1, 0, "top", kWidth, kHeight, true, Utime(1));
  EXPECT_TRUE(decoder.AddFrame(0, good, 0, &error)) << error;
}

TEST_F(TickAssemblerTest, AStateFromTheFutureOrAClockStepBackDoesNotStopTheTicks) {
  std::string error;
  for (int k = 0; k < 3; ++k) State(k);
  // One state stamped an hour ahead (a hostile peer, a broken clock): rejected, and the real
  // states go on making ticks.
  EXPECT_FALSE(dut_.AddState(test_traffic::State(3, Utime(3) + 3'600'000'000LL), Utime(3), &error));
  EXPECT_NE(error.find("in the future"), std::string::npos) << error;
  for (int k = 3; k < 6; ++k) EXPECT_TRUE(State(k)) << k;
  // The source's clock steps back 10 s: after clock_step_states older states in a row the new
  // timeline is followed.
  const int64_t back_us = 10'000'000;
  // (An accepted state finishes the pending tick, so AddState returns it.)
  int rejected = 0;
  for (int k = 6; k < 16; ++k) {
    const int64_t utime = Utime(k) - back_us;
    if (dut_.AddState(test_traffic::State(k, utime), utime + 300, &error)) break;
    ++rejected;
  }
  EXPECT_EQ(rejected, Config().clock_step_states - 1);
  EXPECT_TRUE(
      dut_.AddState(test_traffic::State(20, Utime(20) - back_us), Utime(20) - back_us + 300));
}

TEST_F(TickAssemblerTest, ConvertsBgrAndPaddedRowsToPackedRgbAndKeepsJpegBytes) {
  const std::vector<uint8_t> rgb = Pixels(0, 0, kWidth, kHeight);
  image_t bgr = test_traffic::Frame(&codec_, 0, 0, "top", kWidth, kHeight, false, Utime(0));
  bgr.pixel_format = image_t::PIXEL_FORMAT_BGR8;
  bgr.row_stride = kWidth * 3 + 4;
  bgr.data.assign(bgr.row_stride * kHeight, 0);
  for (int y = 0; y < kHeight; ++y) {
    for (int x = 0; x < kWidth; ++x) {
      for (int ch = 0; ch < 3; ++ch) {
        bgr.data[y * bgr.row_stride + x * 3 + ch] = rgb[(y * kWidth + x) * 3 + (2 - ch)];
      }
    }
  }
  bgr.size = static_cast<int32_t>(bgr.data.size());
  ASSERT_TRUE(dut_.AddFrame(0, bgr, 0));
  Frame(0, 1, 0, /*jpeg=*/true);
  State(0);
  std::optional<AssembledTick> tick = dut_.Finalize();
  ASSERT_TRUE(tick);
  EXPECT_EQ(tick->frames[0].frame->data, rgb);
  EXPECT_TRUE(tick->frames[1].frame->is_jpeg);
  EXPECT_EQ(tick->frames[1].frame->data, JpegPixels(&codec_, 0, 1, kWidth, kHeight));
}

// #15.2: the first frame from anyone used to fix the camera's size; a 2x2 frame made every later
// episode 2x2 and all dropped. The size is configured: neither a tiny frame first nor a huge JPEG
// whose message claims the right size gets in, and the real frames still do.
TEST_F(TickAssemblerTest, FramesOfAnotherSizeAreRejectedWhicheverArrivesFirst) {
  std::string error;
  const image_t tiny = test_traffic::Frame(&codec_, 0, 0, "top", 2, 2, false, Utime(0));
  EXPECT_FALSE(dut_.AddFrame(0, tiny, 0, &error));
  EXPECT_NE(error.find("expects " + std::to_string(kHeight) + "x" + std::to_string(kWidth)),
            std::string::npos)
      << error;
  EXPECT_EQ(dut_.last_rejection(0), error);

  image_t huge =
      test_traffic::Frame(&codec_, 0, 0, "top", kWidth * 50, kHeight * 50, true, Utime(0));
  huge.width = kWidth;  // the message lies about the JPEG inside it
  huge.height = kHeight;
  EXPECT_FALSE(dut_.AddFrame(0, huge, 0, &error));
  EXPECT_NE(error.find("JPEG is " + std::to_string(kHeight * 50)), std::string::npos) << error;
  EXPECT_EQ(dut_.camera_counters(0).invalid, 2);
  EXPECT_EQ(dut_.MissingCameras(), (std::vector<std::string>{"top", "front"}));

  for (int64_t k = 0; k < 3; ++k) {
    Frame(k, 0);
    Frame(k, 1);
    State(k);
  }
  EXPECT_TRUE(dut_.last_rejection(0).empty());
  const std::optional<AssembledTick> tick = dut_.Finalize();
  ASSERT_TRUE(tick);
  EXPECT_FALSE(tick->frames[0].dropped);
  EXPECT_EQ(tick->frames[0].frame->width, kWidth);
  EXPECT_EQ(tick->frames[0].frame->data.size(), static_cast<size_t>(kWidth * kHeight * 3));
}

}  // namespace
}  // namespace msact::recorder
