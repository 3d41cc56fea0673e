// Two hosts on one machine: two network namespaces joined by a veth pair, each with its own
// multicast route, so LCM (ttl=1) crosses the "network" between them exactly as between a
// control PC and a GPU host. The sim runs in one, the policy in the other (both through
// msact-stack's roles); an evaluation episode runs across them; then the link goes down
// mid-run: the sim holds (no commands arrive) and the policy drives it again once the link is
// back. The multicast check of deploy/setup-network passes, and fails while the link is down.
// Needs root (CI runs as root); skipped, saying why, where namespaces cannot be made.
#include <fcntl.h>
#include <gtest/gtest.h>
#include <sched.h>
#include <signal.h>
#include <unistd.h>

#include <cerrno>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <memory>
#include <nlohmann/json.hpp>
#include <sstream>

#include "msact/arm_command_t.hpp"
#include "msact/arm_state_t.hpp"
#include "msact/sim_task_status_t.hpp"
#include "services/common/lcm_node.h"
#include "tests/stack/stack_test_support.h"

namespace msact::stack {
namespace {

namespace fs = std::filesystem;
using msact::testing::ScopedTempDir;
using msact::testing::SpawnProcess;
using msact::testing::WaitProcess;
using testing::Contains;
using testing::RunCaptured;

constexpr int kUdpmBasePort = 60000;
constexpr const char* kIp = "/usr/sbin/ip";
constexpr const char* kAddressA = "10.77.0.1/24";
constexpr const char* kAddressB = "10.77.0.2/24";

// The two "hosts": network namespaces `control_pc` and `gpu_host` with the veth ends `link_a`
// and `link_b`. Names carry the test's pid, so parallel runs never share one. The destructor
// kills whatever still runs inside and deletes both (which deletes the link), however the
// test ended.
class TwoHosts {
 public:
  /// std::nullptr and the reason in `error` when namespaces cannot be made here.
  static std::unique_ptr<TwoHosts> Create(const std::string& scratch, std::string* error) {
    RemoveLeftovers(scratch);
    std::unique_ptr<TwoHosts> hosts(new TwoHosts(scratch));
    const std::string& a = hosts->control_pc_;
    const std::string& b = hosts->gpu_host_;
    const std::vector<std::vector<std::string>> steps = {
        {"netns", "add", a},
        {"netns", "add", b},
        {"link", "add", hosts->link_a_, "netns", a, "type", "veth", "peer", "name", hosts->link_b_,
         "netns", b},
        {"-n", a, "addr", "add", kAddressA, "dev", hosts->link_a_},
        {"-n", b, "addr", "add", kAddressB, "dev", hosts->link_b_},
        {"-n", a, "link", "set", "lo", "up"},
        {"-n", b, "link", "set", "lo", "up"},
        {"-n", a, "link", "set", hosts->link_a_, "up"},
        {"-n", b, "link", "set", hosts->link_b_, "up"},
        {"-n", a, "route", "add", "224.0.0.0/4", "dev", hosts->link_a_},
        {"-n", b, "route", "add", "224.0.0.0/4", "dev", hosts->link_b_},
    };
    for (const auto& step : steps) {
      if (!hosts->Ip(step, error)) return nullptr;
    }
    return hosts;
  }

  ~TwoHosts() {
    for (const std::string& ns : {control_pc_, gpu_host_}) Remove(scratch_, ns);
  }

  const std::string& control_pc() const { return control_pc_; }
  const std::string& gpu_host() const { return gpu_host_; }

  /// The GPU host's end of the link down or up. Bringing it down also drops the routes through
  /// it (the kernel does): up again, the multicast route is put back, as a network manager does.
  void SetLink(bool up) {
    std::string error;
    ASSERT_TRUE(Ip({"-n", gpu_host_, "link", "set", link_b_, up ? "up" : "down"}, &error)) << error;
    if (up) {
      ASSERT_TRUE(Ip({"-n", gpu_host_, "route", "replace", "224.0.0.0/4", "dev", link_b_}, &error))
          << error;
    }
  }

  /// `args` run inside namespace `ns`.
  static std::vector<std::string> In(const std::string& ns, std::vector<std::string> args) {
    args.insert(args.begin(), {kIp, "netns", "exec", ns});
    return args;
  }

