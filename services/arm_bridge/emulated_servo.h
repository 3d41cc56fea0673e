#pragma once

#include <array>
#include <cstdint>
#include <map>
#include <optional>
#include <string>
#include <utility>
#include <vector>

#include "services/arm_bridge/control_table.h"
#include "services/arm_bridge/protocol2.h"

namespace msact::dxl {

/// One control-table item of the emulated firmware: where it is, its size, who may write it
/// and its static range (dynamic ranges such as Goal Position within the position limits are
/// checked by EmulatedServo itself).
struct ControlTableItem {
  uint16_t address;
  uint8_t size;
  bool writable;
  bool eeprom;
  bool is_signed;
  int64_t min;
  int64_t max;
};

/// How one emulated servo starts.
struct EmulatedServoSpec {
  uint8_t id = 1;
  std::string model = "XM430-W350";  ///< a name FindServoModel knows
  uint8_t secondary_id = 255;        ///< shadow ID (253..255: none)
  uint8_t drive_mode = 0;
  uint8_t return_delay = 0;                ///< Return Delay Time register [2 us]
  uint8_t baud_register = 3;               ///< 3 = 1 Mbps
  int32_t initial_position = kCenterTick;  ///< [tick]
  int32_t min_position_limit = 0;
  int32_t max_position_limit = kTicksPerRevolution - 1;
};

/// One X-series servo: its control table (EEPROM lock while torque is on, access and range
/// errors, secondary ID, operating modes, current limit) and a plausible motion model: position
/// modes move toward Goal Position with a first-order lag under the velocity limit; Present
/// Current follows load; in Current-based Position mode the current saturates at Goal Current,
/// in Position mode a blocked servo overloads after kOverloadTimeS and turns its torque off, as
/// the firmware's Shutdown does. A servo with torque off can be moved "by hand".
///
/// Not modelled: drive-mode direction reversal and homing offset (stored, without effect),
/// indirect addresses, PWM and velocity modes' dynamics, temperature.
/// Not thread-safe; EmulatedServoChain serialises access.
class EmulatedServo {
 public:
  static constexpr double kLagTimeConstantS = 0.03;        ///< position tracking lag [s]
  static constexpr double kOverloadTimeS = 1.0;            ///< saturated this long -> overload [s]
  static constexpr double kHandSpeedTicksPerS = 3000;      ///< how fast a hand moves a limp joint
  static constexpr double kStiffnessCurrentPerTick = 4.0;  ///< blocked: current per tick error

  explicit EmulatedServo(const EmulatedServoSpec& spec);

  uint8_t id() const { return Get(address::kId, 1); }
  uint8_t firmware_version() const { return Get(address::kFirmwareVersion, 1); }
  uint8_t secondary_id() const { return Get(address::kSecondaryId, 1); }
  const ServoModel& model() const { return model_; }

  /// Reads `length` bytes at `address`. Returns the status error byte (0 = ok).
  uint8_t Read(uint16_t address, uint16_t length, std::vector<uint8_t>* data) const;
  /// Writes as the firmware does: all items or none. `via_secondary` refuses EEPROM writes
  /// (the e-Manual: the secondary ID reaches the RAM area only). Returns the error byte.
  uint8_t Write(uint16_t address, const uint8_t* data, size_t length, bool via_secondary = false);
  /// Reset of the RAM area (torque off, hardware error cleared), as the Reboot instruction does.
  void Reboot();
  /// Advances the motion model by `dt_s` seconds.
  void Step(double dt_s);
  /// The error byte of a status packet: alert bit when a hardware error is latched.
  uint8_t StatusErrorByte(uint8_t processing_error) const;
  uint8_t status_return_level() const { return Get(address::kStatusReturnLevel, 1); }
  int baud_rate() const { return BaudRateFromRegister(Get(address::kBaudRate, 1)); }
  int64_t return_delay_us() const { return Get(address::kReturnDelayTime, 1) * 2; }

  // Faults and the outside world.
  void LatchHardwareError(uint8_t bits);  ///< sets Hardware Error Status, torque off
  void SetObstacle(std::optional<int32_t> tick) { obstacle_ = tick; }
  void MoveByHand(int32_t tick) { hand_target_ = tick; }

  // Inspection.
  int32_t present_position() const { return static_cast<int32_t>(position_); }
  int32_t goal_position() const { return static_cast<int32_t>(Get(address::kGoalPosition, 4)); }
  bool torque_enabled() const { return Get(address::kTorqueEnable, 1) != 0; }
  OperatingMode operating_mode() const {
    return static_cast<OperatingMode>(Get(address::kOperatingMode, 1));
  }
  int32_t current_limit() const { return static_cast<int32_t>(Get(address::kCurrentLimit, 2)); }
  int32_t goal_current() const { return static_cast<int16_t>(Get(address::kGoalCurrent, 2)); }
  int32_t present_current() const { return static_cast<int32_t>(current_); }
  uint8_t hardware_error() const { return Get(address::kHardwareErrorStatus, 1); }

 private:
  uint32_t Get(uint16_t address, size_t size) const;
  void Set(uint16_t address, size_t size, uint32_t value);
  uint8_t CheckItemValue(const ControlTableItem& item, int64_t value) const;
  void ResetRam();
  void PublishMotion();

  ServoModel model_;
  std::array<uint8_t, address::kEnd> table_{};
  double position_ = 0;  // [tick]
  double velocity_ = 0;  // [tick/s]
  double current_ = 0;   // [2.69 mA]
  double saturated_s_ = 0;
  double clock_ms_ = 0;
  std::optional<int32_t> obstacle_;
  std::optional<int32_t> hand_target_;
};

}  // namespace msact::dxl
