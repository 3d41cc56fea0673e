#include "services/stack/supervisor.h"

#include <gtest/gtest.h>
#include <signal.h>

#include <algorithm>
#include <map>
#include <set>
#include <stdexcept>

namespace msact::stack {
namespace {

constexpr const char* kHost = "control-pc-1";

// Processes that exist only in the test: started, signalled and ended on command.
class FakeProcesses final : public ProcessControl {
 public:
  int Start(const ServiceSpec& service) override {
    if (unstartable.count(service.name) > 0) throw std::runtime_error("no such file");
    const int pid = next_pid_++;
    alive_[pid] = service.name;
    starts.emplace_back(service.name, pid);
    return pid;
  }
  void SignalGroup(int pgid, int signal) override {
    if (alive_.count(pgid) == 0) return;
    signals.emplace_back(alive_[pgid], signal);
    if (signal == SIGKILL || (signal == SIGTERM && ignores_sigterm.count(alive_[pgid]) == 0)) {
      End(pgid, signal == SIGKILL ? ExitStatus{0, SIGKILL} : ExitStatus{0, 0});
    }
  }
  bool GroupAlive(int pgid) override { return alive_.count(pgid) > 0; }
  std::vector<std::pair<int, ExitStatus>> ReapExited() override {
    std::vector<std::pair<int, ExitStatus>> out;
    out.swap(exited_);
    return out;
  }

  /// The process `pid` ends as `status`.
  void End(int pid, ExitStatus status) {
    alive_.erase(pid);
    exited_.emplace_back(pid, status);
  }
  int PidOf(const std::string& name) const {
    for (const auto& [pid, n] : alive_) {
      if (n == name) return pid;
    }
    return -1;
  }
  int StartsOf(const std::string& name) const {
    return static_cast<int>(std::count_if(starts.begin(), starts.end(),
                                          [&](const auto& s) { return s.first == name; }));
  }

  std::vector<std::pair<std::string, int>> starts;   ///< (service, pid) in start order
  std::vector<std::pair<std::string, int>> signals;  ///< (service, signal) in order
  std::set<std::string> ignores_sigterm;
  std::set<std::string> unstartable;