 private:
  explicit TwoHosts(std::string scratch)
      : scratch_(std::move(scratch)),
        control_pc_("msact-test-" + std::to_string(getpid()) + "-control-pc"),
        gpu_host_("msact-test-" + std::to_string(getpid()) + "-gpu-host"),
        link_a_("mva" + std::to_string(getpid())),
        link_b_("mvb" + std::to_string(getpid())) {}

  // Runs `ip ARGS`; false with its output in `output` when it fails (the output either way).
  static bool Ip(const std::string& scratch, std::vector<std::string> args, std::string* output) {
    args.insert(args.begin(), kIp);
    const int status = RunCaptured(args, scratch, output);
    if (status != 0) *output = "`ip` failed: " + *output;
    return status == 0;
  }
  bool Ip(std::vector<std::string> args, std::string* output) const {
    return Ip(scratch_, std::move(args), output);
  }

  // Kills whatever runs in namespace `ns` and deletes it.
  static void Remove(const std::string& scratch, const std::string& ns) {
    std::string pids;
    if (Ip(scratch, {"netns", "pids", ns}, &pids)) {
      std::istringstream list(pids);
      for (int pid; list >> pid;) kill(pid, SIGKILL);
    }
    std::string ignored;
    Ip(scratch, {"netns", "del", ns}, &ignored);
  }

  // A test killed outright (a ctest timeout) runs no destructor: its namespaces, named after
  // its pid, are removed by the next run once that pid is gone.
  static void RemoveLeftovers(const std::string& scratch) {
    std::string names;
    if (!Ip(scratch, {"netns", "list"}, &names)) return;
    std::istringstream list(names);
    for (std::string line; std::getline(list, line);) {
      const std::string ns = line.substr(0, line.find(' '));
      int pid = 0;
      if (std::sscanf(ns.c_str(), "msact-test-%d-", &pid) == 1 && kill(pid, 0) != 0 &&
          errno == ESRCH) {
        Remove(scratch, ns);
      }
    }
  }

  std::string scratch_;
  std::string control_pc_, gpu_host_, link_a_, link_b_;
};

// While alive, the calling thread's sockets are made in network namespace `name` (so an LcmNode
// created now listens there); the thread's own namespace is restored at the end.
class EnterNetns {
 public:
  explicit EnterNetns(const std::string& name)
      : original_(open("/proc/thread-self/ns/net", O_RDONLY | O_CLOEXEC)) {
    const int target = open(("/var/run/netns/" + name).c_str(), O_RDONLY | O_CLOEXEC);
    entered_ = original_ >= 0 && target >= 0 && setns(target, CLONE_NEWNET) == 0;
    if (target >= 0) close(target);
  }
  ~EnterNetns() {
    if (entered_) setns(original_, CLONE_NEWNET);
    if (original_ >= 0) close(original_);
  }
  EnterNetns(const EnterNetns&) = delete;
  EnterNetns& operator=(const EnterNetns&) = delete;
  bool entered() const { return entered_; }

 private:
  int original_;
  bool entered_ = false;
};

class TwoHostTest : public ::testing::Test {
 protected:
  TwoHostTest() : temp_("msact_two_host") {
    // ttl=1: the packets must cross the link (ttl=0 would keep them in their namespace).
    url_ = msact::testing::UniqueUdpmUrl(kUdpmBasePort);
    url_.replace(url_.find("ttl=0"), 5, "ttl=1&recv_buf_size=16777216");
  }

  void SetUp() override {
    if (geteuid() != 0) GTEST_SKIP() << "needs root to create network namespaces";
    std::string error;
    hosts_ = TwoHosts::Create(temp_ / "ip.txt", &error);
    if (!hosts_) GTEST_SKIP() << "network namespaces are not available here: " << error;
    // deploy/setup-network finds msact-stack in this build.
    setenv("MSACT_BUILD_DIR", MSACT_BUILD_DIR, 1);
  }

