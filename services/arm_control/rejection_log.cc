#include "services/arm_control/rejection_log.h"

#include <spdlog/spdlog.h>

namespace msact::arm_control {

void RejectionLog::Report(const arm_command_t& msg, Rejection reason, int64_t now_utime) {
  int64_t suppressed = 0;
  if (!limiter_.ShouldLog(now_utime, &suppressed)) return;
  spdlog::warn("rejected ALOHA_COMMAND seq {} from '{}': {} ({} more suppressed)", msg.seq,
               msg.source, DescribeRejection(reason), suppressed);
}

}  // namespace msact::arm_control
