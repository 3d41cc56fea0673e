// A second process for lcm_multiprocess_test: publishes `--count` arm_state_t messages on
// ALOHA_STATE at `--period-ms`, skipping every `--skip-every`-th seq number, while its LcmNode
// publishes heartbeats; then keeps heartbeating until SIGTERM.
#include <CLI/CLI.hpp>

#include "services/common/lcm_node.h"
#include "services/common/shutdown.h"

int main(int argc, char** argv) {
  CLI::App app("msact LCM test peer");
  std::string url;
  int count = 20;
  int skip_every = 0;
  int period_ms = 20;
  app.add_option("--url", url)->required();
  app.add_option("--count", count);
  app.add_option("--skip-every", skip_every);
  app.add_option("--period-ms", period_ms);
  CLI11_PARSE(app, argc, argv);
  msact::InstallShutdownHandlers();
  msact::LcmNode node(url, "msact-lcm-test-peer");
  node.SetState(msact::service_heartbeat_t::STATE_RUNNING);
  msact::arm_state_t state;
  state.num_joints = 1;
  state.joint_names = {"j"};
  state.velocity = {0};
  state.effort = {0};
  state.status = msact::arm_state_t::STATUS_OK;
  int64_t seq = 0;
  for (int i = 0; i < count && !msact::ShutdownRequested(); ++i, ++seq) {
    if (skip_every > 0 && i > 0 && i % skip_every == 0) ++seq;  // a "lost" message
    state.utime = node.clock().NowUtime();
    state.seq = seq;
    state.position = {0.001 * i};
    node.PublishAsIs("ALOHA_STATE", state);
    node.HandleFor(period_ms);
  }
  node.Spin(50, msact::ShutdownRequested);
  return 0;
}
