// EpisodeReader (episode_reader.cc): colours of compressed files, and files that are truncated or
// lie about their size.
#include "services/common/episode_io.h"

#include <gtest/gtest.h>
#include <hdf5.h>
#include <sys/wait.h>
#include <unistd.h>

#include <algorithm>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <functional>

#include "services/common/hdf5_handle.h"
#include "services/common/image_codec.h"
#include "tests/common/act_layout.h"
#include "tests/common/episode_fixture.h"
#include "tests/common/test_support.h"

namespace msact {
namespace {

namespace fs = std::filesystem;

using EpisodeReaderTest = EpisodeFileTest;

// ALOHA's colours: cv2.imdecode (TurboJPEG decoding to "BGR") gives back the RGB array, as
// act-plus-plus expects; an ordinary decoder sees red and blue swapped.
TEST_F(EpisodeReaderTest, JpegFramesFollowAlohasColoursSoCv2DecodesTheRgbArray) {
  const std::string path = Path("episode_3.hdf5");
  WriteEpisode(path, ImageStorage::kJpeg, 3);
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

// Which colours a compressed file without msact_jpeg_colour is in: ALOHA's own files (no msact
// attributes at all) are ALOHA's; msact's format 1 wrote standard colours.
TEST_F(EpisodeReaderTest, CompressedFilesWithoutAColourAttributeAreReadByWhoWroteThem) {
  const std::string path = Path("episode_4.hdf5");
  WriteEpisode(path, ImageStorage::kJpeg, 2);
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

TEST_F(EpisodeReaderTest, TruncatedFileIsReportedWithItsName) {
  const std::string path = Path("episode_3.hdf5");
  WriteEpisode(path, ImageStorage::kRaw, 100);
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
TEST_F(EpisodeReaderTest, HugeClaimedTickCountsAreRefusedBeforeAllocating) {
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

// Rewrites dataset `name` of `path` with `fill` applied to its bytes (uint8 datasets only), or
// as a new (dims) dataset when `dims` is given.
void RewriteImages(const std::string& path, const std::string& name,
                   const std::function<void(std::vector<uint8_t>*)>& fill,
                   std::vector<hsize_t> dims = {}) {
  H5Handle file(H5Fopen(path.c_str(), H5F_ACC_RDWR, H5P_DEFAULT));
  ASSERT_TRUE(file.valid());
  if (dims.empty()) {
    H5Handle dataset(H5Dopen2(file.get(), name.c_str(), H5P_DEFAULT));
    H5Handle space(H5Dget_space(dataset.get()));
    std::vector<uint8_t> bytes(H5Sget_simple_extent_npoints(space.get()));
    ASSERT_GE(H5Dread(dataset.get(), H5T_NATIVE_UINT8, H5S_ALL, H5S_ALL, H5P_DEFAULT, bytes.data()),
              0);
    fill(&bytes);
    ASSERT_GE(
        H5Dwrite(dataset.get(), H5T_NATIVE_UINT8, H5S_ALL, H5S_ALL, H5P_DEFAULT, bytes.data()), 0);
    return;
  }
  ASSERT_GE(H5Ldelete(file.get(), name.c_str(), H5P_DEFAULT), 0);
  H5Handle space(H5Screate_simple(static_cast<int>(dims.size()), dims.data(), nullptr));
  H5Handle dataset(H5Dcreate2(file.get(), name.c_str(), H5T_STD_U8LE, space.get(), H5P_DEFAULT,
                              H5P_DEFAULT, H5P_DEFAULT));
  ASSERT_TRUE(dataset.valid());
  std::vector<uint8_t> bytes(H5Sget_simple_extent_npoints(space.get()));
  fill(&bytes);
  ASSERT_GE(H5Dwrite(dataset.get(), H5T_NATIVE_UINT8, H5S_ALL, H5S_ALL, H5P_DEFAULT, bytes.data()),
            0);
}

// A frame is read as the layout's H x W x 3 bytes: a camera of another size would be read past
// its own frames (or short of them) by every reader of the file.
TEST_F(EpisodeReaderTest, CamerasOfDifferentSizesAreRefusedWithTheirSizes) {
  const std::string path = Path("episode_0.hdf5");
  WriteEpisode(path, ImageStorage::kRaw, 3);
  RewriteImages(path, "/observations/images/front",
                [](std::vector<uint8_t>* b) { std::fill(b->begin(), b->end(), 7); },
                {3, kHeight / 2, kWidth / 2, 3});
  try {
    EpisodeReader reader(path);
    FAIL() << "opened cameras of two sizes";
  } catch (const EpisodeFormatError& error) {
    EXPECT_NE(std::string(error.what())
                  .find("/observations/images/front holds 24x32 frames, "
                        "/observations/images/top 48x64"),
              std::string::npos)
        << error.what();
  }
}

TEST_F(EpisodeReaderTest, AFirstFrameThatIsNoJpegIsAFormatErrorNamingTheFile) {
  const std::string path = Path("episode_0.hdf5");
  WriteEpisode(path, ImageStorage::kJpeg, 3);
  RewriteImages(path, "/observations/images/top",
                [](std::vector<uint8_t>* b) { std::fill(b->begin(), b->end(), 0); });
  try {
    EpisodeReader reader(path);
    FAIL() << "read a file whose frames are zeros";
  } catch (const EpisodeFormatError& error) {
    EXPECT_NE(std::string(error.what()).find(path), std::string::npos) << error.what();
    EXPECT_NE(std::string(error.what()).find("frame 0 of /observations/images/top"),
              std::string::npos)
        << error.what();
  }
}

}  // namespace
}  // namespace msact
