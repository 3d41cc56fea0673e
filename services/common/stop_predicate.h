#pragma once

#include <functional>

namespace msact {

/// Asked by a service loop once per iteration (and inside any wait longer than a tick): true
/// means return now. Loops take one rather than reading the process's shutdown flag, so that a
/// test stops a loop by its own condition and only a `main` ties loops to the signals
/// (it passes ShutdownRequested, shutdown.h). An empty predicate never stops.
using StopPredicate = std::function<bool()>;

/// Whether `should_stop` says stop (false for an empty one).
inline bool StopRequested(const StopPredicate& should_stop) { return should_stop && should_stop(); }

}  // namespace msact
