#pragma once

#include <array>
#include <cstdint>
#include <string>
#include <vector>

#include "msact/arm_command_t.hpp"

namespace msact::arm_control {

/// A shared secret for authenticating arm commands. Its bytes never appear in logs.
class CommandKey {
 public:
  static constexpr size_t kMinBytes = 16;
  static constexpr size_t kGeneratedBytes = 32;

  /// @throws ConfigError for non-hex text or a key shorter than kMinBytes.
  static CommandKey FromHex(const std::string& hex);
  /// Reads a file holding the key in hex (surrounding whitespace ignored). @throws ConfigError.
  /// `warning` (optional) receives a sentence when the file is readable by group or others.
  static CommandKey LoadFile(const std::string& path, std::string* warning = nullptr);
  /// A fresh random key (OpenSSL RAND_bytes). @throws std::runtime_error when the RNG fails.
  static CommandKey Generate();

  std::string ToHex() const;
  const std::vector<uint8_t>& bytes() const { return bytes_; }

 private:
  explicit CommandKey(std::vector<uint8_t> bytes) : bytes_(std::move(bytes)) {}
  std::vector<uint8_t> bytes_;
};

/// HMAC-SHA256 of arm_command_t, as its .lcm file defines it: over the LCM encoding of the
/// message with auth_size = 0 and auth empty. The encoding covers every other field — positions,
/// source, seq, utime, the observation it answers — so none can be altered without the key.
/// Pure functions, thread-safe.
std::array<uint8_t, 32> ComputeCommandMac(const arm_command_t& msg, const CommandKey& key);
/// Sets auth_size = 32 and auth to the MAC (publishers call this last, after seq and utime).
void SignCommand(arm_command_t* msg, const CommandKey& key);
/// True when auth holds the MAC of the rest of the message under `key` (constant-time compare).
bool VerifyCommand(const arm_command_t& msg, const CommandKey& key);

}  // namespace msact::arm_control
