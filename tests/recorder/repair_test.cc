#include "services/recorder/repair.h"

#include <gtest/gtest.h>
#include <sys/wait.h>
#include <unistd.h>

#include <cstdlib>
#include <filesystem>
#include <fstream>

#include "services/common/episode_files.h"
#include "services/recorder/dataset_tools.h"
#include "tests/recorder/recorder_fixture.h"

namespace msact::recorder {
namespace {

namespace fs = std::filesystem;
using namespace test_traffic;

using RepairTest = RecorderFixture;

TEST_F(RepairTest, PartialEpisodeBecomesAValidTruncatedEpisode) {
  for (ImageStorage storage : {ImageStorage::kRaw, ImageStorage::kJpeg}) {
    SCOPED_TRACE(storage == ImageStorage::kRaw ? "raw" : "jpeg");
    fs::remove_all(dir_);
    fs::create_directories(dir_);
    const std::string partial = CrashMidEpisode(storage, 23);  // flushed at 5, 10, 15, 20
    ASSERT_TRUE(fs::exists(partial));
    EXPECT_FALSE(VerifyDataset(dir_.string()).empty()) << "verify names the unfinished file";

    const RepairResult result = RepairEpisode(partial);
    EXPECT_EQ(result.flushed_ticks, 20);
    EXPECT_EQ(result.kept_ticks, 20);
    EXPECT_EQ(result.output_path, EpisodePath(dir_.string(), 0));
    EXPECT_FALSE(fs::exists(partial));
    EpisodeReader reader(result.output_path);
    EXPECT_TRUE(reader.complete());
    EXPECT_EQ(reader.num_ticks(), 20);
    EXPECT_EQ(reader.layout().storage, storage);
    const std::vector<float> qpos = reader.ReadJointArray("qpos");
    const std::vector<float> action = reader.ReadJointArray("action");
    for (int t = 0; t < 20; ++t) {
      EXPECT_EQ(TickOf(qpos[t * 14]), t);
      EXPECT_FLOAT_EQ(action[t * 14 + 2], static_cast<float>(CommandPosition(t, 2)));
    }
    Image frame;
    reader.ReadFrame("top", 19, &frame);
    const std::vector<uint8_t> expected = Pixels(19, 0, kWidth, kHeight);
    if (storage == ImageStorage::kRaw) {
      EXPECT_EQ(frame.data, expected);
    } else {
      // The partial's JPEG is copied as stored: read back in the same colours, not swapped.
      ASSERT_EQ(frame.data.size(), expected.size());
      double error = 0;
      for (size_t i = 0; i < expected.size(); ++i) error += std::abs(frame.data[i] - expected[i]);
      EXPECT_LT(error / static_cast<double>(expected.size()), 8.0);
    }
    const auto attributes = ReadNumericRootAttributes(result.output_path);
    EXPECT_EQ(attributes.at("msact_repaired"), 1);
    EXPECT_EQ(attributes.at("quality_num_ticks"), 20);
    // Only the warning that it was repaired remains.
    for (const VerifyIssue& issue : VerifyDataset(dir_.string())) {
      EXPECT_FALSE(issue.fatal) << issue.path << ": " << issue.problem;
    }
  }
}

TEST_F(RepairTest, UnreadableFileIsReportedAndLeftAlone) {
  const std::string partial = (dir_ / "episode_0.hdf5.partial").string();
  std::ofstream(partial) << "not an HDF5 file";
  EXPECT_THROW(RepairEpisode(partial), RepairError);
  EXPECT_TRUE(fs::exists(partial));
  EXPECT_FALSE(fs::exists(EpisodePath(dir_.string(), 0)));
  EXPECT_THROW(RepairEpisode((dir_ / "episode_1.hdf5").string()), RepairError) << "not .partial";
}

TEST_F(RepairTest, RefusesToOverwriteAFinishedEpisode) {
  const std::string partial = CrashMidEpisode(ImageStorage::kRaw, 12);
  std::ofstream(EpisodePath(dir_.string(), 0)) << "x";
  EXPECT_THROW(RepairEpisode(partial), RepairError);
  EXPECT_TRUE(fs::exists(partial));
  const RepairResult result = RepairEpisode(partial, (dir_ / "episode_9.hdf5").string());
  EXPECT_EQ(result.kept_ticks, 10);
}

// #15.13: a recorder killed within its first flush interval left a partial that repair could
// not fix and verify kept failing on; now it is named as holding nothing, and discardable.
TEST_F(RepairTest, APartialWithNoCompleteTickIsNothingToRepairAndVerifySaysHowToDiscardIt) {
  const std::string partial = CrashMidEpisode(ImageStorage::kRaw, 3);  // flushes every 5
  ASSERT_TRUE(fs::exists(partial));
  EXPECT_EQ(FlushedTicks(partial), 0);
  EXPECT_THROW(RepairEpisode(partial), NothingToRepairError);
  EXPECT_TRUE(fs::exists(partial));
  bool named = false;
  for (const VerifyIssue& issue : VerifyDataset(dir_.string())) {
    named |= issue.fatal && issue.problem.find("--discard-empty") != std::string::npos;
  }
  EXPECT_TRUE(named);
  for (const auto& entry : fs::directory_iterator(dir_)) {
    EXPECT_EQ(entry.path().string().find("repairing"), std::string::npos) << entry.path();
  }
}

// #15.13: a repair that failed or was killed left `*.repairing.partial` behind, invisible to
// every dataset tool. Repair removes its own staging files, also an earlier repair's.
TEST_F(RepairTest, RepairLeavesNoStagingFileBehind) {
  const std::string partial = CrashMidEpisode(ImageStorage::kRaw, 12);
  const std::string stale = EpisodePath(dir_.string(), 0) + ".repairing.partial";
  std::ofstream(stale) << "left by a repair that was killed";
  const RepairResult result = RepairEpisode(partial);
  EXPECT_EQ(result.kept_ticks, 10);
  EXPECT_FALSE(fs::exists(stale));
  for (const auto& entry : fs::directory_iterator(dir_)) {
    EXPECT_EQ(entry.path().string().find("repairing"), std::string::npos) << entry.path();
  }
}

}  // namespace
}  // namespace msact::recorder
