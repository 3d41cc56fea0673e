#pragma once

// The smallest policy checkpoint that serves, trained by the real binaries, for the tests that
// need a policy process (the policy's end-to-end tests, the stack launcher's).

#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>
#include <string>

#include "tests/common/test_support.h"

namespace msact::testing {

/// Records two scripted transfer_cube episodes (top camera, 48x64) into `dir`/demos, then
/// trains a tiny `variant` ("act", "sa" or "msact"; width 32, one layer each, 20 steps, ~5 s on
/// 2 cores) on them into `dir`/run_<variant>, and returns its final checkpoint directory. What
/// an earlier call made in `dir` is reused. Failures are gtest failures.
inline std::filesystem::path TinyCheckpoint(const std::filesystem::path& dir,
                                            const std::string& variant,
                                            const std::string& sim_binary,
                                            const std::string& policy_binary) {
  if (!std::filesystem::exists(dir / "model.json")) {
    EXPECT_EQ(WaitProcess(SpawnProcess({sim_binary, "record-scripted", "--task", "transfer_cube",
                                        "--episodes", "2", "--episode-ticks", "80", "--out",
                                        (dir / "demos").string(), "--cameras", "top", "--image",
                                        "48x64", "--log-level", "warn"})),
              0);
    std::ofstream(dir / "model.json") << R"({"backbone_base_channels": 8, "hidden_dim": 32,
        "num_heads": 2, "feedforward_dim": 64, "num_encoder_layers": 1, "num_decoder_layers": 1,
        "chunk_size": 10, "num_points": 3, "attention_image_height_px": 48,
        "attention_image_width_px": 64, "attention_stage_channels": [8, 8, 8]})";
  }
  const std::filesystem::path run = dir / ("run_" + variant);
  if (!std::filesystem::exists(run / "final" / "config.json")) {
    const std::vector<std::string> train{policy_binary,
                                         "train",
                                         "--episodes",
                                         (dir / "demos").string(),
                                         "--output",
                                         run.string(),
                                         "--variant",
                                         variant,
                                         "--cameras",
                                         "top",
                                         "--image",
                                         "48x64",
                                         "--model-config",
                                         (dir / "model.json").string(),
                                         "--steps",
                                         "20",
                                         "--batch",
                                         "4",
                                         "--threads",
                                         "1",
                                         "--validation-fraction",
                                         "0",
                                         "--log-level",
                                         "warn"};
    EXPECT_EQ(WaitProcess(SpawnProcess(train)), 0);
  }
  return run / "final";
}

}  // namespace msact::testing
