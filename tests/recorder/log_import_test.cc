#include "services/recorder/log_import.h"

#include <gtest/gtest.h>
#include <unistd.h>

#include <filesystem>

#include "services/common/episode_files.h"
#include "tests/recorder/log_import_fixture.h"

namespace msact::recorder {
namespace {

namespace fs = std::filesystem;
using namespace test_traffic;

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
