// EpisodeReader and DecodeStoredFrame (episode_io.h).
#include <unistd.h>

#include <algorithm>
#include <cerrno>
#include <cstdio>
#include <cstring>
#include <optional>

#include "services/common/episode_hdf5.h"
#include "services/common/episode_io.h"
#include "services/common/image_codec.h"

namespace msact {

using namespace episode_hdf5;  // the file's own vocabulary

struct EpisodeReader::Impl {
  std::string path;
  H5Handle file;
  EpisodeLayout layout;
  EpisodeMetadata metadata;
  int64_t num_ticks = 0;
  bool complete = true;
  std::vector<H5Handle> images;              // per camera
  std::vector<std::vector<float>> jpeg_len;  // per camera, per tick (compressed files)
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
      Fail("cannot read dataset " + name + " (file truncated or corrupt?): " + Hdf5ErrorMessage());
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
  if (::access(path.c_str(), R_OK) != 0)
    impl.Fail(std::string("cannot read: ") + std::strerror(errno));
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
  std::vector<Check> checks = {
      {"/action", true}, {"/observations/qvel", false}, {"/observations/effort", false}};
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
      if (dims.size() != 2)
        impl.Fail("dataset " + name + " must be (T, padded_len) when compressed");
    } else {
      if (dims.size() != 4 || dims[3] != 3) impl.Fail("dataset " + name + " must be (T, H, W, 3)");
      // One size for every camera: a frame is read as the layout's H x W x 3 bytes.
      const bool first = impl.images.empty();
      if (!first && (static_cast<int>(dims[1]) != impl.layout.image_height ||
                     static_cast<int>(dims[2]) != impl.layout.image_width)) {
        impl.Fail("dataset " + name + " holds " + std::to_string(dims[1]) + "x" +
                  std::to_string(dims[2]) + " frames, /observations/images/" + cameras[0] + " " +
                  std::to_string(impl.layout.image_height) + "x" +
                  std::to_string(impl.layout.image_width) + ": every camera must have one size");
      }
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
        for (size_t c = 0; c < cameras.size(); ++c)
          impl.jpeg_len[c][t] = by_tick[t * cameras.size() + c];
      }
    }
    if (ticks > 0) {
      // Image size from the first frame's JPEG header.
      std::vector<uint8_t> first = ReadStoredFrame(cameras[0], 0);
      try {
        impl.codec.ReadJpegSize(first.data(), first.size(), &impl.layout.image_width,
                                &impl.layout.image_height);
      } catch (const ImageCodecError& error) {
        impl.Fail("frame 0 of /observations/images/" + cameras[0] + ": " + error.what());
      }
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
  const size_t frame_bytes = static_cast<size_t>(layout.image_width) * layout.image_height * 3;
  if (stored.size() != frame_bytes) {
    throw ImageCodecError("a raw frame of " + std::to_string(stored.size()) + " bytes, not " +
                          std::to_string(layout.image_height) + "x" +
                          std::to_string(layout.image_width) + "x3");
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

std::vector<uint8_t> EpisodeReader::ReadFrameAsStandardJpeg(const std::string& camera, int64_t tick,
                                                            int quality, ImageCodec* codec) const {
  const EpisodeLayout& layout = impl_->layout;
  if (layout.storage == ImageStorage::kJpeg && layout.jpeg_colour == JpegColour::kStandard) {
    return ReadStoredFrame(camera, tick);
  }
  Image rgb;
  ReadFrame(camera, tick, &rgb);
  return codec->EncodeJpeg(ImageView::Of(rgb), quality);
}

}  // namespace msact
