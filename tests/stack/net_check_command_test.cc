// Tests services/stack/net_check_command.cc: `msact-stack net-check` (RunNetCheck, declared in
// app.h) on memq://, where no other host can answer; net_check_test covers the probes, the
// echoes and the report themselves.
#include "services/stack/app.h"

#include "tests/stack/stack_commands_fixture.h"

namespace msact::stack::testing {
namespace {

TEST_F(StackCommandsTest, NetCheckListenerTakesTheUrlFromTheEnvironmentAndStopsAfterItsTimeout) {
  env_.environment["LCM_DEFAULT_URL"] = "memq://";
  NetCheckOptions options;
  options.listen = true;
  options.timeout_s = 0.2;
  int code = -1;
  const std::string out = Printed([&] { return RunNetCheck(env_, options); }, &code);
  EXPECT_EQ(code, 0);
  EXPECT_EQ(out, "listening for net-check probes on memq://\n");
}

TEST_F(StackCommandsTest, NetCheckWithoutAListenerFailsAndSaysWhatToCheck) {
  NetCheckOptions options;
  options.lcm_url = "memq://";
  options.timeout_s = 0.3;
  int code = -1;
  const std::string out = Printed([&] { return RunNetCheck(env_, options); }, &code);
  EXPECT_EQ(code, 1);
  EXPECT_TRUE(Contains(out, "net-check: waiting up to 0 s for an answer on memq://\n")) << out;
  EXPECT_TRUE(Contains(out, "net-check on memq://\n")) << out;
  EXPECT_TRUE(Contains(out, "answered by: nobody")) << out;
  EXPECT_TRUE(Contains(out, "FAIL: multicast does not get through reliably")) << out;
  EXPECT_TRUE(Contains(out, "net-check --listen")) << "the hint for a silent network: " << out;
  // Only discovery probes went out: the measured round needs an answer first.
  EXPECT_TRUE(Contains(out, "small (768 B): 0/")) << out;
  EXPECT_FALSE(Contains(out, "raw 480x640")) << out;
}

}  // namespace
}  // namespace msact::stack::testing
