#include "services/common/episode_files.h"

#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>

#include "services/common/episode_hdf5.h"
#include "tests/common/episode_fixture.h"

namespace msact {
namespace {

namespace fs = std::filesystem;

class EpisodeFilesTest : public EpisodeFileTest {
 protected:
  // A finished raw episode of `ticks` ticks.
  void WriteEpisode(int64_t index, int ticks) {
    EpisodeWriter writer(EpisodePath(dir(), index), Layout(ImageStorage::kRaw), EpisodeMetadata{});
    AppendTicks(&writer, 0, ticks);
    writer.Close();
  }
  void Touch(const std::string& name) { std::ofstream(dir_ / name) << "x"; }
  std::string dir() const { return dir_.path().string(); }
};

TEST_F(EpisodeFilesTest, EpisodesAreListedByIndexWithPartialsAfterTheirFinishedFile) {
  for (const char* name :
       {"episode_10.hdf5", "episode_2.hdf5.partial", "episode_2.hdf5", "episode_1234567890123.hdf5",
        "episode_x.hdf5", "notes.txt", "episode_3.hdf5.bak", "episode_-4.hdf5"}) {
    Touch(name);
  }
  const std::vector<EpisodeFileEntry> entries = ListEpisodeFiles(dir());
  ASSERT_EQ(entries.size(), 4u);
  EXPECT_EQ(entries[0].index, 2);
  EXPECT_FALSE(entries[0].partial);
  EXPECT_EQ(entries[1].index, 2);
  EXPECT_TRUE(entries[1].partial);
  EXPECT_EQ(fs::path(entries[1].path).filename(), "episode_2.hdf5.partial");
  EXPECT_EQ(entries[2].index, 10);
  // Beyond the recorder's range, listed all the same so nothing overwrites it.
  EXPECT_EQ(entries[3].index, 1234567890123);
  EXPECT_GT(entries[3].index, kMaxEpisodeIndex);
  EXPECT_EQ(NextEpisodeIndex(dir()), 1234567890124);
}

TEST_F(EpisodeFilesTest, AnInterruptedSessionResumesAfterItsPartialFile) {
  EXPECT_EQ(NextEpisodeIndex(dir()), 0);
  EXPECT_EQ(NextEpisodeIndex(dir() + "/absent"), 0);
  EXPECT_TRUE(ListEpisodeFiles(dir() + "/absent").empty());
  Touch("episode_0.hdf5");
  Touch("episode_1.hdf5.partial");
  EXPECT_EQ(NextEpisodeIndex(dir()), 2);
  EXPECT_EQ(EpisodePath("/data/cube", 7), "/data/cube/episode_7.hdf5");
}

TEST_F(EpisodeFilesTest, TheDatasetsImageSizeComesFromTheFirstEpisodeThatOpens) {
  EXPECT_FALSE(DatasetImageSize(dir()).has_value());
  Touch("episode_0.hdf5");  // not HDF5: skipped
  Touch("episode_1.hdf5.partial");
  WriteEpisode(3, 2);
  const std::optional<EpisodeImageSize> size = DatasetImageSize(dir());
  ASSERT_TRUE(size.has_value());
  EXPECT_EQ(size->height_px, kHeight);
  EXPECT_EQ(size->width_px, kWidth);
}

TEST_F(EpisodeFilesTest, NumericRootAttributesIncludeTheTickCountAndSkipText) {
  WriteEpisode(0, 5);
  const std::string path = EpisodePath(dir(), 0);
  const std::map<std::string, double> values = ReadNumericRootAttributes(path);
  ASSERT_EQ(values.count("num_ticks"), 1u) << "attributes: " << values.size();
  EXPECT_EQ(values.at("num_ticks"), 5);
  EXPECT_EQ(values.at("sim"), 0);  // h5py's bool enum reads as 0/1
  EXPECT_EQ(values.count("camera_names"), 0u);
  EXPECT_TRUE(ReadNumericRootAttributes(dir() + "/absent.hdf5").empty());
  Touch("garbage.hdf5");
  EXPECT_TRUE(ReadNumericRootAttributes(dir_ / "garbage.hdf5").empty());
}

TEST_F(EpisodeFilesTest, FreeSpaceIsKnownForADirectoryAndUnknownForNothing) {
  EXPECT_GT(FreeBytes(dir()), 0);
  EXPECT_EQ(FreeBytes(dir() + "/absent/deeper"), -1);
}

}  // namespace
}  // namespace msact
