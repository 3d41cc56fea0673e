#include "services/recorder/log_import.h"

#include <gtest/gtest.h>
#include <unistd.h>

#include <filesystem>
#include <lcm/lcm-cpp.hpp>
#include <sstream>

#include "services/common/episode_files.h"
#include "services/recorder/app.h"
#include "services/recorder/recorder_service.h"
#include "tests/recorder/recorder_fixture.h"

namespace msact::recorder {
namespace {

namespace fs = std::filesystem;
using namespace test_traffic;

class LogImportTest : public RecorderFixture {
 protected:
  void SetUp() override { log_path_ = (dir_ / "traffic.lcmlog").string(); }

  template <typename Msg>
  void Write(lcm::LogFile* log, const std::string& channel, const Msg& msg, int64_t utime) {
    std::vector<uint8_t> bytes(msg.getEncodedSize());
    msg.encode(bytes.data(), 0, static_cast<int>(bytes.size()));
    WriteRaw(log, channel, bytes, utime);
  }
  void WriteRaw(lcm::LogFile* log, const std::string& channel, std::vector<uint8_t> bytes,
                int64_t utime) {
    lcm::LogEvent event;
    event.eventnum = 0;
    event.timestamp = utime;
    event.channel = channel;
    event.datalen = static_cast<int32_t>(bytes.size());
    event.data = bytes.data();
    ASSERT_EQ(log->writeEvent(&event), 0);
  }

  // 30 ticks of traffic; with `control`, a RECORDER_CONTROL START (10 ticks) before tick 5.
  // The same messages are also fed to `live` in the same order.
  void WriteLog(bool control, Recorder* live) {
    lcm::LogFile log(log_path_, "w");
    ASSERT_TRUE(log.good());
    for (int64_t k = 0; k < 30; ++k) {
      const int64_t utime = Utime(k);
      if (control && k == 5) {
        recorder_control_t start{};
        start.utime = utime;
        start.command = recorder_control_t::COMMAND_START;
        start.episode_index = -1;
        start.duration_s = 0.2;
        Write(&log, kRecorderControlChannel, start, utime);
        std::string error;
        if (live) {
          ASSERT_TRUE(ApplyControl(start, live, &error)) << error;
        }
      }
      const image_t top = FrameAt(k, 0, false);
      const image_t front = FrameAt(k, 1, true);
      const arm_state_t state = State(k, utime);
      const arm_command_t command = Command(k, utime);
      Write(&log, "CAMERA_TOP", top, utime + 1);
      Write(&log, "CAMERA_FRONT", front, utime + 2);
      Write(&log, kStateChannel, state, utime + 3);
      Write(&log, kCommandChannel, command, utime + 4);
      Write(&log, "SERVICE_HEARTBEAT", service_heartbeat_t{}, utime + 5);  // ignored channel
      if (k == 7) WriteRaw(&log, kStateChannel, {1, 2, 3, 4, 5, 6, 7, 8, 9}, utime + 6);
      if (live) {
        live->OnFrame(0, top, utime + 1);
        live->OnFrame(1, front, utime + 2);
        live->OnState(state, utime + 3);
        live->OnCommand(command, utime + 4);
      }
    }
  }

