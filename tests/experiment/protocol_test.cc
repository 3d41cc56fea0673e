#include "services/experiment/protocol.h"

#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>
#include <set>

#include "tests/experiment/protocol_fixture.h"

namespace msact::experiment {
namespace {

using ProtocolTest = testing::ProtocolFixture;
using testing::kProtocol;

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

// The protocols users run: each loads, points at model configs that exist, and has its own
// output directory and LCM network, so that any two can run side by side.
TEST(ShippedProtocolTest, EveryProtocolLoadsWithItsOwnOutputAndNetwork) {
  std::set<std::string> output_dirs, lcm_urls;
  int loaded = 0;
  for (const auto& entry :
       std::filesystem::directory_iterator(std::string(MSACT_SOURCE_DIR) + "/config/experiments")) {
    if (entry.path().extension() != ".toml") continue;
    SCOPED_TRACE(entry.path().string());
    Protocol p;
    ASSERT_NO_THROW(p = LoadProtocol(entry.path().string()));
    for (const VariantSpec& v : p.variants) {
      if (!v.training.model_config.empty()) {
        EXPECT_TRUE(std::filesystem::is_regular_file(v.training.model_config))
            << v.name << ": " << v.training.model_config;
      }
    }
    EXPECT_TRUE(output_dirs.insert(p.output_dir).second) << p.output_dir;
    EXPECT_TRUE(lcm_urls.insert(p.lcm_url).second) << p.lcm_url;
    ++loaded;
  }
  EXPECT_GE(loaded, 3);
}

}  // namespace
}  // namespace msact::experiment
