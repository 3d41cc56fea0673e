// msact-recorder: records teleoperated demonstrations into ACT-format episodes, imports
// lcm-logger logs, replays episodes, repairs episodes left unfinished by a crash.
#include <hdf5.h>
#include <spdlog/spdlog.h>
#include <CLI/CLI.hpp>

#include <iostream>

#include "services/common/episode_files.h"
#include "services/common/exit_codes.h"
#include "services/common/image_size.h"
#include "services/common/lcm_node.h"
#include "services/common/robot_spec.h"
#include "services/common/service_options.h"
#include "services/common/shutdown.h"
#include "services/recorder/log_import.h"
#include "services/recorder/recorder_bench.h"
#include "services/recorder/recorder_service.h"
#include "services/recorder/repair.h"
#include "services/recorder/replay.h"
#include "services/recorder/terminal_session.h"

namespace msact::recorder {
namespace {

constexpr const char* kServiceName = "msact-recorder";
constexpr int kPollMs = 10;

const std::map<std::string, double> kSecondUnits = {{"ms", 1e-3}, {"s", 1}, {"min", 60}};

struct RecorderFlags {
  std::string out_dir;
  std::vector<std::string> cameras{aloha::CameraNames().begin(), aloha::CameraNames().end()};
  std::string image;  ///< HxW; empty: the size of the episodes in out_dir, else ALOHA's
  std::string storage = "raw";
  int jpeg_quality = 90;
  std::string jpeg_colour = "aloha";
  bool sim = false;
  std::string task;
  int flush_ticks = 50;
  double max_frame_age_ms = 40;
  double frame_lead_ms = 10;
};

void AddRecorderFlags(CLI::App* app, RecorderFlags* flags) {
  app->add_option("--out", flags->out_dir, "directory of episode_<N>.hdf5 files")->required();
  app->add_option("--cameras", flags->cameras, "camera names (channels CAMERA_<NAME>)")
      ->delimiter(',')
      ->capture_default_str();
  app->add_option("--image", flags->image,
                  "frame size HxW of every camera; other sizes are rejected (default: the size "
                  "of the episodes already in --out, else 480x640)");
  app->add_option("--storage", flags->storage, "raw (ACT's layout) or jpeg (ALOHA's compress)")
      ->check(CLI::IsMember({"raw", "jpeg"}))
      ->capture_default_str();
  app->add_option("--jpeg-quality", flags->jpeg_quality,
                  "for --storage jpeg of raw (or re-encoded) frames")
      ->check(CLI::Range(1, 100))
      ->capture_default_str();
  app->add_option("--jpeg-colour", flags->jpeg_colour,
                  "for --storage jpeg: aloha (ALOHA's cv2 convention, read by act-plus-plus like "
                  "raw; camera JPEG is re-encoded) or standard (camera JPEG stored as sent)")
      ->check(CLI::IsMember({"aloha", "standard"}))
      ->capture_default_str();
  app->add_flag("--sim", flags->sim, "mark episodes as simulated (ACT's `sim` attribute)");
  app->add_option("--task", flags->task, "task name stored in each episode");
  app->add_option("--flush-ticks", flags->flush_ticks,
                  "flush to disk every N ticks: a crash loses at most this many")
      ->check(CLI::PositiveNumber)
      ->capture_default_str();
  app->add_option("--max-frame-age-ms", flags->max_frame_age_ms,
                  "a frame captured longer than this before the state counts as dropped")
      ->capture_default_str();
  app->add_option("--frame-lead-ms", flags->frame_lead_ms,
                  "a frame captured up to this long after the state still belongs to its tick")
      ->capture_default_str();
}

RecorderConfig MakeRecorderConfig(const RecorderFlags& flags, const CommonOptions& common,
                                  const std::string& source) {
  RecorderConfig config;
  config.out_dir = flags.out_dir;
  config.alignment.camera_names = flags.cameras;
  if (!flags.image.empty()) {
    ParseImageSize(flags.image, &config.alignment.image_height_px,
                   &config.alignment.image_width_px);
  } else if (const auto size = DatasetImageSize(flags.out_dir)) {
    config.alignment.image_height_px = size->height_px;
    config.alignment.image_width_px = size->width_px;
  }
  spdlog::info("recording {}x{} frames", config.alignment.image_height_px,
               config.alignment.image_width_px);
  config.alignment.num_joints = aloha::kNumJoints;
  config.alignment.tick_period_us = aloha::kControlPeriodUs;
  config.alignment.max_frame_age_us = static_cast<int64_t>(flags.max_frame_age_ms * 1000);
  config.alignment.frame_lead_tolerance_us = static_cast<int64_t>(flags.frame_lead_ms * 1000);
  config.storage = flags.storage == "jpeg" ? ImageStorage::kJpeg : ImageStorage::kRaw;
  config.jpeg_quality = flags.jpeg_quality;
  config.jpeg_colour = flags.jpeg_colour == "aloha" ? JpegColour::kAloha : JpegColour::kStandard;
  config.flush_interval_ticks = flags.flush_ticks;
  config.sim = flags.sim;
  config.default_task = flags.task;
  config.robot_config_json = LoadRobotConfig(common).ToJson();
  config.source = source;
  return config;
}

void LogResults(Recorder* recorder) {
  while (std::optional<EpisodeResult> result = recorder->TakeResult()) {
    if (!result->error.empty()) {
      spdlog::error("{}", result->error);
    } else if (result->kept) {
      spdlog::info("episode {} saved to {}: {}", result->index, result->path,
                   result->report.Format());
    } else {
      spdlog::info("episode {} discarded", result->index);
    }
  }
}

}  // namespace
}  // namespace msact::recorder