  std::string log_path_;
};

// `msact-recorder import` (import_command.cc): one line per episode, then what the log held.
TEST_F(LogImportTest, TheImportCommandPrintsEachEpisodeAndTheLogsContents) {
  WriteLog(/*control=*/true, nullptr);
  LogImportConfig config;
  config.log_path = log_path_;
  config.recorder = Config("imported");
  std::ostringstream out;
  EXPECT_EQ(RunImport(config, out), 0);
  EXPECT_NE(out.str().find("episode 0 -> " + EpisodePath(Config("imported").out_dir, 0)),
            std::string::npos)
      << out.str();
  EXPECT_NE(out.str().find("1 invalid; cameras top front; episodes from RECORDER_CONTROL"),
            std::string::npos)
      << out.str();
}

TEST_F(LogImportTest, ImportFollowsRecorderControlAndMatchesLiveRecording) {
  Recorder live(Config("live"));
  WriteLog(/*control=*/true, &live);
  LogImportConfig config;
  config.log_path = log_path_;
  config.recorder = Config("imported");
  const LogImportSummary summary = ImportLog(config);
  EXPECT_TRUE(summary.followed_control);
  EXPECT_EQ(summary.invalid, 1) << "the garbage event is rejected like a live one";
  ASSERT_EQ(summary.episodes.size(), 1u);
  ASSERT_TRUE(summary.episodes[0].kept);

  EpisodeReader imported(summary.episodes[0].path);
  EpisodeReader recorded(EpisodePath(Config("live").out_dir, 0));
  ASSERT_EQ(imported.num_ticks(), 10);
  ASSERT_EQ(recorded.num_ticks(), 10);
  for (const char* name : {"qpos", "qvel", "effort", "action"}) {
    EXPECT_EQ(imported.ReadJointArray(name), recorded.ReadJointArray(name)) << name;
  }
  EXPECT_EQ(TickOf(imported.ReadJointArray("qpos")[0]), 5);
  EXPECT_EQ(imported.ReadTickUtime(), recorded.ReadTickUtime());
  for (const char* camera : {"top", "front"}) {
    EXPECT_EQ(imported.ReadImageUtime(camera), recorded.ReadImageUtime(camera));
    EXPECT_EQ(imported.ReadFrameDropped(camera), recorded.ReadFrameDropped(camera));
    for (int64_t t = 0; t < 10; ++t) {
      EXPECT_EQ(imported.ReadStoredFrame(camera, t), recorded.ReadStoredFrame(camera, t));
    }
  }
}

TEST_F(LogImportTest, WithoutControlTheLogIsSplitByDuration) {
  WriteLog(/*control=*/false, nullptr);
  LogImportConfig config;
  config.log_path = log_path_;
  config.recorder = Config("split");
  config.episode_ticks = 5;
  const LogImportSummary summary = ImportLog(config);
  EXPECT_FALSE(summary.followed_control);
  ASSERT_EQ(summary.episodes.size(), 5u);
  for (const EpisodeResult& episode : summary.episodes) {
    EXPECT_TRUE(episode.kept);
    EXPECT_EQ(EpisodeReader(episode.path).num_ticks(), 5);
  }
  // The whole log as one episode: every state but none lost at the end.
  config.recorder = Config("whole");
  config.episode_ticks = 0;
  const LogImportSummary whole = ImportLog(config);
  ASSERT_EQ(whole.episodes.size(), 1u);
  EXPECT_EQ(EpisodeReader(whole.episodes[0].path).num_ticks(), 30);
}

TEST_F(LogImportTest, CamerasTheLogLacksAreNamedOrLeftOutNeverAnEmptySuccess) {
  WriteLog(/*control=*/false, nullptr);  // CAMERA_TOP and CAMERA_FRONT only
  LogImportConfig config;
  config.log_path = log_path_;
  config.recorder = Config("four");
  config.recorder.alignment.camera_names = {"top", "front", "left_wrist", "right_wrist"};
  try {
    ImportLog(config);
    FAIL() << "imported a log without the wrist cameras";
  } catch (const std::runtime_error& error) {
    const std::string what = error.what();
    EXPECT_NE(what.find("no left_wrist, right_wrist"), std::string::npos) << what;
    EXPECT_NE(what.find("CAMERA_FRONT, CAMERA_TOP"), std::string::npos) << what;
  }
  EXPECT_FALSE(fs::exists(dir_ / "four" / "episode_0.hdf5"));
  // Without --cameras: the cameras the log has.
  config.cameras_from_log = true;
  const LogImportSummary summary = ImportLog(config);
  EXPECT_EQ(summary.cameras, (std::vector<std::string>{"top", "front"}));
  ASSERT_EQ(summary.episodes.size(), 1u);
  EXPECT_EQ(EpisodeReader(summary.episodes[0].path).layout().camera_names,
            (std::vector<std::string>{"top", "front"}));
  // No camera at all, or an episode length the log cannot fill: an error, not "0 episodes".
  config.recorder = Config("wrist");
  config.recorder.alignment.camera_names = {"left_wrist"};
  EXPECT_THROW(ImportLog(config), std::runtime_error);
  config.recorder = Config("long");
  config.episode_ticks = 100;
  EXPECT_THROW(ImportLog(config), std::runtime_error);
}

TEST_F(LogImportTest, MissingLogIsAClearError) {
  LogImportConfig config;
  config.log_path = (dir_ / "missing.lcmlog").string();
  config.recorder = Config("none");
  EXPECT_THROW(ImportLog(config), std::runtime_error);
}

}  // namespace
}  // namespace msact::recorder
