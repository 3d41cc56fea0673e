// Tests services/recorder/bench_command.cc: `msact-recorder bench` (RunBench, declared in
// app.h); recorder_bench_test covers the benchmark run itself.
#include "services/recorder/app.h"

#include <gtest/gtest.h>

#include <sstream>

#include "services/common/episode_files.h"
#include "tests/common/test_support.h"

namespace msact::recorder {
namespace {

class BenchCommandTest : public ::testing::Test {
 protected:
  BenchCommandTest() {
    config_.out_dir = temp_.path().string();
    config_.num_cameras = 1;
    config_.width = 16;
    config_.height = 12;
    config_.ticks = 10;
  }
  std::string Run(const std::string& bench_case) {
    std::ostringstream out;
    EXPECT_EQ(RunBench(config_, bench_case, &clock_, out), 0);
    return out.str();
  }
  static int Count(const std::string& text, const std::string& part) {
    int n = 0;
    for (size_t at = text.find(part); at != std::string::npos; at = text.find(part, at + 1)) ++n;
    return n;
  }

  testing::ScopedTempDir temp_{"msact_bench_command"};
  FakeClock clock_;
  RecorderBenchConfig config_;
};

TEST_F(BenchCommandTest, OneCaseRunsOnlyThatCase) {
  const std::string out = Run("mjpeg");
  EXPECT_EQ(Count(out, "1 cameras 16x12 "), 1) << out;
  EXPECT_EQ(out.rfind("1 cameras 16x12 JPEG in -> JPEG (ALOHA colours) storage, 10 ticks", 0), 0u)
      << out;
  EXPECT_TRUE(out.find("  ticks written 10, dropped 0") != std::string::npos) << out;
}

// `all` runs the four cases in turn, each as its name says; the configuration's other fields
// (size, length) hold for every one.
TEST_F(BenchCommandTest, AllRunsTheFourCasesInTurn) {
  const std::string out = Run("all");
  const std::vector<std::string> headers = {
      "1 cameras 16x12 raw in -> raw storage, 10 ticks",
      "1 cameras 16x12 raw in -> JPEG (ALOHA colours) storage, 10 ticks",
      "1 cameras 16x12 JPEG in -> JPEG (ALOHA colours) storage, 10 ticks",
      "1 cameras 16x12 JPEG in -> JPEG as sent storage, 10 ticks"};
  size_t previous = 0;
  for (const std::string& header : headers) {
    const size_t at = out.find(header);
    ASSERT_NE(at, std::string::npos) << header << " in " << out;
    EXPECT_GE(at, previous) << header;
    previous = at;
  }
  EXPECT_EQ(Count(out, "  ticks written 10, dropped 0"), 4) << out;
  EXPECT_TRUE(ListEpisodeFiles(config_.out_dir).empty()) << "scratch files removed";
}

// With --keep each case leaves its episode, stored as the case says.
TEST_F(BenchCommandTest, KeptEpisodesAreStoredAsEachCaseSays) {
  config_.keep_file = true;
  Run("all");
  const std::vector<EpisodeFileEntry> files = ListEpisodeFiles(config_.out_dir);
  ASSERT_EQ(files.size(), 4u);
  const ImageStorage storage[] = {ImageStorage::kRaw, ImageStorage::kJpeg, ImageStorage::kJpeg,
                                  ImageStorage::kJpeg};
  const JpegColour colour[] = {JpegColour::kAloha, JpegColour::kAloha, JpegColour::kAloha,
                               JpegColour::kStandard};
  for (int i = 0; i < 4; ++i) {
    const EpisodeReader reader(EpisodePath(config_.out_dir, i));
    EXPECT_EQ(reader.layout().storage, storage[i]) << "case " << i;
    if (storage[i] == ImageStorage::kJpeg) {
      EXPECT_EQ(reader.layout().jpeg_colour, colour[i]) << "case " << i;
    }
    EXPECT_EQ(reader.num_ticks(), 10);
  }
}

}  // namespace
}  // namespace msact::recorder
