#include "services/stack/net_check.h"

#include <algorithm>
#include <cstdio>

namespace msact::stack {
namespace {

constexpr const char* kProbePrefix = "netcheck:";

std::string Format(const char* format, double a, double b = 0) {
  char text[128];
  std::snprintf(text, sizeof(text), format, a, b);
  return text;
}

}  // namespace

std::vector<ProbeSize> DefaultProbeSizes() {
  return {{"small (768 B)", 16, 16}, {"raw 480x640 RGB frame (900 KiB)", 640, 480}};
}

std::optional<image_t> MakeEcho(const image_t& probe, const std::string& responder_host) {
  const std::string& name = probe.camera_name;
  if (name.rfind(kProbePrefix, 0) != 0 || name.find('|') != std::string::npos) return std::nullopt;
  image_t echo = probe;
  echo.camera_name = name + "|" + responder_host;
  return echo;
}

bool NetCheckResult::passed() const {
  if (sizes.empty()) return false;
  return std::all_of(sizes.begin(), sizes.end(), [](const ProbeTally& t) {
    return t.sent > 0 && t.answered >= kPassFraction * t.sent;
  });
}

NetCheckProber::NetCheckProber(std::string sender, std::vector<ProbeSize> sizes)
    : sender_(std::move(sender)), sizes_(std::move(sizes)), rtts_ms_(sizes_.size()) {}

image_t NetCheckProber::MakeProbe(size_t size_index, int64_t now_utime, int64_t now_ns) {
  const ProbeSize& size = sizes_.at(size_index);
  image_t probe;
  probe.utime = now_utime;
  probe.seq = next_index_;
  probe.camera_name = kProbePrefix + sender_;
  probe.frame_index = next_index_;
  probe.width = size.width_px;
  probe.height = size.height_px;
  probe.row_stride = size.width_px * 3;
  probe.pixel_format = image_t::PIXEL_FORMAT_RGB8;
  probe.data.assign(static_cast<size_t>(size.width_px) * size.height_px * 3, 0x80);
  probe.size = static_cast<int32_t>(probe.data.size());
  sent_[next_index_] = Sent{size_index, now_ns};
  ++next_index_;
  return probe;
}

bool NetCheckProber::OnEcho(const image_t& echo, int64_t now_ns) {
  const std::string ours = kProbePrefix + sender_ + "|";
  if (echo.camera_name.rfind(ours, 0) != 0) return false;
  const auto it = sent_.find(echo.frame_index);
  if (it == sent_.end() || it->second.answered) return false;
  it->second.answered = true;
  rtts_ms_[it->second.size_index].push_back(static_cast<double>(now_ns - it->second.sent_ns) / 1e6);
  responders_.insert(echo.camera_name.substr(ours.size()));
  return true;
}

NetCheckResult NetCheckProber::Result() const {
  NetCheckResult result;
  result.responders = responders_;
  for (size_t i = 0; i < sizes_.size(); ++i) {
    ProbeTally tally;
    tally.size = sizes_[i];
    tally.bytes = static_cast<int64_t>(sizes_[i].width_px) * sizes_[i].height_px * 3;
    for (const auto& [index, sent] : sent_) {
      if (sent.size_index == i) ++tally.sent;
    }
    std::vector<double> rtts = rtts_ms_[i];
    tally.answered = static_cast<int>(rtts.size());
    if (!rtts.empty()) {
      std::sort(rtts.begin(), rtts.end());
      tally.rtt_p50_ms = rtts[rtts.size() / 2];
      tally.rtt_max_ms = rtts.back();
    }
    result.sizes.push_back(tally);
  }
  return result;
}

std::optional<int> UdpmTtl(const std::string& url) {
  const size_t query = url.find('?');
  if (query == std::string::npos) return std::nullopt;
  size_t at = query + 1;
  while (at < url.size()) {
    const size_t end = std::min(url.find('&', at), url.size());
    const std::string pair = url.substr(at, end - at);
    if (pair.rfind("ttl=", 0) == 0) {
      try {
        return std::stoi(pair.substr(4));
      } catch (const std::exception&) {
        return std::nullopt;
      }
    }
    at = end + 1;
  }
  return std::nullopt;
}

std::string FormatNetCheckReport(const NetCheckResult& result, const std::string& url,
                                 const std::string& this_host, int64_t rmem_max_bytes) {
  std::string out = "net-check on " + url + "\n";
  for (const ProbeTally& t : result.sizes) {
    out += "  " + t.size.label + ": " + std::to_string(t.answered) + "/" + std::to_string(t.sent) +
           " answered";
    if (t.answered > 0)
      out += Format(", round trip p50 %.2f ms, max %.2f ms", t.rtt_p50_ms, t.rtt_max_ms);
    out += "\n";
  }
  std::string responders;
  for (const std::string& host : result.responders) responders += " " + host;
  out += "  answered by:" + (responders.empty() ? std::string(" nobody") : responders) + "\n";
  const bool passed = result.passed();
  out += passed ? "PASS: multicast reaches the other host and back\n"
                : "FAIL: multicast does not get through reliably\n";
  if (result.responders.count(this_host) > 0) {
    out += "  note: the answer came from a host named " + this_host +
           ", like this one: if it is this host, run `net-check --listen` on the other one\n";
  }
  if (passed) return out;
  const std::optional<int> ttl = UdpmTtl(url);
  if (!ttl || *ttl < 1) {
    out += "  hint: the URL's ttl is 0, which keeps packets on this host; use ttl=1\n";
  }
  if (result.responders.empty()) {
    out +=
        "  hint: is `msact-stack net-check --listen` (or `deploy/setup-network --listen`) "
        "running on the other host with the same URL?\n"
        "  hint: `ip route get 239.255.76.67` must name the interface towards the other host, "
        "not lo (deploy/setup-network --interface IF)\n"
        "  hint: a firewall must let UDP to 239.255.76.67 through on both hosts\n";
  } else if (result.sizes.size() > 1 && result.sizes.back().answered < result.sizes.back().sent) {
    out +=
        "  hint: small messages pass but raw frames do not: raise net.core.rmem_max "
        "(deploy/setup-network; now " +
        std::to_string(rmem_max_bytes) +
        " bytes) and add recv_buf_size=16777216 to the URL on both hosts; check the MTU "
        "and that IP fragments are not filtered\n";
  }
  return out;
}

}  // namespace msact::stack
