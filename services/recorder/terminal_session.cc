#include "services/recorder/terminal_session.h"

#include <poll.h>
#include <unistd.h>

#include <cmath>
#include <cstdio>

namespace msact::recorder {

bool TtyKeySource::StdinIsTerminal() { return ::isatty(STDIN_FILENO) == 1; }

TtyKeySource::TtyKeySource() {
  if (::tcgetattr(STDIN_FILENO, &saved_) != 0) {
    restored_ = true;  // not a terminal: nothing to restore
    return;
  }
  termios raw = saved_;
  raw.c_lflag &= ~(ICANON | ECHO);
  raw.c_cc[VMIN] = 0;
  raw.c_cc[VTIME] = 0;
  ::tcsetattr(STDIN_FILENO, TCSANOW, &raw);
}

TtyKeySource::~TtyKeySource() {
  if (!restored_) ::tcsetattr(STDIN_FILENO, TCSANOW, &saved_);
}

std::optional<char> TtyKeySource::Poll() {
  pollfd fd{STDIN_FILENO, POLLIN, 0};
  if (::poll(&fd, 1, 0) <= 0 || (fd.revents & POLLIN) == 0) return std::nullopt;
  char key = 0;
  if (::read(STDIN_FILENO, &key, 1) != 1) return std::nullopt;
  return key;
}

TerminalSession::TerminalSession(const Config& config, Recorder* recorder, Clock* clock,
                                 std::ostream* out)
    : config_(config), recorder_(recorder), clock_(clock), out_(out) {
  BeginCountdown();
}

void TerminalSession::BeginCountdown() {
  phase_ = Phase::kCountdown;
  countdown_end_ns_ = clock_->MonotonicNs() + static_cast<int64_t>(config_.countdown_s * 1e9);
  last_printed_s_ = -1;
  *out_ << "\nEpisode " << kept_ + 1 << " of " << config_.num_episodes << " ("
        << config_.episode_ticks << " ticks): get ready. Keys: Enter start now, d redo the "
        << "previous episode, q quit" << std::endl;
}

void TerminalSession::StartEpisode() {
  EpisodeRequest request;
  request.task = config_.task;
  request.num_ticks = config_.episode_ticks;
  std::string error;
  if (!recorder_->Start(request, &error)) {
    *out_ << "cannot start an episode: " << error << std::endl;
    failed_ = true;
    phase_ = Phase::kDone;
    return;
  }
  phase_ = Phase::kRecording;
  last_progress_ticks_ = -1;
  last_printed_s_ = -1;
  *out_ << "RECORDING episode " << recorder_->episode_index()
        << ". Keys: s/Enter stop and keep, r redo, q discard and quit" << std::endl;
}

void TerminalSession::HandleResult(const EpisodeResult& result) {
  if (!result.error.empty()) {
    *out_ << "ERROR: " << result.error << std::endl;
    failed_ = true;
    phase_ = Phase::kDone;
    return;
  }
  if (!result.kept) {
    *out_ << "Episode " << result.index << " discarded." << std::endl;
  } else {
    ++kept_;
    last_kept_index_ = result.index;
    *out_ << "Episode " << result.index << " saved to " << result.path << ": "
          << result.report.Format() << std::endl;
    if (!result.report.rate_ok()) {
      *out_ << "WARNING: control rate below " << kMinEpisodeRateHz
            << " Hz; press d during the countdown to record it again." << std::endl;
    }
  }
  if (quit_after_ || kept_ >= config_.num_episodes) {
    phase_ = Phase::kDone;
  } else {
    BeginCountdown();
  }
}

void TerminalSession::PrintProgress() {
  const int64_t now_ns = clock_->MonotonicNs();
  if (phase_ == Phase::kCountdown) {
    const int64_t remaining_s = static_cast<int64_t>(std::ceil((countdown_end_ns_ - now_ns) / 1e9));
    if (remaining_s != last_printed_s_ && remaining_s > 0) {
      *out_ << "  " << remaining_s << "..." << std::endl;
      last_printed_s_ = remaining_s;
    }
    return;
  }
  const recorder_status_t status = recorder_->Status();
  const int64_t second = static_cast<int64_t>(status.elapsed_s);
  if (second == last_printed_s_) return;
  last_printed_s_ = second;
  const std::string pending = recorder_->PendingReason();
  if (!pending.empty()) {
    *out_ << "  " << pending << std::endl;
  } else {
    *out_ << "  " << status.ticks << "/" << config_.episode_ticks << " ticks, "
          << status.dropped_ticks << " with dropped frames" << std::endl;
  }
}

bool TerminalSession::Step(std::optional<char> key) {
  while (phase_ != Phase::kDone) {
    std::optional<EpisodeResult> result = recorder_->TakeResult();
    if (!result) break;
    HandleResult(*result);
  }
  if (phase_ == Phase::kCountdown) {
    if (key == 'q') {
      phase_ = Phase::kDone;
    } else if (key == 'd' && last_kept_index_ >= 0) {
      const std::string path = recorder_->Status().path;
      if (std::remove(path.c_str()) == 0) {
        --kept_;
        *out_ << "Deleted " << path << "; recording it again." << std::endl;
      }
      last_kept_index_ = -1;
      BeginCountdown();
    } else if (key == '\n' || key == ' ' || clock_->MonotonicNs() >= countdown_end_ns_) {
      StartEpisode();
    }
  } else if (phase_ == Phase::kRecording) {
    if (key == 's' || key == '\n') {
      recorder_->Stop();
    } else if (key == 'r') {
      recorder_->Discard();
    } else if (key == 'q') {
      quit_after_ = true;
      recorder_->Discard();
    }
  }
  if (phase_ != Phase::kDone) PrintProgress();
  return phase_ != Phase::kDone;
}

}  // namespace msact::recorder
