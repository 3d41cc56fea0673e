#include "services/common/episode_hdf5.h"

#include <gtest/gtest.h>

#include <string>
#include <vector>

#include "tests/common/test_support.h"

namespace msact::episode_hdf5 {
namespace {

// An HDF5 file with the attributes a test writes on its root group.
class EpisodeHdf5Test : public ::testing::Test {
 protected:
  EpisodeHdf5Test()
      : file_(H5Fcreate((dir_ / "attributes.hdf5").c_str(), H5F_ACC_TRUNC, H5P_DEFAULT,
                        H5P_DEFAULT)) {
    SilenceHdf5Errors();
  }
  hid_t root() const { return file_.get(); }

  // An attribute of `count` doubles: a shape no episode file has.
  void WriteDoubleArray(const std::string& name, hsize_t count) {
    const std::vector<double> values(count, 7.0);
    H5Handle space(H5Screate_simple(1, &count, nullptr));
    H5Handle attribute(
        H5Acreate2(root(), name.c_str(), H5T_IEEE_F64LE, space.get(), H5P_DEFAULT, H5P_DEFAULT));
    ASSERT_GE(H5Awrite(attribute.get(), H5T_NATIVE_DOUBLE, values.data()), 0);
  }

  msact::testing::ScopedTempDir dir_{"msact_episode_hdf5"};
  H5Handle file_;
};

TEST_F(EpisodeHdf5Test, AttributesReadBackAsWrittenAndBoolsAsH5pyEnums) {
  ASSERT_TRUE(WriteBoolAttribute(root(), "sim", true));
  ASSERT_TRUE(WriteNumberAttribute(root(), "jitter_ms", 1.25));
  ASSERT_TRUE(WriteInt64Attribute(root(), "num_ticks", int64_t{1} << 40));
  ASSERT_TRUE(WriteStringAttribute(root(), "task", "transfer_cube"));
  ASSERT_TRUE(WriteStringAttribute(root(), "empty", ""));
  double number = 0;
  ASSERT_TRUE(ReadNumberAttribute(root(), "sim", &number));
  EXPECT_EQ(number, 1);
  ASSERT_TRUE(ReadNumberAttribute(root(), "jitter_ms", &number));
  EXPECT_EQ(number, 1.25);
  ASSERT_TRUE(ReadNumberAttribute(root(), "num_ticks", &number));
  EXPECT_EQ(number, static_cast<double>(int64_t{1} << 40));
  std::string text;
  ASSERT_TRUE(ReadStringAttribute(root(), "task", &text));
  EXPECT_EQ(text, "transfer_cube");
  ASSERT_TRUE(ReadStringAttribute(root(), "empty", &text));
  EXPECT_EQ(text, "");
  // h5py reads `sim` as a bool only if it is its int8 enum {FALSE, TRUE}.
  H5Handle attribute(H5Aopen(root(), "sim", H5P_DEFAULT));
  H5Handle type(H5Aget_type(attribute.get()));
  EXPECT_EQ(H5Tget_class(type.get()), H5T_ENUM);
  EXPECT_EQ(H5Tget_size(type.get()), 1u);
  // Types do not convert into each other, and absent names read nothing.
  EXPECT_FALSE(ReadNumberAttribute(root(), "task", &number));
  EXPECT_FALSE(ReadStringAttribute(root(), "jitter_ms", &text));
  EXPECT_FALSE(ReadNumberAttribute(root(), "absent", &number));
}

TEST_F(EpisodeHdf5Test, RewritingAnAttributeReplacesIt) {
  ASSERT_TRUE(WriteStringAttribute(root(), "task", "a much longer task name"));
  ASSERT_TRUE(WriteStringAttribute(root(), "task", "short"));
  std::string text;
  ASSERT_TRUE(ReadStringAttribute(root(), "task", &text));
  EXPECT_EQ(text, "short");
}

TEST_F(EpisodeHdf5Test, ArrayAttributesAreNotReadIntoOneValue) {
  // A corrupt or hostile file: reading 4096 doubles into one would overrun it (ASan sees it).
  WriteDoubleArray("quality_jitter_ms", 4096);
  double number = 0;
  EXPECT_FALSE(ReadNumberAttribute(root(), "quality_jitter_ms", &number));
  H5Handle type(H5Tcopy(H5T_C_S1));
  H5Tset_size(type.get(), 8);
  const hsize_t count = 512;
  H5Handle space(H5Screate_simple(1, &count, nullptr));
  H5Handle strings(H5Acreate2(root(), "task", type.get(), space.get(), H5P_DEFAULT, H5P_DEFAULT));
  const std::string bytes(8 * count, 'x');
  ASSERT_GE(H5Awrite(strings.get(), type.get(), bytes.data()), 0);
  std::string text;
  EXPECT_FALSE(ReadStringAttribute(root(), "task", &text));
  // Nor does a wider enum than h5py's bool.
  H5Handle wide(H5Tenum_create(H5T_NATIVE_INT32));
  for (int32_t v = 0; v < 2; ++v) H5Tenum_insert(wide.get(), v == 0 ? "NO" : "YES", &v);
  const int32_t yes = 1;
  ASSERT_TRUE(WriteAttribute(root(), "wide", wide.get(), wide.get(), &yes));
  EXPECT_FALSE(ReadNumberAttribute(root(), "wide", &number));
  // The metadata reader skips them all and keeps the good ones.
  ASSERT_TRUE(WriteNumberAttribute(root(), "quality_fps", 49.5));
  EpisodeMetadata metadata;
  ReadExtraAttributes(root(), &metadata);
  EXPECT_EQ(metadata.numbers.size(), 1u);
  EXPECT_EQ(metadata.numbers["quality_fps"], 49.5);
  EXPECT_TRUE(metadata.text.empty());
}

TEST_F(EpisodeHdf5Test, ExtraAttributesLeaveOutTheLayoutsOwn) {
  ASSERT_TRUE(WriteBoolAttribute(root(), "compress", true));
  ASSERT_TRUE(WriteStringAttribute(root(), "task", "insertion"));
  ASSERT_TRUE(WriteStringAttribute(root(), "scripted_outcome", "success"));
  ASSERT_TRUE(WriteNumberAttribute(root(), "quality_dropped", 2));
  EpisodeMetadata metadata;
  ReadExtraAttributes(root(), &metadata);
  EXPECT_EQ(metadata.text, (std::map<std::string, std::string>{{"scripted_outcome", "success"}}));
  EXPECT_EQ(metadata.numbers, (std::map<std::string, double>{{"quality_dropped", 2}}));
  EXPECT_EQ(AttributeNames(root()),
            (std::vector<std::string>{"compress", "quality_dropped", "scripted_outcome", "task"}));
  EXPECT_TRUE(IsLayoutAttribute("camera_names"));
  EXPECT_FALSE(IsLayoutAttribute("scripted_outcome"));
}

TEST_F(EpisodeHdf5Test, StoredRowsCountsOnlyRowsTheFileHolds) {
  // 100 rows of 14 floats claimed, in chunks of 10 rows, of which only the first is written: a
  // reader allocates for the rows the file holds, not for those it claims.
  const hsize_t dims[2] = {100, 14};
  H5Handle space(H5Screate_simple(2, dims, nullptr));
  H5Handle properties(H5Pcreate(H5P_DATASET_CREATE));
  const hsize_t chunk[2] = {10, 14};
  H5Pset_chunk(properties.get(), 2, chunk);
  H5Handle dataset(H5Dcreate2(root(), "qpos", H5T_IEEE_F32LE, space.get(), H5P_DEFAULT,
                              properties.get(), H5P_DEFAULT));
  ASSERT_TRUE(dataset.valid());
  EXPECT_EQ(StoredRows(dataset.get()), 0u);  // nothing written: no chunk allocated
  const std::vector<float> rows(10 * 14, 1.0f);
  H5Handle memory(H5Screate_simple(2, chunk, nullptr));
  H5Handle file_space(H5Dget_space(dataset.get()));
  const hsize_t start[2] = {0, 0};
  H5Sselect_hyperslab(file_space.get(), H5S_SELECT_SET, start, nullptr, chunk, nullptr);
  ASSERT_GE(H5Dwrite(dataset.get(), H5T_NATIVE_FLOAT, memory.get(), file_space.get(), H5P_DEFAULT,
                     rows.data()),
            0);
  EXPECT_EQ(StoredRows(dataset.get()), 10u);
  EXPECT_EQ(DatasetDims(dataset.get()), (std::vector<hsize_t>{100, 14}));
}

TEST(EpisodeHdf5NamesTest, CameraNamesJoinAndSplitBack) {
  const std::vector<std::string> names{"top", "left_wrist", "front"};
  EXPECT_EQ(JoinNames(names), "top,left_wrist,front");
  EXPECT_EQ(SplitNames(JoinNames(names)), names);
  EXPECT_EQ(SplitNames(",top,,front,"), (std::vector<std::string>{"top", "front"}));
  EXPECT_TRUE(SplitNames("").empty());
  EXPECT_EQ(JointDatasetPath("action"), "/action");
  EXPECT_EQ(JointDatasetPath("qpos"), "/observations/qpos");
}

}  // namespace
}  // namespace msact::episode_hdf5
