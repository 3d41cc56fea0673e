#include "services/common/heartbeat_state.h"

#include "msact/service_heartbeat_t.hpp"

namespace msact {

const char* HeartbeatStateName(int8_t state) {
  switch (state) {
    case service_heartbeat_t::STATE_STARTING:
      return "STARTING";
    case service_heartbeat_t::STATE_RUNNING:
      return "RUNNING";
    case service_heartbeat_t::STATE_DEGRADED:
      return "DEGRADED";
    case service_heartbeat_t::STATE_STOPPING:
      return "STOPPING";
    case service_heartbeat_t::STATE_ERROR:
      return "ERROR";
    default:
      return "UNKNOWN";
  }
}

}  // namespace msact