  ScopedTempDir temp_;
  std::string url_;
  std::unique_ptr<TwoHosts> hosts_;
  std::string output_;
};

TEST_F(TwoHostTest, MulticastCheckPassesAndFailsWhileTheLinkIsDown) {
  const std::string setup_network = std::string(MSACT_SOURCE_DIR) + "/deploy/setup-network";
  const pid_t listener = SpawnProcess(TwoHosts::In(
      hosts_->gpu_host(), {setup_network, "--listen", "--lcm-url", url_, "--timeout", "120s"}));
  ASSERT_GT(listener, 0);
  const auto check = [&](const std::string& timeout_s) {
    return RunCaptured(TwoHosts::In(hosts_->control_pc(), {setup_network, "--check", "--lcm-url",
                                                           url_, "--timeout", timeout_s}),
                       temp_ / "check.txt", &output_);
  };
  EXPECT_EQ(check("20s"), 0) << output_;
  EXPECT_TRUE(Contains(output_, "PASS")) << output_;
  EXPECT_TRUE(Contains(output_, "raw 480x640 RGB frame (900 KiB): 20/20 answered")) << output_;

  hosts_->SetLink(false);
  EXPECT_EQ(check("3s"), 1) << output_;
  EXPECT_TRUE(Contains(output_, "FAIL")) << output_;
  EXPECT_TRUE(Contains(output_, "answered by: nobody")) << output_;

  hosts_->SetLink(true);
  EXPECT_EQ(check("20s"), 0) << output_;
  kill(listener, SIGTERM);
  EXPECT_EQ(WaitProcess(listener), 0);
}

// What the control PC saw of the sim and the policy over one stretch of time.
struct Window {
  int commands = 0;        ///< ALOHA_COMMAND received
  int64_t ticks = 0;       ///< sim ticks that passed
  int64_t held_ticks = 0;  ///< of which the sim held (no valid command)
  int policy_heartbeats = 0;
  int8_t last_status = -1;  ///< ALOHA_STATE status at the end
  std::string Describe() const {
    return std::to_string(commands) + " commands, " + std::to_string(held_ticks) + " of " +
           std::to_string(ticks) + " ticks held, " + std::to_string(policy_heartbeats) +
           " policy heartbeats, status " + std::to_string(last_status);
  }
  /// The policy drives the sim: commands arrive, and most ticks are answered.
  bool Driven() const { return commands >= 10 && ticks >= 20 && held_ticks * 2 < ticks; }
};

// Listens on the control PC's side of the link.
class ControlPcObserver {
 public:
  explicit ControlPcObserver(const std::string& url) : node_(url, "msact-two-host-test") {
    node_.Subscribe<arm_command_t>(
        "ALOHA_COMMAND", [this](const arm_command_t&, const ReceiveInfo&) { ++window_.commands; },
        200);
    node_.Subscribe<arm_state_t>("ALOHA_STATE", [this](const arm_state_t& m, const ReceiveInfo&) {
      window_.last_status = m.status;
    });
    node_.Subscribe<sim_task_status_t>("SIM_TASK_STATUS",
                                       [this](const sim_task_status_t& m, const ReceiveInfo&) {
                                         last_tick_ = m.tick;
                                         last_held_ = m.held_ticks;
                                       });
    node_.Subscribe<service_heartbeat_t>("SERVICE_HEARTBEAT",
                                         [this](const service_heartbeat_t& m, const ReceiveInfo&) {
                                           if (m.service == "msact-policy")
                                             ++window_.policy_heartbeats;
                                         });
  }

  Window Observe(double seconds) {
    node_.Drain();
    const int64_t tick = last_tick_, held = last_held_;
    window_ = Window{};
    const int64_t end_ns = node_.clock().MonotonicNs() + static_cast<int64_t>(seconds * 1e9);
    while (node_.clock().MonotonicNs() < end_ns) node_.HandleFor(20);
    window_.ticks = last_tick_ - tick;
    window_.held_ticks = last_held_ - held;
    return window_;
  }
  /// Observes 1 s windows until one satisfies `done`, for up to `timeout_s`; the last window.
  Window ObserveUntil(const std::function<bool(const Window&)>& done, double timeout_s) {
    Window window;
    for (double waited = 0; waited < timeout_s; waited += 1) {
      window = Observe(1);
      if (done(window)) break;
    }
    return window;
  }

