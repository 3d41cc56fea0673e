#include "services/common/heartbeat_state.h"

#include <gtest/gtest.h>

#include <string>

#include "msact/service_heartbeat_t.hpp"

namespace msact {
namespace {

TEST(HeartbeatStateTest, EveryStateHasItsNameAndAnythingElseIsUnknown) {
  EXPECT_STREQ(HeartbeatStateName(service_heartbeat_t::STATE_STARTING), "STARTING");
  EXPECT_STREQ(HeartbeatStateName(service_heartbeat_t::STATE_RUNNING), "RUNNING");
  EXPECT_STREQ(HeartbeatStateName(service_heartbeat_t::STATE_DEGRADED), "DEGRADED");
  EXPECT_STREQ(HeartbeatStateName(service_heartbeat_t::STATE_STOPPING), "STOPPING");
  EXPECT_STREQ(HeartbeatStateName(service_heartbeat_t::STATE_ERROR), "ERROR");
  // A newer peer's state, or a corrupted byte, is shown, never trusted.
  EXPECT_STREQ(HeartbeatStateName(42), "UNKNOWN");
  EXPECT_STREQ(HeartbeatStateName(-1), "UNKNOWN");
}

}  // namespace
}  // namespace msact
