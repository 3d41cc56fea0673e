#include "services/viewer/joint_history.h"

#include <algorithm>
#include <type_traits>

namespace msact::viewer {

JointHistory::JointHistory(const Config& config) : config_(config) {}

template <typename T>
void JointHistory::Expire(std::deque<T>* events, int64_t now_utime) const {
  const auto time_of = [](const T& e) {
    if constexpr (std::is_same_v<T, int64_t>) {
      return e;
    } else if constexpr (std::is_same_v<T, Sample>) {
      return e.recv_utime;
    } else {
      return e.first;
    }
  };
  while (!events->empty() && time_of(events->front()) < now_utime - config_.window_us) {
    events->pop_front();
  }
}

void JointHistory::Append(std::deque<Sample>* series, int64_t recv_utime,
                          const std::vector<double>& values) {
  series->push_back({recv_utime, values});
  Expire(series, recv_utime);
}

void JointHistory::OnState(const arm_state_t& state, int64_t recv_utime) {
  joint_names_ = state.joint_names;
  Append(&state_, recv_utime, state.position);
  holding_now_ = state.status != arm_state_t::STATUS_OK;
  status_detail_ = holding_now_ ? state.status_detail : "";
  if (holding_now_) holding_.push_back(recv_utime);
  Expire(&holding_, recv_utime);
}

void JointHistory::OnLeader(const arm_state_t& state, int64_t recv_utime) {
  Append(&leader_, recv_utime, state.position);
}

void JointHistory::OnCommand(const arm_command_t& command, int64_t recv_utime) {
  Append(&command_, recv_utime, command.position);
}

void JointHistory::OnRejected(int64_t count, int64_t recv_utime) {
  rejected_.emplace_back(recv_utime, count);
  Expire(&rejected_, recv_utime);
}

JointSeries JointHistory::Thin(const std::deque<Sample>& series, int64_t now_utime) const {
  JointSeries out;
  const int64_t begin_utime = now_utime - config_.window_us;
  std::vector<const Sample*> in_window;
  for (const Sample& s : series) {
    if (s.recv_utime >= begin_utime && s.recv_utime <= now_utime) in_window.push_back(&s);
  }
  const size_t n = in_window.size();
  const size_t keep = std::min(n, static_cast<size_t>(std::max(config_.max_samples, 2)));
  for (size_t i = 0; i < keep; ++i) {
    // Evenly spaced, always including the newest sample.
    const size_t index = keep == 1 ? n - 1 : (i * (n - 1)) / (keep - 1);
    out.t_s.push_back(static_cast<double>(in_window[index]->recv_utime - now_utime) / 1e6);
    out.values.push_back(in_window[index]->values);
  }
  return out;
}

JointPlot JointHistory::Plot(int64_t now_utime) const {
  JointPlot plot;
  plot.joint_names = joint_names_;
  plot.window_s = static_cast<double>(config_.window_us) / 1e6;
  plot.state = Thin(state_, now_utime);
  plot.command = Thin(command_, now_utime);
  plot.leader = Thin(leader_, now_utime);
  int64_t last_marked = 0;
  for (int64_t t : holding_) {
    // One mark per 100 ms is enough to shade the span.
    if (t >= now_utime - config_.window_us && t - last_marked >= 100'000) {
      plot.holding_t_s.push_back(static_cast<double>(t - now_utime) / 1e6);
      last_marked = t;
    }
  }
  for (const auto& [t, count] : rejected_) {
    if (t < now_utime - config_.window_us) continue;
    plot.rejected_t_s.push_back(static_cast<double>(t - now_utime) / 1e6);
    plot.rejected_counts.push_back(count);
  }
  plot.holding_now = holding_now_;
  plot.status_detail = status_detail_;
  return plot;
}

}  // namespace msact::viewer
