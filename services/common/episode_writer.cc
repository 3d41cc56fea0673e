// EpisodeWriter (episode_io.h).
#include <fcntl.h>
#include <sys/stat.h>
#include <unistd.h>

#include <algorithm>
#include <cerrno>
#include <cstdio>
#include <cstring>
#include <optional>

#include "services/common/atomic_file.h"
#include "services/common/episode_files.h"
#include "services/common/episode_hdf5.h"
#include "services/common/episode_io.h"
#include "services/common/episode_write_lock.h"
#include "services/common/image_codec.h"

namespace msact {

using namespace episode_hdf5;  // the file's own vocabulary

namespace {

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
    if (H5Dwrite(dataset_.get(), mem_type_, mem_space.get(), file_space.get(), H5P_DEFAULT, data) <
        0) {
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

}  // namespace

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
  int flush_interval_ticks = 1;   // set by the constructor
  size_t largest_jpeg_bytes = 0;  // of any frame so far: the JPEG tick size estimate
  bool closed = false;
  bool failed = false;  // a write failed: nothing more is written, not even on destruction
  std::unique_ptr<EpisodeWriteLock> lock;  // from creation to the rename (or the discard)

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
    bool ok =
        WriteBoolAttribute(root, "sim", m.sim) &&
        WriteBoolAttribute(root, "compress", layout.storage == ImageStorage::kJpeg) &&
        WriteStringAttribute(root, "task", m.task) &&
        WriteStringAttribute(root, "robot_config", m.robot_config_json) &&
        WriteStringAttribute(root, "camera_names", JoinNames(layout.camera_names)) &&
        WriteInt64Attribute(root, "msact_format_version", kFormatVersion) &&
        (layout.storage != ImageStorage::kJpeg ||
         WriteStringAttribute(root, "msact_jpeg_colour",
                              layout.jpeg_colour == JpegColour::kAloha ? "aloha" : "standard")) &&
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
                           : largest_jpeg_bytes > 0             ? 2 * largest_jpeg_bytes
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
    if (fd < 0)
      throw EpisodeWriteError("cannot open to reserve space: " + std::string(std::strerror(errno)));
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
  impl_->lock = std::make_unique<EpisodeWriteLock>(partial);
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
      impl_->joints[i] =
          RowAppender(name == "action" ? root : observations.get(), name, H5T_IEEE_F32LE,
                      H5T_NATIVE_FLOAT, {joints}, {kJointChunkTicks, joints}, false);
    }
    impl_->tick_utime = RowAppender(observations.get(), "utime", H5T_STD_I64LE, H5T_NATIVE_INT64,
                                    {}, {kJointChunkTicks}, false);
    const hsize_t h = layout.image_height, w = layout.image_width;
    for (const auto& camera : layout.camera_names) {
      if (layout.storage == ImageStorage::kRaw) {
        impl_->images.emplace_back(images.get(), camera, H5T_STD_U8LE, H5T_NATIVE_UINT8,
                                   std::vector<hsize_t>{h, w, 3}, std::vector<hsize_t>{1, h, w, 3},
                                   false);
      } else {
        impl_->images.emplace_back(images.get(), camera, H5T_STD_U8LE, H5T_NATIVE_UINT8,
                                   std::vector<hsize_t>{0},
                                   std::vector<hsize_t>{1, kJpegChunkBytes}, true);
      }
      impl_->image_utime.emplace_back(image_utime.get(), camera, H5T_STD_I64LE, H5T_NATIVE_INT64,
                                      std::vector<hsize_t>{},
                                      std::vector<hsize_t>{kJointChunkTicks}, false);
      impl_->frame_dropped.emplace_back(frame_dropped.get(), camera, H5T_STD_U8LE, H5T_NATIVE_UINT8,
                                        std::vector<hsize_t>{},
                                        std::vector<hsize_t>{kJointChunkTicks}, false);
    }
    if (layout.storage == ImageStorage::kJpeg) {
      const hsize_t cameras = layout.camera_names.size();
      impl_->compress_len =
          RowAppender(root, "msact_compress_len_by_tick", H5T_IEEE_F32LE, H5T_NATIVE_FLOAT,
                      {cameras}, {kJointChunkTicks, cameras}, false);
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
      if (frame.data == nullptr)
        throw std::invalid_argument("EpisodeWriter: no data for " + camera);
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
        // A camera's JPEG is in standard colours: ALOHA's layout re-encodes it.
        const bool reencode = frame.is_jpeg && aloha && !frame.in_layout_colour;
        const uint8_t* rgb = frame.data;
        if (reencode) {
          impl.codec.DecodeJpeg(frame.data, frame.size, PixelFormat::kRgb8, &impl.transcode_buffer);
          if (impl.transcode_buffer.width != layout.image_width ||
              impl.transcode_buffer.height != layout.image_height) {
            throw std::invalid_argument("EpisodeWriter: JPEG frame of " + camera + " wrong size");
          }
          rgb = impl.transcode_buffer.data.data();
        } else if (!frame.is_jpeg && frame.size != raw_size) {
          throw std::invalid_argument("EpisodeWriter: raw frame of " + camera + " wrong size");
        }
        if (!frame.is_jpeg || reencode) {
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
                                                     H5S_ALL, H5P_DEFAULT, by_camera.data()) < 0)) {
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
  SyncToDisk(partial);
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
      throw EpisodeWriteError(
          partial + ": cannot rename to " + path_ + ": " +
          std::strerror(rename_error == EINVAL || rename_error == ENOSYS ? errno : rename_error));
    }
    std::remove(partial.c_str());
  }
  SyncParentDirectory(path_);
  impl.lock.reset();
}

void EpisodeWriter::Discard() {
  Impl& impl = *impl_;
  if (impl.closed) return;
  impl.CloseFile();
  std::remove(partial_path().c_str());
  impl.lock.reset();
}

}  // namespace msact
