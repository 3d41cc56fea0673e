#pragma once

#include <cstdint>

namespace msact {

/// "STARTING", "RUNNING", "DEGRADED", "STOPPING", "ERROR" for a service_heartbeat_t state;
/// "UNKNOWN" for any other value (a newer peer's, or a corrupted one's).
const char* HeartbeatStateName(int8_t state);

}  // namespace msact
