#include "services/arm_control/command_auth.h"

#include <openssl/crypto.h>
#include <openssl/evp.h>
#include <openssl/hmac.h>
#include <openssl/rand.h>
#include <sys/stat.h>

#include <cctype>
#include <fstream>
#include <sstream>
#include <stdexcept>

#include "services/common/robot_spec.h"

namespace msact::arm_control {
namespace {

int HexValue(char c) {
  if (c >= '0' && c <= '9') return c - '0';
  if (c >= 'a' && c <= 'f') return c - 'a' + 10;
  if (c >= 'A' && c <= 'F') return c - 'A' + 10;
  return -1;
}

}  // namespace

CommandKey CommandKey::FromHex(const std::string& text) {
  std::string hex;
  for (char c : text) {
    if (!std::isspace(static_cast<unsigned char>(c))) hex += c;
  }
  if (hex.size() % 2 != 0) throw ConfigError("command key: odd number of hex digits");
  std::vector<uint8_t> bytes;
  for (size_t i = 0; i < hex.size(); i += 2) {
    const int hi = HexValue(hex[i]);
    const int lo = HexValue(hex[i + 1]);
    if (hi < 0 || lo < 0) throw ConfigError("command key: not hexadecimal");
    bytes.push_back(static_cast<uint8_t>(hi * 16 + lo));
  }
  if (bytes.size() < kMinBytes) {
    throw ConfigError("command key: " + std::to_string(bytes.size()) + " bytes, at least " +
                      std::to_string(kMinBytes) + " needed (msact-arm-bridge keygen makes one)");
  }
  return CommandKey(std::move(bytes));
}

CommandKey CommandKey::LoadFile(const std::string& path, std::string* warning) {
  std::ifstream file(path);
  if (!file) throw ConfigError(path + ": cannot open the command key file");
  std::stringstream text;
  text << file.rdbuf();
  struct stat st {};
  if (warning != nullptr && stat(path.c_str(), &st) == 0 && (st.st_mode & (S_IRWXG | S_IRWXO))) {
    *warning = path +
               " is readable by other users; anyone who reads it can move the arms "
               "(chmod 600 " +
               path + ")";
  }
  try {
    return FromHex(text.str());
  } catch (const ConfigError& error) {
    throw ConfigError(path + ": " + error.what());
  }
}

CommandKey CommandKey::Generate() {
  std::vector<uint8_t> bytes(kGeneratedBytes);
  if (RAND_bytes(bytes.data(), static_cast<int>(bytes.size())) != 1) {
    throw std::runtime_error("OpenSSL RAND_bytes failed");
  }
  return CommandKey(std::move(bytes));
}

std::string CommandKey::ToHex() const {
  static const char* const kDigits = "0123456789abcdef";
  std::string hex;
  for (uint8_t b : bytes_) {
    hex += kDigits[b >> 4];
    hex += kDigits[b & 0xF];
  }
  return hex;
}

std::array<uint8_t, 32> ComputeCommandMac(const arm_command_t& msg, const CommandKey& key) {
  arm_command_t unsigned_msg = msg;
  unsigned_msg.auth_size = 0;
  unsigned_msg.auth.clear();
  std::vector<uint8_t> encoded(static_cast<size_t>(unsigned_msg.getEncodedSize()));
  unsigned_msg.encode(encoded.data(), 0, static_cast<int>(encoded.size()));
  std::array<uint8_t, 32> mac{};
  unsigned int mac_size = 0;
  HMAC(EVP_sha256(), key.bytes().data(), static_cast<int>(key.bytes().size()), encoded.data(),
       encoded.size(), mac.data(), &mac_size);
  return mac;
}

void SignCommand(arm_command_t* msg, const CommandKey& key) {
  const std::array<uint8_t, 32> mac = ComputeCommandMac(*msg, key);
  msg->auth_size = static_cast<int32_t>(mac.size());
  msg->auth.assign(mac.begin(), mac.end());
}

bool VerifyCommand(const arm_command_t& msg, const CommandKey& key) {
  if (msg.auth_size != 32 || msg.auth.size() != 32) return false;
  const std::array<uint8_t, 32> mac = ComputeCommandMac(msg, key);
  return CRYPTO_memcmp(mac.data(), msg.auth.data(), mac.size()) == 0;
}

}  // namespace msact::arm_control
