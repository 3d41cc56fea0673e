#include "services/arm_bridge/emulated_servo.h"

#include <algorithm>
#include <cmath>
#include <stdexcept>

namespace msact::dxl {

namespace a = address;

namespace {

using Item = ControlTableItem;

// The X-series items the emulator models (e-Manual, XM430-W350 / XM540-W270 control tables).
// Dynamic ranges (goal position within the position limits, goal current within the current
// limit) are checked in CheckItemValue.
constexpr Item kItems[] = {
    {a::kModelNumber, 2, false, true, false, 0, 65535},
    {a::kModelInformation, 4, false, true, false, 0, 0xFFFFFFFF},
    {a::kFirmwareVersion, 1, false, true, false, 0, 255},
    {a::kId, 1, true, true, false, 0, 252},
    {a::kBaudRate, 1, true, true, false, 0, 7},
    {a::kReturnDelayTime, 1, true, true, false, 0, 254},
    {a::kDriveMode, 1, true, true, false, 0, 5},
    {a::kOperatingMode, 1, true, true, false, 0, 16},
    {a::kSecondaryId, 1, true, true, false, 0, 255},
    {a::kProtocolType, 1, true, true, false, 1, 2},
    {a::kHomingOffset, 4, true, true, true, -1044479, 1044479},
    {a::kMovingThreshold, 4, true, true, false, 0, 1023},
    {a::kTemperatureLimit, 1, true, true, false, 0, 100},
    {a::kMaxVoltageLimit, 2, true, true, false, 95, 160},
    {a::kMinVoltageLimit, 2, true, true, false, 95, 160},
    {a::kPwmLimit, 2, true, true, false, 0, 885},
    {a::kCurrentLimit, 2, true, true, false, 0, 2047},
    {a::kAccelerationLimit, 4, true, true, false, 0, 32767},
    {a::kVelocityLimit, 4, true, true, false, 0, 1023},
    {a::kMaxPositionLimit, 4, true, true, false, 0, 4095},
    {a::kMinPositionLimit, 4, true, true, false, 0, 4095},
    {a::kShutdown, 1, true, true, false, 0, 255},
    {a::kTorqueEnable, 1, true, false, false, 0, 1},
    {a::kLed, 1, true, false, false, 0, 1},
    {a::kStatusReturnLevel, 1, true, false, false, 0, 2},
    {a::kRegisteredInstruction, 1, false, false, false, 0, 1},
    {a::kHardwareErrorStatus, 1, false, false, false, 0, 255},
    {a::kVelocityIGain, 2, true, false, false, 0, 16383},
    {a::kVelocityPGain, 2, true, false, false, 0, 16383},
    {a::kPositionDGain, 2, true, false, false, 0, 16383},
    {a::kPositionIGain, 2, true, false, false, 0, 16383},
    {a::kPositionPGain, 2, true, false, false, 0, 16383},
    {a::kFeedforward2ndGain, 2, true, false, false, 0, 16383},
    {a::kFeedforward1stGain, 2, true, false, false, 0, 16383},
    {a::kBusWatchdog, 1, true, false, false, 0, 127},
    {a::kGoalPwm, 2, true, false, true, -885, 885},
    {a::kGoalCurrent, 2, true, false, true, -2047, 2047},
    {a::kGoalVelocity, 4, true, false, true, -1023, 1023},
    {a::kProfileAcceleration, 4, true, false, false, 0, 32767},
    {a::kProfileVelocity, 4, true, false, false, 0, 32767},
    {a::kGoalPosition, 4, true, false, true, -1048575, 1048575},
    {a::kRealtimeTick, 2, false, false, false, 0, 32767},
    {a::kMoving, 1, false, false, false, 0, 1},
    {a::kMovingStatus, 1, false, false, false, 0, 255},
    {a::kPresentPwm, 2, false, false, true, -885, 885},
    {a::kPresentCurrent, 2, false, false, true, -32768, 32767},
    {a::kPresentVelocity, 4, false, false, true, INT32_MIN, INT32_MAX},
    {a::kPresentPosition, 4, false, false, true, INT32_MIN, INT32_MAX},
    {a::kVelocityTrajectory, 4, false, false, true, INT32_MIN, INT32_MAX},
    {a::kPositionTrajectory, 4, false, false, true, INT32_MIN, INT32_MAX},
    {a::kPresentInputVoltage, 2, false, false, false, 0, 65535},
    {a::kPresentTemperature, 1, false, false, false, 0, 255},
};

const Item* ItemAt(uint16_t address) {
  for (const Item& item : kItems) {
    if (item.address == address) return &item;
  }
  return nullptr;
}

constexpr uint8_t kErrResultFail = static_cast<uint8_t>(StatusError::kResultFail);
constexpr uint8_t kErrRange = static_cast<uint8_t>(StatusError::kDataRangeError);
constexpr uint8_t kErrLength = static_cast<uint8_t>(StatusError::kDataLengthError);
constexpr uint8_t kErrLimit = static_cast<uint8_t>(StatusError::kDataLimitError);
constexpr uint8_t kErrAccess = static_cast<uint8_t>(StatusError::kAccessError);

constexpr double kTicksPerSecPerVelocityUnit = kRpmPerVelocityUnit / 60.0 * kTicksPerRevolution;

}  // namespace

EmulatedServo::EmulatedServo(const EmulatedServoSpec& spec) {
  const std::optional<ServoModel> model = FindServoModel(spec.model);
  if (!model) throw std::invalid_argument("EmulatedServo: unknown model " + spec.model);
  model_ = *model;
  Set(a::kModelNumber, 2, model_.model_number);
  Set(a::kFirmwareVersion, 1, 45);
  Set(a::kId, 1, spec.id);
  Set(a::kBaudRate, 1, spec.baud_register);
  Set(a::kReturnDelayTime, 1, spec.return_delay);
  Set(a::kDriveMode, 1, spec.drive_mode);
  Set(a::kOperatingMode, 1, static_cast<uint8_t>(OperatingMode::kPosition));
  Set(a::kSecondaryId, 1, spec.secondary_id);
  Set(a::kProtocolType, 1, 2);
  Set(a::kMovingThreshold, 4, 10);
  Set(a::kTemperatureLimit, 1, 80);
  Set(a::kMaxVoltageLimit, 2, 160);
  Set(a::kMinVoltageLimit, 2, 95);
  Set(a::kPwmLimit, 2, 885);
  Set(a::kCurrentLimit, 2, static_cast<uint32_t>(model_.current_limit_max));
  Set(a::kAccelerationLimit, 4, 32767);
  Set(a::kVelocityLimit, 4, 131);  // the Interbotix configuration's value
  Set(a::kMaxPositionLimit, 4, static_cast<uint32_t>(spec.max_position_limit));
  Set(a::kMinPositionLimit, 4, static_cast<uint32_t>(spec.min_position_limit));
  Set(a::kShutdown, 1, 52);  // overload, electrical shock, overheating
  position_ = spec.initial_position;
  ResetRam();
}

uint32_t EmulatedServo::Get(uint16_t address, size_t size) const {
  return ReadLe(table_.data() + address, size);
}

void EmulatedServo::Set(uint16_t address, size_t size, uint32_t value) {
  for (size_t i = 0; i < size; ++i) table_[address + i] = static_cast<uint8_t>(value >> (8 * i));
}

void EmulatedServo::ResetRam() {
  for (size_t i = a::kTorqueEnable; i < table_.size(); ++i) table_[i] = 0;
  Set(a::kStatusReturnLevel, 1, 2);
  Set(a::kVelocityIGain, 2, 1920);
  Set(a::kVelocityPGain, 2, 100);
  Set(a::kPositionPGain, 2, 800);
  Set(a::kGoalPwm, 2, 885);
  Set(a::kGoalCurrent, 2, Get(a::kCurrentLimit, 2));
  Set(a::kGoalPosition, 4, static_cast<uint32_t>(static_cast<int32_t>(position_)));
  Set(a::kPresentInputVoltage, 2, 120);
  Set(a::kPresentTemperature, 1, 35);
  velocity_ = 0;
  current_ = 0;
  saturated_s_ = 0;
  PublishMotion();
}

uint8_t EmulatedServo::Read(uint16_t address, uint16_t length, std::vector<uint8_t>* data) const {
  if (length == 0) return kErrLength;
  if (static_cast<size_t>(address) + length > table_.size()) return kErrAccess;
  data->assign(table_.begin() + address, table_.begin() + address + length);
  return 0;
}

uint8_t EmulatedServo::CheckItemValue(const ControlTableItem& item, int64_t value) const {
  if (value < item.min || value > item.max) return kErrRange;
  switch (item.address) {
    case a::kOperatingMode: {
      const auto mode = static_cast<OperatingMode>(value);
      const bool valid =
          mode == OperatingMode::kCurrent || mode == OperatingMode::kVelocity ||
          mode == OperatingMode::kPosition || mode == OperatingMode::kExtendedPosition ||
          mode == OperatingMode::kCurrentBasedPosition || mode == OperatingMode::kPwm;
      const bool needs_current =
          mode == OperatingMode::kCurrent || mode == OperatingMode::kCurrentBasedPosition;
      if (!valid || (needs_current && !model_.has_current)) return kErrRange;
      return 0;
    }
    case a::kCurrentLimit:
      if (!model_.has_current) return kErrAccess;
      return value <= model_.current_limit_max ? 0 : kErrRange;
    case a::kGoalCurrent:
      if (!model_.has_current) return kErrAccess;
      return std::abs(value) <= current_limit() ? 0 : kErrLimit;
    case a::kGoalPosition:
      if (operating_mode() == OperatingMode::kPosition &&
          (value < static_cast<int32_t>(Get(a::kMinPositionLimit, 4)) ||
           value > static_cast<int32_t>(Get(a::kMaxPositionLimit, 4)))) {
        return kErrLimit;
      }
      return 0;
    case a::kTorqueEnable:
      return (value == 1 && hardware_error() != 0) ? kErrResultFail : 0;
    default:
      return 0;
  }
}

uint8_t EmulatedServo::Write(uint16_t address, const uint8_t* data, size_t length,
                             bool via_secondary) {
  if (length == 0) return kErrLength;
  // Validate every item the write covers before changing any.
  std::vector<std::pair<const Item*, int64_t>> writes;
  size_t offset = 0;
  while (offset < length) {
    const Item* item = ItemAt(static_cast<uint16_t>(address + offset));
    if (item == nullptr || !item->writable) return kErrAccess;
    if (offset + item->size > length) return kErrLength;
    if (item->eeprom && (torque_enabled() || via_secondary)) return kErrAccess;
    const int64_t value = item->is_signed ? ReadLeSigned(data + offset, item->size)
                                          : static_cast<int64_t>(ReadLe(data + offset, item->size));
    writes.emplace_back(item, value);
    offset += item->size;
  }
  for (const auto& [item, value] : writes) {
    const uint8_t error = CheckItemValue(*item, value);
    if (error != 0) return error;
  }
  for (const auto& [item, value] : writes) {
    const uint8_t previous_mode = static_cast<uint8_t>(operating_mode());
    Set(item->address, item->size, static_cast<uint32_t>(value));
    if (item->address == a::kOperatingMode && previous_mode != value) {
      // The e-Manual: switching mode resets the profile and the goal current/PWM to the limits.
      Set(a::kProfileVelocity, 4, 0);
      Set(a::kProfileAcceleration, 4, 0);
      Set(a::kGoalCurrent, 2, Get(a::kCurrentLimit, 2));
      Set(a::kGoalPwm, 2, Get(a::kPwmLimit, 2));
    }
    if (item->address == a::kCurrentLimit &&
        std::abs(goal_current()) > static_cast<int32_t>(value)) {
      Set(a::kGoalCurrent, 2, static_cast<uint32_t>(value));
    }
    if (item->address == a::kTorqueEnable && value == 1) {
      saturated_s_ = 0;
    }
  }
  return 0;
}

void EmulatedServo::Reboot() {
  ResetRam();
  hand_target_.reset();
}

void EmulatedServo::LatchHardwareError(uint8_t bits) {
  Set(a::kHardwareErrorStatus, 1, hardware_error() | bits);
  Set(a::kTorqueEnable, 1, 0);
}

uint8_t EmulatedServo::StatusErrorByte(uint8_t processing_error) const {
  return static_cast<uint8_t>(processing_error | (hardware_error() != 0 ? kAlertBit : 0));
}

void EmulatedServo::Step(double dt_s) {
  if (dt_s <= 0) return;
  clock_ms_ += dt_s * 1000.0;
  const double before = position_;
  const OperatingMode mode = operating_mode();
  const bool position_mode = mode == OperatingMode::kPosition ||
                             mode == OperatingMode::kExtendedPosition ||
                             mode == OperatingMode::kCurrentBasedPosition;
  double demand = 0;  // [current units] what the controller asks for
  if (torque_enabled() && position_mode) {
    double max_speed = Get(a::kVelocityLimit, 4) * kTicksPerSecPerVelocityUnit;
    const uint32_t profile = Get(a::kProfileVelocity, 4);
    if (profile > 0) max_speed = std::min(max_speed, profile * kTicksPerSecPerVelocityUnit);
    const double goal = static_cast<int32_t>(Get(a::kGoalPosition, 4));
    const double step = std::clamp((goal - position_) * std::min(1.0, dt_s / kLagTimeConstantS),
                                   -max_speed * dt_s, max_speed * dt_s);
    double next = position_ + step;
    if (obstacle_) {
      const double wall = *obstacle_;
      if ((position_ <= wall && next > wall) || (position_ >= wall && next < wall)) next = wall;
    }
    position_ = next;
    const double error = goal - position_;
    const bool blocked = obstacle_ && std::abs(position_ - *obstacle_) < 0.5 && std::abs(error) > 2;
    // Free motion draws a small current; pushing against an obstacle draws stiffness * error.
    demand = blocked ? kStiffnessCurrentPerTick * error
                     : 0.02 * (position_ - before) / dt_s + (error > 0 ? 5.0 : -5.0);
  } else if (!torque_enabled() && hand_target_) {
    const double hand_step = kHandSpeedTicksPerS * dt_s;
    position_ += std::clamp(*hand_target_ - position_, -hand_step, hand_step);
  }
  // Current-based position limits the current to Goal Current; otherwise the motor gives what
  // it has, and persistent saturation is an overload.
  const double max_current = model_.has_current ? model_.current_limit_max : 1000.0;
  const double limit = mode == OperatingMode::kCurrentBasedPosition
                           ? std::min<double>(std::abs(goal_current()), max_current)
                           : max_current;
  current_ = std::clamp(demand, -limit, limit);
  const bool saturated = std::abs(current_) >= 0.95 * max_current;
  saturated_s_ = saturated ? saturated_s_ + dt_s : 0;
  if (saturated_s_ >= kOverloadTimeS && (Get(a::kShutdown, 1) & hardware_error::kOverload)) {
    LatchHardwareError(hardware_error::kOverload);
    current_ = 0;
  }
  velocity_ = (position_ - before) / dt_s;
  PublishMotion();
}

void EmulatedServo::PublishMotion() {
  Set(a::kPresentPosition, 4, static_cast<uint32_t>(static_cast<int32_t>(std::lround(position_))));
  Set(a::kPresentVelocity, 4,
      static_cast<uint32_t>(
          static_cast<int32_t>(std::lround(velocity_ / kTicksPerSecPerVelocityUnit))));
  Set(a::kPresentCurrent, 2,
      static_cast<uint32_t>(static_cast<int16_t>(model_.has_current ? std::lround(current_) : 0)));
  Set(a::kMoving, 1,
      std::abs(velocity_ / kTicksPerSecPerVelocityUnit) > Get(a::kMovingThreshold, 4));
  Set(a::kPositionTrajectory, 4, Get(a::kGoalPosition, 4));
  Set(a::kRealtimeTick, 2, static_cast<uint32_t>(std::fmod(clock_ms_, 32768.0)));
}

}  // namespace msact::dxl