 private:
  int next_pid_ = 1000;
  std::map<int, std::string> alive_;
  std::vector<std::pair<int, ExitStatus>> exited_;
};

ServiceSpec Service(const std::string& name, HostRole role = HostRole::kAny,
                    std::vector<std::string> after = {}) {
  ServiceSpec s;
  s.name = name;
  s.argv = {"msact-" + name, "run"};
  s.role = role;
  s.heartbeat = "msact-" + name;
  s.after = std::move(after);
  s.stop_timeout_ms = 2000;
  return s;
}

class StackSupervisorTest : public ::testing::Test {
 protected:
  void Create(std::vector<ServiceSpec> services, std::optional<HostRole> role = std::nullopt) {
    stack_.name = "test";
    stack_.services = std::move(services);
    SupervisorConfig config;
    config.host = kHost;
    config.heartbeat_timeout_ms = 10'000;
    config.heartbeat_silence_ms = 5'000;
    config.backoff = {500, 4000, 30'000};
    config.log_dir = "/run/logs";
    dut_ = std::make_unique<Supervisor>(
        config, stack_, ServicesForRole(stack_, role), &processes_, &clock_,
        [this](const std::string& line) { reports_.push_back(line); });
  }
  void Beat(const std::string& name, int pid, const std::string& host = kHost,
            int8_t state = service_heartbeat_t::STATE_RUNNING) {
    service_heartbeat_t heartbeat{};
    heartbeat.service = "msact-" + name;
    heartbeat.host = host;
    heartbeat.pid = pid;
    heartbeat.state = state;
    dut_->OnHeartbeat(heartbeat);
  }
  void AdvanceMs(int64_t ms) {
    // Poll every 100 ms, as the real loop does.
    for (int64_t t = 0; t < ms; t += 100) {
      clock_.AdvanceNs(100'000'000);
      dut_->Poll();
    }
  }
  bool Reported(const std::string& text) const {
    return std::any_of(reports_.begin(), reports_.end(),
                       [&](const std::string& r) { return r.find(text) != std::string::npos; });
  }
  std::string AllReports() const {
    std::string out;
    for (const auto& r : reports_) out += r + "\n";
    return out;
  }

  FakeClock clock_;
  FakeProcesses processes_;
  StackSpec stack_;
  std::vector<std::string> reports_;
  std::unique_ptr<Supervisor> dut_;
};

TEST_F(StackSupervisorTest, StartsEveryServiceAndReportsTheirHeartbeats) {
  Create({Service("sim"), Service("policy")});
  dut_->Poll();
  ASSERT_EQ(processes_.starts.size(), 2u);
  EXPECT_EQ(processes_.starts[0].first, "sim");
  EXPECT_TRUE(Reported("sim: started (pid 1000): msact-sim run"));
  EXPECT_FALSE(dut_->startup_done());
  AdvanceMs(500);
  Beat("sim", processes_.PidOf("sim"));
  EXPECT_TRUE(Reported("sim: heartbeat RUNNING after 0.5 s"));
  Beat("policy", processes_.PidOf("policy"));
  dut_->Poll();
  EXPECT_TRUE(dut_->startup_done());
  EXPECT_TRUE(dut_->startup_missing().empty());
  EXPECT_TRUE(Reported("startup: 2 of 2 services report heartbeats")) << AllReports();
  EXPECT_EQ(dut_->Problems(), "");
}

TEST_F(StackSupervisorTest, OnlyTheRunningChildsOwnHeartbeatCounts) {
  Create({Service("sim")});
  dut_->Poll();
  const int pid = processes_.PidOf("sim");
  Beat("sim", pid + 1);            // another process of that name
  Beat("sim", pid, "gpu-host-1");  // the same pid on another host
  dut_->Poll();
  EXPECT_FALSE(dut_->startup_done());
  EXPECT_EQ(dut_->Problems(), "sim: no heartbeat");
  Beat("sim", pid);
  dut_->Poll();
  EXPECT_TRUE(dut_->startup_done());
}

TEST_F(StackSupervisorTest, ReportsAServiceWithoutHeartbeatAfterTheTimeout) {
  Create({Service("sim"), Service("policy")});
  dut_->Poll();
  Beat("sim", processes_.PidOf("sim"));
  AdvanceMs(9'900);
  EXPECT_FALSE(dut_->startup_done());
  AdvanceMs(200);
  EXPECT_TRUE(dut_->startup_done());
  EXPECT_EQ(dut_->startup_missing(), (std::vector<std::string>{"policy"}));
  EXPECT_TRUE(
      Reported("policy: NO HEARTBEAT (msact-policy) within 10.0 s of its start (log: "
               "/run/logs/policy.log)"));
  EXPECT_TRUE(Reported("startup: 1 of 2 services report heartbeats; missing: policy"));
}

TEST_F(StackSupervisorTest, RestartsAnExitedServiceWithBackoffAndReportsIt) {
  Create({Service("sim")});
  dut_->Poll();
  Beat("sim", processes_.PidOf("sim"));
  AdvanceMs(2000);
  processes_.End(processes_.PidOf("sim"), ExitStatus{0, SIGKILL});
  dut_->Poll();
  EXPECT_TRUE(
      Reported("sim: exited (killed by signal 9 (Killed)) after 2.0 s; restart 1 in "
               "0.5 s (log: /run/logs/sim.log)"))
      << AllReports();
  EXPECT_EQ(dut_->Problems(), "sim: restarting");
  AdvanceMs(400);
  EXPECT_EQ(processes_.StartsOf("sim"), 1) << "not before the backoff delay";
  AdvanceMs(200);
  ASSERT_EQ(processes_.StartsOf("sim"), 2);
  EXPECT_TRUE(Reported("sim: restarted (pid 1001)"));
  Beat("sim", 1000);  // the old process: must not count
  Beat("sim", 1001);
  EXPECT_TRUE(Reported("sim: heartbeat RUNNING again after restart 1")) << AllReports();
  EXPECT_EQ(dut_->statuses()[0].restarts, 1);

  // A second quick failure waits twice as long.
  processes_.End(1001, ExitStatus{3, 0});
  dut_->Poll();
  EXPECT_TRUE(Reported("sim: exited (exit code 3) after 0.1 s; restart 2 in 1.0 s"));
  AdvanceMs(900);
  EXPECT_EQ(processes_.StartsOf("sim"), 2);
  AdvanceMs(200);
  EXPECT_EQ(processes_.StartsOf("sim"), 3);
}

TEST_F(StackSupervisorTest, RestartPolicyDecidesWhetherAnExitIsRestarted) {
  ServiceSpec job = Service("job");
  job.restart = RestartPolicy::kOnFailure;
  ServiceSpec once = Service("once");
  once.restart = RestartPolicy::kNever;
  Create({Service("always"), job, once});
  dut_->Poll();
  for (const char* name : {"always", "job", "once"}) {
    processes_.End(processes_.PidOf(name), ExitStatus{0, 0});
  }
  dut_->Poll();
  AdvanceMs(1000);
  EXPECT_EQ(processes_.StartsOf("always"), 2);
  EXPECT_EQ(processes_.StartsOf("job"), 1);
  EXPECT_EQ(processes_.StartsOf("once"), 1);
  EXPECT_TRUE(
      Reported("job: exited (exit code 0) after 0.0 s; not restarted (restart = "
               "on-failure)"));
  EXPECT_EQ(dut_->Problems(), "always: no heartbeat") << "a clean exit is no problem";
  EXPECT_TRUE(dut_->statuses()[1].finished);
  EXPECT_TRUE(dut_->statuses()[2].finished);
  EXPECT_FALSE(dut_->statuses()[0].finished) << "restarted: not done";

  processes_.End(processes_.PidOf("always"), ExitStatus{0, 0});
  dut_->Poll();
  EXPECT_EQ(dut_->statuses()[2].phase, "exited");
  // on-failure does restart a failure.
  Create({job});
  dut_->Poll();
  processes_.End(processes_.PidOf("job"), ExitStatus{1, 0});
  AdvanceMs(600);
  EXPECT_EQ(processes_.StartsOf("job"), 3);  // 1 + 1 above, + this restart
}

TEST_F(StackSupervisorTest, AServiceThatCannotStartIsRetriedWithBackoff) {
  processes_.unstartable.insert("sim");
  Create({Service("sim")});
  dut_->Poll();
  EXPECT_TRUE(Reported("sim: cannot start: no such file"));
  EXPECT_TRUE(Reported("sim: exited (exit code 127) after 0.0 s; restart 1 in 0.5 s"));
  processes_.unstartable.clear();
  AdvanceMs(600);
  EXPECT_EQ(processes_.StartsOf("sim"), 1);
}

TEST_F(StackSupervisorTest, AfterWaitsForTheDependencysHeartbeat) {
  Create({Service("sim"), Service("recorder"), Service("teleop", HostRole::kAny, {"recorder"})});
  dut_->Poll();
  EXPECT_EQ(processes_.StartsOf("teleop"), 0);
  AdvanceMs(1000);
  EXPECT_EQ(processes_.StartsOf("teleop"), 0);
  Beat("recorder", processes_.PidOf("recorder"));
  dut_->Poll();
  EXPECT_EQ(processes_.StartsOf("teleop"), 1);
  EXPECT_FALSE(Reported("although"));
}

TEST_F(StackSupervisorTest, AfterStartsAnywayOnceTheDependencyTimedOut) {
  Create({Service("recorder"), Service("teleop", HostRole::kAny, {"recorder"})});
  dut_->Poll();
  AdvanceMs(10'100);
  EXPECT_EQ(processes_.StartsOf("teleop"), 1);
  EXPECT_TRUE(Reported("teleop: starting although recorder has not published a heartbeat"));
}

TEST_F(StackSupervisorTest, AfterAServiceOfAnotherHostWaitsForItsHeartbeatFromAnyHost) {
  Create({Service("sim", HostRole::kControlPc), Service("policy", HostRole::kGpuHost, {"sim"})},
         HostRole::kGpuHost);
  dut_->Poll();
  ASSERT_TRUE(processes_.starts.empty());
  Beat("sim", 42, "control-pc-2");
  dut_->Poll();
  ASSERT_EQ(processes_.starts.size(), 1u);
  EXPECT_EQ(processes_.starts[0].first, "policy");
}

TEST_F(StackSupervisorTest, ReportsHeartbeatSilenceAndItsEndAndStateChanges) {
  Create({Service("sim")});
  dut_->Poll();
  const int pid = processes_.PidOf("sim");
  Beat("sim", pid);
  AdvanceMs(5'100);
  EXPECT_TRUE(Reported("sim: heartbeat silent for 5.0 s (still running)")) << AllReports();
  EXPECT_EQ(dut_->Problems(), "sim: no heartbeat");
  Beat("sim", pid);
  EXPECT_TRUE(Reported("sim: heartbeat back after 5.1 s of silence"));
  Beat("sim", pid, kHost, service_heartbeat_t::STATE_DEGRADED);
  EXPECT_TRUE(Reported("sim: RUNNING -> DEGRADED"));
}

TEST_F(StackSupervisorTest, StopsLastStartedFirstAndKillsWhatIgnoresSigterm) {
  Create({Service("cameras"), Service("arms"), Service("policy")});
  dut_->Poll();
  processes_.ignores_sigterm.insert("arms");
  dut_->RequestStop();
  dut_->Poll();
  dut_->Poll();
  // policy went at once; arms got SIGTERM and hold out; cameras wait their turn.
  ASSERT_GE(processes_.signals.size(), 2u);
  EXPECT_EQ(processes_.signals[0], std::make_pair(std::string("policy"), SIGTERM));
  EXPECT_EQ(processes_.signals[1], std::make_pair(std::string("arms"), SIGTERM));
  EXPECT_EQ(processes_.signals.size(), 2u);
  EXPECT_TRUE(Reported("policy: stopped (exit code 0)"));
  AdvanceMs(1900);
  EXPECT_FALSE(dut_->stopped());
  EXPECT_EQ(processes_.PidOf("cameras") > 0, true) << "cameras wait for the arms";
  AdvanceMs(300);
  EXPECT_TRUE(Reported("arms: still running 2.0 s after SIGTERM: SIGKILL")) << AllReports();
  AdvanceMs(200);
  EXPECT_TRUE(dut_->stopped()) << AllReports();
  EXPECT_EQ(processes_.signals.back(), std::make_pair(std::string("cameras"), SIGTERM));
  EXPECT_EQ(processes_.PidOf("cameras"), -1);
}

TEST_F(StackSupervisorTest, StopCancelsPendingStartsAndRestarts) {
  Create({Service("sim"), Service("teleop", HostRole::kAny, {"sim"})});
  dut_->Poll();
  processes_.End(processes_.PidOf("sim"), ExitStatus{1, 0});
  dut_->Poll();  // restart pending; teleop still waiting
  dut_->RequestStop();
  AdvanceMs(2000);
  EXPECT_TRUE(dut_->stopped());
  EXPECT_EQ(processes_.StartsOf("sim"), 1);
  EXPECT_EQ(processes_.StartsOf("teleop"), 0);
}

TEST_F(StackSupervisorTest, ExitStatusDescribesItself) {
  EXPECT_EQ((ExitStatus{2, 0}).Describe(), "exit code 2");
  EXPECT_EQ((ExitStatus{0, SIGTERM}).Describe(), "killed by signal 15 (Terminated)");
  EXPECT_FALSE((ExitStatus{0, 0}).failed());
  EXPECT_TRUE((ExitStatus{0, SIGKILL}).failed());
}

}  // namespace
}  // namespace msact::stack
