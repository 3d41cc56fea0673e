// EpisodeWriter (episode_writer.cc): ACT's layout, crash and full-disk safety; read back by
// EpisodeReader.
#include "services/common/episode_io.h"

#include <gtest/gtest.h>
#include <hdf5.h>
#include <sys/wait.h>
#include <unistd.h>

#include <cstdio>
#include <filesystem>
#include <fstream>

#include "services/common/episode_write_lock.h"
#include "services/common/hdf5_handle.h"
#include "services/common/image_codec.h"
#include "tests/common/act_layout.h"
#include "tests/common/episode_fixture.h"
#include "tests/common/test_support.h"

namespace msact {
namespace {

namespace fs = std::filesystem;

using EpisodeWriterTest = EpisodeFileTest;

TEST_F(EpisodeWriterTest, RawEpisodeRoundTripsExactly) {
  constexpr int kTicks = 300;
  const std::string path = Path("episode_0.hdf5");
  EpisodeMetadata metadata;
  metadata.sim = true;
  metadata.task = "transfer_cube";
  metadata.robot_config_json = "{\"name\": \"test\"}";
  {
    EpisodeWriter dut(path, Layout(ImageStorage::kRaw), metadata);
    AppendTicks(&dut, 0, kTicks);
    EXPECT_FALSE(fs::exists(path)) << "final name must appear only on Close()";
    EXPECT_TRUE(fs::exists(dut.partial_path()));
    EpisodeMetadata report = metadata;
    report.numbers["mean_rate_hz"] = 49.8;
    dut.Close(&report);
  }
  EXPECT_TRUE(fs::exists(path));
  EXPECT_FALSE(fs::exists(path + ".partial"));

  EpisodeReader reader(path);
  EXPECT_TRUE(reader.complete());
  EXPECT_EQ(reader.num_ticks(), kTicks);
  EXPECT_TRUE(reader.metadata().sim);
  EXPECT_EQ(reader.metadata().task, "transfer_cube");
  EXPECT_DOUBLE_EQ(reader.metadata().numbers.at("mean_rate_hz"), 49.8);
  EXPECT_EQ(reader.layout().camera_names, (std::vector<std::string>{"top", "front"}));
  EXPECT_EQ(reader.layout().image_height, kHeight);
  EXPECT_EQ(reader.layout().storage, ImageStorage::kRaw);
  const std::vector<float> qpos = reader.ReadJointArray("qpos");
  const std::vector<float> action = reader.ReadJointArray("action");
  ASSERT_EQ(qpos.size(), static_cast<size_t>(kTicks * kJoints));
  for (int t = 0; t < kTicks; t += 37) {
    EXPECT_EQ(std::vector<float>(qpos.begin() + t * kJoints, qpos.begin() + (t + 1) * kJoints),
              Joints(t, 0));
    EXPECT_EQ(std::vector<float>(action.begin() + t * kJoints, action.begin() + (t + 1) * kJoints),
              Joints(t, 3));
    Image frame;
    reader.ReadFrame("front", t, &frame);
    EXPECT_EQ(frame.data, Frame(t, 1).data) << "tick " << t;
  }
  const std::vector<int64_t> utime = reader.ReadTickUtime();
  EXPECT_EQ(utime[10], 1'000'000 + 10 * 20'000);
  EXPECT_EQ(reader.ReadImageUtime("top")[10], utime[10] - 3000);
  const std::vector<uint8_t> dropped = reader.ReadFrameDropped("front");
  EXPECT_EQ(dropped[7], 1);
  EXPECT_EQ(dropped[8], 0);
  EXPECT_THROW(reader.ReadFrame("left_wrist", 0, nullptr), EpisodeFormatError);
}

TEST_F(EpisodeWriterTest, JpegEpisodeFollowsAlohaCompressConvention) {
  constexpr int kTicks = 250;
  const std::string path = Path("episode_1.hdf5");
  {
    EpisodeWriter dut(path, Layout(ImageStorage::kJpeg), EpisodeMetadata{});
    AppendTicks(&dut, 0, kTicks);
    dut.Close();
  }
  EpisodeReader reader(path);
  EXPECT_EQ(reader.layout().storage, ImageStorage::kJpeg);
  EXPECT_EQ(reader.num_ticks(), kTicks);
  EXPECT_EQ(reader.layout().image_width, kWidth);
  for (int t = 0; t < kTicks; t += 49) {
    Image frame;
    reader.ReadFrame("top", t, &frame);
    EXPECT_LT(MeanAbsError(frame, Frame(t, 0)), 4.0) << "tick " << t;
    // The stored bytes are exactly one JPEG of compress_len bytes.
    const std::vector<uint8_t> stored = reader.ReadStoredFrame("top", t);
    EXPECT_EQ(stored[0], 0xFF);
    EXPECT_EQ(stored[stored.size() - 2], 0xFF);
    EXPECT_EQ(stored[stored.size() - 1], 0xD9);  // EOI
  }

  // ALOHA's layout: root attribute compress = True, /compress_len (num_cameras, T),
  // images (T, padded_len) uint8.
  SilenceHdf5Errors();
  H5Handle file(H5Fopen(path.c_str(), H5F_ACC_RDONLY, H5P_DEFAULT));
  H5Handle compress_len(H5Dopen2(file.get(), "/compress_len", H5P_DEFAULT));
  ASSERT_TRUE(compress_len.valid());
  H5Handle space(H5Dget_space(compress_len.get()));
  hsize_t dims[2] = {};
  ASSERT_EQ(H5Sget_simple_extent_ndims(space.get()), 2);
  H5Sget_simple_extent_dims(space.get(), dims, nullptr);
  EXPECT_EQ(dims[0], 2u);
  EXPECT_EQ(dims[1], static_cast<hsize_t>(kTicks));
  H5Handle images(H5Dopen2(file.get(), "/observations/images/top", H5P_DEFAULT));
  H5Handle image_space(H5Dget_space(images.get()));
  EXPECT_EQ(H5Sget_simple_extent_ndims(image_space.get()), 2);
}

// A camera's JPEG: stored as sent in standard colours, re-encoded in ALOHA's; read back alike.
TEST_F(EpisodeWriterTest, CameraJpegIsStoredAsSentOrReencodedInAlohasColours) {
  ImageCodec codec;
  const Image rgb = Frame(5, 0);
  const std::vector<uint8_t> camera_jpeg = codec.EncodeJpeg(ImageView::Of(rgb), 95);
  for (const JpegColour colour : {JpegColour::kStandard, JpegColour::kAloha}) {
    const std::string path =
        Path(colour == JpegColour::kAloha ? "episode_10.hdf5" : "episode_11.hdf5");
    EpisodeLayout layout = Layout(ImageStorage::kJpeg);
    layout.camera_names = {"top"};
    layout.jpeg_colour = colour;
    {
      EpisodeWriter dut(path, layout, EpisodeMetadata{});
      const std::vector<float> joints = Joints(0, 0);
      EpisodeTick tick;
      tick.utime = 1;
      tick.qpos = tick.qvel = tick.effort = tick.action = joints.data();
      EpisodeFrame frame;
      frame.data = camera_jpeg.data();
      frame.size = camera_jpeg.size();
      frame.is_jpeg = true;
      tick.frames = {frame};
      dut.Append(tick);
      dut.Close();
    }
    EpisodeReader reader(path);
    EXPECT_EQ(reader.layout().jpeg_colour, colour);
    const std::vector<uint8_t> stored = reader.ReadStoredFrame("top", 0);
    if (colour == JpegColour::kStandard) {
      EXPECT_EQ(stored, camera_jpeg);
    } else {
      EXPECT_NE(stored, camera_jpeg);
    }
    Image read;
    reader.ReadFrame("top", 0, &read);
    EXPECT_LT(MeanAbsError(read, rgb), 5.0);
  }
}

// The layout ACT's and LeRobot's loaders read: names, shapes, dtypes and the `sim` attribute.
TEST_F(EpisodeWriterTest, LayoutMatchesActLoaders) {
  const std::string path = Path("episode_2.hdf5");
  EpisodeMetadata metadata;
  metadata.sim = true;
  {
    EpisodeWriter dut(path, Layout(ImageStorage::kRaw), metadata);
    AppendTicks(&dut, 0, 20);
    dut.Close();
  }
  testing::ExpectActRawLayout(path, 20, kJoints, {"top", "front"}, kHeight, kWidth);
}

// Other processes (repair, verify) tell a recording in progress from a crashed one by this.
TEST_F(EpisodeWriterTest, ThePartialIsLockedFromCreationToTheRename) {
  const std::string path = Path("episode_2.hdf5");
  EpisodeWriter dut(path, Layout(ImageStorage::kRaw), EpisodeMetadata{}, 5);
  EXPECT_TRUE(EpisodeWriteLock::IsHeld(dut.partial_path()));
  AppendTicks(&dut, 0, 7);
  EXPECT_TRUE(EpisodeWriteLock::IsHeld(dut.partial_path()));
  dut.Close();
  EXPECT_FALSE(EpisodeWriteLock::IsHeld(path));
  EXPECT_EQ(EpisodeReader(path).num_ticks(), 7);
}

TEST_F(EpisodeWriterTest, CloseNeverReplacesAnExistingEpisode) {
  const std::string path = Path("episode_5.hdf5");
  std::ofstream(path) << "an episode recorded earlier";
  EpisodeWriter dut(path, Layout(ImageStorage::kRaw), EpisodeMetadata{});
  AppendTicks(&dut, 0, 5);
  try {
    dut.Close();
    FAIL() << "closed over an existing file";
  } catch (const EpisodeWriteError& error) {
    EXPECT_NE(std::string(error.what()).find("already exists"), std::string::npos) << error.what();
  }
  std::ifstream kept(path);
  EXPECT_EQ(std::string(std::istreambuf_iterator<char>(kept), {}), "an episode recorded earlier");
  EpisodeReader partial(path + ".partial");  // the new episode is whole, beside it
  EXPECT_EQ(partial.num_ticks(), 5);
}

TEST_F(EpisodeWriterTest, WriterKilledMidEpisodeLeavesAReadablePartialFile) {
  const std::string path = Path("episode_4.hdf5");
  const pid_t child = fork();
  ASSERT_GE(child, 0);
  if (child == 0) {
    EpisodeWriter writer(path, Layout(ImageStorage::kRaw), EpisodeMetadata{}, 25);
    AppendTicks(&writer, 0, 110);  // flushed at 25, 50, 75, 100
    _exit(0);                      // dies without Close(), like a SIGKILL
  }
  int status = 0;
  waitpid(child, &status, 0);
  ASSERT_TRUE(WIFEXITED(status));
  EXPECT_FALSE(fs::exists(path));
  ASSERT_TRUE(fs::exists(path + ".partial"));
  EpisodeReader reader(path + ".partial");
  EXPECT_FALSE(reader.complete());
  EXPECT_EQ(reader.num_ticks(), 100);
  Image frame;
  reader.ReadFrame("top", 99, &frame);
  EXPECT_EQ(frame.data, Frame(99, 0).data);
}

TEST_F(EpisodeWriterTest, MismatchedTickIsRejectedAndDiscardRemovesFile) {
  const std::string path = Path("episode_5.hdf5");
  EpisodeWriter dut(path, Layout(ImageStorage::kRaw), EpisodeMetadata{});
  const std::vector<float> joints(kJoints, 0.f);
  const std::vector<uint8_t> small(10, 0);
  EpisodeTick tick;
  tick.qpos = tick.qvel = tick.effort = tick.action = joints.data();
  tick.frames.push_back({small.data(), small.size(), false, 0, false});
  EXPECT_THROW(dut.Append(tick), std::invalid_argument);  // one frame for two cameras
  tick.frames.push_back(tick.frames[0]);
  EXPECT_THROW(dut.Append(tick), std::invalid_argument);  // wrong frame size
  EXPECT_EQ(dut.num_ticks(), 0);
  dut.Discard();
  EXPECT_FALSE(fs::exists(dut.partial_path()));
  EXPECT_FALSE(fs::exists(path));
}

TEST_F(EpisodeWriterTest, WriteFailureOnFullDiskIsAClearError) {
  // /dev/full accepts opens and fails every write with ENOSPC, as a full disk does.
  if (!fs::exists("/dev/full")) GTEST_SKIP() << "no /dev/full";
  const std::string path = Path("episode_6.hdf5");
  {
    EpisodeWriter earlier(path, Layout(ImageStorage::kRaw), EpisodeMetadata{});
    AppendTicks(&earlier, 0, 10);
    earlier.Close();
  }
  fs::create_symlink("/dev/full", Path("episode_7.hdf5.partial"));
  try {
    EpisodeWriter dut(Path("episode_7.hdf5"), Layout(ImageStorage::kRaw), EpisodeMetadata{});
    AppendTicks(&dut, 0, 60);
    dut.Close();
    FAIL() << "writing to a full disk succeeded";
  } catch (const EpisodeWriteError& error) {
    EXPECT_NE(std::string(error.what()).find("episode_7"), std::string::npos) << error.what();
  }
  // The episode written before is untouched.
  EpisodeReader reader(path);
  EXPECT_EQ(reader.num_ticks(), 10);
}

}  // namespace
}  // namespace msact
