// Every subscribing service as its own process on real udpm LCM, flooded with hostile messages
// of every type it takes (MessageMutator): each must stay alive, keep its heartbeat, and keep its
// memory bounded. MSACT_FUZZ_SECONDS sets the length (default 30 s; longer runs are a
// benchmark, not CI).
#include <gtest/gtest.h>
#include <signal.h>
#include <sys/wait.h>

#include <chrono>
#include <cstdlib>
#include <fstream>
#include <map>
#include <thread>

#include "services/common/lcm_node.h"
#include "tests/common/test_support.h"
#include "tests/common/tiny_checkpoint.h"
#include "tests/fuzz/message_mutator.h"

namespace msact {
namespace {

namespace fs = std::filesystem;

// [kB] resident memory of a process; 0 once it is gone.
int64_t ResidentKb(pid_t pid) {
  std::ifstream status("/proc/" + std::to_string(pid) + "/status");
  std::string key;
  while (status >> key) {
    if (key == "VmRSS:") {
      int64_t kb = 0;
      status >> kb;
      return kb;
    }
  }
  return 0;
}

bool Alive(pid_t pid) { return waitpid(pid, nullptr, WNOHANG) == 0; }

struct Service {
  std::string heartbeat;  // its SERVICE_HEARTBEAT name
  pid_t pid = -1;
  int64_t settled_rss_kb = 0;
  int64_t last_heartbeat_ns = 0;
};

TEST(LcmFuzzTest, EveryServiceSurvivesHostileTrafficWithItsHeartbeatAndBoundedMemory) {
  const char* seconds_env = std::getenv("MSACT_FUZZ_SECONDS");
  const double fuzz_seconds = seconds_env != nullptr ? std::atof(seconds_env) : 30.0;
  testing::ScopedTempDir dir("msact_lcm_fuzz");
  const fs::path checkpoint =
      testing::TinyCheckpoint(dir.path() / "tiny", "msact", MSACT_SIM_BINARY, MSACT_POLICY_BINARY);
  ASSERT_TRUE(fs::exists(checkpoint / "config.json"));
  const std::string url = testing::UniqueUdpmUrl(40000, 5000) + "&recv_buf_size=16777216";

  std::map<std::string, Service> services;
  // Whatever fails, no service outlives the test.
  struct KillLeftovers {
    std::map<std::string, Service>* services;
    ~KillLeftovers() {
      for (auto& [name, service] : *services) {
        if (service.pid > 0 && kill(service.pid, SIGKILL) == 0) waitpid(service.pid, nullptr, 0);
      }
    }
  } kill_leftovers{&services};
  auto spawn = [&](const std::string& name, const std::string& heartbeat,
                   std::vector<std::string> args) {
    args.insert(args.end(), {"--lcm-url", url, "--log-level", "error"});
    services[name] = Service{heartbeat, testing::SpawnProcess(args)};
    ASSERT_GT(services[name].pid, 0) << name;
  };
  spawn("sim", "msact-sim",
        {MSACT_SIM_BINARY, "run", "--mode", "realtime", "--cameras", "top", "--image", "48x64"});
  spawn("recorder", "msact-recorder",
        {MSACT_RECORDER_BINARY, "run", "--out", (dir.path() / "episodes").string(), "--cameras",
         "top", "--image", "48x64", "--sim"});
  spawn("policy", "msact-policy",
        {MSACT_POLICY_BINARY, "serve", "--checkpoint", checkpoint.string(), "--threads", "1"});
  spawn("viewer", "msact-viewer",
        {MSACT_VIEWER_BINARY, "--listen", "127.0.0.1:0", "--dataset",
         (dir.path() / "episodes").string()});
  spawn(
      "arms", "msact-arm-bridge",
      {MSACT_ARM_BRIDGE_BINARY, "run", "--bus", "emulated", "--no-ceremonies", "--accept-chunks"});

  LcmNode listener(url, "lcm-fuzz-test");
  listener.Subscribe<service_heartbeat_t>(
      "SERVICE_HEARTBEAT", [&](const service_heartbeat_t& m, const ReceiveInfo&) {
        for (auto& [name, service] : services) {
          if (m.service == service.heartbeat && m.pid == service.pid) {
            service.last_heartbeat_ns = listener.clock().MonotonicNs();
          }
        }
      });
  auto all_beating = [&] {
    for (const auto& [name, service] : services) {
      if (service.last_heartbeat_ns == 0) return false;
    }
    return true;
  };
  const int64_t start_deadline = listener.clock().MonotonicNs() + 60'000'000'000LL;
  while (!all_beating() && listener.clock().MonotonicNs() < start_deadline) listener.HandleFor(50);
  for (const auto& [name, service] : services) {
    ASSERT_GT(service.last_heartbeat_ns, 0) << name << " never sent a heartbeat";
  }
  for (auto& [name, service] : services) service.settled_rss_kb = ResidentKb(service.pid);

  fuzz::MessageMutator mutator(20261216);
  lcm::LCM& lcm = listener.lcm();
  int64_t sent = 0;
  const int64_t fuzz_start = listener.clock().MonotonicNs();
  const int64_t fuzz_end = fuzz_start + static_cast<int64_t>(fuzz_seconds * 1e9);
  int64_t next_check = fuzz_start + 1'000'000'000;
  std::map<std::string, int64_t> peak_rss_kb;
  while (listener.clock().MonotonicNs() < fuzz_end) {
    // Bursts of 50, then LCM for 20 ms: as fast as this host publishes them (frames of up to
    // 600 kB among them), with room for the real traffic (the sim's frames, the heartbeats).
    for (int i = 0; i < 50; ++i) {
      const fuzz::Datagram datagram = mutator.Next();
      lcm.publish(datagram.channel, datagram.bytes.data(),
                  static_cast<unsigned int>(datagram.bytes.size()));
      ++sent;
    }
    listener.HandleFor(20);
    const int64_t now = listener.clock().MonotonicNs();
    if (now < next_check) continue;
    next_check = now + 1'000'000'000;
    for (auto& [name, service] : services) {
      if (!Alive(service.pid)) {
        service.pid = -1;
        FAIL() << name << " died after " << sent << " hostile messages";
      }
      // One missed beat is a loaded CI host; three are a service that stopped handling LCM.
      EXPECT_LT(now - service.last_heartbeat_ns, 3'500'000'000LL)
          << name << ": no heartbeat for " << (now - service.last_heartbeat_ns) / 1e9 << " s";
      peak_rss_kb[name] = std::max(peak_rss_kb[name], ResidentKb(service.pid));
    }
  }
  // Large frames make publishing slow (about 300 a second here): at least 100 a second.
  EXPECT_GT(sent, static_cast<int64_t>(fuzz_seconds * 100)) << "the fuzzer itself stalled";
  for (auto& [name, service] : services) {
    // Bounded: no more than 300 MB above what it held once started (a 4000-joint state or a
    // 600 kB frame is kept at most a few times, never accumulated).
    EXPECT_LT(peak_rss_kb[name] - service.settled_rss_kb, 300 * 1024)
        << name << " grew from " << service.settled_rss_kb / 1024 << " MB to "
        << peak_rss_kb[name] / 1024 << " MB";
    std::printf("%-9s resident %5lld MB settled, %5lld MB peak under %lld hostile messages\n",
                name.c_str(), static_cast<long long>(service.settled_rss_kb / 1024),
                static_cast<long long>(peak_rss_kb[name] / 1024), static_cast<long long>(sent));
    kill(service.pid, SIGTERM);
  }
  for (auto& [name, service] : services) {
    int exit_code = -2;
    for (int i = 0; i < 1000 && exit_code == -2; ++i) {  // 10 s
      exit_code = testing::PollProcess(service.pid);
      if (exit_code == -2) std::this_thread::sleep_for(std::chrono::milliseconds(10));
    }
    EXPECT_EQ(exit_code, 0) << name << " did not exit cleanly within 10 s of SIGTERM";
    if (exit_code != -2) service.pid = -1;
  }
}

}  // namespace
}  // namespace msact
