#pragma once

// The HDF5 vocabulary of an episode file, shared by EpisodeWriter (episode_writer.cc) and
// EpisodeReader (episode_reader.cc): dataset paths, attributes read and written with the types
// ACT's loaders expect, and the checks a reader makes before trusting a dataset's size. Internal
// to services/common; the public API is episode_io.h.

#include <hdf5.h>

#include <cstdint>
#include <string>
#include <vector>

#include "services/common/episode_io.h"
#include "services/common/hdf5_handle.h"

namespace msact::episode_hdf5 {

/// msact_format_version: 2 since compressed files say their JpegColour (msact_jpeg_colour); 1
/// wrote kStandard without it.
inline constexpr int kFormatVersion = 2;
inline constexpr hsize_t kJointChunkTicks = 64;  ///< [ticks] per chunk of the joint datasets
inline constexpr hsize_t kJpegChunkBytes = 1 << 16;
inline constexpr const char* kJointArrays[] = {"qpos", "qvel", "effort", "action"};

/// "/action" or "/observations/<name>".
std::string JointDatasetPath(const std::string& name);

/// h5py's bool: an int8 enum {FALSE, TRUE}, so ACT's loaders read `sim` and `compress` as bools.
H5Handle BoolType();
bool WriteAttribute(hid_t object, const std::string& name, hid_t file_type, hid_t mem_type,
                    const void* value);
bool WriteBoolAttribute(hid_t object, const std::string& name, bool value);
bool WriteStringAttribute(hid_t object, const std::string& name, const std::string& value);
bool WriteNumberAttribute(hid_t object, const std::string& name, double value);
bool WriteInt64Attribute(hid_t object, const std::string& name, int64_t value);
/// A scalar attribute of any numeric or enum-bool type as double; false when absent, of another
/// type, or holding more than one value.
bool ReadNumberAttribute(hid_t object, const std::string& name, double* value);
/// A string attribute (fixed or variable length); false when absent, not a string, or holding
/// more than one.
bool ReadStringAttribute(hid_t object, const std::string& name, std::string* value);
/// The names of `object`'s attributes, in name order.
std::vector<std::string> AttributeNames(hid_t object);
/// Root attributes the layout itself uses; everything else is reported as metadata.
bool IsLayoutAttribute(const std::string& name);
/// Scalar numeric and string root attributes (quality report, scripted outcome, ...).
void ReadExtraAttributes(hid_t root, EpisodeMetadata* metadata);

std::vector<hsize_t> DatasetDims(hid_t dataset);
/// The number of leading rows the dataset's allocated storage can hold, so that a reader never
/// allocates for rows a corrupt or hostile file only claims.
uint64_t StoredRows(hid_t dataset);

/// Camera names as the `camera_names` attribute stores them: comma-separated.
std::string JoinNames(const std::vector<std::string>& names);
std::vector<std::string> SplitNames(const std::string& joined);

}  // namespace msact::episode_hdf5
