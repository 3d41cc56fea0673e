#pragma once

#include <cstdint>
#include <deque>
#include <string>
#include <vector>

#include "msact/arm_command_t.hpp"
#include "msact/arm_state_t.hpp"

namespace msact::viewer {

/// One series of joint vectors over time.
struct JointSeries {
  std::vector<double> t_s;                  ///< [s] relative to now (<= 0)
  std::vector<std::vector<double>> values;  ///< per sample, the joints in LCM units
};

/// The joint plot's data over the last window: follower state, command and leader, with the
/// moments the arms held (state status HOLDING or FAULT) and the moments the arm side reported
/// rejected commands.
struct JointPlot {
  std::vector<std::string> joint_names;
  double window_s = 0;
  JointSeries state, command, leader;
  std::vector<double> holding_t_s;   ///< [s] relative to now, states that were not OK
  std::vector<double> rejected_t_s;  ///< [s] relative to now
  std::vector<int64_t> rejected_counts;
  bool holding_now = false;
  std::string status_detail;  ///< of the newest state when it is not OK
};

/// Keeps the last `window_us` of follower state, command and leader state, and hands the page
/// an evenly thinned copy (at most `max_samples` per series), so the plot's cost does not grow
/// with the rig's rate. Not thread-safe; ViewerService guards it.
class JointHistory {
 public:
  struct Config {
    int64_t window_us = 10'000'000;  ///< [us] plotted span
    int max_samples = 250;           ///< per series handed to the page
  };
  explicit JointHistory(const Config& config);

  void OnState(const arm_state_t& state, int64_t recv_utime);
  void OnLeader(const arm_state_t& state, int64_t recv_utime);
  void OnCommand(const arm_command_t& command, int64_t recv_utime);
  /// The arm side's count of rejected commands rose by `count` at `recv_utime`.
  void OnRejected(int64_t count, int64_t recv_utime);

  JointPlot Plot(int64_t now_utime) const;

 private:
  struct Sample {
    int64_t recv_utime;
    std::vector<double> values;
  };
  void Append(std::deque<Sample>* series, int64_t recv_utime, const std::vector<double>& values);
  JointSeries Thin(const std::deque<Sample>& series, int64_t now_utime) const;
  template <typename T>
  void Expire(std::deque<T>* events, int64_t now_utime) const;

  Config config_;
  std::vector<std::string> joint_names_;
  std::deque<Sample> state_, command_, leader_;
  std::deque<int64_t> holding_;
  std::deque<std::pair<int64_t, int64_t>> rejected_;
  bool holding_now_ = false;
  std::string status_detail_;
};

}  // namespace msact::viewer
