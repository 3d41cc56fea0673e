#include "services/sim/bench.h"

#include <cstdio>

#include "services/common/clock.h"
#include "services/common/lcm_node.h"
#include "services/sim/offscreen_renderer.h"
#include "services/sim/scripted_demo.h"
#include "services/sim/sim_service.h"

namespace msact::sim {
namespace {

double Seconds(int64_t start_ns) { return (DefaultClock().MonotonicNs() - start_ns) / 1e9; }

void BenchScene(const std::string& scene_file, const BenchConfig& config,
                const RobotConfig& robot) {
  std::printf("scene %s\n", scene_file.empty() ? "built-in" : scene_file.c_str());
  AlohaSim sim(SceneSource{scene_file}, TaskId::kTransferCube, robot);
  sim.Reset(0);
  constexpr int kTicks = 500;
  int64_t start = DefaultClock().MonotonicNs();
  for (int t = 0; t < kTicks; ++t) sim.Step();
  const double physics_ms_per_tick = 1000 * Seconds(start) / kTicks;
  std::printf("  physics: %.0f steps/s (%.2f ms per %d-step tick, no rendering)\n",
              AlohaSim::kPhysicsStepsPerTick / physics_ms_per_tick * 1000, physics_ms_per_tick,
              AlohaSim::kPhysicsStepsPerTick);

  const int width = config.image_width_px, height = config.image_height_px;
  double render_ms_per_tick = 0;
  std::vector<std::string> cameras;  // those of config.cameras the scene has
  {
    OffscreenRenderer renderer(sim.model(), width, height, config.msaa_samples);
    Image frame;
    for (const std::string& camera : config.cameras) {
      const int id = sim.CameraId(camera);
      if (id < 0) {
        std::printf("  render %-11s: the scene has no such camera\n", camera.c_str());
        continue;
      }
      cameras.push_back(camera);
      renderer.Render(sim.data(), id, width, height, &frame);  // warm-up
      constexpr int kFrames = 20;
      start = DefaultClock().MonotonicNs();
      for (int i = 0; i < kFrames; ++i) renderer.Render(sim.data(), id, width, height, &frame);
      const double ms = 1000 * Seconds(start) / kFrames;
      render_ms_per_tick += ms;
      std::printf("  render %-11s %dx%d: %.2f ms/frame (%d MSAA samples, shadow map %d px)\n",
                  camera.c_str(), height, width, ms, renderer.msaa_samples(),
                  renderer.shadow_size_px());
    }
  }

  LcmNode node("memq://", "msact-sim-bench");
  SimServiceConfig service_config;
  service_config.scene_file = scene_file;
  service_config.cameras = cameras;
  service_config.image_width_px = width;
  service_config.image_height_px = height;
  service_config.msaa_samples = config.msaa_samples;
  service_config.mode = StepMode::kFast;
  SimService service(service_config, robot, &node, &DefaultClock());
  service.RunTick();  // warm-up
  constexpr int kServiceTicks = 100;
  start = DefaultClock().MonotonicNs();
  for (int t = 0; t < kServiceTicks; ++t) service.RunTick();
  const double tick_ms = 1000 * Seconds(start) / kServiceTicks;
  std::printf(
      "  msact-sim --mode fast, %zu camera(s) %dx%d raw: %.0f ticks/s (%.2f ms a tick: "
      "physics %.2f, rendering %.2f, the rest %.2f); realtime needs 50\n",
      cameras.size(), height, width, 1000 / tick_ms, tick_ms, physics_ms_per_tick,
      render_ms_per_tick, tick_ms - physics_ms_per_tick - render_ms_per_tick);
}

}  // namespace

int RunBenchmarks(const BenchConfig& config) {
  const RobotConfig robot = RobotConfig::OriginalAloha();
  std::printf("msact-sim bench\n");
  BenchScene("", config, robot);
  for (const std::string& scene : config.scene_files) BenchScene(scene, config, robot);

  for (TaskId task : {TaskId::kTransferCube, TaskId::kInsertion}) {
    if (config.scripted_seeds <= 0) break;
    AlohaSim replay({}, task, robot);
    int successes = 0;
    const int64_t start = DefaultClock().MonotonicNs();
    for (int seed = 0; seed < config.scripted_seeds; ++seed) {
      const auto commands = ScriptedJointTrajectory(task, seed, robot);
      successes += ReplayJointTrajectory(&replay, seed, commands) == kMaxRewardStage ? 1 : 0;
    }
    std::printf("scripted %-13s: %d/%d succeeded (%.1f%%), %.2f s per episode\n", TaskName(task),
                successes, config.scripted_seeds, 100.0 * successes / config.scripted_seeds,
                Seconds(start) / config.scripted_seeds);
  }
  return 0;
}

}  // namespace msact::sim