int main(int argc, char** argv) {
  using namespace msact;
  using namespace msact::recorder;
  // An episode file whose writes failed (full disk) must not be "closed" by HDF5's exit
  // handler: that flushes stale metadata into the partial file and can crash in H5D_close.
  // Finished episodes are closed explicitly.
  H5dont_atexit();
  CLI::App app("msact-recorder: record, import, replay and repair ALOHA demonstrations");
  app.require_subcommand(1);
  app.fallthrough();
  CommonOptions common;
  AddCommonOptions(&app, &common);

  RecorderFlags flags;
  CLI::App* run = app.add_subcommand("run", "record episodes on RECORDER_CONTROL messages");
  AddRecorderFlags(run, &flags);

  CLI::App* record = app.add_subcommand("record", "record N episodes from the terminal");
  AddRecorderFlags(record, &flags);
  TerminalSession::Config session;
  double duration_s = 20;
  record->add_option("--episodes", session.num_episodes, "episodes to keep")
      ->check(CLI::PositiveNumber)
      ->capture_default_str();
  record->add_option("--duration", duration_s, "episode length, e.g. 20s, 1.5min")
      ->transform(CLI::AsNumberWithUnit(kSecondUnits))
      ->capture_default_str();
  record->add_option("--countdown", session.countdown_s, "pause before each episode, e.g. 3s")
      ->transform(CLI::AsNumberWithUnit(kSecondUnits))
      ->capture_default_str();

  CLI::App* import = app.add_subcommand("import", "build episodes from an lcm-logger log");
  AddRecorderFlags(import, &flags);
  std::string log_path;
  double import_duration_s = 0;
  import->add_option("log", log_path, "lcm-logger file")->required()->check(CLI::ExistingFile);
  import
      ->add_option("--duration", import_duration_s,
                   "without RECORDER_CONTROL in the log: split it into episodes this long "
                   "(default: one episode of the whole log)")
      ->transform(CLI::AsNumberWithUnit(kSecondUnits));

  CLI::App* replay = app.add_subcommand("replay", "publish an episode back on LCM");
  ReplayConfig replay_config;
  replay->add_option("episode", replay_config.episode_path)->required()->check(CLI::ExistingFile);
  replay->add_option("--speed", replay_config.speed, "1 = original rate; 0 = as fast as possible")
      ->capture_default_str();
  replay->add_flag("--decode-jpeg", replay_config.decode_jpeg,
                   "publish RGB8 frames even when the episode stores JPEG");
  bool no_commands = false;
  replay->add_flag("--no-commands", no_commands, "do not publish /action on ALOHA_COMMAND");

  CLI::App* repair = app.add_subcommand("repair", "turn a .partial episode into a valid one");
  std::vector<std::string> partials;
  std::string repair_out;
  repair->add_option("partial", partials, "episode_<N>.hdf5.partial files")->required();
  repair->add_option("--out", repair_out, "output path (one input only; default: strip .partial)");
  bool discard_empty = false;
  repair->add_flag("--discard-empty", discard_empty,
                   "delete a partial file that holds no complete tick (the recorder stopped "
                   "within its first flush interval) instead of failing on it");

  CLI::App* bench = app.add_subcommand("bench", "sustained 50 Hz recording benchmark");
  RecorderBenchConfig bench_config;
  double bench_seconds = 30;
  std::string bench_case = "all";
  bench->add_option("--out", bench_config.out_dir, "scratch directory")->required();
  bench->add_option("--duration", bench_seconds, "episode length, e.g. 60s")
      ->transform(CLI::AsNumberWithUnit(kSecondUnits))
      ->capture_default_str();
  bench->add_option("--cameras", bench_config.num_cameras)->capture_default_str();
  bench->add_option("--width", bench_config.width)->capture_default_str();
  bench->add_option("--height", bench_config.height)->capture_default_str();
  bench
      ->add_option("--case", bench_case,
                   "raw, jpeg (raw in, JPEG stored), mjpeg (JPEG in, re-encoded in ALOHA's "
                   "colours), mjpeg-as-sent (JPEG in, stored as sent) or all")
      ->check(CLI::IsMember({"raw", "jpeg", "mjpeg", "mjpeg-as-sent", "all"}))
      ->capture_default_str();
  bench->add_flag("--keep", bench_config.keep_file, "keep the episode files");

  if (const auto status = msact::ParseFlags(&app, argc, argv)) return *status;
  return RunMain(kServiceName, [&]() -> int {
    SetupLogging(kServiceName, common.log_level);
    InstallShutdownHandlers();
    if (*run || *record) {
      Recorder recorder(MakeRecorderConfig(flags, common, "live"));
      LcmNode node(ResolveLcmUrl(common.lcm_url), kServiceName);
      RecorderService service(&node, &recorder);
      if (*run) {
        while (!ShutdownRequested()) {
          service.Poll(kPollMs);
          LogResults(&recorder);
        }
        recorder.Stop();
        LogResults(&recorder);
        return 0;
      }
      session.episode_ticks = DurationTicks(duration_s, aloha::kControlPeriodUs);
      session.task = flags.task;
      std::unique_ptr<TtyKeySource> keys;
      if (TtyKeySource::StdinIsTerminal()) keys = std::make_unique<TtyKeySource>();
      TerminalSession terminal(session, &recorder, &DefaultClock(), &std::cout);
      while (!ShutdownRequested() && terminal.Step(keys ? keys->Poll() : std::nullopt)) {
        service.Poll(kPollMs);
      }
      recorder.Stop();
      terminal.Step(std::nullopt);  // prints what the stop finished
      service.PublishStatus();
      std::cout << terminal.episodes_kept() << " episode(s) kept in " << flags.out_dir << std::endl;
      return terminal.failed() ? 1 : 0;
    }
    if (*import) {
      LogImportConfig config;
      config.log_path = log_path;
      config.recorder = MakeRecorderConfig(flags, common, "import:" + log_path);
      config.episode_ticks = DurationTicks(import_duration_s, aloha::kControlPeriodUs);
      config.cameras_from_log = import->count("--cameras") == 0;
      const LogImportSummary summary = ImportLog(config);
      bool failed = false;
      for (const EpisodeResult& result : summary.episodes) {
        if (!result.error.empty()) failed = true;
        std::cout << (result.kept ? "episode " + std::to_string(result.index) + " -> " +
                                        result.path + ": " + result.report.Format()
                      : result.error.empty() ? "episode discarded"
                                             : result.error)
                  << "\n";
      }
      std::cout << summary.events << " events, " << summary.invalid << " invalid; cameras";
      for (const std::string& camera : summary.cameras) std::cout << " " << camera;
      std::cout << "; episodes "
                << (summary.followed_control ? "from RECORDER_CONTROL" : "by duration") << "\n";
      return failed ? 1 : 0;
    }
    if (*replay) {
      replay_config.publish_commands = !no_commands;
      LcmNode node(ResolveLcmUrl(common.lcm_url), kServiceName);
      node.SetState(service_heartbeat_t::STATE_RUNNING, "replay " + replay_config.episode_path);
      EpisodeReplayer replayer(replay_config, &node, &DefaultClock());
      const int64_t published = replayer.Run(ShutdownRequested);
      std::cout << "published " << published << " of " << replayer.num_ticks() << " ticks\n";
      return 0;
    }
    if (*repair) {
      if (!repair_out.empty() && partials.size() != 1) {
        throw std::invalid_argument("--out needs exactly one partial file");
      }
      int failures = 0;
      for (const std::string& partial : partials) {
        try {
          const RepairResult result = RepairEpisode(partial, repair_out);
          std::cout << partial << " -> " << result.output_path << ": kept " << result.kept_ticks
                    << " of " << result.flushed_ticks << " flushed ticks\n";
        } catch (const NothingToRepairError& error) {
          if (discard_empty && std::remove(partial.c_str()) == 0) {
            std::cout << partial << ": held no complete tick; deleted\n";
            continue;
          }
          std::cout << partial << ": " << error.what()
                    << (discard_empty ? ""
                                      : "; `msact-recorder repair --discard-empty " + partial +
                                            "` deletes it")
                    << "\n";
          ++failures;
        } catch (const RepairError& error) {
          std::cout << partial << ": " << error.what() << "\n";
          ++failures;
        }
      }
      return failures > 0 ? 1 : 0;
    }
    bench_config.ticks = DurationTicks(bench_seconds, aloha::kControlPeriodUs);
    struct Case {
      const char* name;
      ImageStorage storage;
      bool jpeg_input;
      JpegColour colour;
    };
    const Case cases[] = {{"raw", ImageStorage::kRaw, false, JpegColour::kAloha},
                          {"jpeg", ImageStorage::kJpeg, false, JpegColour::kAloha},
                          {"mjpeg", ImageStorage::kJpeg, true, JpegColour::kAloha},
                          {"mjpeg-as-sent", ImageStorage::kJpeg, true, JpegColour::kStandard}};
    for (const Case& c : cases) {
      if (bench_case != "all" && bench_case != c.name) continue;
      bench_config.storage = c.storage;
      bench_config.jpeg_input = c.jpeg_input;
      bench_config.jpeg_colour = c.colour;
      std::cout << FormatBenchResult(bench_config, RunRecorderBench(bench_config, &DefaultClock()))
                << std::flush;
    }
    return 0;
  });
}
