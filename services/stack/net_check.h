#pragma once

#include <cstdint>
#include <map>
#include <optional>
#include <set>
#include <string>
#include <vector>

#include "msact/image_t.hpp"

namespace msact::stack {

/// A probe size. Probes are image_t frames, the stack's largest messages, so the check
/// exercises fragmentation and kernel receive buffers exactly as the cameras will.
struct ProbeSize {
  std::string label;
  int width_px = 0;
  int height_px = 0;  ///< RGB8: width_px * height_px * 3 bytes of pixels
};
/// A small message (a command's size) and one raw 480x640 RGB frame.
std::vector<ProbeSize> DefaultProbeSizes();

/// The answer to a probe from the host that listens (`net-check --listen`): the probe itself,
/// marked with the responder's host; std::nullopt for a message that is not a probe.
std::optional<image_t> MakeEcho(const image_t& probe, const std::string& responder_host);

/// Round trips of one probe size.
struct ProbeTally {
  ProbeSize size;
  int64_t bytes = 0;  ///< per probe
  int sent = 0;
  int answered = 0;
  double rtt_p50_ms = 0, rtt_max_ms = 0;  ///< over the answered ones
};

/// What a check found.
struct NetCheckResult {
  std::vector<ProbeTally> sizes;
  std::set<std::string> responders;  ///< hosts that answered
  /// Every size had at least `kPassFraction` of its probes answered.
  bool passed() const;
  static constexpr double kPassFraction = 0.8;
};

/// The sending side of the check: makes numbered probes and matches the echoes that come back,
/// ignoring echoes of other senders' probes. Pure (times are passed in); the caller publishes
/// and subscribes. Not thread-safe.
class NetCheckProber {
 public:
  /// `sender` identifies this process among all senders on the group (host and pid).
  NetCheckProber(std::string sender, std::vector<ProbeSize> sizes);

  /// The next probe of `sizes[size_index]`, recorded as sent at `now_ns` [monotonic ns].
  image_t MakeProbe(size_t size_index, int64_t now_utime, int64_t now_ns);
  /// Records an echo received at `now_ns`; false when it does not answer one of our probes.
  bool OnEcho(const image_t& echo, int64_t now_ns);
  /// True once any probe was answered.
  bool answered_any() const { return !responders_.empty(); }

  NetCheckResult Result() const;

 private:
  struct Sent {
    size_t size_index;
    int64_t sent_ns;
    bool answered = false;
  };
  std::string sender_;
  std::vector<ProbeSize> sizes_;
  std::map<int64_t, Sent> sent_;              ///< by probe number
  std::vector<std::vector<double>> rtts_ms_;  ///< per size
  std::set<std::string> responders_;
  int64_t next_index_ = 0;
};

/// The `ttl` parameter of a udpm URL, std::nullopt when it has none (LCM then uses 0).
std::optional<int> UdpmTtl(const std::string& url);

/// The human report: per size sent/answered and round-trip times, who answered, the verdict,
/// and for a failure the likely causes (ttl=0, the loopback route, receive buffers below
/// `rmem_max_bytes` needs, a firewall).
std::string FormatNetCheckReport(const NetCheckResult& result, const std::string& url,
                                 const std::string& this_host, int64_t rmem_max_bytes);

}  // namespace msact::stack
