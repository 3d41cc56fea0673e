#include "services/recorder/repair.h"

#include <hdf5.h>

#include <cstdio>
#include <filesystem>

#include "services/common/episode_io.h"
#include "services/common/episode_write_lock.h"
#include "services/common/hdf5_handle.h"
#include "services/recorder/quality_report.h"

namespace msact::recorder {

namespace fs = std::filesystem;

namespace {

constexpr const char* kPartialSuffix = ".partial";

std::string DefaultOutput(const std::string& partial_path) {
  const std::string suffix = kPartialSuffix;
  if (partial_path.size() > suffix.size() &&
      partial_path.compare(partial_path.size() - suffix.size(), suffix.size(), suffix) == 0) {
    return partial_path.substr(0, partial_path.size() - suffix.size());
  }
  throw RepairError(partial_path + ": not a .partial file; give the output path");
}

// Number of leading ticks whose data chunks all lie inside the file as it is on disk. A writer
// that died (or hit a full disk) may have recorded chunks, or a tick count, that never reached
// the disk: such chunks read back as zeros, not as errors, so they are found by address.
int64_t TicksOnDisk(const std::string& path, const EpisodeLayout& layout, int64_t ticks) {
  std::error_code error;
  const uintmax_t file_size = fs::file_size(path, error);
  if (error) return 0;
  H5Handle file(H5Fopen(path.c_str(), H5F_ACC_RDONLY, H5P_DEFAULT));
  if (!file.valid()) return 0;
  std::vector<std::string> datasets = {"/observations/qpos", "/observations/qvel",
                                       "/observations/effort", "/action", "/observations/utime"};
  for (const auto& camera : layout.camera_names) {
    datasets.push_back("/observations/images/" + camera);
    datasets.push_back("/observations/image_utime/" + camera);
    datasets.push_back("/observations/frame_dropped/" + camera);
  }
  int64_t on_disk = ticks;
  for (const std::string& name : datasets) {
    if (H5Lexists(file.get(), name.c_str(), H5P_DEFAULT) <= 0) continue;
    H5Handle dataset(H5Dopen2(file.get(), name.c_str(), H5P_DEFAULT));
    H5Handle plist(H5Dget_create_plist(dataset.get()));
    H5Handle space(H5Dget_space(dataset.get()));
    const int rank = H5Sget_simple_extent_ndims(space.get());
    if (rank <= 0 || H5Pget_layout(plist.get()) != H5D_CHUNKED) continue;
    std::vector<hsize_t> chunk(rank);
    H5Pget_chunk(plist.get(), rank, chunk.data());
    // The first chunk of each tick's row (for JPEG rows, the first 64 KiB; the decode check
    // covers the rest).
    for (int64_t t = 0; t < on_disk; t += static_cast<int64_t>(chunk[0])) {
      std::vector<hsize_t> offset(rank, 0);
      offset[0] = t;
      unsigned filter_mask = 0;
      haddr_t address = HADDR_UNDEF;
      hsize_t size = 0;
      if (H5Dget_chunk_info_by_coord(dataset.get(), offset.data(), &filter_mask, &address, &size) <
              0 ||
          address == HADDR_UNDEF || address + size > file_size) {
        on_disk = t;
        break;
      }
    }
  }
  return on_disk;
}

}  // namespace

RepairResult RepairEpisode(const std::string& partial_path, const std::string& output_path) {
  RepairResult result;
  result.output_path = output_path.empty() ? DefaultOutput(partial_path) : output_path;
  if (fs::exists(result.output_path)) {
    throw RepairError(result.output_path + " already exists; not overwriting it");
  }
  if (EpisodeWriteLock::IsHeld(partial_path)) {
    throw RepairError("a recorder is writing it now; repair it only if that recorder dies");
  }
  std::unique_ptr<EpisodeReader> reader;
  try {
    reader = std::make_unique<EpisodeReader>(partial_path);
  } catch (const EpisodeFormatError& error) {
    throw NothingToRepairError(std::string("nothing to keep: ") + error.what());
  }
  const EpisodeLayout& layout = reader->layout();
  result.flushed_ticks = reader->num_ticks();

  // The joint arrays and timestamps of every flushed tick; then keep ticks up to the first
  // whose frames do not read back.
  std::vector<float> arrays[4];
  std::vector<int64_t> utime;
  std::vector<std::vector<int64_t>> image_utime;
  std::vector<std::vector<uint8_t>> dropped;
  try {
    const char* names[4] = {"qpos", "qvel", "effort", "action"};
    for (int i = 0; i < 4; ++i) arrays[i] = reader->ReadJointArray(names[i]);
    utime = reader->ReadTickUtime();
    for (const auto& camera : layout.camera_names) {
      image_utime.push_back(reader->ReadImageUtime(camera));
      dropped.push_back(reader->ReadFrameDropped(camera));
    }
  } catch (const EpisodeFormatError& error) {
    throw RepairError(std::string("cannot be repaired: ") + error.what());
  }

  const int64_t ticks_on_disk = TicksOnDisk(partial_path, layout, result.flushed_ticks);
  const std::string staging = result.output_path + ".repairing";
  // A repair killed part-way left these; they are ours, never an episode.
  std::error_code ignored;
  fs::remove(staging, ignored);
  fs::remove(staging + kPartialSuffix, ignored);
  EpisodeMetadata metadata = reader->metadata();
  std::unique_ptr<EpisodeWriter> writer;
  Image decoded;
  QualityMeter meter(layout.camera_names);
  try {
    writer = std::make_unique<EpisodeWriter>(staging, layout, metadata);
    const size_t joints = layout.num_joints;
    std::vector<std::vector<uint8_t>> stored(layout.camera_names.size());
    for (int64_t t = 0; t < ticks_on_disk; ++t) {
      try {
        for (size_t c = 0; c < layout.camera_names.size(); ++c) {
          stored[c] = reader->ReadStoredFrame(layout.camera_names[c], t);
          if (layout.storage == ImageStorage::kJpeg) {
            reader->ReadFrame(layout.camera_names[c], t, &decoded);  // must decode
          }
        }
      } catch (const EpisodeFormatError&) {
        break;  // the last complete tick was t - 1
      }
      EpisodeTick tick;
      tick.utime = utime.empty() ? 0 : utime[t];
      tick.qpos = &arrays[0][t * joints];
      tick.qvel = &arrays[1][t * joints];
      tick.effort = &arrays[2][t * joints];
      tick.action = &arrays[3][t * joints];
      std::vector<bool> flags;
      for (size_t c = 0; c < layout.camera_names.size(); ++c) {
        const bool is_dropped = !dropped[c].empty() && dropped[c][t] != 0;
        EpisodeFrame frame;
        frame.data = stored[c].data();
        frame.size = stored[c].size();
        frame.is_jpeg = layout.storage == ImageStorage::kJpeg;
        frame.in_layout_colour = true;  // the partial's own bytes, in its own colours
        frame.capture_utime = image_utime[c].empty() ? 0 : image_utime[c][t];
        frame.dropped = is_dropped;
        tick.frames.push_back(frame);
        flags.push_back(is_dropped);
      }
      writer->Append(tick);
      meter.AddTick(tick.utime, flags);
      ++result.kept_ticks;
    }
    if (result.kept_ticks == 0) {
      throw NothingToRepairError(partial_path + ": nothing to keep: no complete tick (the " +
                                 "recorder stopped within its first flush interval)");
    }
    meter.report().ToMetadata(&metadata);
    metadata.numbers["msact_repaired"] = 1;
    metadata.text["msact_repair_note"] =
        "truncated to " + std::to_string(result.kept_ticks) + " of " +
        std::to_string(result.flushed_ticks) + " flushed ticks from " +
        fs::path(partial_path).filename().string() + " (the recorder did not finish it)";
    writer->Close(&metadata);
  } catch (const RepairError&) {
    if (writer) writer->Discard();
    throw;
  } catch (const std::exception& error) {
    // EpisodeWriteError (disk), or a frame the writer refuses: either way no staging file stays.
    if (writer) writer->Discard();
    fs::remove(staging, ignored);
    fs::remove(staging + kPartialSuffix, ignored);
    throw RepairError(std::string("cannot write the repaired episode: ") + error.what());
  }
  std::error_code error;
  fs::rename(staging, result.output_path, error);
  if (error) {
    fs::remove(staging, ignored);
    throw RepairError("cannot rename " + staging + " to " + result.output_path + ": " +
                      error.message());
  }
  reader.reset();
  fs::remove(partial_path, error);
  return result;
}

int64_t FlushedTicks(const std::string& partial_path) {
  try {
    return EpisodeReader(partial_path).num_ticks();
  } catch (const EpisodeFormatError&) {
    return 0;
  }
}

}  // namespace msact::recorder
