#include "services/stack/app.h"

#include <unistd.h>

#include <cstdio>
#include <filesystem>
#include <fstream>
#include <set>

#include "msact/image_t.hpp"
#include "services/common/channels.h"
#include "services/common/clock.h"
#include "services/common/shutdown.h"
#include "services/stack/loaded_stack.h"
#include "services/stack/net_check.h"

namespace msact::stack {

int RunNetCheck(const StackEnvironment& env, const NetCheckOptions& options) {
  const std::string url = !options.lcm_url.empty()
                              ? options.lcm_url
                              : EnvValue(env, "LCM_DEFAULT_URL").value_or(kTwoHostLcmUrl);
  LcmNode node(url, "msact-stack-net-check");
  Clock& clock = DefaultClock();
  InstallShutdownHandlers();
  const int64_t start_ns = clock.MonotonicNs();
  const int64_t timeout_ns = static_cast<int64_t>(options.timeout_s * 1e9);
  if (options.listen) {
    std::set<std::string> senders;
    node.Subscribe<image_t>(kNetCheckProbeChannel, [&](const image_t& probe, const ReceiveInfo&) {
      const std::optional<image_t> echo = MakeEcho(probe, env.host);
      if (!echo) return;
      node.PublishAsIs(kNetCheckEchoChannel, *echo);
      if (senders.insert(probe.camera_name).second) {
        std::printf("answering %s\n", probe.camera_name.c_str());
        std::fflush(stdout);
      }
    });
    std::printf("listening for net-check probes on %s%s\n", url.c_str(),
                options.timeout_s > 0 ? "" : " (Ctrl-C to stop)");
    std::fflush(stdout);
    while (!ShutdownRequested() &&
           (options.timeout_s <= 0 || clock.MonotonicNs() - start_ns < timeout_ns)) {
      node.HandleFor(kPollMs);
    }
    return 0;
  }

  const std::string sender = env.host + "/" + std::to_string(getpid());
  NetCheckProber discovery(sender + "/discovery", {DefaultProbeSizes().front()});
  NetCheckProber prober(sender, DefaultProbeSizes());
  node.Subscribe<image_t>(
      kNetCheckEchoChannel,
      [&](const image_t& echo, const ReceiveInfo&) {
        const int64_t now_ns = clock.MonotonicNs();
        if (!discovery.OnEcho(echo, now_ns)) prober.OnEcho(echo, now_ns);
      },
      100);
  std::printf("net-check: waiting up to %.0f s for an answer on %s\n", options.timeout_s,
              url.c_str());
  std::fflush(stdout);
  // Until someone answers, a small probe every 200 ms: the listener may start after us.
  while (!discovery.answered_any() && !ShutdownRequested() &&
         clock.MonotonicNs() - start_ns < timeout_ns) {
    image_t probe = discovery.MakeProbe(0, clock.NowUtime(), clock.MonotonicNs());
    node.PublishAsIs(kNetCheckProbeChannel, probe);
    node.HandleFor(200);
  }
  NetCheckResult result = discovery.Result();
  if (discovery.answered_any()) {
    // The measured round: each size in turn, spaced so the receiver is never flooded.
    const std::vector<ProbeSize> sizes = DefaultProbeSizes();
    for (size_t size = 0; size < sizes.size(); ++size) {
      for (int i = 0; i < options.probes && !ShutdownRequested(); ++i) {
        image_t probe = prober.MakeProbe(size, clock.NowUtime(), clock.MonotonicNs());
        node.PublishAsIs(kNetCheckProbeChannel, probe);
        node.HandleFor(size == 0 ? 20 : 100);
      }
    }
    const int64_t drain_until_ns = clock.MonotonicNs() + 1'000'000'000;
    while (clock.MonotonicNs() < drain_until_ns) node.HandleFor(50);
    result = prober.Result();
  }
  int64_t rmem_max = 0;
  std::ifstream("/proc/sys/net/core/rmem_max") >> rmem_max;
  std::printf("%s", FormatNetCheckReport(result, url, env.host, rmem_max).c_str());
  return result.passed() ? 0 : 1;
}

}  // namespace msact::stack
