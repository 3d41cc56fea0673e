#include "services/policy/train/train_command.h"

#include <gtest/gtest.h>

#include <fstream>

#include "tests/common/test_support.h"

namespace msact::policy {
namespace {

TrainConfig Resolve(std::vector<std::string> args) {
  CLI::App app("test");
  TrainFlags flags;
  AddTrainCommand(app, &flags);
  args.insert(args.begin(), {"msact-policy", "train", "--episodes", "e", "--output", "o"});
  std::vector<const char*> argv;
  for (const std::string& arg : args) argv.push_back(arg.c_str());
  app.parse(static_cast<int>(argv.size()), argv.data());
  return ResolveTrainConfig(flags);
}

// The model file is the base; a model setting given as a flag wins. The file used to replace
// the flags, so the experiment's msact_no_latt (--attention-loss-weight 0 with the protocol's
// --model-config) would have trained with L_att after all.
TEST(TrainCommandTest, ModelSettingsGivenAsFlagsWinOverTheModelConfigFile) {
  testing::ScopedTempDir dir("msact_train_command");
  const std::string file = (dir.path() / "model.json").string();
  std::ofstream(file) << R"({"chunk_size": 50, "kl_weight": 20.0, "hidden_dim": 64,
                             "attention_loss_weight": 2.0, "attention_target_stride": 5})";
  const TrainConfig from_file = Resolve({"--model-config", file});
  EXPECT_EQ(from_file.model.chunk_size, 50);
  EXPECT_EQ(from_file.model.kl_weight, 20.0);
  EXPECT_EQ(from_file.model.attention_loss_weight, 2.0);
  EXPECT_EQ(from_file.model.hidden_dim, 64);
  EXPECT_EQ(from_file.model.attention_target_stride, 5);

  const TrainConfig flags_win = Resolve(
      {"--model-config", file, "--attention-loss-weight", "0", "--kl-weight", "10", "--chunk-size",
       "20", "--attention-target-stride", "2", "--recompute-attention-targets"});
  EXPECT_EQ(flags_win.model.attention_loss_weight, 0.0);
  EXPECT_EQ(flags_win.model.kl_weight, 10.0);
  EXPECT_EQ(flags_win.model.chunk_size, 20);
  EXPECT_EQ(flags_win.model.attention_target_stride, 2);
  EXPECT_TRUE(flags_win.model.recompute_attention_targets);
  EXPECT_FALSE(from_file.model.recompute_attention_targets);
  EXPECT_EQ(flags_win.model.hidden_dim, 64) << "what no flag names stays the file's";

  const TrainConfig defaults = Resolve({"--attention-loss-weight", "0"});
  EXPECT_EQ(defaults.model.attention_loss_weight, 0.0);
  EXPECT_EQ(defaults.model.chunk_size, ModelConfig{}.chunk_size);
}

// A checkpoint's model config as the base trains the same model: its variant and cameras unless
// flags name others.
TEST(TrainCommandTest, TheModelConfigFilesVariantAndCamerasAreKeptUnlessFlagsNameOthers) {
  testing::ScopedTempDir dir("msact_train_command");
  const std::string file = (dir.path() / "model.json").string();
  std::ofstream(file) << R"({"variant": "sa", "camera_names": ["top", "front", "left_wrist"],
                             "attention_camera_names": ["front"], "image_height_px": 96,
                             "image_width_px": 128})";
  const TrainConfig from_file = Resolve({"--model-config", file});
  EXPECT_EQ(from_file.model.variant, Variant::kSa);
  EXPECT_EQ(from_file.model.camera_names, (std::vector<std::string>{"top", "front", "left_wrist"}));
  EXPECT_EQ(from_file.model.attention_camera_names, std::vector<std::string>{"front"});
  EXPECT_EQ(from_file.model.image_height_px, 0) << "frames as stored unless --image";

  const TrainConfig flags_win =
      Resolve({"--model-config", file, "--variant", "act", "--cameras", "top,front"});
  EXPECT_EQ(flags_win.model.variant, Variant::kAct);
  EXPECT_EQ(flags_win.model.camera_names, (std::vector<std::string>{"top", "front"}));
  EXPECT_EQ(flags_win.model.attention_camera_names, (std::vector<std::string>{"top", "front"}))
      << "new cameras get the default attention cameras";
  EXPECT_EQ(
      Resolve({"--model-config", file, "--attention-cameras", "top"}).model.attention_camera_names,
      std::vector<std::string>{"top"});

  // An ACT checkpoint's model names no attention cameras; one that names none at all gets the
  // default for its cameras.
  std::ofstream(file) << R"({"variant": "act", "camera_names": ["top", "front"],
                             "attention_camera_names": []})";
  EXPECT_EQ(Resolve({"--model-config", file}).model.attention_camera_names.size(), 0u);
  EXPECT_EQ(Resolve({"--model-config", file, "--variant", "msact"}).model.attention_camera_names,
            (std::vector<std::string>{"top", "front"}));
  std::ofstream(file) << R"({"camera_names": ["top", "front"]})";
  EXPECT_EQ(Resolve({"--model-config", file}).model.attention_camera_names,
            (std::vector<std::string>{"top", "front"}));

  const TrainConfig no_file = Resolve({"--cameras", "top,front,left_wrist"});
  EXPECT_EQ(no_file.model.variant, Variant::kMsact);
  EXPECT_EQ(no_file.model.attention_camera_names, (std::vector<std::string>{"top", "front"}));
  EXPECT_EQ(Resolve({"--image", "120x160"}).model.image_width_px, 160);
}

}  // namespace
}  // namespace msact::policy
