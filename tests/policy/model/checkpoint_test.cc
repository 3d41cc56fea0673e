#include "services/policy/model/checkpoint.h"

#include <cmath>
#include <filesystem>
#include <fstream>
#include <limits>

#include <gtest/gtest.h>

#include "services/policy/model/synthetic_scene.h"

namespace msact::policy {
namespace {

namespace fs = std::filesystem;

const LearningRates kRates{1e-3, 1e-3, 1e-3};

class CheckpointTest : public ::testing::Test {
 protected:
  void SetUp() override {
    torch::set_num_threads(1);
    torch::manual_seed(5);
    dir_ = fs::temp_directory_path() /
           ("msact_checkpoint_test_" + std::to_string(::getpid()) + "_" +
            ::testing::UnitTest::GetInstance()->current_test_info()->name());
    fs::remove_all(dir_);
    fs::create_directories(dir_);
    config_ = SmallSyntheticModelConfig(Variant::kMsact, scene_);
    stats_ = {{0.1f, 0.2f}, {1.0f, 2.0f}, {0.3f, 0.4f}, {0.5f, 0.6f}};
  }
  void TearDown() override { fs::remove_all(dir_); }

  std::string Path(const std::string& name) const { return (dir_ / name).string(); }

  SyntheticSceneConfig scene_;
  ModelConfig config_;
  NormStats stats_;
  fs::path dir_;
};

void ExpectThrowsWith(const std::function<void()>& f, const std::string& fragment) {
  try {
    f();
    ADD_FAILURE() << "no CheckpointError; expected one mentioning '" << fragment << "'";
  } catch (const CheckpointError& e) {
    EXPECT_NE(std::string(e.what()).find(fragment), std::string::npos) << e.what();
  }
}

TEST_F(CheckpointTest, SaveThenLoadGivesIdenticalOutputs) {
  MsactModel model(config_);
  // A few training steps so that batch-norm statistics and weights differ from a fresh model.
  auto optimizer = MakeOptimizer(model, kRates, 1e-4);
  std::mt19937_64 rng(1);
  const auto episodes = MakeSyntheticEpisodes(scene_);
  model->train();
  for (int i = 0; i < 3; ++i) {
    const SyntheticBatch b = SampleSyntheticBatch(episodes, config_, 2, &rng);
    TrainStep(model, *optimizer, b.input, b.targets);
  }
  SaveCheckpoint(Path("ckpt"), model, stats_);
  EXPECT_FALSE(fs::exists(Path("ckpt.partial")));
  LoadedCheckpoint dut = LoadCheckpoint(Path("ckpt"), torch::kCPU, Variant::kMsact);
  EXPECT_EQ(ToJson(dut.config), ToJson(config_));
  EXPECT_EQ(dut.stats.action_std, stats_.action_std);

  model->eval();
  torch::NoGradGuard no_grad;
  const SyntheticBatch b = SampleSyntheticBatch(episodes, config_, 3, &rng);
  const ModelOutput expected = model->Forward(b.input);
  const ModelOutput actual = dut.model->Forward(b.input);
  EXPECT_TRUE(torch::equal(expected.actions, actual.actions));
  EXPECT_TRUE(torch::equal(expected.current_points[0], actual.current_points[0]));
  EXPECT_TRUE(torch::equal(expected.future_points[0], actual.future_points[0]));
  const torch::Tensor a = DenormaliseActions(dut.stats, actual.actions);
  EXPECT_TRUE(torch::allclose(a.select(2, 1), actual.actions.select(2, 1) * 0.6 + 0.4));

  // Saved again under the same name (final/ of a resumed run): the new one replaces it whole.
  NormStats other = stats_;
  other.action_std = {7.0f, 8.0f};
  SaveCheckpoint(Path("ckpt"), model, other);
  EXPECT_FALSE(fs::exists(Path("ckpt.partial")));
  EXPECT_EQ(LoadCheckpoint(Path("ckpt"), torch::kCPU).stats.action_std, other.action_std);
}

TEST_F(CheckpointTest, RefusesMissingFilesOtherVariantsAndMismatchedShapes) {
  MsactModel model(config_);
  SaveCheckpoint(Path("ckpt"), model, stats_);
  ExpectThrowsWith([&] { LoadCheckpoint(Path("ckpt"), torch::kCPU, Variant::kAct); },
                   "holds variant msact, expected act");
  ExpectThrowsWith([&] { LoadCheckpoint(Path("nowhere"), torch::kCPU); }, "not a directory");

  // config.json claims another variant than the weights hold.
  ModelConfig act = config_;
  act.variant = Variant::kAct;
  fs::copy(Path("ckpt"), Path("act"));
  std::ofstream(Path("act/config.json"))
      << R"({"format": "msact-policy-checkpoint", "format_version": 1, "model": )" << ToJson(act)
      << "}";
  ExpectThrowsWith([&] { LoadCheckpoint(Path("act"), torch::kCPU); }, "unexpected tensor");

  ModelConfig wider = config_;
  wider.hidden_dim = 48;
  fs::copy(Path("ckpt"), Path("wider"));
  std::ofstream(Path("wider/config.json"))
      << R"({"format": "msact-policy-checkpoint", "format_version": 1, "model": )" << ToJson(wider)
      << "}";
  ExpectThrowsWith([&] { LoadCheckpoint(Path("wider"), torch::kCPU); }, "has shape");

  fs::remove(Path("ckpt/norm_stats.json"));
  ExpectThrowsWith([&] { LoadCheckpoint(Path("ckpt"), torch::kCPU); }, "lacks norm_stats.json");
  fs::remove(Path("ckpt/weights.pt"));
  ExpectThrowsWith([&] { LoadCheckpoint(Path("ckpt"), torch::kCPU); }, "lacks weights.pt");
  ExpectThrowsWith([&] { LoadTrainingState(Path("wider"), nullptr); }, "lacks optimizer.pt");
}

// Losses of steps [from, to) of a seeded run; step s reseeds from s, as the trainer does.
std::vector<double> RunSteps(MsactModel& model, torch::optim::Optimizer& optimizer,
                             const std::vector<SyntheticEpisode>& episodes,
                             const ModelConfig& config, int from, int to) {
  std::vector<double> losses;
  model->train();
  for (int step = from; step < to; ++step) {
    torch::manual_seed(1000 + step);
    std::mt19937_64 rng(2000 + step);
    const SyntheticBatch b = SampleSyntheticBatch(episodes, config, 2, &rng);
    losses.push_back(TrainStep(model, optimizer, b.input, b.targets).total);
  }
  return losses;
}

TEST_F(CheckpointTest, ResumeContinuesTheSameLossTrajectory) {
  const auto episodes = MakeSyntheticEpisodes(scene_);
  MsactModel model(config_);
  auto optimizer = MakeOptimizer(model, kRates, 1e-4);
  RunSteps(model, *optimizer, episodes, config_, 0, 3);
  TrainingState state;
  state.step = 3;
  state.seed = 42;
  state.run_json = R"({"note": "test"})";
  // Not exact in decimal, and diverged losses, which JSON has no number for.
  state.pending_log_sum = {1.0 / 3.0, 2e-17, std::numeric_limits<double>::infinity(),
                           std::numeric_limits<double>::quiet_NaN()};
  state.pending_log_steps = 2;
  SaveCheckpoint(Path("ckpt"), model, stats_, optimizer.get(), &state);
  const std::vector<double> uninterrupted = RunSteps(model, *optimizer, episodes, config_, 3, 6);

  LoadedCheckpoint resumed = LoadCheckpoint(Path("ckpt"), torch::kCPU, Variant::kMsact);
  auto resumed_optimizer = MakeOptimizer(resumed.model, kRates, 1e-4);
  const TrainingState loaded = LoadTrainingState(Path("ckpt"), resumed_optimizer.get());
  EXPECT_EQ(loaded.step, 3);
  EXPECT_EQ(loaded.seed, 42u);
  // The half-gathered metrics row comes back bit for bit.
  EXPECT_EQ(loaded.pending_log_steps, 2);
  EXPECT_EQ(loaded.pending_log_sum.total, 1.0 / 3.0);
  EXPECT_EQ(loaded.pending_log_sum.reconstruction, 2e-17);
  EXPECT_EQ(loaded.pending_log_sum.kl, std::numeric_limits<double>::infinity());
  EXPECT_TRUE(std::isnan(loaded.pending_log_sum.attention));
  const std::vector<double> continued =
      RunSteps(resumed.model, *resumed_optimizer, episodes, config_, 3, 6);
  ASSERT_EQ(continued.size(), uninterrupted.size());
  for (size_t i = 0; i < continued.size(); ++i) {
    EXPECT_DOUBLE_EQ(continued[i], uninterrupted[i]) << "step " << 3 + i;
  }

  // A fresh optimizer (no resume) diverges: the test can tell.
  LoadedCheckpoint fresh = LoadCheckpoint(Path("ckpt"), torch::kCPU);
  auto fresh_optimizer = MakeOptimizer(fresh.model, kRates, 1e-4);
  const std::vector<double> restarted =
      RunSteps(fresh.model, *fresh_optimizer, episodes, config_, 3, 6);
  EXPECT_NE(restarted.back(), uninterrupted.back());
}

TEST_F(CheckpointTest, APendingRowReadsEarlierNullsAsNanAndRefusesAWordThatIsNoNumber) {
  MsactModel model(config_);
  auto optimizer = MakeOptimizer(model, kRates, 1e-4);
  TrainingState state;
  state.pending_log_steps = 1;
  SaveCheckpoint(Path("ckpt"), model, stats_, optimizer.get(), &state);
  auto write_pending = [&](const std::string& pending) {
    std::ofstream(Path("ckpt/training_state.json"))
        << R"({"step": 1, "seed": 2, "run": {}, "pending_log": )" << pending << "}";
  };
  write_pending(
      R"({"steps": 1, "total": null, "reconstruction": "-inf", "kl": 0, "attention": 1})");
  const TrainingState loaded = LoadTrainingState(Path("ckpt"), optimizer.get());
  EXPECT_TRUE(std::isnan(loaded.pending_log_sum.total)) << "as checkpoints before strings wrote it";
  EXPECT_EQ(loaded.pending_log_sum.reconstruction, -std::numeric_limits<double>::infinity());
  EXPECT_EQ(loaded.pending_log_sum.attention, 1.0);
  write_pending(R"({"steps": 1, "total": "huge", "reconstruction": 0, "kl": 0, "attention": 0})");
  ExpectThrowsWith([&] { LoadTrainingState(Path("ckpt"), optimizer.get()); }, "malformed");
}

// A torchvision-style ResNet18 state dict: every backbone tensor plus fc.* and
// num_batches_tracked, random values.
TensorMap TorchvisionStyleResnet18() {
  ResNet18Backbone reference(64);
  TensorMap tensors;
  for (auto& [name, tensor] : NamedState(*reference)) {
    tensors[name] = torch::randn_like(tensor);
    const size_t dot = name.rfind('.');
    if (name.find("bn") != std::string::npos || name.find("downsample.1") != std::string::npos) {
      tensors[name.substr(0, dot) + ".num_batches_tracked"] = torch::tensor(int64_t{7});
    }
  }
  tensors["fc.weight"] = torch::randn({1000, 512});
  tensors["fc.bias"] = torch::randn({1000});
  return tensors;
}

TEST_F(CheckpointTest, Resnet18LoaderMapsEveryTensor) {
  const TensorMap file = TorchvisionStyleResnet18();
  SaveTensorFile(Path("resnet18.pth"), file);
  ResNet18Backbone dut(64);
  LoadResnet18Weights(Path("resnet18.pth"), dut);
  size_t mapped = 0;
  for (auto& [name, tensor] : NamedState(*dut)) {
    ASSERT_TRUE(file.count(name)) << name;
    EXPECT_TRUE(torch::equal(tensor, file.at(name))) << name;
    ++mapped;
  }
  EXPECT_EQ(mapped, 100u);  // 20 convs + 20 batch norms x 4 buffers of ResNet18 (less fc)
}

TEST_F(CheckpointTest, Resnet18LoaderRefusesBadFiles) {
  ResNet18Backbone dut(64);
  TensorMap missing = TorchvisionStyleResnet18();
  missing.erase("layer3.1.conv2.weight");
  SaveTensorFile(Path("missing.pth"), missing);
  ExpectThrowsWith([&] { LoadResnet18Weights(Path("missing.pth"), dut); },
                   "lacks tensor 'layer3.1.conv2.weight'");

  TensorMap misshaped = TorchvisionStyleResnet18();
  misshaped["layer2.0.downsample.0.weight"] = torch::zeros({128, 64, 3, 3});
  SaveTensorFile(Path("misshaped.pth"), misshaped);
  ExpectThrowsWith([&] { LoadResnet18Weights(Path("misshaped.pth"), dut); },
                   "'layer2.0.downsample.0.weight' has shape");

  TensorMap resnet50_like = TorchvisionStyleResnet18();
  resnet50_like["layer1.0.conv3.weight"] = torch::zeros({256, 64, 1, 1});
  SaveTensorFile(Path("other.pth"), resnet50_like);
  ExpectThrowsWith([&] { LoadResnet18Weights(Path("other.pth"), dut); },
                   "unexpected tensor 'layer1.0.conv3.weight'");

  std::ofstream(Path("garbage.pth")) << "not a pickle";
  ExpectThrowsWith([&] { LoadResnet18Weights(Path("garbage.pth"), dut); }, "not a torch");
  ResNet18Backbone narrow(16);
  SaveTensorFile(Path("good.pth"), TorchvisionStyleResnet18());
  ExpectThrowsWith([&] { LoadResnet18Weights(Path("good.pth"), narrow); }, "has shape");
}

}  // namespace
}  // namespace msact::policy
