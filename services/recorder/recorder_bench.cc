#include "services/recorder/recorder_bench.h"

#include <filesystem>
#include <fstream>
#include <random>
#include <sstream>

#include "services/common/episode_files.h"
#include "services/common/rate_loop.h"
#include "services/common/robot_spec.h"
#include "services/recorder/recorder.h"

namespace msact::recorder {
namespace {

constexpr int kDistinctFrames = 8;

// [MiB] a field of /proc/self/status ("VmRSS", "VmHWM").
double ProcStatusMb(const std::string& field) {
  std::ifstream status("/proc/self/status");
  for (std::string line; std::getline(status, line);) {
    if (line.rfind(field + ":", 0) == 0) return std::stod(line.substr(field.size() + 1)) / 1024;
  }
  return 0;
}

double CpuSeconds() { return static_cast<double>(ProcessCpuNs()) * 1e-9; }

// Camera-like content: smooth gradients, a moving bright square and mild noise, so JPEG sizes
// are realistic (neither flat nor pure noise).
std::vector<uint8_t> SyntheticFrame(int width, int height, int camera, int variant,
                                    std::mt19937* rng) {
  std::vector<uint8_t> data(static_cast<size_t>(width) * height * 3);
  std::uniform_int_distribution<int> noise(0, 7);
  const int square_x = (variant * 37 + camera * 101) % std::max(1, width - 40);
  const int square_y = (variant * 23 + camera * 53) % std::max(1, height - 40);
  for (int y = 0; y < height; ++y) {
    for (int x = 0; x < width; ++x) {
      uint8_t* p = &data[(static_cast<size_t>(y) * width + x) * 3];
      const bool in_square =
          x >= square_x && x < square_x + 40 && y >= square_y && y < square_y + 40;
      p[0] = static_cast<uint8_t>(in_square ? 250 : (x * 255 / width + noise(*rng)));
      p[1] = static_cast<uint8_t>(in_square ? 40 : (y * 255 / height + noise(*rng)));
      p[2] = static_cast<uint8_t>((camera * 60 + variant * 8 + noise(*rng)) % 256);
    }
  }
  return data;
}

}  // namespace

RecorderBenchResult RunRecorderBench(const RecorderBenchConfig& config, Clock* clock) {
  namespace fs = std::filesystem;
  RecorderBenchResult result;
  RecorderConfig recorder_config;
  recorder_config.out_dir = config.out_dir;
  recorder_config.storage = config.storage;
  recorder_config.jpeg_colour = config.jpeg_colour;
  recorder_config.source = "bench";
  recorder_config.alignment.image_width_px = config.width;
  recorder_config.alignment.image_height_px = config.height;
  for (int c = 0; c < config.num_cameras; ++c) {
    recorder_config.alignment.camera_names.push_back(c < 4 ? aloha::CameraNames()[c]
                                                           : "camera_" + std::to_string(c));
  }
  fs::create_directories(config.out_dir);
  const int64_t index = NextEpisodeIndex(config.out_dir);

  // Pre-built messages; only timestamps change per tick.
  std::mt19937 rng(7);
  ImageCodec codec;
  std::vector<std::vector<image_t>> frames(config.num_cameras);
  for (int c = 0; c < config.num_cameras; ++c) {
    for (int v = 0; v < kDistinctFrames; ++v) {
      image_t image;
      image.camera_name = recorder_config.alignment.camera_names[c];
      image.width = config.width;
      image.height = config.height;
      image.data = SyntheticFrame(config.width, config.height, c, v, &rng);
      image.pixel_format = image_t::PIXEL_FORMAT_RGB8;
      image.row_stride = config.width * 3;
      if (config.jpeg_input) {
        const ImageView view{config.width, config.height, PixelFormat::kRgb8, image.row_stride,
                             image.data.data()};
        image.data = codec.EncodeJpeg(view, 90);
        image.pixel_format = image_t::PIXEL_FORMAT_JPEG;
        image.row_stride = 0;
      }
      image.size = static_cast<int32_t>(image.data.size());
      frames[c].push_back(std::move(image));
    }
  }
  arm_state_t state;
  state.num_joints = aloha::kNumJoints;
  state.joint_names.assign(aloha::JointNames().begin(), aloha::JointNames().end());
  state.position.assign(aloha::kNumJoints, 0.1);
  state.velocity.assign(aloha::kNumJoints, 0.0);
  state.effort.assign(aloha::kNumJoints, 0.0);
  arm_command_t command;
  command.source = "bench";
  command.num_joints = aloha::kNumJoints;
  command.position.assign(aloha::kNumJoints, 0.2);

  Recorder recorder(recorder_config);
  std::string error;
  EpisodeRequest request;
  request.index = index;
  request.num_ticks = 0;  // until Stop(), so that closing is timed on its own
  if (!recorder.Start(request, &error)) throw std::runtime_error("bench: " + error);

  std::vector<float> tick_ms;
  tick_ms.reserve(config.ticks + 1);
  const int64_t period_ns = aloha::kControlPeriodUs * 1000;
  const int64_t start_ns = clock->MonotonicNs();
  const int64_t start_utime = clock->NowUtime();
  const double cpu_start = CpuSeconds();
  int64_t recording_end_ns = start_ns;
  for (int64_t t = 0; t < config.ticks && recorder.state() != Recorder::State::kError; ++t) {
    const int64_t deadline_ns = start_ns + t * period_ns;
    clock->SleepUntilNs(deadline_ns);
    const int64_t now_ns = clock->MonotonicNs();
    for (int quarter = 1; quarter <= 4; ++quarter) {
      if (t == config.ticks * quarter / 4 - 1) result.rss_mb.push_back(ProcStatusMb("VmRSS"));
    }
    if (now_ns - deadline_ns > config.queue_ticks * period_ns) {
      ++result.ticks_dropped;  // the queue overflowed: this tick never reaches the recorder
      continue;
    }
    ++result.ticks_offered;
    const int64_t utime = start_utime + t * aloha::kControlPeriodUs;
    const int64_t recv_utime = clock->NowUtime();
    for (int c = 0; c < config.num_cameras; ++c) {
      image_t& image = frames[c][t % kDistinctFrames];
      image.utime = utime;
      image.seq = t;
      image.frame_index = t;
      recorder.OnFrame(c, image, recv_utime);
    }
    state.utime = utime;
    state.seq = t;
    recorder.OnState(state, recv_utime);
    command.utime = utime;
    command.observation_utime = utime;
    command.seq = t;
    recorder.OnCommand(command, recv_utime);
    const int64_t done_ns = clock->MonotonicNs();
    tick_ms.push_back(static_cast<float>((done_ns - now_ns) / 1e6));
    recording_end_ns = done_ns;
  }
  const int64_t close_start_ns = clock->MonotonicNs();
  recorder.Stop();
  result.close_ms = (clock->MonotonicNs() - close_start_ns) / 1e6;
  std::optional<EpisodeResult> episode = recorder.TakeResult();
  if (!episode || !episode->kept) {
    throw std::runtime_error("bench: episode not written: " +
                             (episode ? episode->error : std::string("no result")));
  }
  result.wall_s = (recording_end_ns - start_ns) / 1e9;
  result.cpu_percent = 100 * (CpuSeconds() - cpu_start) / std::max(1e-9, result.wall_s);
  result.ticks_written = episode->report.num_ticks;
  if (!tick_ms.empty()) {
    double sum = 0;
    for (float ms : tick_ms) sum += ms;
    result.tick_mean_ms = sum / tick_ms.size();
    result.tick_p99_ms = Percentile(tick_ms, 99);
    result.tick_max_ms = Percentile(tick_ms, 100);
  }
  result.peak_rss_mb = ProcStatusMb("VmHWM");
  result.file_mb = fs::file_size(episode->path) / (1024.0 * 1024.0);
  result.write_mb_per_s = result.file_mb / std::max(1e-9, result.wall_s);
  if (!config.keep_file) fs::remove(episode->path);
  return result;
}

std::string FormatBenchResult(const RecorderBenchConfig& config,
                              const RecorderBenchResult& result) {
  std::ostringstream out;
  out.setf(std::ios::fixed);
  out.precision(1);
  out << config.num_cameras << " cameras " << config.width << "x" << config.height << " "
      << (config.jpeg_input ? "JPEG" : "raw") << " in -> "
      << (config.storage == ImageStorage::kJpeg
              ? (config.jpeg_colour == JpegColour::kAloha ? "JPEG (ALOHA colours)" : "JPEG as sent")
              : "raw")
      << " storage, " << config.ticks << " ticks (" << config.ticks / 50.0 << " s at 50 Hz)\n"
      << "  ticks written " << result.ticks_written << ", dropped " << result.ticks_dropped
      << " (queue " << config.queue_ticks << " ticks)\n"
      << "  per-tick processing [ms]: mean " << result.tick_mean_ms << ", p99 "
      << result.tick_p99_ms << ", max " << result.tick_max_ms << " (budget 20.0)\n"
      << "  close (flush + fsync + rename) [ms]: " << result.close_ms << "\n"
      << "  resident memory [MiB] at 25/50/75/100 %:";
  for (double mb : result.rss_mb) out << " " << mb;
  out << "; peak " << result.peak_rss_mb << "\n"
      << "  file " << result.file_mb << " MiB, write throughput " << result.write_mb_per_s
      << " MiB/s, CPU " << result.cpu_percent << " % of one core over " << result.wall_s << " s\n";
  return out.str();
}

}  // namespace msact::recorder
