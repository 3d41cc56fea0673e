// PolicyEngine in process: a checkpoint of a tiny MSACT written here, observations as the
// service assembles them (raw and JPEG frames), and what comes out in LCM units.
#include "services/policy/runtime/policy_engine.h"

#include <gtest/gtest.h>

#include "services/common/image_codec.h"
#include "services/policy/model/checkpoint.h"
#include "tests/common/test_messages.h"
#include "tests/common/test_support.h"
#include "tests/policy/model/tiny_model.h"

namespace msact::policy {
namespace {

constexpr int kJoints = 14;

class PolicyEngineTest : public ::testing::Test {
 protected:
  void SetUp() override {
    torch::manual_seed(8);
    config_ = TinyConfig(Variant::kMsact, 1);
    config_.num_joints = kJoints;
    MsactModel model(config_);
    // A zero action head predicts the normalised mean: the engine must then answer the
    // dataset's mean action, whatever the frames, at every step of the chunk.
    torch::NoGradGuard no_grad;
    for (auto& item : model->named_parameters()) {
      if (item.key().rfind("action_head.", 0) == 0) item.value().zero_();
    }
    for (int j = 0; j < kJoints; ++j) {
      stats_.qpos_mean.push_back(0.1f * j);
      stats_.qpos_std.push_back(1.0f);
      stats_.action_mean.push_back(0.5f - 0.05f * j);
      stats_.action_std.push_back(2.0f);
    }
    SaveCheckpoint(temp_ / "checkpoint", model, stats_);
    PolicyEngineConfig engine;
    engine.checkpoint_dir = temp_ / "checkpoint";
    engine.threads = 1;
    dut_ = std::make_unique<PolicyEngine>(engine);
  }

  Observation At(image_t frame) const {
    Observation observation;
    observation.state_utime = 1'000'000;
    observation.qpos.assign(kJoints, 0.2);
    observation.frames.push_back(std::move(frame));
    return observation;
  }

  testing::ScopedTempDir temp_{"msact_policy_engine"};
  ModelConfig config_;
  NormStats stats_;
  std::unique_ptr<PolicyEngine> dut_;
};

TEST_F(PolicyEngineTest, AnswersAChunkInLcmUnitsWithItsPoints) {
  EXPECT_EQ(dut_->variant(), "msact");
  EXPECT_EQ(dut_->chunk_size(), config_.chunk_size);
  const InferenceResult r = dut_->Infer(At(
      testing::RgbFrame("top", config_.image_width_px, config_.image_height_px, 1'000'000, 0, 90)));
  ASSERT_EQ(r.num_steps, config_.chunk_size);
  ASSERT_EQ(r.num_joints, kJoints);
  ASSERT_EQ(r.actions.size(), static_cast<size_t>(config_.chunk_size * kJoints));
  for (int k = 0; k < r.num_steps; ++k) {
    for (int j = 0; j < kJoints; ++j) {
      EXPECT_NEAR(r.actions[k * kJoints + j], stats_.action_mean[j], 1e-5) << k << "," << j;
    }
  }
  ASSERT_EQ(r.current_points.size(), 1u);
  ASSERT_EQ(r.current_points[0].size(), static_cast<size_t>(2 * config_.num_points));
  for (float v : r.current_points[0]) {
    EXPECT_GE(v, 0.0f);
    EXPECT_LE(v, 1.0f);
  }
  EXPECT_EQ(r.future_points[0].size(),
            static_cast<size_t>(config_.chunk_size * config_.num_points * 2));
  EXPECT_EQ(r.modality_names, (std::vector<std::string>{"latent", "joints", "points", "camera"}));
}

// A camera's JPEG of another size than the checkpoint's is decoded and resized, as the raw
// frame is; what cannot be decoded, or a state of the wrong length, is an error for the caller.
TEST_F(PolicyEngineTest, DecodesAndResizesJpegAndRefusesWhatItCannotUse) {
  const image_t raw = testing::RgbFrame("top", 2 * config_.image_width_px,
                                        2 * config_.image_height_px, 1'000'000, 0, 90);
  image_t jpeg = raw;
  ImageCodec codec;
  jpeg.data = codec.EncodeJpeg(
      ImageView{raw.width, raw.height, PixelFormat::kRgb8, raw.row_stride, raw.data.data()}, 90);
  jpeg.pixel_format = image_t::PIXEL_FORMAT_JPEG;
  jpeg.row_stride = 0;
  jpeg.size = static_cast<int32_t>(jpeg.data.size());
  const InferenceResult from_raw = dut_->Infer(At(raw));
  const InferenceResult from_jpeg = dut_->Infer(At(jpeg));
  ASSERT_EQ(from_jpeg.current_points[0].size(), from_raw.current_points[0].size());
  for (size_t i = 0; i < from_raw.current_points[0].size(); ++i) {
    EXPECT_NEAR(from_jpeg.current_points[0][i], from_raw.current_points[0][i], 0.05) << i;
  }

  image_t broken = jpeg;
  broken.data.resize(broken.data.size() / 3);
  broken.size = static_cast<int32_t>(broken.data.size());
  EXPECT_THROW(dut_->Infer(At(broken)), std::invalid_argument);
  Observation short_state = At(raw);
  short_state.qpos.pop_back();
  EXPECT_THROW(dut_->Infer(short_state), std::invalid_argument);
  // The engine goes on after a refused observation.
  EXPECT_EQ(dut_->Infer(At(raw)).num_steps, config_.chunk_size);
}

TEST(PolicyEngineLoadTest, AMissingCheckpointIsAnErrorNamingIt) {
  PolicyEngineConfig engine;
  engine.checkpoint_dir = "/nonexistent/msact_checkpoint";
  try {
    PolicyEngine dut(engine);
    FAIL() << "loaded a checkpoint that does not exist";
  } catch (const std::runtime_error& error) {
    EXPECT_NE(std::string(error.what()).find("/nonexistent/msact_checkpoint"), std::string::npos)
        << error.what();
  }
}

}  // namespace
}  // namespace msact::policy
