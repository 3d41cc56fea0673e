#include "services/common/episode_hdf5.h"

#include <algorithm>
#include <cstring>
#include <mutex>
#include <sstream>

namespace msact {

void SilenceHdf5Errors() {
  static std::once_flag once;
  std::call_once(once, [] { H5Eset_auto2(H5E_DEFAULT, nullptr, nullptr); });
}

std::string Hdf5ErrorMessage() {
  std::string message;
  H5Ewalk2(
      H5E_DEFAULT, H5E_WALK_DOWNWARD,
      [](unsigned, const H5E_error2_t* error, void* out) -> herr_t {
        auto* text = static_cast<std::string*>(out);
        if (error->desc != nullptr && *error->desc != '\0') {
          if (!text->empty()) *text += "; ";
          *text += error->desc;
        }
        return 0;
      },
      &message);
  return message.empty() ? "unknown HDF5 error" : message;
}

namespace episode_hdf5 {

std::string JointDatasetPath(const std::string& name) {
  return name == "action" ? "/action" : "/observations/" + name;
}

// h5py stores numpy bools as an int8 enum {FALSE, TRUE}; writing the same type lets ACT's
// loaders read `sim` and `compress` as the bools they expect.
H5Handle BoolType() {
  H5Handle type(H5Tenum_create(H5T_NATIVE_INT8));
  int8_t value = 0;
  H5Tenum_insert(type.get(), "FALSE", &value);
  value = 1;
  H5Tenum_insert(type.get(), "TRUE", &value);
  return type;
}

bool WriteAttribute(hid_t object, const std::string& name, hid_t file_type, hid_t mem_type,
                    const void* value) {
  if (H5Aexists(object, name.c_str()) > 0) H5Adelete(object, name.c_str());
  H5Handle space(H5Screate(H5S_SCALAR));
  H5Handle attribute(
      H5Acreate2(object, name.c_str(), file_type, space.get(), H5P_DEFAULT, H5P_DEFAULT));
  return attribute.valid() && H5Awrite(attribute.get(), mem_type, value) >= 0;
}

bool WriteBoolAttribute(hid_t object, const std::string& name, bool value) {
  H5Handle type = BoolType();
  const int8_t stored = value ? 1 : 0;
  return WriteAttribute(object, name, type.get(), type.get(), &stored);
}

bool WriteStringAttribute(hid_t object, const std::string& name, const std::string& value) {
  H5Handle type(H5Tcopy(H5T_C_S1));
  H5Tset_size(type.get(), std::max<size_t>(1, value.size()));
  H5Tset_cset(type.get(), H5T_CSET_UTF8);
  // A fixed-length string of exactly value.size() bytes; an empty string stores one NUL.
  std::string padded = value.empty() ? std::string(1, '\0') : value;
  return WriteAttribute(object, name, type.get(), type.get(), padded.data());
}

bool WriteNumberAttribute(hid_t object, const std::string& name, double value) {
  return WriteAttribute(object, name, H5T_IEEE_F64LE, H5T_NATIVE_DOUBLE, &value);
}

bool WriteInt64Attribute(hid_t object, const std::string& name, int64_t value) {
  return WriteAttribute(object, name, H5T_STD_I64LE, H5T_NATIVE_INT64, &value);
}

// Reads a scalar attribute of any numeric or enum-bool type as double; nullopt when absent.
namespace {

// Opens attribute `name` of `object` when it holds exactly one value: H5Aread writes every
// element of the attribute's dataspace, so an array attribute (a corrupt or hostile file) read
// into one value would overrun it.
H5Handle OpenSingleValueAttribute(hid_t object, const std::string& name) {
  if (H5Aexists(object, name.c_str()) <= 0) return H5Handle();
  H5Handle attribute(H5Aopen(object, name.c_str(), H5P_DEFAULT));
  if (!attribute.valid()) return H5Handle();
  H5Handle space(H5Aget_space(attribute.get()));
  if (H5Sget_simple_extent_npoints(space.get()) != 1) return H5Handle();
  return attribute;
}

}  // namespace

bool ReadNumberAttribute(hid_t object, const std::string& name, double* value) {
  H5Handle attribute = OpenSingleValueAttribute(object, name);
  if (!attribute.valid()) return false;
  H5Handle type(H5Aget_type(attribute.get()));
  const H5T_class_t type_class = H5Tget_class(type.get());
  if (type_class == H5T_ENUM) {
    // h5py's bools are one byte; a wider enum is not one of ours.
    int8_t small = 0;
    if (H5Tget_size(type.get()) != 1 || H5Aread(attribute.get(), type.get(), &small) < 0) {
      return false;
    }
    *value = small;
    return true;
  }
  if (type_class == H5T_INTEGER) {
    int64_t integer = 0;
    if (H5Aread(attribute.get(), H5T_NATIVE_INT64, &integer) < 0) return false;
    *value = static_cast<double>(integer);
    return true;
  }
  if (type_class == H5T_FLOAT) return H5Aread(attribute.get(), H5T_NATIVE_DOUBLE, value) >= 0;
  return false;
}

bool ReadStringAttribute(hid_t object, const std::string& name, std::string* value) {
  H5Handle attribute = OpenSingleValueAttribute(object, name);
  if (!attribute.valid()) return false;
  H5Handle type(H5Aget_type(attribute.get()));
  if (H5Tget_class(type.get()) != H5T_STRING) return false;
  if (H5Tis_variable_str(type.get()) > 0) {
    char* text = nullptr;
    H5Handle mem_type(H5Tcopy(H5T_C_S1));
    H5Tset_size(mem_type.get(), H5T_VARIABLE);
    if (H5Aread(attribute.get(), mem_type.get(), &text) < 0) return false;
    *value = text != nullptr ? text : "";
    H5free_memory(text);
    return true;
  }
  std::string buffer(H5Tget_size(type.get()), '\0');
  if (H5Aread(attribute.get(), type.get(), buffer.data()) < 0) return false;
  *value = buffer.c_str();
  return true;
}

// Root attributes the layout itself uses; everything else is reported as metadata.
bool IsLayoutAttribute(const std::string& name) {
  static const char* kLayout[] = {"sim",          "compress",       "task",
                                  "robot_config", "camera_names",   "msact_format_version",
                                  "num_ticks",    "msact_complete", "msact_jpeg_colour"};
  return std::find(std::begin(kLayout), std::end(kLayout), name) != std::end(kLayout);
}

// Scalar numeric and string root attributes (quality report, scripted outcome, ...).
std::vector<std::string> AttributeNames(hid_t object) {
  std::vector<std::string> names;
  hsize_t index = 0;
  H5Aiterate2(
      object, H5_INDEX_NAME, H5_ITER_INC, &index,
      [](hid_t, const char* name, const H5A_info_t*, void* out) -> herr_t {
        static_cast<std::vector<std::string>*>(out)->push_back(name);
        return 0;
      },
      &names);
  return names;
}

void ReadExtraAttributes(hid_t root, EpisodeMetadata* metadata) {
  for (const auto& name : AttributeNames(root)) {
    if (IsLayoutAttribute(name)) continue;
    double number = 0;
    std::string text;
    if (ReadNumberAttribute(root, name, &number)) {
      metadata->numbers[name] = number;
    } else if (ReadStringAttribute(root, name, &text)) {
      metadata->text[name] = text;
    }
  }
}

std::vector<hsize_t> DatasetDims(hid_t dataset) {
  H5Handle space(H5Dget_space(dataset));
  const int rank = H5Sget_simple_extent_ndims(space.get());
  std::vector<hsize_t> dims(std::max(rank, 0));
  if (rank > 0) H5Sget_simple_extent_dims(space.get(), dims.data(), nullptr);
  return dims;
}

// A filter (gzip, ...) may shrink real data this much at most; beyond it, rows are claimed that
// no write ever stored (unallocated chunks read back as fill values).
constexpr uint64_t kMaxCompressionRatio = 1000;

// The number of leading rows the dataset's allocated storage can hold, so that a reader never
// allocates for rows a corrupt or hostile file only claims (a 30 KB file claiming 40 million
// ticks). Rows of zero bytes are all "stored".
uint64_t StoredRows(hid_t dataset) {
  const std::vector<hsize_t> dims = DatasetDims(dataset);
  if (dims.empty()) return 0;
  H5Handle type(H5Dget_type(dataset));
  uint64_t row_bytes = H5Tget_size(type.get());
  for (size_t i = 1; i < dims.size(); ++i) {
    if (dims[i] != 0 && row_bytes > UINT64_MAX / dims[i]) return 0;
    row_bytes *= dims[i];
  }
  if (row_bytes == 0) return dims[0];
  H5Handle properties(H5Dget_create_plist(dataset));
  const bool filtered = H5Pget_nfilters(properties.get()) > 0;
  const uint64_t storage = H5Dget_storage_size(dataset);
  const uint64_t capacity = filtered && storage <= UINT64_MAX / kMaxCompressionRatio
                                ? storage * kMaxCompressionRatio
                                : storage;
  return std::min<uint64_t>(dims[0], capacity / row_bytes);
}

std::string JoinNames(const std::vector<std::string>& names) {
  std::string joined;
  for (const auto& name : names) joined += (joined.empty() ? "" : ",") + name;
  return joined;
}

std::vector<std::string> SplitNames(const std::string& joined) {
  std::vector<std::string> names;
  std::stringstream stream(joined);
  for (std::string name; std::getline(stream, name, ',');) {
    if (!name.empty()) names.push_back(name);
  }
  return names;
}

}  // namespace episode_hdf5
}  // namespace msact
