#include "services/stack/supervisor.h"

#include <signal.h>

#include <cstdio>
#include <cstring>

#include "services/stack/command_line.h"
#include "services/stack/stack_status.h"

namespace msact::stack {
namespace {

constexpr int64_t kNsPerMs = 1'000'000;

std::string Seconds(double s) {
  char text[32];
  std::snprintf(text, sizeof(text), "%.1f s", s);
  return text;
}

}  // namespace

std::string ExitStatus::Describe() const {
  if (signal != 0) {
    return "killed by signal " + std::to_string(signal) + " (" + strsignal(signal) + ")";
  }
  return "exit code " + std::to_string(exit_code);
}

Supervisor::Supervisor(const SupervisorConfig& config, const StackSpec& stack,
                       std::vector<ServiceSpec> local, ProcessControl* process, Clock* clock,
                       Report report)
    : config_(config),
      stack_(stack),
      process_(process),
      clock_(clock),
      report_(std::move(report)),
      created_ns_(clock->MonotonicNs()) {
  for (ServiceSpec& spec : local) {
    services_.emplace_back(std::move(spec), config.backoff);
  }
}

double Supervisor::SecondsSince(int64_t since_ns, int64_t now_ns) const {
  return static_cast<double>(now_ns - since_ns) / 1e9;
}

Supervisor::Service* Supervisor::FindByPid(int pid) {
  for (Service& s : services_) {
    if (s.pid == pid) return &s;
  }
  return nullptr;
}

void Supervisor::OnHeartbeat(const service_heartbeat_t& heartbeat) {
  heard_.insert(heartbeat.service);
  const int64_t now_ns = clock_->MonotonicNs();
  for (Service& s : services_) {
    if (s.phase != Phase::kRunning || s.spec.heartbeat != heartbeat.service ||
        heartbeat.host != config_.host || heartbeat.pid != s.pid) {
      continue;
    }
    const std::string& name = s.spec.name;
    if (!s.heartbeat) {
      const std::string since = Seconds(SecondsSince(s.started_ns, now_ns));
      report_(name + ": heartbeat " + HeartbeatStateName(heartbeat.state) +
              (s.restarts == 0 ? " after " + since
                               : " again after restart " + std::to_string(s.restarts) + " (" +
                                     since + " after its start)"));
    } else if (s.silent) {
      report_(name + ": heartbeat back after " +
              Seconds(SecondsSince(s.last_heartbeat_ns, now_ns)) + " of silence");
    } else if (heartbeat.state != s.last_state) {
      report_(name + ": " + HeartbeatStateName(s.last_state) + " -> " +
              HeartbeatStateName(heartbeat.state) +
              (heartbeat.state_detail.empty() ? "" : ": " + heartbeat.state_detail));
    }
    s.heartbeat = true;
    s.ever_heartbeat = true;
    s.settled = true;
    s.silent = false;
    s.last_state = heartbeat.state;
    s.last_heartbeat_ns = now_ns;
  }
}

void Supervisor::Start(Service* service, int64_t now_ns) {
  const std::string& name = service->spec.name;
  service->started_ns = now_ns;
  service->heartbeat = false;
  service->silent = false;
  service->last_state = -1;
  try {
    service->pid = process_->Start(service->spec);
  } catch (const std::exception& error) {
    report_(name + ": cannot start: " + error.what());
    service->pid = -1;
    service->phase = Phase::kRunning;  // so that OnExit schedules the retry
    OnExit(service, ExitStatus{127, 0}, now_ns);
    return;
  }
  service->phase = Phase::kRunning;
  if (service->spec.heartbeat.empty()) service->settled = true;
  report_(name + ": " + (service->restarts == 0 ? "started" : "restarted") + " (pid " +
          std::to_string(service->pid) + "): " + JoinCommandLine(service->spec.argv));
}

void Supervisor::OnExit(Service* service, const ExitStatus& status, int64_t now_ns) {
  service->exit = status;
  if (service->phase == Phase::kStopping) {
    service->leader_exited = true;
    return;
  }
  const std::string& name = service->spec.name;
  const double ran_s = SecondsSince(service->started_ns, now_ns);
  if (service->pid > 0) {
    // Whatever the leader left behind in its group goes with it, so a restart starts clean.
    process_->SignalGroup(service->pid, SIGKILL);
  }
  service->pid = -1;
  service->heartbeat = false;
  const RestartPolicy policy = service->spec.restart;
  const bool restart = !stopping_ && (policy == RestartPolicy::kAlways ||
                                      (policy == RestartPolicy::kOnFailure && status.failed()));
  std::string line = name + ": exited (" + status.Describe() + ") after " + Seconds(ran_s);
  if (!restart) {
    service->phase = Phase::kExited;
    service->settled = true;
    report_(line + "; not restarted (restart = " + RestartPolicyName(policy) + ")");
    return;
  }
  const int64_t delay_ms = service->backoff.NextDelayMs(static_cast<int64_t>(ran_s * 1000));
  ++service->restarts;
  service->phase = Phase::kRestartPending;
  service->restart_at_ns = now_ns + delay_ms * kNsPerMs;
  report_(line + "; restart " + std::to_string(service->restarts) + " in " +
          Seconds(static_cast<double>(delay_ms) / 1000) + " (log: " + config_.log_dir + "/" + name +
          ".log)");
}

bool Supervisor::DependenciesReady(const Service& service, int64_t now_ns) {
  std::vector<std::string> unheard;  // reported only once the service actually starts
  for (const std::string& dependency : service.spec.after) {
    const Service* local = nullptr;
    for (const Service& s : services_) {
      if (s.spec.name == dependency) local = &s;
    }
    if (local != nullptr) {
      if (!local->settled) return false;
      if (!local->ever_heartbeat && !local->spec.heartbeat.empty()) unheard.push_back(dependency);
      continue;
    }
    // A service of another role: wait for its heartbeat from any host, up to the timeout.
    std::string heartbeat;
    for (const ServiceSpec& s : stack_.services) {
      if (s.name == dependency) heartbeat = s.heartbeat;
    }
    if (heartbeat.empty() || heard_.count(heartbeat) > 0) continue;
    if (now_ns - created_ns_ < config_.heartbeat_timeout_ms * kNsPerMs) return false;
    unheard.push_back(dependency + " (another host)");
  }
  for (const std::string& dependency : unheard) {
    report_(service.spec.name + ": starting although " + dependency +
            " has not published a heartbeat");
  }
  return true;
}

void Supervisor::CheckHeartbeatDeadlines(Service* service, int64_t now_ns) {
  if (service->phase != Phase::kRunning || service->spec.heartbeat.empty()) return;
  const std::string& name = service->spec.name;
  if (!service->heartbeat) {
    if (!service->settled &&
        now_ns - service->started_ns >= config_.heartbeat_timeout_ms * kNsPerMs) {
      service->settled = true;
      report_(name + ": NO HEARTBEAT (" + service->spec.heartbeat + ") within " +
              Seconds(static_cast<double>(config_.heartbeat_timeout_ms) / 1000) +
              " of its start (log: " + config_.log_dir + "/" + name + ".log)");
    }
    return;
  }
  if (!service->silent &&
      now_ns - service->last_heartbeat_ns >= config_.heartbeat_silence_ms * kNsPerMs) {
    service->silent = true;
    report_(name + ": heartbeat silent for " +
            Seconds(SecondsSince(service->last_heartbeat_ns, now_ns)) + " (still running)");
  }
}

void Supervisor::CheckStartupDone() {
  if (startup_done_) return;
  for (const Service& s : services_) {
    if (!s.settled) return;
  }
  startup_done_ = true;
  int beating = 0;
  for (const Service& s : services_) {
    if (s.ever_heartbeat || s.spec.heartbeat.empty()) {
      ++beating;
    } else {
      startup_missing_.push_back(s.spec.name);
    }
  }
  std::string line = "startup: " + std::to_string(beating) + " of " +
                     std::to_string(services_.size()) + " services report heartbeats";
  if (!startup_missing_.empty()) {
    line += "; missing:";
    for (const std::string& name : startup_missing_) line += " " + name;
  }
  report_(line);
}

void Supervisor::Poll() {
  const int64_t now_ns = clock_->MonotonicNs();
  for (const auto& [pid, status] : process_->ReapExited()) {
    if (Service* s = FindByPid(pid)) OnExit(s, status, now_ns);
  }
  if (stopping_) {
    AdvanceStop(now_ns);
    return;
  }
  for (Service& s : services_) {
    if (s.phase == Phase::kWaiting && DependenciesReady(s, now_ns)) Start(&s, now_ns);
    if (s.phase == Phase::kRestartPending && now_ns >= s.restart_at_ns) Start(&s, now_ns);
    CheckHeartbeatDeadlines(&s, now_ns);
  }
  CheckStartupDone();
}

void Supervisor::RequestStop() {
  if (stopping_) return;
  stopping_ = true;
  stop_index_ = 0;
  report_("stopping " + std::to_string(services_.size()) + " services, last started first");
  for (Service& s : services_) {
    if (s.phase == Phase::kRunning) {
      s.phase = Phase::kStopping;
    } else if (s.phase != Phase::kExited) {
      s.phase = Phase::kExited;  // waiting or between restarts: nothing to stop
    }
  }
}

void Supervisor::AdvanceStop(int64_t now_ns) {
  while (stop_index_ < services_.size()) {
    Service& s = services_[services_.size() - 1 - stop_index_];
    if (s.phase != Phase::kStopping) {
      ++stop_index_;
      continue;
    }
    const std::string& name = s.spec.name;
    if (!s.signalled) {
      s.signalled = true;
      s.stop_deadline_ns = now_ns + s.spec.stop_timeout_ms * kNsPerMs;
      process_->SignalGroup(s.pid, SIGTERM);
      report_(name + ": SIGTERM (pid " + std::to_string(s.pid) + ")");
    }
    const bool gone = s.leader_exited && !process_->GroupAlive(s.pid);
    if (gone) {
      const int64_t signalled_ns = s.stop_deadline_ns - s.spec.stop_timeout_ms * kNsPerMs;
      report_(name + ": stopped (" + s.exit.Describe() + ") in " +
              Seconds(SecondsSince(signalled_ns, now_ns)));
    } else if (!s.killed && now_ns >= s.stop_deadline_ns) {
      s.killed = true;
      process_->SignalGroup(s.pid, SIGKILL);
      report_(name + ": still running " +
              Seconds(static_cast<double>(s.spec.stop_timeout_ms) / 1000) +
              " after SIGTERM: SIGKILL");
      return;
    } else if (s.killed && now_ns >= s.stop_deadline_ns + config_.kill_wait_ms * kNsPerMs) {
      report_(name + ": process group " + std::to_string(s.pid) +
              " survived SIGKILL; giving up on it");
    } else {
      return;  // wait for it
    }
    s.phase = Phase::kExited;
    s.pid = -1;
    ++stop_index_;
  }
}

bool Supervisor::stopped() const { return stopping_ && stop_index_ >= services_.size(); }

std::vector<SupervisedStatus> Supervisor::statuses() const {
  static const char* const kPhaseNames[] = {"waiting", "running", "restart-pending", "stopping",
                                            "exited"};
  std::vector<SupervisedStatus> out;
  for (const Service& s : services_) {
    out.push_back({s.spec.name, s.restarts, kPhaseNames[static_cast<int>(s.phase)],
                   s.phase == Phase::kExited && !s.exit.failed() && !stopping_});
  }
  return out;
}

std::string Supervisor::Problems() const {
  std::string out;
  auto add = [&out](const std::string& text) { out += (out.empty() ? "" : "; ") + text; };
  for (const Service& s : services_) {
    switch (s.phase) {
      case Phase::kWaiting:
        add(s.spec.name + ": waiting to start");
        break;
      case Phase::kRestartPending:
        add(s.spec.name + ": restarting");
        break;
      case Phase::kRunning:
        if (!s.spec.heartbeat.empty() && (!s.heartbeat || s.silent)) {
          add(s.spec.name + ": no heartbeat");
        }
        break;
      case Phase::kExited:
        if (s.exit.failed()) add(s.spec.name + ": exited, " + s.exit.Describe());
        break;
      case Phase::kStopping:
        break;
    }
  }
  return out;
}

}  // namespace msact::stack
