#include "services/common/episode_io.h"

#include <gtest/gtest.h>
#include <hdf5.h>
#include <sys/wait.h>
#include <unistd.h>

#include <cstdio>
#include <filesystem>
#include <fstream>

#include "services/common/hdf5_handle.h"
#include "services/common/image_codec.h"
#include "tests/common/act_layout.h"
#include "tests/common/test_support.h"

namespace msact {
namespace {

namespace fs = std::filesystem;

constexpr int kHeight = 48;
constexpr int kWidth = 64;
constexpr int kJoints = 14;

class EpisodeIoTest : public ::testing::Test {
 protected:
  static EpisodeLayout Layout(ImageStorage storage) {
    EpisodeLayout layout;
    layout.camera_names = {"top", "front"};
    layout.image_height = kHeight;
    layout.image_width = kWidth;
    layout.num_joints = kJoints;
    layout.storage = storage;
    layout.jpeg_quality = 95;
    return layout;
  }

  // Deterministic content per tick and camera: smooth, so JPEG error is small.
  static Image Frame(int tick, int camera) {
    Image image(kWidth, kHeight, PixelFormat::kRgb8);
    for (int y = 0; y < kHeight; ++y) {
      for (int x = 0; x < kWidth; ++x) {
        uint8_t* p = &image.data[(y * kWidth + x) * 3];
        p[0] = static_cast<uint8_t>((x * 4 + tick) % 256);
        p[1] = static_cast<uint8_t>((y * 5 + camera * 60) % 256);
        p[2] = static_cast<uint8_t>(tick % 256);
      }
    }
    return image;
  }

  static std::vector<float> Joints(int tick, float offset) {
    std::vector<float> values(kJoints);
    for (int j = 0; j < kJoints; ++j) values[j] = offset + 0.01f * tick + 0.1f * j;
    return values;
  }

  // Writes ticks [0, ticks) and returns the writer (not closed).
  static void AppendTicks(EpisodeWriter* writer, int first, int ticks) {
    for (int t = first; t < first + ticks; ++t) {
      const std::vector<float> qpos = Joints(t, 0), qvel = Joints(t, 1), effort = Joints(t, 2),
                               action = Joints(t, 3);
      const Image top = Frame(t, 0), front = Frame(t, 1);
      EpisodeTick tick;
      tick.utime = 1'000'000 + t * 20'000;
      tick.qpos = qpos.data();
      tick.qvel = qvel.data();
      tick.effort = effort.data();
      tick.action = action.data();
      tick.frames.push_back({top.data.data(), top.data.size(), false, tick.utime - 3000, false});
      tick.frames.push_back(
          {front.data.data(), front.data.size(), false, tick.utime - 4000, t % 7 == 0});
      writer->Append(tick);
    }
  }

  std::string Path(const std::string& name) const { return dir_ / name; }

