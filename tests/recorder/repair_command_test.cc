#include <gtest/gtest.h>

#include <fstream>
#include <sstream>

#include "services/recorder/app.h"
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

}  // namespace
}  // namespace msact::recorder
