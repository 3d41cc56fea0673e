#include "services/common/episode_io.h"

#include <fcntl.h>
#include <sys/stat.h>
#include <unistd.h>

#include <algorithm>
#include <cerrno>
#include <cstdio>
#include <cstring>
#include <mutex>
#include <optional>
#include <sstream>

#include "services/common/hdf5_handle.h"
#include "services/common/episode_files.h"
#include "services/common/image_codec.h"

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

namespace {

// 2: compressed files say their JpegColour (msact_jpeg_colour); 1 wrote kStandard without it.
constexpr int kFormatVersion = 2;
constexpr hsize_t kJointChunkTicks = 64;
constexpr hsize_t kJpegChunkBytes = 1 << 16;

const char* const kJointArrays[] = {"qpos", "qvel", "effort", "action"};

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
  H5Handle attribute(H5Acreate2(object, name.c_str(), file_type, space.get(), H5P_DEFAULT,
                                H5P_DEFAULT));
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
bool ReadNumberAttribute(hid_t object, const std::string& name, double* value) {
  if (H5Aexists(object, name.c_str()) <= 0) return false;
  H5Handle attribute(H5Aopen(object, name.c_str(), H5P_DEFAULT));
  H5Handle type(H5Aget_type(attribute.get()));
  const H5T_class_t type_class = H5Tget_class(type.get());
  if (type_class == H5T_ENUM || type_class == H5T_INTEGER) {
    int64_t integer = 0;
    if (type_class == H5T_ENUM) {
      int8_t small = 0;
      if (H5Aread(attribute.get(), type.get(), &small) < 0) return false;
      integer = small;
    } else if (H5Aread(attribute.get(), H5T_NATIVE_INT64, &integer) < 0) {
      return false;
    }
    *value = static_cast<double>(integer);
    return true;
  }
  if (type_class == H5T_FLOAT) return H5Aread(attribute.get(), H5T_NATIVE_DOUBLE, value) >= 0;
  return false;
}

bool ReadStringAttribute(hid_t object, const std::string& name, std::string* value) {
  if (H5Aexists(object, name.c_str()) <= 0) return false;
  H5Handle attribute(H5Aopen(object, name.c_str(), H5P_DEFAULT));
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
  static const char* kLayout[] = {"sim",          "compress",   "task",
                                  "robot_config", "camera_names", "msact_format_version",
                                  "num_ticks",    "msact_complete", "msact_jpeg_colour"};
  return std::find(std::begin(kLayout), std::end(kLayout), name) != std::end(kLayout);
}

// Scalar numeric and string root attributes (quality report, scripted outcome, ...).
void ReadExtraAttributes(hid_t root, EpisodeMetadata* metadata) {
  std::vector<std::string> names;
  hsize_t index = 0;
  H5Aiterate2(
      root, H5_INDEX_NAME, H5_ITER_INC, &index,
      [](hid_t, const char* name, const H5A_info_t*, void* out) -> herr_t {
        static_cast<std::vector<std::string>*>(out)->push_back(name);
        return 0;
      },
      &names);
  for (const auto& name : names) {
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
  const uint64_t capacity =
      filtered && storage <= UINT64_MAX / kMaxCompressionRatio ? storage * kMaxCompressionRatio
                                                                : storage;
  return std::min<uint64_t>(dims[0], capacity / row_bytes);
}

// One dataset that grows along its first dimension, one row per tick.
class RowAppender {
 public:
  RowAppender() = default;
  // `row_dims` are the dimensions after the first; `chunk` includes the first dimension.
  RowAppender(hid_t parent, const std::string& name, hid_t file_type, hid_t mem_type,
              std::vector<hsize_t> row_dims, std::vector<hsize_t> chunk, bool grow_last_dim)
      : name_(name), mem_type_(mem_type), dims_(1, 0), grow_last_dim_(grow_last_dim) {
    dims_.insert(dims_.end(), row_dims.begin(), row_dims.end());
    std::vector<hsize_t> max_dims = dims_;
    max_dims[0] = H5S_UNLIMITED;
    if (grow_last_dim_) max_dims.back() = H5S_UNLIMITED;
    H5Handle space(H5Screate_simple(static_cast<int>(dims_.size()), dims_.data(), max_dims.data()));
    H5Handle properties(H5Pcreate(H5P_DATASET_CREATE));
    H5Pset_chunk(properties.get(), static_cast<int>(chunk.size()), chunk.data());
    dataset_ = H5Handle(H5Dcreate2(parent, name.c_str(), file_type, space.get(), H5P_DEFAULT,
                                   properties.get(), H5P_DEFAULT));
    if (!dataset_.valid()) {
      throw EpisodeWriteError("cannot create dataset " + name + ": " + Hdf5ErrorMessage());
    }
  }

  // Writes one row of `row_elements` elements at index `row` (the dataset must have `row` rows).
  // For a grow_last_dim dataset the last dimension is widened when the row is longer.
  void Append(const void* data, hsize_t row_elements) {
    std::vector<hsize_t> new_dims = dims_;
    new_dims[0] += 1;
    if (grow_last_dim_) new_dims.back() = std::max(new_dims.back(), row_elements);
    if (H5Dset_extent(dataset_.get(), new_dims.data()) < 0) Fail("extend");
    dims_ = new_dims;
    H5Handle file_space(H5Dget_space(dataset_.get()));
    std::vector<hsize_t> start(dims_.size(), 0);
    std::vector<hsize_t> count = dims_;
    start[0] = dims_[0] - 1;
    count[0] = 1;
    if (grow_last_dim_) count.back() = row_elements;
    H5Sselect_hyperslab(file_space.get(), H5S_SELECT_SET, start.data(), nullptr, count.data(),
                        nullptr);
    H5Handle mem_space(H5Screate_simple(static_cast<int>(count.size()), count.data(), nullptr));
    if (H5Dwrite(dataset_.get(), mem_type_, mem_space.get(), file_space.get(), H5P_DEFAULT,
                 data) < 0) {
      Fail("write");
    }
  }

  hid_t get() const { return dataset_.get(); }

 private:
  [[noreturn]] void Fail(const char* what) const {
    throw EpisodeWriteError(std::string("cannot ") + what + " dataset " + name_ + ": " +
                            Hdf5ErrorMessage());
  }

  std::string name_;
  H5Handle dataset_;
  hid_t mem_type_ = -1;
  std::vector<hsize_t> dims_;
  bool grow_last_dim_ = false;
};

void FsyncPath(const std::string& path, int flags) {
  const int fd = ::open(path.c_str(), flags);
  if (fd < 0) return;
  ::fsync(fd);
  ::close(fd);
}

std::string ParentDirectory(const std::string& path) {
  const size_t slash = path.find_last_of('/');
  if (slash == std::string::npos) return ".";
  return slash == 0 ? "/" : path.substr(0, slash);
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

}  // namespace

// ---------------------------------------------------------------------------------------------
// EpisodeWriter

struct EpisodeWriter::Impl {
  EpisodeLayout layout;
  EpisodeMetadata metadata;
  H5Handle file;
  RowAppender joints[4];
  RowAppender tick_utime;
  std::vector<RowAppender> images;
  std::vector<RowAppender> image_utime;
  std::vector<RowAppender> frame_dropped;
  RowAppender compress_len;  // (T, num_cameras) while writing; see Close()
  ImageCodec codec;
  std::vector<uint8_t> jpeg_buffer;
  Image transcode_buffer;  // a camera's JPEG decoded, to re-encode it in ALOHA's colours
  int64_t num_ticks = 0;
  int flush_interval_ticks = 1;  // set by the constructor
  size_t largest_jpeg_bytes = 0;  // of any frame so far: the JPEG tick size estimate
  bool closed = false;
  bool failed = false;  // a write failed: nothing more is written, not even on destruction

  // Datasets first, then the file, so that H5Fclose really closes it.
  herr_t CloseFile() {
    for (auto& appender : joints) appender = RowAppender();
    tick_utime = RowAppender();
    compress_len = RowAppender();
    images.clear();
    image_utime.clear();
    frame_dropped.clear();
    closed = true;
    return H5Fclose(file.Release());
  }

  void WriteMetadata(const EpisodeMetadata& m, bool complete) {
    const hid_t root = file.get();
    bool ok = WriteBoolAttribute(root, "sim", m.sim) &&
              WriteBoolAttribute(root, "compress", layout.storage == ImageStorage::kJpeg) &&
              WriteStringAttribute(root, "task", m.task) &&
              WriteStringAttribute(root, "robot_config", m.robot_config_json) &&
              WriteStringAttribute(root, "camera_names", JoinNames(layout.camera_names)) &&
              WriteInt64Attribute(root, "msact_format_version", kFormatVersion) &&
              (layout.storage != ImageStorage::kJpeg ||
               WriteStringAttribute(root, "msact_jpeg_colour",
                                    layout.jpeg_colour == JpegColour::kAloha ? "aloha"
                                                                             : "standard")) &&
              WriteInt64Attribute(root, "num_ticks", num_ticks) &&
              WriteBoolAttribute(root, "msact_complete", complete);
    for (const auto& [key, value] : m.text) ok = ok && WriteStringAttribute(root, key, value);
    for (const auto& [key, value] : m.numbers) ok = ok && WriteNumberAttribute(root, key, value);
    if (!ok) throw EpisodeWriteError("cannot write attributes: " + Hdf5ErrorMessage());
  }

  // [bytes] the next flush interval will add to the file, with room for the HDF5 index and
  // object headers it rewrites.
  uint64_t NextIntervalBytes() const {
    const uint64_t raw_frame = static_cast<uint64_t>(layout.image_height) * layout.image_width * 3;
    const uint64_t frame = layout.storage == ImageStorage::kRaw ? raw_frame
                           : largest_jpeg_bytes > 0            ? 2 * largest_jpeg_bytes
                                                               : raw_frame / 2;
    const uint64_t tick = layout.camera_names.size() * (frame + 16) + 4 * layout.num_joints * 4 + 8;
    return tick * flush_interval_ticks * 5 / 4 + (64 << 10);
  }

  // Allocates the next interval's bytes past the end of the file (FALLOC_FL_KEEP_SIZE: HDF5 sees
  // no change, its writes land in space already held). File systems without fallocate get a
  // free-space check instead.
  void ReserveNextInterval(const std::string& partial) {
    const uint64_t bytes = NextIntervalBytes();
    const int fd = ::open(partial.c_str(), O_WRONLY | O_CLOEXEC);
    if (fd < 0) throw EpisodeWriteError("cannot open to reserve space: " + std::string(std::strerror(errno)));
    struct stat info {};
    int result = ::fstat(fd, &info);
    if (result == 0) result = ::fallocate(fd, FALLOC_FL_KEEP_SIZE, info.st_size, bytes);
    const int reserve_error = result == 0 ? 0 : errno;
    // A failed reservation may hold part of the space: give it back to the other writers.
    if (reserve_error != 0) {
      ::fallocate(fd, FALLOC_FL_PUNCH_HOLE | FALLOC_FL_KEEP_SIZE, info.st_size, bytes);
    }
    ::close(fd);
    if (reserve_error == EOPNOTSUPP || reserve_error == ENOSYS) {
      const long long free = FreeBytes(partial);
      if (free >= 0 && static_cast<uint64_t>(free) < bytes) {
        throw EpisodeWriteError(DiskFullMessage(bytes, static_cast<uint64_t>(free)));
      }
    } else if (reserve_error == ENOSPC || reserve_error == EDQUOT) {
      throw EpisodeWriteError(
          DiskFullMessage(bytes, static_cast<uint64_t>(std::max(FreeBytes(partial), 0LL))));
    } else if (reserve_error != 0) {
      throw EpisodeWriteError("cannot reserve space: " + std::string(std::strerror(reserve_error)));
    }
  }

  std::string DiskFullMessage(uint64_t needed, uint64_t free) const {
    return "disk full: the next " + std::to_string(flush_interval_ticks) + " ticks need " +
           std::to_string(needed >> 10) + " KiB, " + std::to_string(free >> 10) +
           " KiB free (No space left on device)";
  }
};

EpisodeWriter::EpisodeWriter(const std::string& path, const EpisodeLayout& layout,
                             const EpisodeMetadata& metadata, int flush_interval_ticks)
    : path_(path), impl_(std::make_unique<Impl>()) {
  SilenceHdf5Errors();
  if (layout.num_joints <= 0 || layout.image_height <= 0 || layout.image_width <= 0) {
    throw std::invalid_argument("EpisodeWriter: layout sizes must be positive");
  }
  impl_->layout = layout;
  impl_->metadata = metadata;
  impl_->flush_interval_ticks = std::max(1, flush_interval_ticks);
  const std::string partial = partial_path();
  // Closing the file closes every object in it, also after a failed write.
  H5Handle access(H5Pcreate(H5P_FILE_ACCESS));
  H5Pset_fclose_degree(access.get(), H5F_CLOSE_STRONG);
  impl_->file = H5Handle(H5Fcreate(partial.c_str(), H5F_ACC_TRUNC, H5P_DEFAULT, access.get()));
  if (!impl_->file.valid()) {
    throw EpisodeWriteError(partial + ": cannot create episode file: " + Hdf5ErrorMessage());
  }
  try {
    const hid_t root = impl_->file.get();
    H5Handle observations(H5Gcreate2(root, "observations", H5P_DEFAULT, H5P_DEFAULT, H5P_DEFAULT));
    H5Handle images(
        H5Gcreate2(observations.get(), "images", H5P_DEFAULT, H5P_DEFAULT, H5P_DEFAULT));
    H5Handle image_utime(
        H5Gcreate2(observations.get(), "image_utime", H5P_DEFAULT, H5P_DEFAULT, H5P_DEFAULT));
    H5Handle frame_dropped(
        H5Gcreate2(observations.get(), "frame_dropped", H5P_DEFAULT, H5P_DEFAULT, H5P_DEFAULT));
    if (!frame_dropped.valid()) throw EpisodeWriteError("cannot create groups");
    const hsize_t joints = layout.num_joints;
    for (int i = 0; i < 4; ++i) {
      const std::string name = kJointArrays[i];
      impl_->joints[i] = RowAppender(name == "action" ? root : observations.get(), name,
                                     H5T_IEEE_F32LE, H5T_NATIVE_FLOAT, {joints},
                                     {kJointChunkTicks, joints}, false);
    }
    impl_->tick_utime = RowAppender(observations.get(), "utime", H5T_STD_I64LE, H5T_NATIVE_INT64,
                                    {}, {kJointChunkTicks}, false);
    const hsize_t h = layout.image_height, w = layout.image_width;
    for (const auto& camera : layout.camera_names) {
      if (layout.storage == ImageStorage::kRaw) {
        impl_->images.emplace_back(images.get(), camera, H5T_STD_U8LE, H5T_NATIVE_UINT8,
                                   std::vector<hsize_t>{h, w, 3},
                                   std::vector<hsize_t>{1, h, w, 3}, false);
      } else {
        impl_->images.emplace_back(images.get(), camera, H5T_STD_U8LE, H5T_NATIVE_UINT8,
                                   std::vector<hsize_t>{0}, std::vector<hsize_t>{1, kJpegChunkBytes},
                                   true);
      }
      impl_->image_utime.emplace_back(image_utime.get(), camera, H5T_STD_I64LE, H5T_NATIVE_INT64,
                                      std::vector<hsize_t>{}, std::vector<hsize_t>{kJointChunkTicks},
                                      false);
      impl_->frame_dropped.emplace_back(frame_dropped.get(), camera, H5T_STD_U8LE,
                                        H5T_NATIVE_UINT8, std::vector<hsize_t>{},
                                        std::vector<hsize_t>{kJointChunkTicks}, false);
    }
    if (layout.storage == ImageStorage::kJpeg) {
      const hsize_t cameras = layout.camera_names.size();
      impl_->compress_len = RowAppender(root, "msact_compress_len_by_tick", H5T_IEEE_F32LE,
                                        H5T_NATIVE_FLOAT, {cameras}, {kJointChunkTicks, cameras},
                                        false);
    }
    impl_->WriteMetadata(metadata, false);
    impl_->ReserveNextInterval(partial);
  } catch (const EpisodeWriteError& error) {
    // Nothing recorded yet: no empty .partial is left behind for repair to refuse.
    impl_->failed = true;
    impl_->CloseFile();
    std::remove(partial.c_str());
    throw EpisodeWriteError(partial + ": " + error.what());
  }
}

EpisodeWriter::~EpisodeWriter() {
  if (!impl_ || impl_->closed || !impl_->file.valid()) return;
  if (!impl_->failed) {
    try {
      Flush();
    } catch (const EpisodeWriteError&) {
      // The partial file keeps whatever was flushed before; nothing more can be done here.
    }
  }
  impl_->CloseFile();
}

int64_t EpisodeWriter::num_ticks() const { return impl_->num_ticks; }

void EpisodeWriter::Append(const EpisodeTick& tick) {
  Impl& impl = *impl_;
  const EpisodeLayout& layout = impl.layout;
  if (impl.closed) throw std::logic_error("EpisodeWriter::Append after Close");
  if (impl.failed) throw EpisodeWriteError(partial_path() + ": an earlier write failed");
  if (tick.frames.size() != layout.camera_names.size()) {
    throw std::invalid_argument("EpisodeWriter: tick has " + std::to_string(tick.frames.size()) +
                                " frames, layout has " +
                                std::to_string(layout.camera_names.size()) + " cameras");
  }
  const float* arrays[4] = {tick.qpos, tick.qvel, tick.effort, tick.action};
  const std::vector<float> zeros(layout.num_joints, 0.0f);
  const size_t raw_size = static_cast<size_t>(layout.image_height) * layout.image_width * 3;
  std::vector<float> jpeg_sizes;
  try {
    for (size_t c = 0; c < tick.frames.size(); ++c) {
      const EpisodeFrame& frame = tick.frames[c];
      const std::string& camera = layout.camera_names[c];
      if (frame.data == nullptr) throw std::invalid_argument("EpisodeWriter: no data for " + camera);
      if (layout.storage == ImageStorage::kRaw) {
        if (frame.is_jpeg) {
          Image decoded;
          impl.codec.DecodeJpeg(frame.data, frame.size, PixelFormat::kRgb8, &decoded);
          if (decoded.width != layout.image_width || decoded.height != layout.image_height) {
            throw std::invalid_argument("EpisodeWriter: JPEG of " + camera + " has wrong size");
          }
          impl.images[c].Append(decoded.data.data(), 0);
        } else {
          if (frame.size != raw_size) {
            throw std::invalid_argument("EpisodeWriter: raw frame of " + camera + " has " +
                                        std::to_string(frame.size) + " bytes, expected " +
                                        std::to_string(raw_size));
          }
          impl.images[c].Append(frame.data, 0);
        }
      } else {
        const uint8_t* jpeg = frame.data;
        size_t jpeg_size = frame.size;
        // ALOHA's convention: the RGB bytes are encoded as if they were BGR (see JpegColour).
        const bool aloha = layout.jpeg_colour == JpegColour::kAloha;
        const uint8_t* rgb = frame.data;
        if (frame.is_jpeg && aloha && !frame.in_layout_colour) {
          impl.codec.DecodeJpeg(frame.data, frame.size, PixelFormat::kRgb8, &impl.transcode_buffer);
          if (impl.transcode_buffer.width != layout.image_width ||
              impl.transcode_buffer.height != layout.image_height) {
            throw std::invalid_argument("EpisodeWriter: JPEG frame of " + camera + " wrong size");
          }
          rgb = impl.transcode_buffer.data.data();
        } else if (!frame.is_jpeg && frame.size != raw_size) {
          throw std::invalid_argument("EpisodeWriter: raw frame of " + camera + " wrong size");
        }
        if (!frame.is_jpeg || (aloha && !frame.in_layout_colour)) {
          ImageView view{layout.image_width, layout.image_height,
                         aloha ? PixelFormat::kBgr8 : PixelFormat::kRgb8, layout.image_width * 3,
                         rgb};
          impl.codec.EncodeJpeg(view, layout.jpeg_quality, &impl.jpeg_buffer);
          jpeg = impl.jpeg_buffer.data();
          jpeg_size = impl.jpeg_buffer.size();
        }
        impl.images[c].Append(jpeg, jpeg_size);
        jpeg_sizes.push_back(static_cast<float>(jpeg_size));
        impl.largest_jpeg_bytes = std::max(impl.largest_jpeg_bytes, jpeg_size);
      }
      const uint8_t dropped = frame.dropped ? 1 : 0;
      impl.image_utime[c].Append(&frame.capture_utime, 0);
      impl.frame_dropped[c].Append(&dropped, 0);
    }
    if (layout.storage == ImageStorage::kJpeg) impl.compress_len.Append(jpeg_sizes.data(), 0);
    for (int i = 0; i < 4; ++i) impl.joints[i].Append(arrays[i] ? arrays[i] : zeros.data(), 0);
    impl.tick_utime.Append(&tick.utime, 0);
  } catch (const ImageCodecError& error) {
    throw std::invalid_argument(std::string("EpisodeWriter: ") + error.what());
  } catch (const EpisodeWriteError& error) {
    impl.failed = true;
    throw EpisodeWriteError(partial_path() + ": " + error.what());
  }
  ++impl.num_ticks;
  if (impl.num_ticks % impl.flush_interval_ticks == 0) Flush();
}

void EpisodeWriter::Flush() {
  Impl& impl = *impl_;
  if (impl.failed) throw EpisodeWriteError(partial_path() + ": an earlier write failed");
  // Data first, then the tick count that vouches for it: a crash or a full disk between the two
  // leaves a count that is too low, never one that claims ticks the file does not hold.
  if (H5Fflush(impl.file.get(), H5F_SCOPE_LOCAL) < 0 ||
      !WriteInt64Attribute(impl.file.get(), "num_ticks", impl.num_ticks) ||
      H5Fflush(impl.file.get(), H5F_SCOPE_LOCAL) < 0) {
    impl.failed = true;
    throw EpisodeWriteError(partial_path() + ": flush failed: " + Hdf5ErrorMessage());
  }
  try {
    impl.ReserveNextInterval(partial_path());
  } catch (const EpisodeWriteError& error) {
    impl.failed = true;  // the file is consistent at this flush; nothing more goes into it
    throw EpisodeWriteError(partial_path() + ": " + error.what());
  }
}

void EpisodeWriter::Close(const EpisodeMetadata* final_metadata) {
  Impl& impl = *impl_;
  if (impl.closed) return;
  const std::string partial = partial_path();
  try {
    if (impl.layout.storage == ImageStorage::kJpeg) {
      // ALOHA stores /compress_len as (num_cameras, T); it is written transposed from the
      // per-tick rows once the length is known.
      const size_t cameras = impl.layout.camera_names.size();
      const size_t ticks = impl.num_ticks;
      std::vector<float> by_tick(cameras * ticks);
      if (ticks > 0 && H5Dread(impl.compress_len.get(), H5T_NATIVE_FLOAT, H5S_ALL, H5S_ALL,
                               H5P_DEFAULT, by_tick.data()) < 0) {
        throw EpisodeWriteError("cannot read back frame sizes: " + Hdf5ErrorMessage());
      }
      std::vector<float> by_camera(cameras * ticks);
      for (size_t t = 0; t < ticks; ++t) {
        for (size_t c = 0; c < cameras; ++c) by_camera[c * ticks + t] = by_tick[t * cameras + c];
      }
      hsize_t dims[2] = {cameras, ticks};
      H5Handle space(H5Screate_simple(2, dims, nullptr));
      H5Handle dataset(H5Dcreate2(impl.file.get(), "compress_len", H5T_IEEE_F32LE, space.get(),
                                  H5P_DEFAULT, H5P_DEFAULT, H5P_DEFAULT));
      if (!dataset.valid() || (ticks > 0 && H5Dwrite(dataset.get(), H5T_NATIVE_FLOAT, H5S_ALL,
                                                      H5S_ALL, H5P_DEFAULT,
                                                      by_camera.data()) < 0)) {
        throw EpisodeWriteError("cannot write /compress_len: " + Hdf5ErrorMessage());
      }
    }
    if (impl.failed) throw EpisodeWriteError("an earlier write failed");
    impl.WriteMetadata(final_metadata ? *final_metadata : impl.metadata, true);
    Flush();
  } catch (const EpisodeWriteError& error) {
    impl.failed = true;
    throw EpisodeWriteError(partial + ": " + error.what());
  }
  const herr_t closed = impl.CloseFile();
  if (closed < 0) throw EpisodeWriteError(partial + ": close failed: " + Hdf5ErrorMessage());
  // The rename is the commit point: make the data durable first, then the directory entry.
  FsyncPath(partial, O_RDONLY);
  // Never over an existing episode (another writer's, or one a corrupted index pointed at):
  // the partial then stays, complete and repairable, beside it.
  if (renameat2(AT_FDCWD, partial.c_str(), AT_FDCWD, path_.c_str(), RENAME_NOREPLACE) != 0) {
    const int rename_error = errno;
    if (rename_error == EEXIST) {
      throw EpisodeWriteError(partial + ": " + path_ + " already exists; the episode stays in " +
                              partial);
    }
    // File systems without RENAME_NOREPLACE: a hard link fails the same way on an existing name.
    if ((rename_error != EINVAL && rename_error != ENOSYS) ||
        link(partial.c_str(), path_.c_str()) != 0) {
      throw EpisodeWriteError(partial + ": cannot rename to " + path_ + ": " +
                              std::strerror(rename_error == EINVAL || rename_error == ENOSYS
                                                ? errno
                                                : rename_error));
    }
    std::remove(partial.c_str());
  }
  FsyncPath(ParentDirectory(path_), O_RDONLY | O_DIRECTORY);
}

void EpisodeWriter::Discard() {
  Impl& impl = *impl_;
  if (impl.closed) return;
  impl.CloseFile();
  std::remove(partial_path().c_str());
}

// ---------------------------------------------------------------------------------------------
// EpisodeReader

struct EpisodeReader::Impl {
  std::string path;
  H5Handle file;
  EpisodeLayout layout;
  EpisodeMetadata metadata;
  int64_t num_ticks = 0;
  bool complete = true;
  std::vector<H5Handle> images;            // per camera
  std::vector<std::vector<float>> jpeg_len; // per camera, per tick (compressed files)
  mutable ImageCodec codec;

  [[noreturn]] void Fail(const std::string& what) const {
    throw EpisodeFormatError(path + ": " + what);
  }

  H5Handle OpenDataset(const std::string& name, bool required) const {
    if (H5Lexists(file.get(), name.c_str(), H5P_DEFAULT) <= 0) {
      if (required) Fail("missing dataset " + name + " (not an ACT-format episode)");
      return H5Handle();
    }
    H5Handle dataset(H5Dopen2(file.get(), name.c_str(), H5P_DEFAULT));
    if (!dataset.valid()) Fail("cannot open dataset " + name + ": " + Hdf5ErrorMessage());
    return dataset;
  }

  // Reads rows [0, num_ticks) of a dataset whose rows have `row_elements` elements.
  void ReadRows(const std::string& name, hid_t mem_type, size_t row_elements, void* out) const {
    H5Handle dataset = OpenDataset(name, true);
    ReadHyperslab(dataset.get(), name, mem_type, 0, num_ticks, row_elements, out);
  }

  void ReadHyperslab(hid_t dataset, const std::string& name, hid_t mem_type, int64_t first_row,
                     int64_t rows, size_t row_elements, void* out) const {
    std::vector<hsize_t> dims = DatasetDims(dataset);
    if (dims.empty()) Fail("dataset " + name + " is a scalar");
    std::vector<hsize_t> start(dims.size(), 0), count = dims;
    start[0] = first_row;
    count[0] = rows;
    size_t elements = rows;
    for (size_t i = 1; i < dims.size(); ++i) elements *= dims[i];
    if (elements != rows * row_elements) Fail("dataset " + name + " has an unexpected row size");
    if (rows == 0) return;
    H5Handle file_space(H5Dget_space(dataset));
    H5Sselect_hyperslab(file_space.get(), H5S_SELECT_SET, start.data(), nullptr, count.data(),
                        nullptr);
    H5Handle mem_space(H5Screate_simple(static_cast<int>(count.size()), count.data(), nullptr));
    if (H5Dread(dataset, mem_type, mem_space.get(), file_space.get(), H5P_DEFAULT, out) < 0) {
      Fail("cannot read dataset " + name + " (file truncated or corrupt?): " +
           Hdf5ErrorMessage());
    }
  }

  int CameraIndex(const std::string& camera) const {
    const auto& names = layout.camera_names;
    const auto it = std::find(names.begin(), names.end(), camera);
    if (it == names.end()) Fail("no camera named " + camera);
    return static_cast<int>(it - names.begin());
  }
};

EpisodeReader::EpisodeReader(const std::string& path) : impl_(std::make_unique<Impl>()) {
  SilenceHdf5Errors();
  Impl& impl = *impl_;
  impl.path = path;
  if (::access(path.c_str(), R_OK) != 0) impl.Fail(std::string("cannot read: ") + std::strerror(errno));
  impl.file = H5Handle(H5Fopen(path.c_str(), H5F_ACC_RDONLY, H5P_DEFAULT));
  if (!impl.file.valid()) {
    impl.Fail("not a readable HDF5 file (truncated, cut off mid-write, or corrupt): " +
              Hdf5ErrorMessage());
  }
  const hid_t root = impl.file.get();

  double number = 0;
  impl.metadata.sim = ReadNumberAttribute(root, "sim", &number) && number != 0;
  const bool compressed = ReadNumberAttribute(root, "compress", &number) && number != 0;
  impl.layout.storage = compressed ? ImageStorage::kJpeg : ImageStorage::kRaw;
  std::string jpeg_colour;
  if (ReadStringAttribute(root, "msact_jpeg_colour", &jpeg_colour)) {
    if (jpeg_colour != "aloha" && jpeg_colour != "standard") {
      impl.Fail("attribute msact_jpeg_colour is '" + jpeg_colour + "', not aloha or standard");
    }
    impl.layout.jpeg_colour = jpeg_colour == "aloha" ? JpegColour::kAloha : JpegColour::kStandard;
  } else {
    // ALOHA's own files say nothing; msact's first format wrote ordinary JPEG colours.
    const bool written_by_msact = ReadNumberAttribute(root, "msact_format_version", &number);
    impl.layout.jpeg_colour = written_by_msact ? JpegColour::kStandard : JpegColour::kAloha;
  }
  if (ReadNumberAttribute(root, "msact_complete", &number)) impl.complete = number != 0;
  double flushed_ticks = -1;
  ReadNumberAttribute(root, "num_ticks", &flushed_ticks);
  ReadStringAttribute(root, "task", &impl.metadata.task);
  ReadStringAttribute(root, "robot_config", &impl.metadata.robot_config_json);
  ReadExtraAttributes(root, &impl.metadata);

  // Tick count and joint count from qpos; every other per-tick dataset must agree.
  H5Handle qpos = impl.OpenDataset("/observations/qpos", true);
  std::vector<hsize_t> qpos_dims = DatasetDims(qpos.get());
  if (qpos_dims.size() != 2 || qpos_dims[1] == 0) {
    impl.Fail("dataset /observations/qpos must have shape (T, num_joints)");
  }
  int64_t ticks = static_cast<int64_t>(qpos_dims[0]);
  impl.layout.num_joints = static_cast<int>(qpos_dims[1]);
  // Every per-tick dataset must hold the ticks it claims; an unfinished file's count shrinks to
  // what its storage holds (repair then checks what is really on disk).
  const auto require_stored = [&](hid_t dataset, const std::string& name) {
    const uint64_t stored = StoredRows(dataset);
    if (static_cast<int64_t>(stored) >= ticks) return;
    if (impl.complete) {
      impl.Fail("dataset " + name + " claims " + std::to_string(DatasetDims(dataset)[0]) +
                " ticks but its storage holds at most " + std::to_string(stored) +
                " (corrupt file)");
    }
    ticks = static_cast<int64_t>(stored);
  };
  require_stored(qpos.get(), "/observations/qpos");

  std::vector<std::string> cameras;
  std::string camera_list;
  if (ReadStringAttribute(root, "camera_names", &camera_list)) {
    cameras = SplitNames(camera_list);
  } else if (H5Lexists(root, "/observations/images", H5P_DEFAULT) > 0) {
    H5Handle group(H5Gopen2(root, "/observations/images", H5P_DEFAULT));
    H5Literate(
        group.get(), H5_INDEX_NAME, H5_ITER_INC, nullptr,
        [](hid_t, const char* name, const H5L_info_t*, void* out) -> herr_t {
          static_cast<std::vector<std::string>*>(out)->push_back(name);
          return 0;
        },
        &cameras);
  }
  impl.layout.camera_names = cameras;

  struct Check {
    std::string name;
    bool required;
  };
  std::vector<Check> checks = {{"/action", true},
                               {"/observations/qvel", false},
                               {"/observations/effort", false}};
  for (const Check& check : checks) {
    H5Handle dataset = impl.OpenDataset(check.name, check.required);
    if (!dataset.valid()) continue;
    std::vector<hsize_t> dims = DatasetDims(dataset.get());
    if (dims.size() != 2 || dims[1] != qpos_dims[1]) {
      impl.Fail("dataset " + check.name + " must have shape (T, " + std::to_string(qpos_dims[1]) +
                ")");
    }
    if (static_cast<int64_t>(dims[0]) != ticks) {
      if (impl.complete) {
        impl.Fail("dataset " + check.name + " has " + std::to_string(dims[0]) +
                  " ticks, /observations/qpos has " + std::to_string(ticks));
      }
      ticks = std::min<int64_t>(ticks, dims[0]);
    }
    require_stored(dataset.get(), check.name);
  }

  for (const auto& camera : cameras) {
    const std::string name = "/observations/images/" + camera;
    H5Handle dataset = impl.OpenDataset(name, true);
    std::vector<hsize_t> dims = DatasetDims(dataset.get());
    if (compressed) {
      if (dims.size() != 2) impl.Fail("dataset " + name + " must be (T, padded_len) when compressed");
    } else {
      if (dims.size() != 4 || dims[3] != 3) impl.Fail("dataset " + name + " must be (T, H, W, 3)");
      impl.layout.image_height = static_cast<int>(dims[1]);
      impl.layout.image_width = static_cast<int>(dims[2]);
    }
    H5Handle type(H5Dget_type(dataset.get()));
    if (H5Tget_class(type.get()) != H5T_INTEGER || H5Tget_size(type.get()) != 1) {
      impl.Fail("dataset " + name + " must be uint8");
    }
    if (static_cast<int64_t>(dims[0]) != ticks) {
      if (impl.complete) {
        impl.Fail("dataset " + name + " has " + std::to_string(dims[0]) + " ticks, expected " +
                  std::to_string(ticks));
      }
      ticks = std::min<int64_t>(ticks, dims[0]);
    }
    require_stored(dataset.get(), name);
    impl.images.push_back(std::move(dataset));
  }
  if (!impl.complete && flushed_ticks >= 0) ticks = std::min<int64_t>(ticks, flushed_ticks);
  impl.num_ticks = ticks;

  if (compressed && !cameras.empty()) {
    // Written on Close(); an unclosed file carries the per-tick copy instead.
    const bool final_lengths = H5Lexists(root, "/compress_len", H5P_DEFAULT) > 0;
    impl.jpeg_len.assign(cameras.size(), std::vector<float>(ticks));
    if (final_lengths) {
      H5Handle dataset = impl.OpenDataset("/compress_len", true);
      std::vector<hsize_t> dims = DatasetDims(dataset.get());
      if (dims.size() != 2 || dims[0] != cameras.size() || static_cast<int64_t>(dims[1]) < ticks) {
        impl.Fail("dataset /compress_len must be (num_cameras, T)");
      }
      if (StoredRows(dataset.get()) < dims[0]) {
        impl.Fail("dataset /compress_len claims " + std::to_string(dims[1]) +
                  " ticks that its storage does not hold (corrupt file)");
      }
      std::vector<float> all(dims[0] * dims[1]);
      if (H5Dread(dataset.get(), H5T_NATIVE_FLOAT, H5S_ALL, H5S_ALL, H5P_DEFAULT, all.data()) < 0) {
        impl.Fail("cannot read dataset /compress_len: " + Hdf5ErrorMessage());
      }
      for (size_t c = 0; c < cameras.size(); ++c) {
        std::copy_n(all.begin() + c * dims[1], ticks, impl.jpeg_len[c].begin());
      }
    } else {
      std::vector<float> by_tick(ticks * cameras.size());
      impl.ReadRows("/msact_compress_len_by_tick", H5T_NATIVE_FLOAT, cameras.size(),
                    by_tick.data());
      for (int64_t t = 0; t < ticks; ++t) {
        for (size_t c = 0; c < cameras.size(); ++c) impl.jpeg_len[c][t] = by_tick[t * cameras.size() + c];
      }
    }
    if (ticks > 0) {
      // Image size from the first frame's JPEG header.
      std::vector<uint8_t> first = ReadStoredFrame(cameras[0], 0);
      impl.codec.ReadJpegSize(first.data(), first.size(), &impl.layout.image_width,
                              &impl.layout.image_height);
    }
  }
}

EpisodeReader::~EpisodeReader() = default;

int64_t EpisodeReader::num_ticks() const { return impl_->num_ticks; }
const EpisodeLayout& EpisodeReader::layout() const { return impl_->layout; }
const EpisodeMetadata& EpisodeReader::metadata() const { return impl_->metadata; }
bool EpisodeReader::complete() const { return impl_->complete; }
const std::string& EpisodeReader::path() const { return impl_->path; }

std::vector<float> EpisodeReader::ReadJointArray(const std::string& name) const {
  if (std::find(std::begin(kJointArrays), std::end(kJointArrays), name) == std::end(kJointArrays)) {
    throw std::invalid_argument("ReadJointArray: unknown array " + name);
  }
  const size_t joints = impl_->layout.num_joints;
  std::vector<float> values(impl_->num_ticks * joints);
  impl_->ReadRows(JointDatasetPath(name), H5T_NATIVE_FLOAT, joints, values.data());
  return values;
}

std::vector<int64_t> EpisodeReader::ReadTickUtime() const {
  if (H5Lexists(impl_->file.get(), "/observations/utime", H5P_DEFAULT) <= 0) return {};
  std::vector<int64_t> values(impl_->num_ticks);
  impl_->ReadRows("/observations/utime", H5T_NATIVE_INT64, 1, values.data());
  return values;
}

std::vector<int64_t> EpisodeReader::ReadImageUtime(const std::string& camera) const {
  impl_->CameraIndex(camera);
  const std::string name = "/observations/image_utime/" + camera;
  if (H5Lexists(impl_->file.get(), "/observations/image_utime", H5P_DEFAULT) <= 0 ||
      H5Lexists(impl_->file.get(), name.c_str(), H5P_DEFAULT) <= 0) {
    return {};
  }
  std::vector<int64_t> values(impl_->num_ticks);
  impl_->ReadRows(name, H5T_NATIVE_INT64, 1, values.data());
  return values;
}

std::vector<uint8_t> EpisodeReader::ReadFrameDropped(const std::string& camera) const {
  impl_->CameraIndex(camera);
  const std::string name = "/observations/frame_dropped/" + camera;
  if (H5Lexists(impl_->file.get(), "/observations/frame_dropped", H5P_DEFAULT) <= 0 ||
      H5Lexists(impl_->file.get(), name.c_str(), H5P_DEFAULT) <= 0) {
    return {};
  }
  std::vector<uint8_t> values(impl_->num_ticks);
  impl_->ReadRows(name, H5T_NATIVE_UINT8, 1, values.data());
  return values;
}

std::vector<uint8_t> EpisodeReader::ReadStoredFrame(const std::string& camera, int64_t tick) const {
  const Impl& impl = *impl_;
  const int c = impl.CameraIndex(camera);
  if (tick < 0 || tick >= impl.num_ticks) {
    throw std::out_of_range(impl.path + ": tick " + std::to_string(tick) + " out of range");
  }
  const std::string name = "/observations/images/" + camera;
  const hid_t dataset = impl.images[c].get();
  std::vector<hsize_t> dims = DatasetDims(dataset);
  size_t row = 1;
  for (size_t i = 1; i < dims.size(); ++i) row *= dims[i];
  std::vector<uint8_t> bytes(row);
  impl.ReadHyperslab(dataset, name, H5T_NATIVE_UINT8, tick, 1, row, bytes.data());
  if (impl.layout.storage == ImageStorage::kJpeg) {
    const float length = impl.jpeg_len[c][tick];
    if (!(length > 0) || length > static_cast<float>(row)) {
      impl.Fail("frame " + std::to_string(tick) + " of " + name + " has invalid compress_len");
    }
    bytes.resize(static_cast<size_t>(length));
  }
  return bytes;
}

void DecodeStoredFrame(const EpisodeLayout& layout, const std::vector<uint8_t>& stored,
                       ImageCodec* codec, Image* out) {
  if (layout.storage == ImageStorage::kJpeg) {
    // Decoding ALOHA's colours as BGR yields the RGB array they were encoded from.
    const bool aloha = layout.jpeg_colour == JpegColour::kAloha;
    codec->DecodeJpeg(stored.data(), stored.size(), aloha ? PixelFormat::kBgr8 : PixelFormat::kRgb8,
                      out);
    out->format = PixelFormat::kRgb8;
    return;
  }
  if (out->width != layout.image_width || out->height != layout.image_height ||
      out->format != PixelFormat::kRgb8) {
    *out = Image(layout.image_width, layout.image_height, PixelFormat::kRgb8);
  }
  out->data = stored;
}

void EpisodeReader::ReadFrame(const std::string& camera, int64_t tick, Image* out) const {
  const std::vector<uint8_t> bytes = ReadStoredFrame(camera, tick);
  try {
    DecodeStoredFrame(impl_->layout, bytes, &impl_->codec, out);
  } catch (const ImageCodecError& error) {
    impl_->Fail("frame " + std::to_string(tick) + " of /observations/images/" + camera + ": " +
                error.what());
  }
}

}  // namespace msact
