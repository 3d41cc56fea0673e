#pragma once

#include <cstdint>
#include <map>
#include <memory>
#include <stdexcept>
#include <string>
#include <vector>

#include "services/common/image.h"

namespace msact {

class ImageCodec;

/// Thrown when an episode file cannot be read: missing, not HDF5, truncated, or not in ACT's
/// layout. what() names the file and, where one is at fault, the dataset.
class EpisodeFormatError : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

/// Thrown when writing an episode fails (disk full, permission, I/O error). Ticks appended and
/// flushed before the failure stay readable in the ".partial" file.
class EpisodeWriteError : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

/// How camera frames are stored: ACT's raw (T, H, W, 3) uint8 datasets, or ALOHA's JPEG
/// convention (root attribute `compress` = true, each image dataset (T, padded_len) uint8 and
/// `/compress_len` (num_cameras, T) with each frame's byte count).
enum class ImageStorage { kRaw, kJpeg };

/// What the RGB values of a stored JPEG mean. ALOHA's recorder (and so ACT's successor loaders,
/// which decode with `cv2.imdecode`) hands the RGB array to `cv2.imencode`, which takes it for
/// BGR: its JPEGs decode under OpenCV to the RGB array itself, and show red and blue swapped in
/// any other viewer.
///  - kAloha: that convention; a loader using cv2 gets the same arrays as from raw storage.
///    Frames that arrive as JPEG from a camera are re-encoded to follow it.
///  - kStandard: ordinary JPEG colours; a camera's JPEG is stored byte for byte, and cv2-based
///    loaders see red and blue swapped.
/// Stored as the root attribute `msact_jpeg_colour` ("aloha", "standard"); a compressed file
/// without it is ALOHA's own (kAloha) unless msact wrote it (format version 1: kStandard).
enum class JpegColour { kAloha, kStandard };

/// Shape of one episode: what every tick holds.
struct EpisodeLayout {
  std::vector<std::string> camera_names;  ///< datasets /observations/images/<name>
  int image_height = 480;                 ///< [px]
  int image_width = 640;                  ///< [px]
  int num_joints = 14;                    ///< ACT layout (see robot_spec.h)
  ImageStorage storage = ImageStorage::kRaw;
  int jpeg_quality = 90;  ///< 1..100, for kJpeg when frames arrive raw (or are re-encoded)
  JpegColour jpeg_colour = JpegColour::kAloha;  ///< for kJpeg
};

/// Episode-level facts stored as root attributes. `sim` is ACT's own attribute; the others are
/// msact additions that ACT's loaders ignore.
struct EpisodeMetadata {
  bool sim = false;
  std::string task;
  std::string robot_config_json;            ///< the robot configuration used to record
  std::map<std::string, std::string> text;  ///< further string attributes
  std::map<std::string, double> numbers;    ///< further numeric attributes (quality report)
};

/// One camera frame of a tick, either raw RGB8 (height x width x 3, packed) or JPEG bytes.
/// Borrowed: the data must stay valid for the duration of EpisodeWriter::Append.
struct EpisodeFrame {
  const uint8_t* data = nullptr;
  size_t size = 0;            ///< [bytes]
  bool is_jpeg = false;       ///< true: `data` holds one JPEG image of the layout's size
  int64_t capture_utime = 0;  ///< [us since epoch]
  bool dropped = false;       ///< no fresh frame this tick; data repeats the previous frame
  /// With is_jpeg: the JPEG already follows the layout's JpegColour (copied from another
  /// episode, as repair does) and is written byte for byte. Otherwise a JPEG is taken to be in
  /// standard colours, as cameras send it.
  bool in_layout_colour = false;
};

/// One 50 Hz tick of a demonstration. Arrays have layout.num_joints entries.
struct EpisodeTick {
  int64_t utime = 0;            ///< [us since epoch] when the state was read
  const float* qpos = nullptr;  ///< [rad; grippers normalised]
  const float* qvel = nullptr;  ///< [rad/s]
  const float* effort = nullptr;
  const float* action = nullptr;     ///< commanded targets, same units as qpos
  std::vector<EpisodeFrame> frames;  ///< one per layout.camera_names, same order
};

/// Streams an episode to an HDF5 file in ACT's layout, tick by tick, with memory bounded by one
/// chunk per dataset whatever the episode length.
///
/// Layout (ACT): /observations/qpos, /observations/qvel, /observations/effort, /action, all
/// (T, num_joints) float32; /observations/images/<cam> (T, H, W, 3) uint8 (or JPEG, see
/// ImageStorage); root attribute `sim`. Additions: /observations/utime (T) int64,
/// /observations/image_utime/<cam> (T) int64, /observations/frame_dropped/<cam> (T) uint8, root
/// attributes `task`, `robot_config`, `num_ticks`, `msact_complete`, `msact_format_version`.
///
/// The file is written as `<path>.partial` and renamed to `path` by Close() once flushed, so a
/// crash never leaves a file under the final name that is incomplete. Not thread-safe.
class EpisodeWriter {
 public:
  /// Creates `<path>.partial` (overwriting a stale one), flushed every `flush_interval_ticks`
  /// [ticks]. @throws EpisodeWriteError, and then leaves no file, e.g. when the disk cannot hold
  /// the first flush interval.
  EpisodeWriter(const std::string& path, const EpisodeLayout& layout,
                const EpisodeMetadata& metadata, int flush_interval_ticks = 50);
  /// Closes without renaming if Close() was not called: the ".partial" file is left for repair.
  ~EpisodeWriter();
  EpisodeWriter(const EpisodeWriter&) = delete;
  EpisodeWriter& operator=(const EpisodeWriter&) = delete;

