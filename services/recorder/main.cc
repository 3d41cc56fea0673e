// msact-recorder: records teleoperated demonstrations into ACT-format episodes, imports
// lcm-logger logs, replays episodes, repairs episodes left unfinished by a crash.
#include <hdf5.h>
#include <spdlog/spdlog.h>
#include <CLI/CLI.hpp>

#include <iostream>

#include "services/common/exit_codes.h"
#include "services/common/flag_vocabulary.h"
#include "services/common/image_size.h"
#include "services/common/lcm_node.h"
#include "services/common/robot_spec.h"
#include "services/common/service_options.h"
#include "services/common/shutdown.h"
#include "services/recorder/app.h"

namespace msact::recorder {
namespace {

constexpr const char* kServiceName = "msact-recorder";

void AddRecorderFlags(CLI::App* app, RecorderFlags* flags) {
  app->add_option("--out", flags->out_dir, "directory of episode_<N>.hdf5 files")->required();
  app->add_option("--cameras", flags->cameras, "camera names (channels CAMERA_<NAME>)")
      ->delimiter(',')
      ->capture_default_str();
  app->add_option("--image", flags->image,
                  "frame size HxW of every camera; other sizes are rejected (default: the size "
                  "of the episodes already in --out, else 480x640)")
      ->check(ImageSizeCheck());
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
  AddDurationOption(app, "--max-frame-age", &flags->max_frame_age_us,
                    "a frame captured longer than this before the state counts as dropped");
  AddDurationOption(app, "--frame-lead", &flags->frame_lead_us,
                    "a frame captured up to this long after the state still belongs to its tick");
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
  flags.cameras.assign(aloha::CameraNames().begin(), aloha::CameraNames().end());
  CLI::App* run = app.add_subcommand("run", "record episodes on RECORDER_CONTROL messages");
  AddRecorderFlags(run, &flags);

  CLI::App* record = app.add_subcommand("record", "record N episodes from the terminal");
  AddRecorderFlags(record, &flags);
  TerminalSession::Config session;
  double duration_s = 20;
  record->add_option("--episodes", session.num_episodes, "episodes to keep")
      ->check(CLI::PositiveNumber)
      ->capture_default_str();
  AddDurationOption(record, "--duration", &duration_s, "episode length");
  AddDurationOption(record, "--countdown", &session.countdown_s, "pause before each episode");

  CLI::App* import = app.add_subcommand("import", "build episodes from an lcm-logger log");
  AddRecorderFlags(import, &flags);
  std::string log_path;
  double import_duration_s = 0;
  import->add_option("log", log_path, "lcm-logger file")->required()->check(CLI::ExistingFile);
  AddDurationOption(import, "--duration", &import_duration_s,
                    "without RECORDER_CONTROL in the log: split it into episodes this long "
                    "(0s: one episode of the whole log)");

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
  RepairOptions repair_options;
  repair->add_option("partial", repair_options.partials, "episode_<N>.hdf5.partial files")
      ->required();
  repair->add_option("--out", repair_options.out,
                     "output path (one input only; default: strip .partial)");
  repair->add_flag("--discard-empty", repair_options.discard_empty,
                   "delete a partial file that holds no complete tick (the recorder stopped "
                   "within its first flush interval) instead of failing on it");

  CLI::App* bench = app.add_subcommand("bench", "sustained 50 Hz recording benchmark");
  RecorderBenchConfig bench_config;
  double bench_seconds = 30;
  std::string bench_case = "all";
  bench->add_option("--out", bench_config.out_dir, "scratch directory")->required();
  AddDurationOption(bench, "--duration", &bench_seconds, "episode length");
  bench->add_option("--cameras", bench_config.num_cameras)->capture_default_str();
  std::string bench_image = "480x640";
  bench->add_option("--image", bench_image, "frame size HxW [px]")
      ->check(ImageSizeCheck())
      ->capture_default_str();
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
    const auto robot_json = [&] { return LoadRobotConfig(common).ToJson(); };
    if (*run || *record) {
      Recorder recorder(MakeRecorderConfig(flags, robot_json(), "live"));
      LcmNode node(ResolveLcmUrl(common.lcm_url), kServiceName);
      if (*run) return RunLive(&recorder, &node, ShutdownRequested);
      session.episode_ticks = DurationTicks(duration_s, aloha::kControlPeriodUs);
      session.task = flags.task;
      std::unique_ptr<TtyKeySource> keys;
      if (TtyKeySource::StdinIsTerminal()) keys = std::make_unique<TtyKeySource>();
      return RunRecord(session, &recorder, &node, &DefaultClock(), keys.get(), std::cout,
                       ShutdownRequested);
    }
    if (*import) {
      LogImportConfig config;
      config.log_path = log_path;
      config.recorder = MakeRecorderConfig(flags, robot_json(), "import:" + log_path);
      config.episode_ticks = DurationTicks(import_duration_s, aloha::kControlPeriodUs);
      config.cameras_from_log = import->count("--cameras") == 0;
      return RunImport(config, std::cout);
    }
    if (*replay) {
      replay_config.publish_commands = !no_commands;
      LcmNode node(ResolveLcmUrl(common.lcm_url), kServiceName);
      return RunReplay(replay_config, &node, &DefaultClock(), std::cout, ShutdownRequested);
    }
    if (*repair) return RunRepair(repair_options, std::cout);
    bench_config.ticks = DurationTicks(bench_seconds, aloha::kControlPeriodUs);
    ParseImageSize(bench_image, &bench_config.height, &bench_config.width);
    return RunBench(bench_config, bench_case, &DefaultClock(), std::cout);
  });
}
