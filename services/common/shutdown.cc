#include "services/common/shutdown.h"

#include <csignal>

namespace msact {
namespace {

// The one global this library keeps: a signal handler can reach nothing else.
volatile std::sig_atomic_t g_shutdown_requested = 0;

void OnSignal(int signal) {
  if (g_shutdown_requested) std::signal(signal, SIG_DFL);
  g_shutdown_requested = 1;
}

}  // namespace

void InstallShutdownHandlers() {
  struct sigaction action {};
  action.sa_handler = OnSignal;
  sigemptyset(&action.sa_mask);
  action.sa_flags = 0;  // no SA_RESTART: blocking calls return EINTR and loops notice the flag
  sigaction(SIGINT, &action, nullptr);
  sigaction(SIGTERM, &action, nullptr);
  // A closed terminal stops a run the same way, unless it was started to outlive it (nohup).
  struct sigaction hangup {};
  sigaction(SIGHUP, nullptr, &hangup);
  if (hangup.sa_handler != SIG_IGN) sigaction(SIGHUP, &action, nullptr);
}

bool ShutdownRequested() { return g_shutdown_requested != 0; }
void ClearShutdownRequest() { g_shutdown_requested = 0; }

}  // namespace msact
