// Tests services/recorder/import_command.cc: `msact-recorder import` (RunImport, declared in
// app.h); log_import_test covers ImportLog itself.
#include "services/recorder/app.h"

#include <gtest/gtest.h>

#include <sstream>
#include <stdexcept>

#include "services/common/episode_files.h"
#include "tests/recorder/log_import_fixture.h"

namespace msact::recorder {
namespace {

// The output's entries: each starts at a line that does not start with a space (an episode's
// quality report continues on indented lines).
std::vector<std::string> Entries(const std::string& text) {
  std::vector<std::string> entries;
  std::istringstream in(text);
  for (std::string line; std::getline(in, line);) {
    if (entries.empty() || line.rfind(' ', 0) != 0) {
      entries.push_back(line);
    } else {
      entries.back() += "\n" + line;
    }
  }
  return entries;
}

class ImportCommandTest : public LogImportTest {
 protected:
  LogImportConfig ImportConfig(const std::string& subdir) const {
    LogImportConfig config;
    config.log_path = log_path_;
    config.recorder = Config(subdir);
    return config;
  }
};

// One line per episode, then what the log held.
TEST_F(ImportCommandTest, TheImportCommandPrintsEachEpisodeAndTheLogsContents) {
  WriteLog(/*control=*/true, nullptr);
  std::ostringstream out;
  EXPECT_EQ(RunImport(ImportConfig("imported"), out), 0);
  EXPECT_NE(out.str().find("episode 0 -> " + EpisodePath(Config("imported").out_dir, 0)),
            std::string::npos)
      << out.str();
  EXPECT_NE(out.str().find("1 invalid; cameras top front; episodes from RECORDER_CONTROL"),
            std::string::npos)
      << out.str();
}

// Split by duration: each kept episode with its quality report; the counts are the log's (30
// ticks of five events each, plus the garbage state).
TEST_F(ImportCommandTest, ALogSplitByDurationPrintsEveryEpisodeWithItsReport) {
  WriteLog(/*control=*/false, nullptr);
  LogImportConfig config = ImportConfig("split");
  config.episode_ticks = 10;
  std::ostringstream out;
  EXPECT_EQ(RunImport(config, out), 0);
  const std::vector<std::string> entries = Entries(out.str());
  // Two whole episodes; the remainder is too short for a third (tick 0 waits for every camera).
  ASSERT_EQ(entries.size(), 3u) << out.str();
  EXPECT_EQ(entries.back(), "151 events, 1 invalid; cameras top front; episodes by duration");
  for (int e = 0; e < 2; ++e) {
    const std::string prefix =
        "episode " + std::to_string(e) + " -> " + EpisodePath(config.recorder.out_dir, e) + ": ";
    EXPECT_EQ(entries[e].rfind(prefix + "10 ticks in 0.2 s", 0), 0u) << entries[e];
    EXPECT_NE(entries[e].find("\n  dropped ticks: 0;"), std::string::npos)
        << "the quality report follows: " << entries[e];
  }
}

// An episode the log's RECORDER_CONTROL discarded is listed as such, and is no failure.
TEST_F(ImportCommandTest, AnEpisodeDiscardedInTheLogIsSaidSoAndIsNoFailure) {
  WriteLog({{2, Control(recorder_control_t::COMMAND_START)},
            {8, Control(recorder_control_t::COMMAND_DISCARD)},
            {12, Control(recorder_control_t::COMMAND_START, 0.2)}},
           nullptr);
  std::ostringstream out;
  EXPECT_EQ(RunImport(ImportConfig("discarded"), out), 0);
  const std::vector<std::string> entries = Entries(out.str());
  ASSERT_EQ(entries.size(), 3u) << out.str();
  EXPECT_EQ(entries[0], "episode discarded");
  EXPECT_EQ(entries[1].rfind(
                "episode 0 -> " + EpisodePath(Config("discarded").out_dir, 0) + ": 10 ticks", 0),
            0u)
      << "the discarded episode's index is free again: " << entries[1];
  EXPECT_EQ(entries[2], "154 events, 1 invalid; cameras top front; episodes from RECORDER_CONTROL");
}

// A log that cannot be imported is an error for main to report, with nothing printed as if
// episodes had come out of it.
TEST_F(ImportCommandTest, ALogThatCannotBeImportedThrowsAndPrintsNothing) {
  std::ostringstream out;
  LogImportConfig config = ImportConfig("none");
  config.log_path = (dir_ / "missing.lcmlog").string();
  EXPECT_THROW(RunImport(config, out), std::runtime_error);
  EXPECT_EQ(out.str(), "");
}

}  // namespace
}  // namespace msact::recorder
