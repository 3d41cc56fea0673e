#include "services/recorder/dataset_tools.h"

#include <gtest/gtest.h>
#include <unistd.h>

#include <algorithm>
#include <filesystem>
#include <fstream>
#include <functional>

#include "services/common/episode_files.h"
#include "tests/recorder/recorder_fixture.h"

namespace msact::recorder {
namespace {

namespace fs = std::filesystem;
using namespace test_traffic;

class DatasetToolsTest : public RecorderFixture {
 protected:
  // Records episode 3 (5 ticks) from ticks 100..109; `before_tick(k, &state)` may withhold or
  // change what tick k sends (the front frame is sent unless it returns false).
  void RecordFourthEpisode(const std::function<bool(int64_t, arm_state_t*)>& before_tick) {
    Recorder recorder(Config());
    std::string error;
    ASSERT_TRUE(recorder.Start(Ticks(5), &error)) << error;
    for (int64_t k = 100; k < 110; ++k) {
      arm_state_t state = State(k, Utime(k));
      const bool front = before_tick(k, &state);
      recorder.OnFrame(0, FrameAt(k, 0, false), Utime(k));
      if (front) {
        recorder.OnFrame(1, FrameAt(k, 1, false), Utime(k));
      } else if (k == 100) {
        // One frame captured a second before the episode: stale at every tick.
        recorder.OnFrame(1, FrameAt(0, 1, false, Utime(k) - Utime(0) - 1'000'000), Utime(k));
      }
      recorder.OnState(state, Utime(k));
      recorder.OnCommand(Command(k, Utime(k)), Utime(k));
    }
  }

  void SetUp() override {
    Recorder recorder(Config());
    int64_t k = 0;
    for (int episode = 0; episode < 3; ++episode) {
      std::string error;
      ASSERT_TRUE(recorder.Start(Ticks(10 + episode), &error)) << error;
      for (int i = 0; i < 15; ++i, ++k) {
        if (k == 5) {  // one withheld frame in episode 0
          recorder.OnFrame(1, FrameAt(k, 1, false), Utime(k));
          recorder.OnState(State(k, Utime(k)), Utime(k));
          recorder.OnCommand(Command(k, Utime(k)), Utime(k));
        } else {
          Feed(&recorder, k, k + 1);
        }
      }
    }
  }