 private:
  LcmNode node_;
  Window window_;
  int64_t last_tick_ = 0, last_held_ = 0;
};

TEST_F(TwoHostTest, EvalEpisodeAcrossHostsThenTheSimHoldsWhileTheLinkIsDownAndRecovers) {
  // The shipped stack file, unchanged: its variables fit it to the tiny checkpoint.
  testing::FitSimEvalToTinyCheckpoint(temp_.path(), MSACT_SIM_BINARY, MSACT_POLICY_BINARY);
  if (HasFailure()) return;
  const std::string gpu_run = temp_ / "gpu-host", pc_run = temp_ / "control-pc";

  // The GPU host: the shipped sim-eval stack, its gpu-host role (the policy).
  const pid_t policy_stack = SpawnProcess(
      TwoHosts::In(hosts_->gpu_host(), {MSACT_STACK_BINARY, "up", "sim-eval", "--role", "gpu-host",
                                        "--run-dir", gpu_run, "--lcm-url", url_}));
  ASSERT_GT(policy_stack, 0);

  // An evaluation episode on the control PC, answered across the link.
  const std::string eval_json = temp_ / "eval.json";
  ASSERT_EQ(RunCaptured(TwoHosts::In(hosts_->control_pc(), {MSACT_SIM_BINARY,
                                                            "eval",
                                                            "--lcm-url",
                                                            url_,
                                                            "--task",
                                                            "transfer_cube",
                                                            "--episodes",
                                                            "1",
                                                            "--episode-ticks",
                                                            "40",
                                                            "--cameras",
                                                            "top",
                                                            "--image",
                                                            "48x64",
                                                            "--json",
                                                            eval_json,
                                                            "--wait-for-policy",
                                                            "90s",
                                                            "--log-level",
                                                            "warn"}),
                        temp_ / "eval.txt", &output_),
            0)
      << output_;
  std::ifstream report_file(eval_json);
  ASSERT_TRUE(report_file.good());
  const auto report = nlohmann::json::parse(report_file);
  EXPECT_EQ(report["per_episode"][0]["ticks"], 40);
  EXPECT_EQ(report["per_episode"][0]["answered_ticks"], 40) << "a tick went unanswered";

  // The control PC's role: the sim in realtime mode, as the real arm side would run.
  const pid_t sim_stack = SpawnProcess(
      TwoHosts::In(hosts_->control_pc(), {MSACT_STACK_BINARY, "up", "sim-eval", "--role",
                                          "control-pc", "--run-dir", pc_run, "--lcm-url", url_}));
  ASSERT_GT(sim_stack, 0);
  {
    const EnterNetns inside(hosts_->control_pc());
    ASSERT_TRUE(inside.entered());
    ControlPcObserver observer(url_);
    const Window driven = observer.ObserveUntil([](const Window& w) { return w.Driven(); }, 60);
    std::printf("link up:     %s\n", driven.Describe().c_str());
    ASSERT_TRUE(driven.Driven()) << driven.Describe();

    hosts_->SetLink(false);
    observer.Observe(0.5);  // what was in flight
    const Window cut = observer.Observe(2);
    std::printf("link down:   %s\n", cut.Describe().c_str());
    EXPECT_EQ(cut.commands, 0) << cut.Describe();
    EXPECT_EQ(cut.policy_heartbeats, 0) << cut.Describe();
    EXPECT_GE(cut.ticks, 20) << "the sim kept its 50 Hz: " << cut.Describe();
    EXPECT_EQ(cut.held_ticks, cut.ticks) << "every tick held: " << cut.Describe();
    EXPECT_EQ(+cut.last_status, +arm_state_t::STATUS_HOLDING) << cut.Describe();

    hosts_->SetLink(true);
    const Window back = observer.ObserveUntil(
        [](const Window& w) { return w.Driven() && w.policy_heartbeats > 0; }, 30);
    std::printf("link back:   %s\n", back.Describe().c_str());
    EXPECT_TRUE(back.Driven()) << back.Describe();
    EXPECT_GT(back.policy_heartbeats, 0) << back.Describe();
  }

  for (const auto& [ns, run_dir] : {std::make_pair(hosts_->control_pc(), pc_run),
                                    std::make_pair(hosts_->gpu_host(), gpu_run)}) {
    EXPECT_EQ(RunCaptured(
                  TwoHosts::In(ns, {MSACT_STACK_BINARY, "down", "sim-eval", "--run-dir", run_dir}),
                  temp_ / "down.txt", &output_),
              0)
        << output_;
    EXPECT_TRUE(Contains(output_, "sim-eval is down")) << output_;
  }
  EXPECT_EQ(WaitProcess(sim_stack), 0);
  EXPECT_EQ(WaitProcess(policy_stack), 0);
}

}  // namespace
}  // namespace msact::stack
