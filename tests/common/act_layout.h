#pragma once

// The episode layout ACT's and LeRobot's ALOHA loaders read, checked on a file: shared by the
// tests of every writer of episodes (EpisodeWriter, the recorder).

#include <gtest/gtest.h>
#include <hdf5.h>

#include <string>
#include <vector>

#include "services/common/hdf5_handle.h"

namespace msact::testing {

/// Expects `path` to hold ACT's raw layout: /observations/{qpos,qvel,effort} and /action as
/// (ticks, joints) float32, /observations/images/<camera> as (ticks, height, width, 3) uint8,
/// and the root attribute `sim` as h5py's bool (an int8 enum) set to TRUE.
inline void ExpectActRawLayout(const std::string& path, hsize_t ticks, hsize_t joints,
                               const std::vector<std::string>& cameras, hsize_t height,
                               hsize_t width) {
  SilenceHdf5Errors();
  H5Handle file(H5Fopen(path.c_str(), H5F_ACC_RDONLY, H5P_DEFAULT));
  ASSERT_TRUE(file.valid()) << path;
  struct Expected {
    std::string name;
    std::vector<hsize_t> dims;
    H5T_class_t type_class;
    size_t type_size;
  };
  std::vector<Expected> expected;
  for (const char* name :
       {"/observations/qpos", "/observations/qvel", "/observations/effort", "/action"}) {
    expected.push_back({name, {ticks, joints}, H5T_FLOAT, 4});
  }
  for (const auto& camera : cameras) {
    expected.push_back(
        {"/observations/images/" + camera, {ticks, height, width, 3}, H5T_INTEGER, 1});
  }
  for (const Expected& e : expected) {
    SCOPED_TRACE(e.name);
    H5Handle dataset(H5Dopen2(file.get(), e.name.c_str(), H5P_DEFAULT));
    ASSERT_TRUE(dataset.valid());
    H5Handle space(H5Dget_space(dataset.get()));
    std::vector<hsize_t> dims(H5Sget_simple_extent_ndims(space.get()));
    H5Sget_simple_extent_dims(space.get(), dims.data(), nullptr);
    EXPECT_EQ(dims, e.dims);
    H5Handle type(H5Dget_type(dataset.get()));
    EXPECT_EQ(H5Tget_class(type.get()), e.type_class);
    EXPECT_EQ(H5Tget_size(type.get()), e.type_size);
    if (e.type_class == H5T_INTEGER) {
      EXPECT_EQ(H5Tget_sign(type.get()), H5T_SGN_NONE);
    }
  }
  // h5py's bool: an int8 enum with FALSE/TRUE members, value TRUE.
  H5Handle sim(H5Aopen(file.get(), "sim", H5P_DEFAULT));
  ASSERT_TRUE(sim.valid());
  H5Handle sim_type(H5Aget_type(sim.get()));
  EXPECT_EQ(H5Tget_class(sim_type.get()), H5T_ENUM);
  char member[8] = {};
  int8_t value = 0;
  H5Aread(sim.get(), sim_type.get(), &value);
  H5Tenum_nameof(sim_type.get(), &value, member, sizeof(member));
  EXPECT_STREQ(member, "TRUE");
}

}  // namespace msact::testing
