#pragma once

namespace msact {

/// Graceful shutdown on SIGINT/SIGTERM, and on SIGHUP (its terminal closed) unless SIGHUP is
/// ignored (started under nohup): the handler only sets a flag, which the service loops poll,
/// so a service finishes its tick, parks hardware and flushes files before it exits.
/// A second signal while shutting down restores the default action (so a third one kills).
void InstallShutdownHandlers();
bool ShutdownRequested();
/// Clears the flag (tests that run several loops in one process).
void ClearShutdownRequest();

}  // namespace msact
