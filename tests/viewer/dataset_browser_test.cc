#include "services/viewer/dataset_browser.h"

#include <gtest/gtest.h>
#include <hdf5.h>

#include <filesystem>
#include <fstream>
#include <nlohmann/json.hpp>

#include "services/common/episode_io.h"
#include "services/common/episode_write_lock.h"
#include "services/common/image_codec.h"
#include "services/common/robot_spec.h"
#include "tests/common/test_support.h"
#include "tests/viewer/test_episodes.h"

namespace msact::viewer {
namespace {

namespace fs = std::filesystem;
using nlohmann::json;

class DatasetBrowserTest : public ::testing::Test {
 protected:
  DatasetBrowserTest() {
    testing::WriteEpisode(dir_.path() / "episode_0.hdf5");
    std::ofstream(dir_.path() / "episode_1.hdf5.partial") << "cut off";
  }
  // The status of the BrowseError `request` throws; 0 when it throws none.
  template <typename Request>
  static int ErrorStatus(Request request, std::string* message = nullptr) {
    try {
      request();
    } catch (const BrowseError& error) {
      if (message != nullptr) *message = error.what();
      return error.http_status();
    }
    return 0;
  }
  // The first pixel of frame `tick` as the page gets it.
  std::vector<uint8_t> FirstPixel(const std::string& name, int64_t tick) {
    const std::vector<uint8_t> jpeg = dut_.FrameJpeg(name, "top", tick);
    const Image image = codec_.DecodeJpeg(jpeg);
    return {image.data[0], image.data[1], image.data[2]};
  }

