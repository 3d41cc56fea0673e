#include "services/camera/camera_bench.h"

#include <time.h>
#include <unistd.h>

#include <algorithm>
#include <atomic>
#include <cstdio>
#include <fstream>
#include <memory>
#include <thread>

#include "services/camera/camera_service.h"
#include "services/camera/test_pattern.h"
#include "services/common/channels.h"
#include "services/common/clock.h"
#include "services/common/lcm_node.h"
#include "services/common/rate_loop.h"

namespace msact::camera {
namespace {

std::string ReadProcValue(const std::string& path) {
  std::ifstream file(path);
  std::string value;
  if (!(file >> value)) return "unknown";
  return value;
}

// What the subscriber saw on one camera's channel. Guarded by the subscriber thread (written)
// and read after it joined.
struct Received {
  int64_t frames = 0;
  int64_t frame_gaps = 0;  // frame_index gaps between consecutive received frames
  int64_t last_index = -1;
  std::vector<float> latency_us;  // recv_utime - utime: capture -> receive
};

// One camera's publish-side samples, from the service's observer.
struct Published {
  std::vector<float> latency_us;  // capture -> publish
  std::vector<float> encode_us;
  double bytes_sum = 0;
};

double Ms(double us) { return us / 1000.0; }

// Renders a few frames to say how much of the capture thread's CPU is the synthetic pattern,
// which a real camera does not cost.
double PatternRenderMs(const BenchOptions& options) {
  constexpr int kFrames = 20;
  Image image;
  const Clock& clock = DefaultClock();
  const int64_t start = clock.MonotonicNs();
  for (int i = 0; i < kFrames; ++i) {
    RenderTestPattern(i, "top", options.width_px, options.height_px, &image);
  }
  return static_cast<double>(clock.MonotonicNs() - start) * 1e-6 / kFrames;
}

int RunOne(const BenchOptions& options, OutputEncoding encoding, const std::string& url,
           std::ostream& out) {
  CameraServiceConfig config;
  config.rate_hz = options.rate_hz;
  config.encoding = encoding;
  config.jpeg_quality = options.jpeg_quality;
  for (int i = 0; i < options.num_cameras; ++i) {
    CameraConfig camera;
    camera.name = aloha::CameraNames()[i];
    camera.source = SourceKind::kPattern;
    camera.width_px = options.width_px;
    camera.height_px = options.height_px;
    camera.frame_rate_hz = options.rate_hz;
    config.cameras.push_back(camera);
  }
  ValidateConfig(config);

  LcmNode publisher(url, "msact-camera-bench");
  LcmNode subscriber(url, "msact-camera-bench-subscriber");
  std::vector<Received> received(config.cameras.size());
  for (size_t i = 0; i < config.cameras.size(); ++i) {
    subscriber.Subscribe<image_t>(
        CameraChannel(config.cameras[i].name),
        [&received, i](const image_t& msg, const ReceiveInfo& info) {
          Received& r = received[i];
          ++r.frames;
          if (r.last_index >= 0 && msg.frame_index > r.last_index + 1) {
            r.frame_gaps += msg.frame_index - r.last_index - 1;
          }
          r.last_index = msg.frame_index;
          r.latency_us.push_back(static_cast<float>(info.recv_utime - msg.utime));
        });
  }
  std::atomic<bool> stop_subscriber{false};
  std::atomic<int64_t> subscriber_cpu_ns{0};
  std::thread subscriber_thread([&] {
    const int64_t start = ThreadCpuNs();
    while (!stop_subscriber) subscriber.HandleFor(20);
    subscriber_cpu_ns = ThreadCpuNs() - start;
  });

  std::vector<Published> published(config.cameras.size());
  std::vector<std::unique_ptr<CameraSource>> sources;
  Clock& clock = publisher.clock();
  for (const CameraConfig& camera : config.cameras) {
    sources.push_back(MakeCameraSource(camera, &clock));
  }
  std::unique_ptr<CameraService> service;
  try {
    service = std::make_unique<CameraService>(config, std::move(sources), &publisher);
  } catch (const std::exception& error) {
    stop_subscriber = true;
    subscriber_thread.join();
    out << "bench could not start: " << error.what() << "\n";
    return 1;
  }
  service->SetPublishObserver([&published](const PublishRecord& record) {
    published[record.camera].latency_us.push_back(
        static_cast<float>(record.publish_utime - record.capture_utime));
    published[record.camera].encode_us.push_back(static_cast<float>(record.encode_us));
    published[record.camera].bytes_sum += static_cast<double>(record.bytes);
  });
  std::vector<int64_t> cpu_start(config.cameras.size());
  for (size_t i = 0; i < cpu_start.size(); ++i) cpu_start[i] = service->Report(i).capture.cpu_ns;
  const int64_t process_cpu_start = ProcessCpuNs();
  const int64_t publish_cpu_start = ThreadCpuNs();
  const int64_t start_ns = clock.MonotonicNs();
  const int64_t end_ns = start_ns + static_cast<int64_t>(options.duration_s * 1e9);
  service->Run([&] { return clock.MonotonicNs() >= end_ns; });
  const double elapsed_ns = static_cast<double>(clock.MonotonicNs() - start_ns);
  const int64_t publish_cpu_ns = ThreadCpuNs() - publish_cpu_start;
  std::vector<CameraReport> reports;
  for (size_t i = 0; i < config.cameras.size(); ++i) reports.push_back(service->Report(i));
  const RateLoopStats loop = service->loop_stats();
  service.reset();                                        // joins the capture threads
  clock.SleepUntilNs(clock.MonotonicNs() + 500'000'000);  // let the last frames arrive
  stop_subscriber = true;
  subscriber_thread.join();
  const int64_t process_cpu_ns = ProcessCpuNs() - process_cpu_start;

  const auto pct = [elapsed_ns](int64_t cpu_ns) { return 100.0 * cpu_ns / elapsed_ns; };
  char line[512];
  out << "\n== " << ToString(encoding)
      << (encoding == OutputEncoding::kJpeg ? " q" + std::to_string(options.jpeg_quality) : "")
      << ", " << options.num_cameras << " pattern cameras " << options.height_px << "x"
      << options.width_px << " @ " << options.rate_hz << " Hz, " << elapsed_ns * 1e-9 << " s ==\n";
  std::snprintf(line, sizeof(line), "%-11s %9s %8s %8s %9s %8s %8s %6s %15s %15s %15s %9s\n",
                "camera", "published", "received", "dev_gaps", "svc_drops", "lcm_lost", "idx_gaps",
                "cpu%", "encode_ms mean/max", "c2pub_ms p50/p99", "c2recv_ms p50/p99", "KB/frame");
  out << line;
  int64_t total_lost = 0;
  for (size_t i = 0; i < reports.size(); ++i) {
    const CameraReport& r = reports[i];
    const Received& rx = received[i];
    const Published& tx = published[i];
    const int64_t lcm_lost = r.published - rx.frames;
    total_lost += r.capture.device_gap_frames + r.service_drop_frames() + lcm_lost;
    double encode_max = 0;
    double encode_sum = 0;
    for (float e : tx.encode_us) {
      encode_sum += e;
      encode_max = std::max<double>(encode_max, e);
    }
    const double encode_mean = tx.encode_us.empty() ? 0 : encode_sum / tx.encode_us.size();
    const double frame_kb =
        tx.encode_us.empty() ? 0 : tx.bytes_sum / 1024.0 / static_cast<double>(tx.encode_us.size());
    std::snprintf(line, sizeof(line),
                  "%-11s %9lld %8lld %8lld %9lld %8lld %8lld %6.1f %7.2f/%-7.2f %7.2f/%-7.2f "
                  "%7.2f/%-7.2f %9.1f\n",
                  r.name.c_str(), static_cast<long long>(r.published),
                  static_cast<long long>(rx.frames),
                  static_cast<long long>(r.capture.device_gap_frames),
                  static_cast<long long>(r.service_drop_frames()), static_cast<long long>(lcm_lost),
                  static_cast<long long>(rx.frame_gaps), pct(r.capture.cpu_ns - cpu_start[i]),
                  Ms(encode_mean), Ms(encode_max), Ms(Percentile(tx.latency_us, 50)),
                  Ms(Percentile(tx.latency_us, 99)), Ms(Percentile(rx.latency_us, 50)),
                  Ms(Percentile(rx.latency_us, 99)), frame_kb);
    out << line;
  }
  out << "frames lost in total (device gaps + service drops + LCM): " << total_lost
      << " (target 0)\n";
  std::snprintf(line, sizeof(line),
                "cpu: publish thread %.1f%%, subscriber thread %.1f%%, whole process %.1f%% "
                "(of one core); publish loop overruns %lld, jitter p99 %.0f us\n",
                pct(publish_cpu_ns), pct(subscriber_cpu_ns), pct(process_cpu_ns),
                static_cast<long long>(loop.overruns), loop.p99_abs_jitter_us);
  out << line;
  return 0;
}

}  // namespace

int RunBench(const BenchOptions& options, std::ostream& out) {
  if (options.num_cameras < 1 || options.num_cameras > 4 || !(options.duration_s > 0)) {
    out << "bench: --cameras must be 1..4 and --duration positive\n";
    return 1;
  }
  const std::string url = !options.lcm_url.empty()
                              ? options.lcm_url
                              : "udpm://239.255.76.67:" + std::to_string(30000 + getpid() % 10000) +
                                    "?ttl=0&recv_buf_size=16777216";
  out << "msact-camera bench: LCM " << url << "\n"
      << "kernel: net.core.rmem_max = " << ReadProcValue("/proc/sys/net/core/rmem_max")
      << " bytes (deploy/setup-network sets 16777216; a smaller limit caps recv_buf_size)\n"
      << "capture-thread cpu% includes rendering the test pattern: " << PatternRenderMs(options)
      << " ms/frame, which a real camera does not cost\n";
  int status = 0;
  for (OutputEncoding encoding : options.encodings) {
    status = std::max(status, RunOne(options, encoding, url, out));
  }
  return status;
}

}  // namespace msact::camera
