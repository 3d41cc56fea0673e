#include "services/experiment/protocol.h"

#include <gtest/gtest.h>

#include <fstream>

#include "services/experiment/stage_plan.h"
#include "tests/common/test_support.h"

namespace msact::experiment {
namespace {

const char* kProtocol = R"(
output_dir = "out"
tasks = ["transfer_cube", "insertion"]
[demonstrations]
episodes = 4
image = "48x64"
[training]
model_config = "model.json"
steps = 40
threads = 2
[[variant]]
name = "act"
[[variant]]
name = "msact"
lr = 3e-4
[[variant]]
name = "msact_no_latt"
model = "msact"
attention_loss_weight = 0
conditions = []
[evaluation]
episodes = 3
series_steps = [10, 20, 40]
[evaluation.conditions]
tint = 2
)";

class ProtocolTest : public ::testing::Test {
 protected:
  void SetUp() override { std::ofstream(dir_.path() / "model.json") << R"({"hidden_dim": 32})"; }
  Protocol Parse(const std::string& text) const {
    return ParseProtocol(text, "p.toml", dir_.path().string());
  }
  std::string Error(const std::string& text) const {
    try {
      Parse(text);
    } catch (const ProtocolError& error) {
      return error.what();
    }
    return "";
  }
  msact::testing::ScopedTempDir dir_{"msact_protocol"};
};

TEST_F(ProtocolTest, ReadsSettingsWithVariantOverridesAndPathsRelativeToTheFile) {
  const Protocol p = Parse(kProtocol);
  EXPECT_EQ(p.output_dir, (dir_.path() / "out").string());
  ASSERT_EQ(p.variants.size(), 3u);
  EXPECT_EQ(p.variants[0].model, "act");
  EXPECT_DOUBLE_EQ(p.variants[0].training.lr, 1e-5);  // the paper's default
  EXPECT_DOUBLE_EQ(p.variants[1].training.lr, 3e-4);
  EXPECT_EQ(p.variants[1].training.steps, 40);  // from [training]
  EXPECT_EQ(p.variants[2].model, "msact");
  EXPECT_DOUBLE_EQ(p.variants[2].training.attention_loss_weight, 0);
  EXPECT_EQ(p.variants[0].conditions, std::vector<std::string>{"tint"});
  EXPECT_TRUE(p.variants[2].conditions.empty());
  EXPECT_EQ(p.variants[0].training.model_config, (dir_.path() / "model.json").string());
}

TEST_F(ProtocolTest, ErrorsNameTheLineAndTheKey) {
  std::string text = kProtocol;
  EXPECT_NE(Error(std::string(kProtocol).replace(text.find("steps = 40"), 10, "stpes = 40"))
                .find("p.toml:9: training.stpes: unknown key"),
            std::string::npos);
  EXPECT_NE(Error(std::string(kProtocol).replace(text.find("steps = 40"), 10, "steps = 0"))
                .find("p.toml:9: training.steps: must be positive"),
            std::string::npos);
  EXPECT_NE(Error(std::string(kProtocol).replace(text.find("\"insertion\""), 11, "\"stack\""))
                .find("unknown task 'stack'"),
            std::string::npos);
  EXPECT_NE(Error(text + "[[variant]]\nname = \"act\"\n").find("'act' is used twice"),
            std::string::npos);
  EXPECT_NE(Error(text + "[[variant]]\nname = \"x\"\nmodel = \"act\"\nconditions = [\"fog\"]\n")
                .find("'fog' is not in evaluation.conditions"),
            std::string::npos);
}

TEST_F(ProtocolTest, HashChangesWithWhatResultsDependOnOnly) {
  const std::string text = kProtocol;
  const std::string hash = Parse(text).hash;
  auto with = [&](const std::string& from, const std::string& to) {
    std::string changed = text;
    changed.replace(changed.find(from), from.size(), to);
    return Parse(changed).hash;
  };
  EXPECT_NE(with("lr = 3e-4", "lr = 2e-4"), hash);
  EXPECT_NE(with("episodes = 4", "episodes = 5"), hash);
  EXPECT_NE(with("tint = 2", "tint = 3"), hash);
  EXPECT_EQ(with("output_dir = \"out\"", "output_dir = \"elsewhere\""), hash);
  EXPECT_EQ(with("threads = 2", "threads = 1"), hash);
  Protocol pretrained = Parse(text);
  UsePretrainedBackbone(&pretrained, (dir_.path() / "model.json").string());
  EXPECT_NE(pretrained.hash, hash);
  EXPECT_EQ(pretrained.variants[1].training.resnet18_weights,
            (dir_.path() / "model.json").string());
  // The model file counts by its contents.
  std::ofstream(dir_.path() / "model.json") << R"({"hidden_dim": 64})";
  EXPECT_NE(Parse(text).hash, hash);
}

TEST_F(ProtocolTest, PlanOrdersStagesSoEachVariantsCleanResultComesEarly) {
  const Protocol p = Parse(kProtocol);
  const std::vector<Stage> stages = PlanStages(p);
  std::vector<std::string> ids;
  for (const Stage& s : stages) ids.push_back(s.id);
  const std::vector<std::string> first_task(ids.begin(), ids.begin() + 13);
  EXPECT_EQ(first_task, (std::vector<std::string>{
                            "demos transfer_cube",
                            "train transfer_cube/act",
                            "eval transfer_cube/act/clean",
                            "train transfer_cube/msact",
                            "eval transfer_cube/msact/clean",
                            "train transfer_cube/msact_no_latt",
                            "eval transfer_cube/msact_no_latt/clean",
                            "eval transfer_cube/act/tint",
                            "eval transfer_cube/msact/tint",
                            "eval transfer_cube/act/step_00000010",
                            "eval transfer_cube/act/step_00000020",
                            "eval transfer_cube/msact/step_00000010",
                            "eval transfer_cube/msact/step_00000020",
                        }));
  EXPECT_EQ(ids[13], "eval transfer_cube/msact_no_latt/step_00000010");
  EXPECT_EQ(ids[15], "demos insertion");
  EXPECT_EQ(stages.size(), 30u);
  // Different stages never share a directory or an identity.
  for (size_t i = 0; i < stages.size(); ++i) {
    for (size_t j = i + 1; j < stages.size(); ++j) {
      EXPECT_NE(stages[i].dir, stages[j].dir);
      EXPECT_NE(stages[i].identity_hash, stages[j].identity_hash);
    }
  }
  const Stage& tint = stages[7];
  EXPECT_EQ(EvaluatedCheckpoint(tint),
            (dir_.path() / "out/train/transfer_cube/act/final").string());
  const std::vector<std::string> argv = StageCommand(p, tint, {"/bin", "udpm://x"});
  EXPECT_EQ(argv[0], "/bin/msact-sim");
  EXPECT_EQ(argv.back(), "tint");
  EXPECT_EQ(EvaluatedCheckpoint(stages[9]),
            (dir_.path() / "out/train/transfer_cube/act/checkpoints/step_00000010").string());
  const std::vector<std::string> train = StageCommand(p, stages[3], {"/bin", ""}, "/ck/step_1");
  EXPECT_EQ(train[train.size() - 2], "--resume");
  EXPECT_NE(std::find(train.begin(), train.end(), "0.0003"), train.end());
}

}  // namespace
}  // namespace msact::experiment