  /// Appends one tick. @throws EpisodeWriteError (the file keeps every earlier flushed tick) or
  /// std::invalid_argument when the tick does not match the layout.
  void Append(const EpisodeTick& tick);

  /// Writes buffered data to disk and records `num_ticks`, so a later crash loses nothing before
  /// this point. Called automatically every `flush_interval_ticks`.
  ///
  /// Then reserves the disk space of the next interval (with a margin) in the file system: a disk
  /// too full for it fails here, between intervals, instead of part-way through one. A write that
  /// fails part-way makes HDF5 write index nodes that point at chunks never written, which loses
  /// the earlier, flushed ticks too. @throws EpisodeWriteError.
  void Flush();

  /// Stores extra attributes (e.g. the quality report), flushes, marks the file complete and
  /// renames it to its final path. @throws EpisodeWriteError.
  void Close(const EpisodeMetadata* final_metadata = nullptr);

  /// Closes and deletes the partial file (a discarded episode).
  void Discard();

  int64_t num_ticks() const;
  const std::string& path() const { return path_; }
  std::string partial_path() const { return path_ + ".partial"; }

 private:
  struct Impl;
  std::string path_;
  std::unique_ptr<Impl> impl_;
};

/// Reads an ACT-format episode written by EpisodeWriter, by ACT's own recorders, or by ALOHA's
/// (raw or compressed images). Validates shapes and dtypes on open.
///
/// Not thread-safe (HDF5 serial build): one reader per thread.
class EpisodeReader {
 public:
  /// Opens and validates. @throws EpisodeFormatError naming the file and the faulty dataset, e.g.
  /// when the file was cut off mid-write or datasets disagree on the tick count.
  explicit EpisodeReader(const std::string& path);
  ~EpisodeReader();
  EpisodeReader(const EpisodeReader&) = delete;
  EpisodeReader& operator=(const EpisodeReader&) = delete;

  int64_t num_ticks() const;
  const EpisodeLayout& layout() const;
  const EpisodeMetadata& metadata() const;
  /// False for a file whose writer never reached Close() (e.g. a renamed ".partial").
  bool complete() const;
  const std::string& path() const;

  /// (T x num_joints) row-major float32. Name is "qpos", "qvel", "effort" or "action".
  std::vector<float> ReadJointArray(const std::string& name) const;
  /// Per-tick state utime [us]; empty when the file has none (ACT's own files).
  std::vector<int64_t> ReadTickUtime() const;
  /// Per-tick capture utime [us] of one camera; empty when absent.
  std::vector<int64_t> ReadImageUtime(const std::string& camera) const;
  /// Per-tick dropped-frame flags of one camera; empty when absent.
  std::vector<uint8_t> ReadFrameDropped(const std::string& camera) const;

  /// Decodes frame `tick` of `camera` into `out` as RGB8 (H x W x 3). @throws EpisodeFormatError.
  void ReadFrame(const std::string& camera, int64_t tick, Image* out) const;
  /// The stored bytes of a frame: JPEG when layout().storage is kJpeg, else raw RGB8.
  std::vector<uint8_t> ReadStoredFrame(const std::string& camera, int64_t tick) const;
  /// The frame as a JPEG in standard colours, as a camera sends it: the stored bytes when they
  /// are one, else the frame decoded and encoded at `quality` with `codec` (the caller's).
  /// @throws EpisodeFormatError, ImageCodecError.
  std::vector<uint8_t> ReadFrameAsStandardJpeg(const std::string& camera, int64_t tick, int quality,
                                               ImageCodec* codec) const;

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

/// Decodes a frame's stored bytes (EpisodeReader::ReadStoredFrame) into RGB8 (height x width x
/// 3), as `layout` stores frames: raw, or JPEG in either JpegColour. For readers that read bytes
/// under a lock and decode outside it; `codec` is the caller's (one per thread).
/// @throws ImageCodecError.
void DecodeStoredFrame(const EpisodeLayout& layout, const std::vector<uint8_t>& stored,
                       ImageCodec* codec, Image* out);

}  // namespace msact
