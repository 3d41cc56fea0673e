#include <gtest/gtest.h>

#include <fstream>
#include <sstream>

#include "services/recorder/app.h"
#include "services/recorder/dataset_tools.h"
#include "services/recorder/recorder.h"
#include "tests/recorder/recorder_fixture.h"

namespace msact::recorder {
namespace {

namespace fs = std::filesystem;
using RepairCommandTest = RecorderFixture;

TEST_F(RepairCommandTest, AnEmptyPartialFailsAndSaysHowToDiscardItWhichThenDeletesIt) {
  const std::string partial = CrashMidEpisode(ImageStorage::kRaw, 3);  // flushes every 5
  RepairOptions options;
  options.partials = {partial};
  std::ostringstream out;
  EXPECT_EQ(RunRepair(options, out), 1);
  EXPECT_NE(out.str().find("repair --discard-empty " + partial), std::string::npos) << out.str();
  EXPECT_TRUE(fs::exists(partial)) << "nothing recorded is deleted unasked";

  options.discard_empty = true;
  out.str("");
  EXPECT_EQ(RunRepair(options, out), 0);
  EXPECT_NE(out.str().find("deleted"), std::string::npos) << out.str();
  EXPECT_FALSE(fs::exists(partial));
}

TEST_F(RepairCommandTest, EachPartialGetsALineAndOneFailureFailsTheCommand) {
  const std::string partial = CrashMidEpisode(ImageStorage::kRaw, 12);
  const std::string garbage = (dir_ / "episode_5.hdf5.partial").string();
  std::ofstream(garbage) << "not an HDF5 file";
  RepairOptions options;
  options.partials = {partial, garbage};
  std::ostringstream out;
  EXPECT_EQ(RunRepair(options, out), 1);
  EXPECT_NE(out.str().find(partial + " -> " + EpisodePath(dir_.string(), 0) + ": kept 10 of 10"),
            std::string::npos)
      << out.str();
  EXPECT_NE(out.str().find(garbage + ": "), std::string::npos) << out.str();
  EXPECT_TRUE(fs::exists(EpisodePath(dir_.string(), 0)));

  options.out = (dir_ / "one.hdf5").string();
  EXPECT_THROW(RunRepair(options, out), std::invalid_argument) << "--out with two partials";
}

// The partial of a recording in progress looks like one a crash left with nothing flushed:
// repair, even with --discard-empty, must leave it to its recorder, and verify says what it is.
TEST_F(RepairCommandTest, APartialARecorderIsWritingIsLeftToItAndVerifySaysSo) {
  RecorderConfig config = Config();
  config.flush_interval_ticks = 5;
  Recorder recorder(config);
  std::string error;
  EpisodeRequest request;
  request.num_ticks = 8;
  ASSERT_TRUE(recorder.Start(request, &error)) << error;
  Feed(&recorder, 0, 3);  // within the first flush interval
  const std::string partial = EpisodePath(dir_.string(), 0) + ".partial";
  ASSERT_TRUE(fs::exists(partial));

  const std::vector<VerifyIssue> issues = VerifyDataset(dir_.string());
  ASSERT_EQ(issues.size(), 1u);
  EXPECT_EQ(issues[0].problem, "being recorded now (a recorder has it open)");
  EXPECT_FALSE(issues[0].fatal);
  RepairOptions options;
  options.partials = {partial};
  options.discard_empty = true;
  std::ostringstream out;
  EXPECT_EQ(RunRepair(options, out), 1);
  EXPECT_NE(out.str().find("a recorder is writing it now"), std::string::npos) << out.str();
  ASSERT_TRUE(fs::exists(partial));

  Feed(&recorder, 3, 12);
  EXPECT_EQ(recorder.last_error(), "");
  EXPECT_EQ(EpisodeReader(EpisodePath(dir_.string(), 0)).num_ticks(), 8)
      << "the recording is whole";
  EXPECT_TRUE(VerifyDataset(dir_.string()).empty());
}

}  // namespace
}  // namespace msact::recorder
