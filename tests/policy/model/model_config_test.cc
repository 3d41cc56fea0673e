#include "services/policy/model/model_config.h"

#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>
#include <iterator>

namespace msact::policy {
namespace {

TEST(ModelConfigTest, JsonRoundTripKeepsEveryField) {
  ModelConfig dut;
  dut.variant = Variant::kSa;
  dut.camera_names = {"top", "front", "left_wrist"};
  dut.attention_camera_names = {"front"};
  dut.hidden_dim = 64;
  dut.num_decoder_layers = 3;
  dut.query_resize = QueryResize::kNearest;
  dut.attention_stage_channels = {4, 8, 12};
  dut.detach_attention_targets = false;
  dut.attention_target_stride = 3;
  dut.recompute_attention_targets = true;
  const ModelConfig back = ModelConfigFromJson(ToJson(dut));
  EXPECT_EQ(ToJson(back), ToJson(dut));
  EXPECT_EQ(back.variant, Variant::kSa);
  EXPECT_EQ(back.query_resize, QueryResize::kNearest);
  EXPECT_FALSE(back.detach_attention_targets);
  EXPECT_EQ(back.attention_target_stride, 3);
  EXPECT_TRUE(back.recompute_attention_targets);
}

TEST(ModelConfigTest, RejectsInconsistentSettings) {
  ModelConfig dut;
  dut.attention_camera_names = {"front"};  // not among camera_names {"top"}
  EXPECT_THROW(Validate(dut), PolicyConfigError);
  dut = ModelConfig();
  dut.hidden_dim = 30;
  EXPECT_THROW(Validate(dut), PolicyConfigError);
  for (int stride : {0, ModelConfig().chunk_size + 1}) {
    dut = ModelConfig();
    dut.attention_target_stride = stride;
    EXPECT_THROW(Validate(dut), PolicyConfigError) << stride;
  }
  EXPECT_THROW(ParseVariant("detr"), PolicyConfigError);
  EXPECT_THROW(ModelConfigFromJson("{not json"), PolicyConfigError);
  EXPECT_THROW(ModelConfigFromJson("[4]"), PolicyConfigError);
  EXPECT_NO_THROW(Validate(ModelConfig()));
}

TEST(ModelConfigTest, AKeyNoFieldHasIsAnErrorNamingIt) {
  try {
    ModelConfigFromJson(R"({"chunk_size": 20, "attention_target_strid": 4})");
    FAIL() << "a misspelt key was read as the default";
  } catch (const PolicyConfigError& e) {
    EXPECT_NE(std::string(e.what()).find("'attention_target_strid'"), std::string::npos)
        << e.what();
  }
  EXPECT_EQ(ModelConfigFromJson(R"({"attention_target_stride": 4})").attention_target_stride, 4);
}

// The model configs the experiment protocols, the quick start and the README point at.
TEST(ModelConfigTest, EveryShippedModelConfigLoads) {
  int loaded = 0;
  for (const char* dir : {"/config/models", "/config/policy"}) {
    for (const auto& entry :
         std::filesystem::directory_iterator(std::string(MSACT_SOURCE_DIR) + dir)) {
      if (entry.path().extension() != ".json") continue;
      std::ifstream in(entry.path());
      const std::string text((std::istreambuf_iterator<char>(in)),
                             std::istreambuf_iterator<char>());
      EXPECT_NO_THROW(ModelConfigFromJson(text)) << entry.path();
      ++loaded;
    }
  }
  EXPECT_GE(loaded, 4);
}

TEST(ModelConfigTest, DefaultAttentionCamerasPreferTopAndFront) {
  EXPECT_EQ(DefaultAttentionCameras({"left_wrist", "front", "top"}),
            (std::vector<std::string>{"top", "front"}));
  EXPECT_EQ(DefaultAttentionCameras({"wrist"}), (std::vector<std::string>{"wrist"}));
}

TEST(ModelConfigTest, NormStatsRoundTripChecksLength) {
  NormStats dut{{1, 2}, {3, 4}, {5, 6}, {7, 8}};
  EXPECT_EQ(NormStatsFromJson(ToJson(dut), 2).action_std, (std::vector<float>{7, 8}));
  EXPECT_THROW(NormStatsFromJson(ToJson(dut), 14), PolicyConfigError);
}

}  // namespace
}  // namespace msact::policy
