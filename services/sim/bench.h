#pragma once

#include <string>
#include <vector>

namespace msact::sim {

/// What `msact-sim bench` measures.
struct BenchConfig {
  /// MJCF files to measure besides the project's own scene (e.g. ACT's
  /// bimanual_viperx_transfer_cube.xml).
  std::vector<std::string> scene_files;
  std::vector<std::string> cameras = {"top"};  ///< rendered each tick in the tick-rate figure
  int image_width_px = 640;
  int image_height_px = 480;
  int msaa_samples = -1;    ///< -1: each scene's own
  int scripted_seeds = 50;  ///< scripted episodes per task (built-in scene); 0: skip
};

/// `msact-sim bench`: per scene, physics steps per second (no rendering), milliseconds per frame
/// per camera at the image size, and the tick rate SimService sustains in fast mode with the
/// cameras (the time a tick spends outside physics and rendering is printed as the rest);
/// then the scripted success rate per task. Returns 0.
int RunBenchmarks(const BenchConfig& config);

}  // namespace msact::sim
