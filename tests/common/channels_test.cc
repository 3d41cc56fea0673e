#include "services/common/channels.h"

#include <gtest/gtest.h>

#include <set>
#include <string>

namespace msact {
namespace {

TEST(ChannelsTest, CameraChannelsAreThePrefixAndTheUpperCaseName) {
  EXPECT_EQ(CameraChannel("left_wrist"), "CAMERA_LEFT_WRIST");
  EXPECT_EQ(CameraChannel("top"), "CAMERA_TOP");
}

TEST(ChannelsTest, EveryChannelHasItsOwnName) {
  const std::set<std::string> names = {
      kStateChannel,         kLeaderStateChannel,       kCommandChannel,        kChunkChannel,
      kAttentionChannel,     kModalityAttentionChannel, kPolicyStatusChannel,   kSimControlChannel,
      kSimTaskStatusChannel, kRecorderControlChannel,   kRecorderStatusChannel, kHeartbeatChannel,
      kNetCheckProbeChannel, kNetCheckEchoChannel};
  EXPECT_EQ(names.size(), 14u);
  for (const std::string& name : names) {
    EXPECT_NE(name.rfind(kCameraChannelPrefix, 0), 0u) << name << " would collide with a camera";
  }
}

}  // namespace
}  // namespace msact