  testing::ScopedTempDir dir_{"msact_episode_io"};
};

double MeanAbsError(const Image& a, const Image& b) {
  double sum = 0;
  for (size_t i = 0; i < a.data.size(); ++i) sum += std::abs(a.data[i] - b.data[i]);
  return sum / a.data.size();
}

TEST_F(EpisodeIoTest, RawEpisodeRoundTripsExactly) {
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

TEST_F(EpisodeIoTest, JpegEpisodeFollowsAlohaCompressConvention) {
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

// ALOHA's colours: cv2.imdecode (TurboJPEG decoding to "BGR") gives back the RGB array, as
// act-plus-plus expects; an ordinary decoder sees red and blue swapped.
TEST_F(EpisodeIoTest, JpegFramesFollowAlohasColoursSoCv2DecodesTheRgbArray) {
  const std::string path = Path("episode_3.hdf5");
  {
    EpisodeWriter dut(path, Layout(ImageStorage::kJpeg), EpisodeMetadata{});
    AppendTicks(&dut, 0, 3);
    dut.Close();
  }
  EpisodeReader reader(path);
  EXPECT_EQ(reader.layout().jpeg_colour, JpegColour::kAloha);
  const std::vector<uint8_t> stored = reader.ReadStoredFrame("top", 2);
  ImageCodec codec;
  Image as_cv2_reads_it;
  codec.DecodeJpeg(stored.data(), stored.size(), PixelFormat::kBgr8, &as_cv2_reads_it);
  as_cv2_reads_it.format = PixelFormat::kRgb8;
  EXPECT_LT(MeanAbsError(as_cv2_reads_it, Frame(2, 0)), 4.0);
  const Image as_a_viewer_shows_it = codec.DecodeJpeg(stored, PixelFormat::kRgb8);
  EXPECT_GT(MeanAbsError(as_a_viewer_shows_it, Frame(2, 0)), 20.0);
  Image read;
  reader.ReadFrame("top", 2, &read);
  EXPECT_LT(MeanAbsError(read, Frame(2, 0)), 4.0);
}

// A camera's JPEG: stored as sent in standard colours, re-encoded in ALOHA's; read back alike.
TEST_F(EpisodeIoTest, CameraJpegIsStoredAsSentOrReencodedInAlohasColours) {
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

// Which colours a compressed file without msact_jpeg_colour is in: ALOHA's own files (no msact
// attributes at all) are ALOHA's; msact's format 1 wrote standard colours.
TEST_F(EpisodeIoTest, CompressedFilesWithoutAColourAttributeAreReadByWhoWroteThem) {
  const std::string path = Path("episode_4.hdf5");
  {
    EpisodeWriter dut(path, Layout(ImageStorage::kJpeg), EpisodeMetadata{});
    AppendTicks(&dut, 0, 2);
    dut.Close();
  }
  SilenceHdf5Errors();
  const auto remove_attribute = [&](const char* name) {
    H5Handle file(H5Fopen(path.c_str(), H5F_ACC_RDWR, H5P_DEFAULT));
    ASSERT_GE(H5Adelete(file.get(), name), 0) << name;
  };
  remove_attribute("msact_jpeg_colour");
  EXPECT_EQ(EpisodeReader(path).layout().jpeg_colour, JpegColour::kStandard);
  remove_attribute("msact_format_version");
  EpisodeReader aloha_file(path);
  EXPECT_EQ(aloha_file.layout().jpeg_colour, JpegColour::kAloha);
  Image read;
  aloha_file.ReadFrame("top", 1, &read);
  EXPECT_LT(MeanAbsError(read, Frame(1, 0)), 4.0);
}

// The layout ACT's and LeRobot's loaders read: names, shapes, dtypes and the `sim` attribute.
TEST_F(EpisodeIoTest, LayoutMatchesActLoaders) {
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

TEST_F(EpisodeIoTest, CloseNeverReplacesAnExistingEpisode) {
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

TEST_F(EpisodeIoTest, TruncatedFileIsReportedWithItsName) {
  const std::string path = Path("episode_3.hdf5");
  {
    EpisodeWriter dut(path, Layout(ImageStorage::kRaw), EpisodeMetadata{});
    AppendTicks(&dut, 0, 100);
    dut.Close();
  }
  fs::resize_file(path, fs::file_size(path) / 2);
  try {
    EpisodeReader reader(path);
    // Opening may succeed when the metadata survived; reading the lost half must not.
    Image frame;
    for (int64_t t = 0; t < reader.num_ticks(); ++t) reader.ReadFrame("front", t, &frame);
    reader.ReadJointArray("action");
    FAIL() << "a truncated file read without error";
  } catch (const EpisodeFormatError& error) {
    EXPECT_NE(std::string(error.what()).find(path), std::string::npos) << error.what();
  }
  EXPECT_THROW(EpisodeReader(Path("missing.hdf5")), EpisodeFormatError);
  std::ofstream(Path("not_hdf5.hdf5")) << "hello";
  EXPECT_THROW(EpisodeReader(Path("not_hdf5.hdf5")), EpisodeFormatError);
}

// #15.9: a 30 KB file whose datasets claim 40 million ticks (extents grown, no data written)
// made verify allocate 2.2 GB and read for minutes, and train die of bad_alloc. The reader
// now compares every claim with the storage behind it before allocating anything.
TEST_F(EpisodeIoTest, HugeClaimedTickCountsAreRefusedBeforeAllocating) {
  constexpr hsize_t kClaimedTicks = 40'000'000;
  for (const bool complete : {true, false}) {
    const std::string path = Path(complete ? "episode_0.hdf5" : "episode_1.hdf5");
    std::string written;
    {
      EpisodeWriter dut(path, Layout(ImageStorage::kRaw), EpisodeMetadata{});
      AppendTicks(&dut, 0, 3);
      dut.Close();
      written = path;
    }
    {
      H5Handle file(H5Fopen(written.c_str(), H5F_ACC_RDWR, H5P_DEFAULT));
      ASSERT_TRUE(file.valid());
      for (const char* name :
           {"/observations/qpos", "/observations/qvel", "/observations/effort", "/action",
            "/observations/utime", "/observations/images/top", "/observations/images/front",
            "/observations/image_utime/top", "/observations/image_utime/front",
            "/observations/frame_dropped/top", "/observations/frame_dropped/front"}) {
        H5Handle dataset(H5Dopen2(file.get(), name, H5P_DEFAULT));
        ASSERT_TRUE(dataset.valid()) << name;
        H5Handle space(H5Dget_space(dataset.get()));
        std::vector<hsize_t> dims(H5Sget_simple_extent_ndims(space.get()));
        H5Sget_simple_extent_dims(space.get(), dims.data(), nullptr);
        dims[0] = kClaimedTicks;
        ASSERT_GE(H5Dset_extent(dataset.get(), dims.data()), 0) << name;
      }
      const int64_t claimed = kClaimedTicks;
      H5Handle attribute(H5Aopen(file.get(), "num_ticks", H5P_DEFAULT));
      ASSERT_GE(H5Awrite(attribute.get(), H5T_NATIVE_INT64, &claimed), 0);
      const uint8_t complete_flag = complete ? 1 : 0;
      H5Handle complete_attribute(H5Aopen(file.get(), "msact_complete", H5P_DEFAULT));
      H5Handle type(H5Aget_type(complete_attribute.get()));
      ASSERT_GE(H5Awrite(complete_attribute.get(), type.get(), &complete_flag), 0);
    }
    ASSERT_LT(fs::file_size(written), 1u << 20) << "the corrupt file stays small";
    if (complete) {
      try {
        EpisodeReader reader(written);
        FAIL() << "opened a file claiming " << reader.num_ticks() << " ticks";
      } catch (const EpisodeFormatError& error) {
        EXPECT_NE(std::string(error.what()).find("claims 40000000 ticks"), std::string::npos)
            << error.what();
      }
    } else {
      // Unfinished: the count shrinks to what is stored, and those ticks still read.
      EpisodeReader reader(written);
      EXPECT_LE(reader.num_ticks(), 64);
      EXPECT_GE(reader.num_ticks(), 3);
      Image frame;
      reader.ReadFrame("top", 2, &frame);
      EXPECT_EQ(frame.data, Frame(2, 0).data);
    }
  }
}

TEST_F(EpisodeIoTest, WriterKilledMidEpisodeLeavesAReadablePartialFile) {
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

TEST_F(EpisodeIoTest, MismatchedTickIsRejectedAndDiscardRemovesFile) {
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

TEST_F(EpisodeIoTest, WriteFailureOnFullDiskIsAClearError) {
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