  testing::ScopedTempDir dir_{"msact_dataset_browser"};
  DatasetBrowser dut_{dir_.path().string()};
  ImageCodec codec_;
};

TEST_F(DatasetBrowserTest, ListsEachEpisodeWithItsLayoutAndQualityAndPartialsWithTheFix) {
  const json list = dut_.ListEpisodes();
  EXPECT_EQ(list["dir"], dir_.path().string());
  ASSERT_EQ(list["episodes"].size(), 2u);
  const json& e0 = list["episodes"][0];
  EXPECT_EQ(e0["name"], "episode_0.hdf5");
  EXPECT_EQ(e0["index"], 0);
  EXPECT_FALSE(e0["partial"].get<bool>());
  EXPECT_EQ(e0["error"], "");
  EXPECT_EQ(e0["ticks"], 3);
  EXPECT_TRUE(e0["complete"].get<bool>());
  EXPECT_EQ(e0["cameras"], json::array({"top"}));
  EXPECT_EQ(e0["image"], "8x16");
  EXPECT_EQ(e0["storage"], "raw");
  EXPECT_EQ(e0["task"], "transfer_cube");
  EXPECT_FALSE(e0["sim"].get<bool>());
  EXPECT_EQ(e0["quality"], json({{"mean_rate_hz", 49.5}})) << "quality_ attributes, unprefixed";
  const json& e1 = list["episodes"][1];
  EXPECT_EQ(e1["index"], 1);
  EXPECT_TRUE(e1["partial"].get<bool>());
  EXPECT_EQ(e1["error"], "unfinished: msact-recorder repair " + (dir_ / "episode_1.hdf5.partial"));
  EXPECT_FALSE(e1.contains("ticks")) << "a partial file is not opened";

  // A recording in progress is said to be one, not offered for repair.
  const EpisodeWriteLock recording(dir_ / "episode_1.hdf5.partial");
  ASSERT_TRUE(recording.held());
  EXPECT_EQ(dut_.ListEpisodes()["episodes"][1]["error"], "being recorded now");
}

TEST_F(DatasetBrowserTest, AnEpisodeHasItsJointsTimesAndDroppedFrames) {
  const json episode = dut_.Episode("episode_0.hdf5");
  EXPECT_EQ(episode["name"], "episode_0.hdf5");
  EXPECT_EQ(episode["ticks"], 3);
  EXPECT_EQ(episode["image_width"], 16);
  EXPECT_EQ(episode["image_height"], 8);
  ASSERT_EQ(episode["joint_names"].size(), static_cast<size_t>(aloha::kNumJoints));
  EXPECT_EQ(episode["joint_names"][0], std::string(aloha::JointNames()[0]));
  ASSERT_EQ(episode["qpos"].size(), 3u);
  EXPECT_EQ(episode["qpos"][2].size(), static_cast<size_t>(aloha::kNumJoints));
  EXPECT_FLOAT_EQ(episode["action"][1][13].get<float>(), 0.5f);
  EXPECT_EQ(episode["dropped"]["top"], json::array({2}));
  ASSERT_EQ(episode["t_s"].size(), 3u);
  EXPECT_DOUBLE_EQ(episode["t_s"][0].get<double>(), 0.0) << "from the first tick";
  EXPECT_NEAR(episode["t_s"][2].get<double>(), 0.04, 1e-9);
}

// ACT's own files have no per-tick clock: their ticks are 20 ms apart by definition. A layout
// that is not ALOHA's 14 joints gets numbered joint names.
TEST_F(DatasetBrowserTest, FilesWithoutClockOrWithAnotherJointCountStillBrowse) {
  testing::WriteEpisode(dir_.path() / "episode_2.hdf5",
                        [](EpisodeLayout* layout) { layout->num_joints = 3; });
  {
    const hid_t file = H5Fopen((dir_ / "episode_2.hdf5").c_str(), H5F_ACC_RDWR, H5P_DEFAULT);
    ASSERT_GE(file, 0);
    EXPECT_GE(H5Ldelete(file, "/observations/utime", H5P_DEFAULT), 0);
    H5Fclose(file);
  }
  const json episode = dut_.Episode("episode_2.hdf5");
  EXPECT_EQ(episode["joint_names"], json::array({"joint_0", "joint_1", "joint_2"}));
  EXPECT_EQ(episode["qpos"][0].size(), 3u);
  ASSERT_EQ(episode["t_s"].size(), 3u);
  EXPECT_NEAR(episode["t_s"][1].get<double>(), 0.02, 1e-12);
  EXPECT_NEAR(episode["t_s"][2].get<double>(), 0.04, 1e-12);
}

TEST_F(DatasetBrowserTest, FramesAreServedAsJpegOfTheStoredPixels) {
  EXPECT_NEAR(FirstPixel("episode_0.hdf5", 0)[0], 10, 3);
  EXPECT_NEAR(FirstPixel("episode_0.hdf5", 1)[0], 20, 3);
  EXPECT_NEAR(FirstPixel("episode_0.hdf5", 2)[0], 30, 3);
  const Image image = codec_.DecodeJpeg(dut_.FrameJpeg("episode_0.hdf5", "top", 0));
  EXPECT_EQ(image.width, 16);
  EXPECT_EQ(image.height, 8);
}

// An episode stored in ALOHA's JPEG colours is shown in true colours (re-encoded for the page).
TEST_F(DatasetBrowserTest, AlohaColourJpegEpisodesAreShownInTrueColours) {
  EpisodeLayout layout;
  layout.camera_names = {"top"};
  layout.image_height = 8;
  layout.image_width = 16;
  layout.storage = ImageStorage::kJpeg;
  layout.jpeg_colour = JpegColour::kAloha;
  {
    EpisodeWriter writer((dir_.path() / "episode_5.hdf5").string(), layout, EpisodeMetadata{});
    std::vector<float> joints(14, 0.f);
    std::vector<uint8_t> pixels;
    for (int i = 0; i < 16 * 8; ++i) pixels.insert(pixels.end(), {200, 60, 10});
    EpisodeTick tick;
    tick.utime = 1;
    tick.qpos = tick.qvel = tick.effort = tick.action = joints.data();
    EpisodeFrame frame;
    frame.data = pixels.data();
    frame.size = pixels.size();
    tick.frames = {frame};
    writer.Append(tick);
    writer.Close();
  }
  const std::vector<uint8_t> shown = FirstPixel("episode_5.hdf5", 0);
  EXPECT_NEAR(shown[0], 200, 6);
  EXPECT_NEAR(shown[2], 10, 6);
  EXPECT_EQ(dut_.ListEpisodes()["episodes"][2]["storage"], "jpeg");
}

// Only names the directory listing holds are opened, so no request reaches outside it.
TEST_F(DatasetBrowserTest, RefusesNamesOutsideTheListingAndTicksOrCamerasTheEpisodeLacks) {
  fs::create_directories(dir_.path() / "sub");
  testing::WriteEpisode(dir_.path() / "sub/episode_0.hdf5");
  testing::WriteEpisode(dir_.path() / "notes.hdf5");
  std::string message;
  const std::vector<std::string> outside = {
      "../" + dir_.path().filename().string() + "/episode_0.hdf5",
      "sub/episode_0.hdf5",
      dir_ / "episode_0.hdf5",
      "episode_1.hdf5.partial",
      "episode_1.hdf5",
      "notes.hdf5",
      ""};
  for (const std::string& name : outside) {
    EXPECT_EQ(ErrorStatus([&] { dut_.Episode(name); }, &message), 404) << name;
    EXPECT_EQ(ErrorStatus([&] { dut_.FrameJpeg(name, "top", 0); }), 404) << name;
  }
  EXPECT_EQ(message, "no episode '' in " + dir_.path().string());
  EXPECT_EQ(ErrorStatus([&] { dut_.FrameJpeg("episode_0.hdf5", "front", 0); }, &message), 404);
  EXPECT_EQ(message, "episode_0.hdf5 has no camera 'front'");
  EXPECT_EQ(ErrorStatus([&] { dut_.FrameJpeg("episode_0.hdf5", "top", 3); }, &message), 404);
  EXPECT_EQ(message, "episode_0.hdf5 has no tick 3");
  EXPECT_EQ(ErrorStatus([&] { dut_.FrameJpeg("episode_0.hdf5", "top", -1); }), 404);
  EXPECT_EQ(ErrorStatus([&] { dut_.FrameJpeg("episode_0.hdf5", "top", 2); }), 0);
}

// A file that is not HDF5, or one cut short, is listed with its error and refused with 422
// (unprocessable, not missing) when opened; the good episodes go on opening.
TEST_F(DatasetBrowserTest, DamagedOrTruncatedEpisodesAreListedWithTheirErrorAndRefused) {
  std::ofstream(dir_.path() / "episode_2.hdf5") << "this is not HDF5";
  testing::WriteEpisode(dir_.path() / "episode_3.hdf5");
  fs::resize_file(dir_.path() / "episode_3.hdf5",
                  fs::file_size(dir_.path() / "episode_3.hdf5") / 2);
  const json list = dut_.ListEpisodes();
  ASSERT_EQ(list["episodes"].size(), 4u);
  for (const int i : {2, 3}) {
    const json& entry = list["episodes"][i];
    EXPECT_NE(entry["error"].get<std::string>(), "") << entry;
    EXPECT_NE(entry["error"].get<std::string>().find("episode_" + std::to_string(i) + ".hdf5"),
              std::string::npos)
        << "the error names the file: " << entry;
    EXPECT_FALSE(entry.contains("ticks")) << entry;
  }
  EXPECT_EQ(list["episodes"][0]["error"], "");
  dut_.Episode("episode_0.hdf5");  // one episode open in between
  std::string message;
  EXPECT_EQ(ErrorStatus([&] { dut_.Episode("episode_2.hdf5"); }, &message), 422);
  EXPECT_NE(message.find("episode_2.hdf5"), std::string::npos) << message;
  EXPECT_EQ(ErrorStatus([&] { dut_.FrameJpeg("episode_3.hdf5", "top", 0); }), 422);
  EXPECT_EQ(ErrorStatus([&] { dut_.Episode("episode_0.hdf5"); }), 0);
  EXPECT_NEAR(FirstPixel("episode_0.hdf5", 1)[0], 20, 3);
}

// The open episode is kept between requests for its frames; asking for another one looks at
// the directory again, so an episode removed meanwhile is no longer served.
TEST_F(DatasetBrowserTest, SwitchingEpisodesLooksAtTheDirectoryAgain) {
  testing::WriteEpisode(dir_.path() / "episode_2.hdf5");
  EXPECT_NEAR(FirstPixel("episode_0.hdf5", 0)[0], 10, 3);
  EXPECT_NEAR(FirstPixel("episode_2.hdf5", 0)[0], 10, 3);
  fs::remove(dir_.path() / "episode_0.hdf5");
  EXPECT_EQ(ErrorStatus([&] { dut_.Episode("episode_0.hdf5"); }), 404);
  EXPECT_EQ(ErrorStatus([&] { dut_.Episode("episode_2.hdf5"); }), 0);
}

}  // namespace
}  // namespace msact::viewer