  bool HasFatalIssueAbout(const std::string& path_part, const std::string& problem_part) {
    for (const VerifyIssue& issue : VerifyDataset(dir_.string())) {
      if (issue.fatal && issue.path.find(path_part) != std::string::npos &&
          issue.problem.find(problem_part) != std::string::npos) {
        return true;
      }
    }
    return false;
  }
};

TEST_F(DatasetToolsTest, InfoSummarisesEveryEpisode) {
  const std::vector<EpisodeSummary> episodes = SummarizeDataset(dir_.string());
  ASSERT_EQ(episodes.size(), 3u);
  EXPECT_EQ(episodes[0].num_ticks, 10);
  EXPECT_EQ(episodes[2].num_ticks, 12);
  EXPECT_EQ(episodes[0].quality.dropped_frames.at("top"), 1);
  EXPECT_EQ(episodes[1].quality.dropped_frames.at("top"), 0);
  EXPECT_NEAR(episodes[1].quality.mean_rate_hz, 50, 1e-6);
  const std::string text = FormatDatasetInfo(episodes);
  EXPECT_NE(text.find("3 episodes, 33 ticks"), std::string::npos) << text;
  EXPECT_NE(text.find("top(1 dropped)"), std::string::npos) << text;
}

TEST_F(DatasetToolsTest, VerifyPassesAGoodDatasetAndNamesWhatIsWrong) {
  for (const VerifyIssue& issue : VerifyDataset(dir_.string())) {
    EXPECT_FALSE(issue.fatal) << issue.path << ": " << issue.problem;
  }
  // A truncated file, a gap in the numbering, a partial file.
  const std::string second = EpisodePath(dir_.string(), 1);
  fs::resize_file(second, fs::file_size(second) / 2);
  EXPECT_TRUE(HasFatalIssueAbout("episode_1.hdf5", "episode_1"));
  fs::remove(second);
  EXPECT_TRUE(HasFatalIssueAbout("episode_1.hdf5", "missing"));
  std::ofstream(EpisodePath(dir_.string(), 3) + ".partial") << "x";
  EXPECT_TRUE(HasFatalIssueAbout("episode_3.hdf5.partial", "repair"));
  fs::remove_all(dir_);
  fs::create_directories(dir_);
  EXPECT_TRUE(HasFatalIssueAbout(dir_.string(), "no episode"));
}

// `verify --act`: what ACT's own loaders would not take, as warnings.
TEST_F(DatasetToolsTest, ActWarningsNameLengthsJpegColoursAndCameraNames) {
  std::vector<VerifyIssue> warnings =
      ActLoaderWarnings(dir_.string(), SummarizeDataset(dir_.string()));
  const auto mentions = [&](const std::string& text) {
    return std::any_of(warnings.begin(), warnings.end(), [&](const VerifyIssue& w) {
      return !w.fatal && w.problem.find(text) != std::string::npos;
    });
  };
  EXPECT_TRUE(mentions("episodes have 10 to 12 ticks"));
  EXPECT_TRUE(mentions("camera 'front' is not a name"));
  EXPECT_FALSE(mentions("camera 'top'"));
  EXPECT_FALSE(mentions("JPEG"));

  // A JPEG episode in standard colours.
  RecorderConfig config = Config();
  config.storage = ImageStorage::kJpeg;
  config.jpeg_colour = JpegColour::kStandard;
  {
    Recorder recorder(config);
    std::string error;
    ASSERT_TRUE(recorder.Start(Ticks(10), &error)) << error;
    FeedOptions jpeg;
    jpeg.top_jpeg = jpeg.front_jpeg = true;
    Feed(&recorder, 200, 212, jpeg);
  }
  warnings = ActLoaderWarnings(dir_.string(), SummarizeDataset(dir_.string()));
  EXPECT_TRUE(mentions("red and blue swapped"));
  for (const VerifyIssue& w : warnings) EXPECT_FALSE(w.fatal);
}

TEST_F(DatasetToolsTest, VerifyRefusesAbsurdJointValues) {
  // A finite but absurd position (3e38 was seen) passes message validation and is recorded;
  // verify must not call the dataset OK.
  RecordFourthEpisode([](int64_t k, arm_state_t* state) {
    if (k == 102) state->position[3] = 3e38;
    return true;
  });
  EXPECT_TRUE(HasFatalIssueAbout("episode_3.hdf5", "qpos holds an absurd value"));
}

// #15.2: an episode whose camera sent one stale frame and nothing else is all "dropped"
// frames; verify used to call it OK.
TEST_F(DatasetToolsTest, VerifyRefusesACameraWhoseFramesAreAllDropped) {
  EXPECT_FALSE(HasFatalIssueAbout("episode_", "marked dropped"));
  RecordFourthEpisode([](int64_t, arm_state_t*) { return false; });
  EXPECT_TRUE(
      HasFatalIssueAbout("episode_3.hdf5", "every frame of camera front is marked dropped"));
  EXPECT_FALSE(HasFatalIssueAbout("episode_3.hdf5", "camera top"));
}

TEST_F(DatasetToolsTest, DatasetImageSizeIsTheFirstEpisodesSize) {
  const std::optional<EpisodeImageSize> size = DatasetImageSize(dir_.string());
  ASSERT_TRUE(size);
  EXPECT_EQ(size->height_px, kHeight);
  EXPECT_EQ(size->width_px, kWidth);
  EXPECT_FALSE(DatasetImageSize((dir_ / "absent").string()));
}

TEST_F(DatasetToolsTest, StatsAreActsNormalisationStatistics) {
  const DatasetStatistics stats = ComputeDatasetStatistics(dir_.string());
  EXPECT_EQ(stats.episodes, 3);
  EXPECT_EQ(stats.ticks, 33);
  EXPECT_EQ(stats.min_episode_ticks, 10);
  EXPECT_EQ(stats.max_episode_ticks, 12);
  // Recompute from the files: qpos joint 5 mean and (Bessel) std over all ticks.
  std::vector<double> values;
  for (int e = 0; e < 3; ++e) {
    EpisodeReader reader(EpisodePath(dir_.string(), e));
    const std::vector<float> qpos = reader.ReadJointArray("qpos");
    for (size_t t = 0; t * 14 < qpos.size(); ++t) values.push_back(qpos[t * 14 + 5]);
  }
  double mean = 0, var = 0;
  for (double v : values) mean += v / values.size();
  for (double v : values) var += (v - mean) * (v - mean) / (values.size() - 1);
  EXPECT_NEAR(stats.qpos.mean[5], mean, 1e-9);
  EXPECT_NEAR(stats.qpos.std[5], std::max(std::sqrt(var), DatasetStatistics::kMinStd), 1e-9);
  EXPECT_NEAR(stats.action.min[0], CommandPosition(0, 0), 1e-6);
  EXPECT_NE(FormatDatasetStatistics(stats).find("left_waist"), std::string::npos);
  EXPECT_NE(DatasetStatisticsJson(stats).find("\"action_std\""), std::string::npos);
}

}  // namespace
}  // namespace msact::recorder
